"""The paper's two demonstration filters (DexH2R, Sec. IV-A "Demonstration Dataset").

1. **Rigid contact only** (:func:`check_rigid_grasp`). From the lift frame to the last frame,
   the demonstrated hand must hold the object the way a rigid robot hand could: the thumb tip
   and at least one other fingertip within ``contact_distance`` of the object surface, one such
   pair *opposed* (their friction cones can share a squeezing line), and no fingertip deeper
   than ``max_penetration`` inside the object.
   Grasps that work only because soft skin conforms or wraps, e.g. an upside-down bowl pinched
   on its dome, where both contact normals point up, have no opposed pair and fail.
2. **Stable start** (:func:`check_stable_start`). The object alone, dropped onto a flat table in
   its demonstrated start orientation, must stay put for ``settle_time`` seconds in MuJoCo: its
   centre of mass moves less than ``max_com_displacement`` and it turns less than
   ``max_rotation``.

Both return ``(ok, reason)``; ``reason`` is :data:`OK` or one of the rejection constants below,
so reasons can be counted. :func:`filter_demonstrations` applies them in that order.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import lru_cache

import mujoco
import numpy as np
import trimesh
from dm_control import mjcf
from scipy import ndimage
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from bench.config import require
from bench.human.demonstration import Demonstration
from bench.keypoints import FINGERTIPS
from bench.objects import load_mesh
from bench.scenes.table_top import SceneConfig, add_object

log = logging.getLogger(__name__)

OK = "ok"
FINGERTIP_PENETRATION = "fingertip penetration"
NO_THUMB_CONTACT = "no thumb contact"
NO_FINGER_CONTACT = "no finger contact"
NO_OPPOSING_CONTACT = "no opposing contact"
UNSTABLE_START = "unstable start"

_NORMAL_NEIGHBOURS = 8


@dataclass(frozen=True, kw_only=True)
class FilterConfig:
    """Thresholds of the two filters.

    Attributes:
        contact_distance: A fingertip keypoint at most this far outside the surface touches it (m).
        max_penetration: Deepest accepted fingertip keypoint inside the object (m).
        friction_coefficient: μ of the opposition test: thumb and finger normals may be up to
            ``2 atan μ`` (90° at μ = 1) from anti-parallel.
        min_hold_fraction: Fraction of the frames from the lift frame on that must pass the
            grasp test (1.0: every frame, the paper's reading).
        smoothing_time: Length (s) of the centred moving median applied to the object-frame
            fingertip positions before the grasp test, against keypoint noise (0: none).
        surface_spacing: Mean spacing of the surface samples of the distance queries (m);
            1 mm keeps the two sides of the bowl's 1 mm wall apart.
        settle_time: Simulated time of the stability test (s).
        max_com_displacement: Largest accepted centre-of-mass motion during it (m).
        max_rotation: Largest accepted rotation during it (rad).
        object_scale: Object scale in the stability test (1.0: real size, the human's object).
    """

    contact_distance: float = 0.015
    max_penetration: float = 0.01
    friction_coefficient: float = 1.0
    min_hold_fraction: float = 1.0
    smoothing_time: float = 0.3
    surface_spacing: float = 0.001
    settle_time: float = 2.0
    max_com_displacement: float = 0.005
    max_rotation: float = 0.05
    object_scale: float = 1.0

    def __post_init__(self) -> None:
        require(
            0.0 < self.min_hold_fraction <= 1.0,
            "min_hold_fraction",
            self.min_hold_fraction,
            "a fraction in (0, 1]",
        )
        for key in (
            "friction_coefficient",
            "smoothing_time",
            "max_com_displacement",
            "max_rotation",
        ):
            require(getattr(self, key) >= 0.0, key, getattr(self, key), "a value >= 0")
        for key in (
            "contact_distance",
            "max_penetration",
            "surface_spacing",
            "settle_time",
            "object_scale",
        ):
            require(getattr(self, key) > 0.0, key, getattr(self, key), "a value > 0")


@dataclass(frozen=True, kw_only=True)
class FilterResult:
    """Outcome of :func:`filter_demonstrations`.

    Attributes:
        kept: Demonstrations that pass both filters, in input order.
        rejected: ``(demo_id, reason)`` of the others, in input order.
        counts: Number of rejections per reason.
    """

    kept: list[Demonstration]
    rejected: list[tuple[str, str]]
    counts: dict[str, int] = field(default_factory=dict)


@dataclass(frozen=True, kw_only=True, eq=False)
class _Surface:
    points: np.ndarray
    normals: np.ndarray
    tree: cKDTree


@lru_cache(maxsize=32)
def _surface(name: str, spacing: float) -> _Surface:
    """Area-uniform surface samples of ``name`` (real size), ``area/spacing²`` of them, with face normals."""
    mesh = load_mesh(name)
    count = int(np.ceil(mesh.area / spacing**2))
    points, faces = trimesh.sample.sample_surface(mesh, count, seed=0)
    return _Surface(
        points=points, normals=np.asarray(mesh.face_normals[faces]), tree=cKDTree(points)
    )


def _closest(surface: _Surface, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Signed distance and outward surface normal for (N, 3) model-frame points.

    With ``s_0..s_7`` the 8 nearest samples and ``n_j`` their face normals, the normal is
    ``n = normalise(Σ_j [n_j·n_0 > 0] n_j)`` (neighbours across a thin wall, whose normals
    face the other way, are left out) and the signed distance ``d = sign((p − s_0)·n) ‖p − s_0‖``,
    negative inside. This needs no watertight mesh (most YCB scans are not) and is accurate to
    a fraction of the sample spacing near the surface.
    """
    dist, idx = surface.tree.query(points, k=_NORMAL_NEIGHBOURS)
    normals = surface.normals[idx]
    agree = np.einsum("nkj,nj->nk", normals, normals[:, 0]) > 0.0
    normal = np.einsum("nk,nkj->nj", agree.astype(float), normals)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    nearest = surface.points[idx[:, 0]]
    sign = np.where(np.einsum("nj,nj->n", points - nearest, normal) >= 0.0, 1.0, -1.0)
    return sign * dist[:, 0], normal


def _frame_reasons(
    tips: np.ndarray, signed: np.ndarray, normal: np.ndarray, config: FilterConfig
) -> list[str]:
    """Per frame the grasp verdict, from (F, 5, 3) fingertips with their signed distances and normals.

    Opposition test of the thumb tip ``p_t`` (outward surface normal ``n_t``) and a fingertip
    ``p_f`` (``n_f``), with ``u = (p_f − p_t)/‖p_f − p_t‖``:

    * antipodal normals, ``∠(n_t, −n_f) ≤ 2 atan μ``, i.e. ``n_t·n_f ≤ −cos(2 atan μ)``: only
      then can the two friction cones (half-angle ``atan μ``) share the line of a squeeze;
    * a squeeze, not a spread: ``−n_t·u > 0`` and ``n_f·u > 0``, each tip pushes towards the other.

    Normals at the closest surface points carry the angles because they barely move with
    keypoint noise, while ``u`` between two tips a few mm apart across a thin part (scissors,
    the bowl's rim) does; ``u`` only gives the sign.
    """
    cos_cone = np.cos(2.0 * np.arctan(config.friction_coefficient))
    touching = signed <= config.contact_distance
    chord = tips[:, 1:] - tips[:, :1]
    antipodal = np.einsum("fj,fkj->fk", normal[:, 0], normal[:, 1:]) <= -cos_cone
    squeeze = (np.einsum("fj,fkj->fk", normal[:, 0], chord) < 0.0) & (
        np.einsum("fkj,fkj->fk", normal[:, 1:], chord) > 0.0
    )
    opposed = touching[:, 1:] & antipodal & squeeze
    reasons = []
    for frame in range(len(signed)):
        if np.any(signed[frame] < -config.max_penetration):
            reasons.append(FINGERTIP_PENETRATION)
        elif not touching[frame, 0]:
            reasons.append(NO_THUMB_CONTACT)
        elif not touching[frame, 1:].any():
            reasons.append(NO_FINGER_CONTACT)
        elif not opposed[frame].any():
            reasons.append(NO_OPPOSING_CONTACT)
        else:
            reasons.append(OK)
    return reasons


def check_rigid_grasp(demo: Demonstration, config: FilterConfig | None = None) -> tuple[bool, str]:
    """Criterion 1: the lifted object is held by rigid, opposed fingertip contacts.

    For every frame ``t ≥ lift_frame`` the fingertips go to the object model frame by
    ``p_obj = R_tᵀ (p_t − o_t)`` (``o_t``, ``R_t`` the object pose), where a held grasp keeps
    them still, so a centred moving median over ``w = 2⌊smoothing_time·fps/2⌋ + 1`` frames
    (9 at 0.3 s and 30 fps; ends padded with the end values) removes tracking jitter without
    blurring a real release. The smoothed tips are tested in order:
    penetration (a tip's signed distance below ``−max_penetration``), thumb contact (signed
    distance ≤ ``contact_distance``), another fingertip in contact, and an opposed
    thumb–finger pair (see :func:`_frame_reasons`). The demonstration passes when at least
    ``min_hold_fraction`` of those frames pass; otherwise the reason is that of the first
    failing frame.

    Returns:
        ``(True, OK)`` or ``(False, reason)``.
    """
    config = config or FilterConfig()
    frames = slice(demo.lift_frame, demo.num_frames)
    rot = Rotation.from_quat(demo.object_quat[frames][:, [1, 2, 3, 0]]).as_matrix()
    tips = demo.keypoints[frames][:, list(FINGERTIPS)] - demo.object_pos[frames][:, None]
    local = np.einsum("fji,fkj->fki", rot, tips)
    window = 2 * int(config.smoothing_time * demo.fps / 2) + 1
    if window > 1:
        local = ndimage.median_filter(local, size=(window, 1, 1), mode="nearest")
    signed, normal = _closest(
        _surface(demo.object_name, config.surface_spacing), local.reshape(-1, 3)
    )
    count = len(local)
    reasons = _frame_reasons(local, signed.reshape(count, -1), normal.reshape(count, -1, 3), config)
    failing = [(demo.lift_frame + i, r) for i, r in enumerate(reasons) if r != OK]
    if len(failing) <= (1.0 - config.min_hold_fraction) * count + 1e-9:
        return True, OK
    frame, reason = failing[0]
    log.debug(
        "%s: %s at frame %d (%d of %d frames fail)",
        demo.demo_id,
        reason,
        frame,
        len(failing),
        count,
    )
    return False, reason


def _up_in_object_frame(quat: np.ndarray) -> tuple[float, float, float]:
    """The table's up axis in the object frame, ``R(q)ᵀ e_z``, rounded to 1e-3 (the cache key).

    On a flat table the object's fate depends on which of its directions points up, not on its
    yaw, so demonstrations that differ only by a turn about the vertical share one simulation.
    """
    w, x, y, z = np.asarray(quat, dtype=float)
    up = Rotation.from_quat([x, y, z, w]).inv().apply([0.0, 0.0, 1.0])
    ux, uy, uz = np.round(up, 3) + 0.0  # + 0.0 turns -0.0 into 0.0
    return float(ux), float(uy), float(uz)


def _tilt(up: tuple[float, float, float]) -> Rotation:
    """The shortest rotation ``R`` with ``R·up = e_z``: angle ``acos(u_z)`` about ``up × e_z``."""
    u = np.asarray(up) / np.linalg.norm(up)
    axis = np.cross(u, [0.0, 0.0, 1.0])
    angle = float(np.arccos(np.clip(u[2], -1.0, 1.0)))
    if np.linalg.norm(axis) < 1e-12:  # upright or upside down
        return Rotation.from_rotvec([angle, 0.0, 0.0])
    return Rotation.from_rotvec(angle * axis / np.linalg.norm(axis))


@lru_cache(maxsize=1024)
def settle_motion(
    name: str, up: tuple[float, float, float], scale: float, duration: float
) -> tuple[float, float]:
    """Largest centre-of-mass motion (m) and rotation (rad) of ``name`` left alone on a table.

    The object (scale ``scale``, real mass, collision = its convex hull, the scene's contact
    settings of :class:`~bench.scenes.table_top.SceneConfig`) starts at rest, turned by
    :func:`_tilt` so that its object-frame direction ``up`` points up, with its lowest hull
    vertex on the plane ``z = 0``, and is simulated for ``duration`` s. The hull is exact here:
    a lone rigid body on a plane only touches it at hull vertices. Rotation is
    ``θ = 2 arccos |⟨q_0, q_t⟩|``. Both are maxima over the run, sampled every 10 physics
    steps; a non-finite state gives ``(inf, inf)``. Cached per argument tuple.
    """
    config = SceneConfig(collision="hull")
    root = mjcf.RootElement(model="stability")
    root.option.timestep = config.timestep
    root.option.integrator = "implicitfast"
    root.option.cone = "elliptic"
    root.option.impratio = config.impratio
    root.worldbody.add("geom", name="table", type="plane", size=[2, 2, 0.1])
    add_object(root, name, scale, config)
    model = mujoco.MjModel.from_xml_string(root.to_xml_string(), root.get_assets())
    data = mujoco.MjData(model)
    tilt = _tilt(up)
    vertices = tilt.apply(load_mesh(name).convex_hull.vertices * scale)
    x, y, z, w = tilt.as_quat()
    data.qpos[:7] = [0.0, 0.0, -vertices[:, 2].min(), w, x, y, z]
    mujoco.mj_forward(model, data)
    body = model.body("object").id
    com0, quat0 = data.xipos[body].copy(), data.xquat[body].copy()
    moved = turned = 0.0
    chunk = 10
    for _ in range(int(np.ceil(duration / (chunk * model.opt.timestep)))):
        mujoco.mj_step(model, data, nstep=chunk)
        if not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
            return float("inf"), float("inf")
        moved = max(moved, float(np.linalg.norm(data.xipos[body] - com0)))
        dot = min(1.0, abs(float(np.dot(data.xquat[body], quat0))))
        turned = max(turned, 2.0 * float(np.arccos(dot)))
    return moved, turned


def check_stable_start(demo: Demonstration, config: FilterConfig | None = None) -> tuple[bool, str]:
    """Criterion 2: the object, alone on the table in its start pose, does not fall or roll.

    Only the start tilt matters: the up direction in the object frame under ``object_quat[0]``
    (:func:`_up_in_object_frame`, rounded to 1e-3). The object is dropped to the table (its
    recorded height, often a few mm off, its x, y and its yaw are not used) and
    :func:`settle_motion` measures COM motion ``Δc`` and rotation ``θ`` over ``settle_time``.
    Passes when ``Δc < max_com_displacement`` and ``θ < max_rotation``.

    Returns:
        ``(True, OK)`` or ``(False, UNSTABLE_START)``.
    """
    config = config or FilterConfig()
    moved, turned = settle_motion(
        demo.object_name,
        _up_in_object_frame(demo.object_quat[0]),
        config.object_scale,
        config.settle_time,
    )
    if moved < config.max_com_displacement and turned < config.max_rotation:
        return True, OK
    log.debug("%s: start pose unstable (COM %.4f m, %.3f rad)", demo.demo_id, moved, turned)
    return False, UNSTABLE_START


def filter_demonstrations(
    demos: Iterable[Demonstration], config: FilterConfig | None = None
) -> FilterResult:
    """Keeps the demonstrations that pass :func:`check_rigid_grasp` then :func:`check_stable_start`.

    A rejected demonstration is reported with the reason of the first criterion it fails.
    """
    config = config or FilterConfig()
    kept: list[Demonstration] = []
    rejected: list[tuple[str, str]] = []
    for demo in demos:
        ok, reason = check_rigid_grasp(demo, config)
        if ok:
            ok, reason = check_stable_start(demo, config)
        if ok:
            kept.append(demo)
        else:
            rejected.append((demo.demo_id, reason))
    counts = dict(Counter(reason for _, reason in rejected))
    log.info(
        "Demonstration filter kept %d of %d (%s)", len(kept), len(kept) + len(rejected), counts
    )
    return FilterResult(kept=kept, rejected=rejected, counts=counts)
