"""Augmentation of human demonstrations over the robot's workspace (DexH2R §III-A).

A trajectory ``τ = {(h_t, o_t)}`` of hand keypoints ``h_t`` and object poses ``o_t`` is
moved by one rigid transform ``T′`` (a translation in the table plane and a rotation about
gravity): ``h′_t = T′ h_t``, ``o′_t = T′ o_t``, which keeps the hand–object relative motion
exactly. The paper's procedure, as implemented here:

1. Sample an object start pose uniformly: position ``s ~ U(spec.workspace)`` and a yaw
   offset ``ψ ~ U(yaw_range)`` relative to the demonstration's own start; ``T′`` maps the
   original start ``p_0`` to it: ``T′ x = R_z(ψ) (x − p_0) + p_0 + (s − p_0)``.
2. Apply ``T′`` to the robot end-effector (palm-site) targets derived from the hand
   (:func:`palm_targets`), which keeps the robot–object relative pose.
3. Keep the candidate if palm IK finds every target (warm-started frame to frame) and the
   arm joints move no faster than their velocity limits allow (:func:`check_feasible`).

Each demonstration draws candidates until ``samples_per_demo`` are accepted or
``max_tries_per_demo`` were tried. With the paper's 12 per demonstration its 14 original
master-chef-can demonstrations become ``14 · (1 + 12) = 182`` with the originals.
The object position used throughout is the YCB model-frame origin the demonstrations store.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
import math
import multiprocessing
import os
from collections import Counter
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from bench.config import require
from bench.embodiments import EMBODIMENTS
from bench.embodiments.ik import PalmIK
from bench.embodiments.spec import EmbodimentSpec
from bench.errors import DataFormatError
from bench.fingerprint import code_fingerprint
from bench.human.demonstration import Demonstration, load_demonstration, save_demonstration
from bench.human.hand_frames import palm_center, wrist_frame
from bench.paths import cache_dir, content_key
from bench.scenes.table_top import Scene, SceneConfig, make_scene

log = logging.getLogger(__name__)

CACHE_VERSION = "augment-v1"
"""Part of the cache key: bump it when the augmentation's output changes."""
WARM_ITERATIONS = 50
"""IK iterations per frame after the first (warm-started from the previous frame)."""
IK_POS_TOL = 2e-3
"""IK position tolerance (m) at which iterations stop."""
IK_ROT_TOL = 2e-2
"""IK rotation tolerance (rad) at which iterations stop."""

FailedCheck = Literal["position_error", "rotation_error", "joint_step"]


@dataclass(frozen=True, kw_only=True)
class AugmentationConfig:
    """Parameters of :func:`augment`.

    Attributes:
        samples_per_demo: Accepted augmented copies wanted per demonstration.
        max_tries_per_demo: Candidates drawn per demonstration at most.
        yaw_range: Range (rad) of the yaw offset about gravity, uniform.
        seed: Seed of the sampling (combined with each demonstration id).
        max_position_error: Largest palm IK position error (m) of a feasible frame.
        max_rotation_error: Largest palm IK rotation error (rad) of a feasible frame.
        step_factor: Joint steps may reach ``step_factor · v_max · dt``. This test only
            rejects IK branch jumps ("temporally smooth joints"): a human hand scaled by α
            about the object often moves the arm faster than v_max (measured on the synthetic
            demos: steps of 3-7 rad/s on the UR5e), which the time base then removes by
            stretching time (``bench.human.timebase.stretch_to_velocity_limits``), as the
            paper interpolates robot trajectories to respect velocity limits.
    """

    samples_per_demo: int = 12
    max_tries_per_demo: int = 48
    yaw_range: tuple[float, float] = (-math.pi / 4, math.pi / 4)
    seed: int = 0
    max_position_error: float = 0.02
    max_rotation_error: float = 0.3
    step_factor: float = 3.0

    def __post_init__(self) -> None:
        require(
            0 <= self.samples_per_demo <= self.max_tries_per_demo,
            "samples_per_demo",
            self.samples_per_demo,
            f"an integer in [0, max_tries_per_demo={self.max_tries_per_demo}]",
        )
        require(
            self.yaw_range[0] <= self.yaw_range[1],
            "yaw_range",
            self.yaw_range,
            "a range [low, high] with low <= high",
        )
        require(self.seed >= 0, "seed", self.seed, "an integer >= 0")
        for key in ("max_position_error", "max_rotation_error", "step_factor"):
            require(getattr(self, key) > 0.0, key, getattr(self, key), "a value > 0")


@dataclass(frozen=True, kw_only=True)
class FeasibilityResult:
    """Outcome of :func:`check_feasible`.

    Attributes:
        feasible: Every frame passed.
        reason: Empty when feasible, else the control step, demo frame and failed check.
        max_position_error: Largest IK position error (m) over the frames checked.
        max_rotation_error: Largest IK rotation error (rad) over the frames checked.
        max_joint_step: Largest arm joint step |q_t − q_{t−1}| (rad) over the frames checked.
        failed_check: Which check failed; None when feasible.
        first_arm_q: Arm joints found for the first frame (a warm start for siblings).
    """

    feasible: bool
    reason: str
    max_position_error: float
    max_rotation_error: float
    max_joint_step: float
    failed_check: FailedCheck | None = None
    first_arm_q: np.ndarray | None = None


@dataclass(frozen=True, kw_only=True)
class ObjectCounts:
    """Candidates tried and accepted for one object."""

    tried: int
    accepted: int


@dataclass(frozen=True, kw_only=True)
class AugmentationResult:
    """Outcome of :func:`augment`.

    Attributes:
        demos: The accepted augmented copies (the originals are not included), ordered by
            parent id then copy number.
        per_object: Candidates tried and accepted per object name.
        rejections: Rejected candidates per failed check (see :class:`FeasibilityResult`).
    """

    demos: tuple[Demonstration, ...]
    per_object: dict[str, ObjectCounts]
    rejections: dict[str, int]

    @property
    def tried(self) -> int:
        return sum(c.tried for c in self.per_object.values())

    @property
    def accepted(self) -> int:
        return sum(c.accepted for c in self.per_object.values())


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of wxyz quaternions, broadcast over leading axes."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        axis=-1,
    )


def rigid_transform(
    demo: Demonstration, translation_xy: Sequence[float], yaw: float
) -> Demonstration:
    """Moves a whole demonstration by ``T′``: a yaw about the object's start, then a shift.

    With ``p_0`` the object's start position, ``t = (t_x, t_y, 0)`` and ``R = R_z(yaw)``::

        x′ = R (x − p_0) + p_0 + t        every keypoint and object position
        q′ = q_z(yaw) ⊗ q                  object orientation (wxyz)

    Hand keypoints in the object frame, ``R_o^T (k − p_o)``, are unchanged, so the hand–object
    relative pose is kept exactly; the object starts at ``p_0 + t`` with its yaw increased by
    ``yaw``.

    Args:
        demo: The demonstration.
        translation_xy: (t_x, t_y) in the table plane (m).
        yaw: Rotation about the table's z axis (rad).

    Returns:
        The transformed copy (id and metadata unchanged).
    """
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    pivot = demo.object_pos[0].copy()
    target = pivot + np.array([translation_xy[0], translation_xy[1], 0.0])
    yaw_quat = np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])
    return demo.with_updates(
        keypoints=(demo.keypoints - pivot) @ rot.T + target,
        object_pos=(demo.object_pos - pivot) @ rot.T + target,
        object_quat=_quat_mul(yaw_quat, demo.object_quat),
    )


def anchor_to_workspace(
    demos: Sequence[Demonstration], spec: EmbodimentSpec
) -> list[Demonstration]:
    """Places a human data set in front of a robot.

    Every human data set has its own table frame. One translation for the whole set,
    ``t = spec.object_xy − mean_i(p_0^i[x, y])`` (``p_0^i`` the object start of demo ``i``),
    puts the set's mean object start on the embodiment's default object spot and keeps the
    spread and orientation of the set (no yaw).

    Args:
        demos: The data set.
        spec: The embodiment.

    Returns:
        The translated demonstrations, in order.
    """
    if not demos:
        return []
    starts = np.array([d.object_pos[0, :2] for d in demos])
    shift = np.asarray(spec.object_xy, float) - starts.mean(axis=0)
    return [rigid_transform(d, shift, 0.0) for d in demos]


def palm_targets(
    demo: Demonstration, spec: EmbodimentSpec, step: int = 3
) -> tuple[np.ndarray, np.ndarray]:
    """Palm-site targets of the robot, one per control frame.

    For demo frames ``t = 0, step, 2·step, …`` (30 fps with ``step = 3``: the 10 Hz control
    rate), with ``o_t`` the object position and ``c(h_t)`` the palm centre
    (:func:`bench.human.hand_frames.palm_center`)::

        p_t = o_t + α (c(h_t) − o_t)       the paper's Eq. 3 scaling about the object
        R_t = wrist frame of h_t           same convention as the robot palm site

    Args:
        demo: A right-hand demonstration.
        spec: The embodiment (its ``alpha``).
        step: Demo frames per control frame.

    Returns:
        positions: (T′, 3) table frame (m).
        quats: (T′, 4) wxyz.

    Raises:
        DataFormatError: ``demo`` is a left-hand demonstration (the robots are right hands).
    """
    if demo.hand_side != "right":
        raise DataFormatError(
            f"{demo.demo_id}: a {demo.hand_side}-hand demonstration; the robot hands are right "
            "hands, mirror it first"
        )
    keypoints = demo.keypoints[::step]
    objects = demo.object_pos[::step]
    positions = objects + spec.alpha * (palm_center(keypoints) - objects)
    _, rotations = wrist_frame(keypoints)
    return positions, Rotation.from_matrix(rotations).as_quat(scalar_first=True)


def check_feasible(
    demo: Demonstration,
    scene: Scene,
    spec: EmbodimentSpec,
    *,
    max_position_error: float = 0.02,
    max_rotation_error: float = 0.3,
    step_factor: float = 1.2,
    seed_arm_q: np.ndarray | None = None,
) -> FeasibilityResult:
    """Whether the arm can follow the demonstration's palm targets smoothly.

    Palm IK runs along :func:`palm_targets` at the scene's control rate: the first target
    from the scene's home configuration (``PalmIK.solve_multi_seed``: the home seed, then
    random ones if it does not converge), every later one warm-started from the previous
    solution with ``WARM_ITERATIONS`` iterations. A frame passes when its IK errors are at
    most ``max_position_error`` and ``max_rotation_error`` and, after the first frame, every
    arm joint satisfies ``|q_t − q_{t−1}| ≤ step_factor · v_max · dt`` with ``v_max`` from
    ``spec.arm_velocity_limits`` and ``dt`` the control period. The check stops at the first
    failing frame. Collisions are not checked.

    Args:
        demo: The (augmented) demonstration.
        scene: A scene of ``spec`` (any object: only the arm's kinematics are used).
        spec: The embodiment.
        max_position_error: Position error bound (m).
        max_rotation_error: Rotation error bound (rad).
        step_factor: Factor on the per-step joint bound.
        seed_arm_q: Arm joints to warm-start the first frame from (e.g. the first frame of a
            sibling candidate); the home-and-random-seeds search runs only if it fails.

    Returns:
        The verdict; ``reason`` names the first failing frame and check.
    """
    step = max(1, round(demo.fps * scene.dt))
    dt = step / demo.fps
    positions, quats = palm_targets(demo, spec, step)
    index = scene.index
    arm_adr = index.qpos_adr[: index.num_arm]
    v_max = np.asarray(spec.arm_velocity_limits, float)
    bound = step_factor * v_max * dt
    ik = PalmIK(scene.model, index)
    qpos = scene.model.qpos0.copy()
    qpos[index.qpos_adr] = scene.home
    previous: np.ndarray | None = None
    first_arm_q: np.ndarray | None = None
    worst_pos = worst_rot = worst_step = 0.0
    for k, (position, quat) in enumerate(zip(positions, quats, strict=True)):
        if previous is None:
            result = None
            if seed_arm_q is not None:
                seeded = qpos.copy()
                seeded[arm_adr] = seed_arm_q
                result = ik.solve(
                    seeded,
                    position,
                    quat,
                    iterations=WARM_ITERATIONS,
                    pos_tol=IK_POS_TOL,
                    rot_tol=IK_ROT_TOL,
                )
            if result is None or not result.converged:
                result = ik.solve_multi_seed(
                    qpos, position, quat, pos_tol=IK_POS_TOL, rot_tol=IK_ROT_TOL
                )
            first_arm_q = result.arm_q
        else:
            result = ik.solve(
                qpos,
                position,
                quat,
                iterations=WARM_ITERATIONS,
                pos_tol=IK_POS_TOL,
                rot_tol=IK_ROT_TOL,
            )
        worst_pos = max(worst_pos, result.position_error)
        worst_rot = max(worst_rot, result.rotation_error)
        where = f"control step {k} (demo frame {k * step})"
        failed: FailedCheck | None = None
        if result.position_error > max_position_error:
            failed = "position_error"
            reason = (
                f"{where}: IK position error {result.position_error:.3f} m > {max_position_error} m"
            )
        elif result.rotation_error > max_rotation_error:
            failed = "rotation_error"
            reason = (
                f"{where}: IK rotation error {result.rotation_error:.3f} rad > "
                f"{max_rotation_error} rad"
            )
        elif previous is not None:
            jump = np.abs(result.arm_q - previous)
            worst_step = max(worst_step, float(jump.max()))
            j = int(np.argmax(jump / bound))
            if jump[j] > bound[j]:
                failed = "joint_step"
                reason = (
                    f"{where}: joint step {jump[j]:.3f} rad on {index.joint_names[j]} > "
                    f"{bound[j]:.3f} rad ({step_factor} · {v_max[j]} rad/s · {dt:.3f} s)"
                )
        if failed is not None:
            return FeasibilityResult(
                feasible=False,
                reason=reason,
                max_position_error=worst_pos,
                max_rotation_error=worst_rot,
                max_joint_step=worst_step,
                failed_check=failed,
                first_arm_q=first_arm_q,
            )
        previous = result.arm_q
        qpos[arm_adr] = previous
    return FeasibilityResult(
        feasible=True,
        reason="",
        max_position_error=worst_pos,
        max_rotation_error=worst_rot,
        max_joint_step=worst_step,
        first_arm_q=first_arm_q,
    )


def _demo_seed(seed: int, demo_id: str) -> int:
    return int.from_bytes(hashlib.sha256(f"{seed}:{demo_id}".encode()).digest()[:8], "little")


def _augment_one(
    demo: Demonstration,
    scene: Scene,
    spec: EmbodimentSpec,
    config: AugmentationConfig,
    rejections: Counter[str],
) -> tuple[list[Demonstration], int]:
    """Accepted copies of ``demo`` and the number of candidates tried."""
    rng = np.random.default_rng(_demo_seed(config.seed, demo.demo_id))
    (x_lo, x_hi), (y_lo, y_hi) = spec.workspace
    start = demo.object_pos[0, :2]
    accepted: list[Demonstration] = []
    tried = 0
    seed_arm_q = None  # the first frame of the last feasible sibling: a close warm start
    while len(accepted) < config.samples_per_demo and tried < config.max_tries_per_demo:
        tried += 1
        x, y = rng.uniform((x_lo, y_lo), (x_hi, y_hi))
        yaw = float(rng.uniform(*config.yaw_range))
        dx, dy = float(x - start[0]), float(y - start[1])
        candidate = rigid_transform(demo, (dx, dy), yaw)
        verdict = check_feasible(
            candidate,
            scene,
            spec,
            max_position_error=config.max_position_error,
            max_rotation_error=config.max_rotation_error,
            step_factor=config.step_factor,
            seed_arm_q=seed_arm_q,
        )
        if not verdict.feasible:
            rejections[str(verdict.failed_check)] += 1
            continue
        seed_arm_q = verdict.first_arm_q
        accepted.append(
            candidate.with_updates(
                demo_id=f"{demo.demo_id}/aug{len(accepted):02d}",
                metadata={
                    **demo.metadata,
                    "parent_id": demo.demo_id,
                    "dx": str(dx),
                    "dy": str(dy),
                    "yaw": str(yaw),
                },
            )
        )
    return accepted, tried


IK_SCENE_OBJECT = "061_foam_brick"
"""The object of the scene used for feasibility IK: any object does (its joint is frozen)."""

_worker_scene: Scene | None = None


def _init_worker(embodiment: str) -> None:
    global _worker_scene
    _worker_scene = make_scene(embodiment, IK_SCENE_OBJECT, config=SceneConfig(collision="hull"))


def _augment_task(
    task: tuple[Demonstration, str, AugmentationConfig],
) -> tuple[list[Demonstration], int, Counter[str]]:
    demo, embodiment, config = task
    if _worker_scene is None:
        _init_worker(embodiment)
    assert _worker_scene is not None
    rejections: Counter[str] = Counter()
    copies, tried = _augment_one(
        demo, _worker_scene, EMBODIMENTS.get(embodiment), config, rejections
    )
    return copies, tried, rejections


def _run(
    demos: Sequence[Demonstration], spec: EmbodimentSpec, config: AugmentationConfig, workers: int
) -> AugmentationResult:
    """Augments ``demos`` in order, on ``workers`` processes (fork); results keep the input order."""
    accepted: list[Demonstration] = []
    tried: Counter[str] = Counter()
    kept: Counter[str] = Counter()
    rejections: Counter[str] = Counter()
    tasks = [(demo, spec.name, config) for demo in demos]
    progress = tqdm(total=len(demos), desc=f"augmenting for {spec.name}", unit="demo")
    if workers > 1 and len(demos) > 1:
        pool = multiprocessing.get_context("fork").Pool(
            workers, initializer=_init_worker, initargs=(spec.name,)
        )
        results = pool.imap(_augment_task, tasks)
    else:
        pool, results = None, map(_augment_task, tasks)
    try:
        for demo, (copies, n, rejected) in zip(demos, results, strict=True):
            accepted.extend(copies)
            tried[demo.object_name] += n
            kept[demo.object_name] += len(copies)
            rejections.update(rejected)
            progress.update()
            progress.set_postfix(accepted=len(accepted), tried=sum(tried.values()))
    finally:
        progress.close()
        if pool is not None:
            pool.close()
            pool.join()
    log.info(
        "augmented %d demonstrations for %s: %d of %d candidates accepted; rejections %s",
        len(demos),
        spec.name,
        len(accepted),
        sum(tried.values()),
        dict(rejections),
    )
    return AugmentationResult(
        demos=tuple(accepted),
        per_object={n: ObjectCounts(tried=tried[n], accepted=kept[n]) for n in sorted(tried)},
        rejections=dict(sorted(rejections.items())),
    )


def _cache_key(
    demos: Sequence[Demonstration], spec: EmbodimentSpec, config: AugmentationConfig
) -> str:
    """16 hex digits of the SHA-256 of the version, config, spec, ids and demo contents."""
    header = {
        "version": CACHE_VERSION,
        "config": asdict(config),
        "spec": repr(spec),
        "demo_ids": [d.demo_id for d in demos],
    }
    chunks = [
        chunk
        for d in demos
        for chunk in (
            *(
                np.ascontiguousarray(array, dtype=np.float64).tobytes()
                for array in (d.keypoints, d.object_pos, d.object_quat)
            ),
            f"{d.fps}:{d.contact_frame}:{d.lift_frame}:{d.hand_side}".encode(),
        )
    ]
    return content_key(header, *chunks)


def _load_cache(directory: Path) -> AugmentationResult | None:
    manifest_path = directory / "manifest.json"
    if not manifest_path.is_file():
        return None
    try:
        manifest = json.loads(manifest_path.read_text())
        return AugmentationResult(
            demos=tuple(load_demonstration(directory / f) for f in manifest["files"]),
            per_object={n: ObjectCounts(**c) for n, c in manifest["per_object"].items()},
            rejections={str(k): int(v) for k, v in manifest["rejections"].items()},
        )
    except (ValueError, KeyError, TypeError) as exc:  # DataFormatError and JSONDecodeError too
        log.warning("ignoring unreadable augmentation cache %s (%s); recomputing", directory, exc)
        return None


def _save_cache(directory: Path, result: AugmentationResult) -> None:
    """One ``.npz`` per demonstration, then ``manifest.json`` atomically (its presence = complete)."""
    directory.mkdir(parents=True, exist_ok=True)
    files = []
    for i, demo in enumerate(result.demos):
        files.append(f"{i:05d}.npz")
        save_demonstration(demo, directory / files[-1])
    manifest = {
        "version": CACHE_VERSION,
        "fingerprint": code_fingerprint(),  # the code that augmented (provenance, not a key)
        "files": files,
        "per_object": {n: asdict(c) for n, c in result.per_object.items()},
        "rejections": result.rejections,
    }
    tmp = directory / f".manifest.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(manifest, indent=2))
    os.replace(tmp, directory / "manifest.json")


def augment(
    demos: Sequence[Demonstration],
    embodiment: str,
    config: AugmentationConfig | None = None,
    workers: int | None = None,
) -> AugmentationResult:
    """Augments demonstrations over ``embodiment``'s workspace (see the module docstring).

    Demonstrations are processed in order of their ids on one scene of the embodiment per
    worker (only the arm's kinematics matter); candidate ``k`` accepted for demo ``d`` gets
    id ``f"{d.demo_id}/aug{k:02d}"`` and metadata ``parent_id``, ``dx``, ``dy`` (m) and
    ``yaw`` (rad) of its ``T′`` (:func:`rigid_transform`). Sampling is deterministic per
    ``(config.seed, demo_id)``. The result is cached under
    ``cache_dir()/human/augmented/<embodiment>/<key>/`` (key: 16 hex digits of a SHA-256 over
    :data:`CACHE_VERSION`, the config, the embodiment spec, the sorted demo ids and the demos'
    contents) and loaded from there when present.

    Args:
        demos: Right-hand demonstrations with unique ids, in any table frame.
        embodiment: Registered embodiment name.
        config: Parameters; defaults to :class:`AugmentationConfig()`.
        workers: Processes (fork) checking candidates; None: up to 2 (the results do not
            depend on it).

    Returns:
        The accepted copies with counts per object and per rejection reason.

    Raises:
        DataFormatError: two demonstrations share an id, or one is a left-hand demonstration.
        UnknownNameError: unknown embodiment.
    """
    config = config or AugmentationConfig()
    spec = EMBODIMENTS.get(embodiment)
    ordered = sorted(demos, key=lambda d: d.demo_id)
    ids = [d.demo_id for d in ordered]
    duplicates = sorted({i for i, j in itertools.pairwise(ids) if i == j})
    if duplicates:
        raise DataFormatError(f"duplicate demonstration ids: {', '.join(duplicates)}")
    directory = cache_dir() / "human" / "augmented" / spec.name / _cache_key(ordered, spec, config)
    cached = _load_cache(directory)
    if cached is not None:
        log.info("loaded %d augmented demonstrations from %s", len(cached.demos), directory)
        return cached
    result = _run(
        ordered, spec, config, workers if workers is not None else min(2, os.cpu_count() or 1)
    )
    _save_cache(directory, result)
    return result


def plot_distribution(
    original: Sequence[Demonstration],
    augmented: Sequence[Demonstration],
    spec: EmbodimentSpec,
    path: str | os.PathLike[str],
) -> Path:
    """Saves the paper's "data distribution" figure: object start positions over the workspace.

    A top view of the table frame: the original (anchored) and augmented object start xy, the
    workspace rectangle and the robot base, with counts in the legend.

    Args:
        original: The original demonstrations (anchored with :func:`anchor_to_workspace`).
        augmented: The augmented copies.
        spec: The embodiment (workspace and base position).
        path: PNG file to write.

    Returns:
        ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig = Figure(figsize=(6.0, 6.0))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    (x_lo, x_hi), (y_lo, y_hi) = spec.workspace
    ax.add_patch(
        Rectangle(
            (x_lo, y_lo),
            x_hi - x_lo,
            y_hi - y_lo,
            fill=False,
            linestyle="--",
            edgecolor="0.4",
            label="workspace",
        )
    )
    for demos, name, style in (
        (augmented, "augmented", {"s": 14, "color": "tab:orange", "alpha": 0.7}),
        (original, "original", {"s": 36, "color": "tab:blue", "edgecolors": "k"}),
    ):
        starts = np.array([d.object_pos[0, :2] for d in demos]).reshape(-1, 2)
        ax.scatter(starts[:, 0], starts[:, 1], label=f"{name} ({len(demos)})", **style)
    ax.plot(spec.base_pos[0], spec.base_pos[1], "ks", markersize=10, label="robot base")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    ax.set_title(f"Object start positions, {spec.name}")
    ax.legend(loc="best")
    ax.grid(alpha=0.3)
    fig.savefig(path, dpi=150, bbox_inches="tight")
    return path
