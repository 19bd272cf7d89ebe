"""Synthetic grasp-and-lift demonstrations: the embedded default data source.

DexYCB cannot be downloaded here, so demonstrations are synthesised in its
style: about 25 trajectories per object, 30 fps, a right hand reaching from
20-35 cm away, closing on the real-size object and lifting it 10-25 cm.

Table frame: z up, the table top at z = 0, the robot at the origin facing +x;
objects rest in their resting orientation (``bench.objects.rest_orientation``:
upright for all but the clamp) turned by a random yaw about z, at
x ∈ [0.45, 0.60] m, y ∈ [-0.10, 0.10] m, their origin ``rest_height`` above the table.

Phases (durations drawn per trajectory):

1. rest: the hand still for 0.3-0.8 s, 20-38 cm from the object's centre of mass on the
   wrist's side and above it, in a rest pose between the flat, splayed hand and a loosely
   curled one (curl ~ Beta(½, ½));
2. reach to a pre-grasp pose 3-6 cm back along the palm normal, with a
   minimum-jerk profile ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` (``1.875·D/T`` peak speed
   on a line of length D) plus an arc ``b·sin(π s)`` (``|b|`` up to 0.17 D), its
   duration set for a peak wrist speed of 0.4-0.8 m/s (at least 0.4 s), rotating
   ``R(s) = R₀ exp(s log(R₀ᵀ R_g))``. Meanwhile the fingers open from the rest pose to the
   widest aperture (20-60 % of the way from the preshape to the flat hand) as the reach
   starts and shape to the preshape as it ends, each a minimum-jerk joint move;
3. approach along the palm normal to the grasp (0.3-0.5 s), the fingers in the preshape;
4. close the fingers along their planned paths onto the surface (at least 0.15 s);
5. hold 0.1-0.3 s, then lift: the centre of mass rises by the lift height and
   drifts up to 8 cm towards the robot and ±5 cm sideways over 1-2 s while the
   hand turns (yaw up to ±25°, tilt up to 20°) about the centre of mass, the
   rotation following ``s²`` so it starts after the object clears the table;
6. hold until the trajectory lasts 3-6 s.

Finger moves run at a peak joint speed ω drawn per trajectory from ``joint_speed_range``
(3.9-4.3 rad/s, under 0.15 rad a frame at 30 fps), each at its own pace. In the opening and
the shaping every joint moves for ``T_j = 1.875 |Δq_j| / ω`` (its minimum-jerk peak at ω),
the joints of a finger centred on the middle of its longest move; in the closure every
finger walks its path for ``T_f = 1.875 s_f / ω`` (``s_f`` its path's joint span, at least
0.15 s), all fingers ending together. A joint or finger with less to travel is done sooner;
a reach lengthens when its finger moves need longer.

The object rests until the hand takes it and then moves rigidly with the
wrist: ``T_obj(t) = T_wrist(t) · T_wrist(t_c)⁻¹ · T_obj(t_c)`` for t after the
contact frame ``t_c`` (the wrist does not move between contact and lift).
Perception noise, applied to the keypoints only and in hand-pose space, as a hand-model
fit (MANO in DexYCB) makes it: the keypoints are those of the hand model at a noisy wrist
position, wrist orientation and joint angles, so bone lengths and the hand's shape are kept
(independent noise per keypoint would open and close the grip by several millimetres from
frame to frame). Each noisy quantity x gets white Gaussian jitter plus a slow bias, an AR(1)
process ``b_{k+1} = ρ b_k + √(1−ρ²) σ_b ε`` with ``ρ = exp(−1/(fps·τ_b))``: wrist position
jitter ``noise_sigma`` and bias ``noise_bias_sigma`` (m, per axis), wrist rotation jitter and
bias ``noise_rotation_sigma`` (rad, a rotation vector per axis, applied about the wrist) and
white joint-angle jitter ``noise_joint_sigma`` (rad). The amplitudes are assumptions of this
generator (a few millimetres and about a degree), not measured DexYCB statistics.

Every trajectory is a function of ``(config, object, index)`` only: its random
stream is seeded from SHA-256 of ``"{seed}/{object}/{index}"``, so the same
demonstration comes out whatever the number of workers, and a noise-free
config (every ``noise_*`` amplitude 0) gives the same motion as the noisy one.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import multiprocessing
import os
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation
from tqdm import tqdm

from bench.config import require
from bench.errors import DataFormatError
from bench.human.demonstration import Demonstration, load_demonstration, save_demonstration
from bench.human.synthetic.grasps import (
    CONTACT_TOL,
    FINGER_MARGIN,
    Grasp,
    ObjectGeometry,
    object_geometry,
    synthesize_grasp,
)
from bench.human.synthetic.hand_model import HandModel, clip_joints, couple_dip, segment_points
from bench.objects import object_key
from bench.paths import cache_dir, content_key

log = logging.getLogger(__name__)

GENERATOR_VERSION = 4
"""Bumped whenever the generated data change; part of the cache key."""
_MAX_TRIES = 20
_FLAT_HAND = couple_dip(
    np.array(
        [
            [0.45, -0.25, -0.10, 0.05],
            [0.22, -0.15, 0.02, 0.0],
            [0.0, -0.12, 0.02, 0.0],
            [-0.22, -0.12, 0.02, 0.0],
            [-0.40, -0.10, 0.02, 0.0],
        ]
    ).ravel()
)
"""The open hand stretched flat with the fingers spread (the widest hand aperture)."""
_CURLED_HAND = couple_dip(
    np.array(
        [
            [0.10, 0.45, 0.45, 0.50],
            [0.02, 1.20, 1.75, 0.0],
            [0.0, 1.30, 1.80, 0.0],
            [-0.02, 1.35, 1.80, 0.0],
            [-0.05, 1.40, 1.80, 0.0],
        ]
    ).ravel()
)
"""The relaxed, loosely curled hand resting before a reach."""


@dataclass(frozen=True, kw_only=True)
class SyntheticConfig:
    """Settings of the synthetic data set (all lengths in metres, angles in radians).

    Attributes:
        trajectories_per_object: Demonstrations per object (DexYCB: about 25).
        seed: Master seed.
        fps: Frame rate.
        noise_sigma: Standard deviation of the white wrist-position jitter, per axis.
        noise_bias_sigma: Stationary standard deviation of the slow wrist-position bias.
        noise_rotation_sigma: Standard deviation of the white wrist-rotation jitter and of the
            slow rotation bias (rad, per rotation-vector axis).
        noise_joint_sigma: Standard deviation of the white joint-angle jitter (rad).
        noise_bias_timescale: Correlation time of the biases, s.
        size_range: Range of the subject's hand size factor (1 = a hand 189 mm long; the
            default spans about the 5th-percentile woman to the 95th-percentile man).
        lift_height_range: Range of the rise of the object's centre of mass.
        object_x_range: Range of the object's x on the table.
        object_y_range: Range of the object's y on the table.
        reach_distance_range: How much farther from the object's centre of mass than the
            pre-grasp wrist the reach starts (at most 38 cm from it).
        reach_speed_range: Peak wrist speed of the reach, m/s.
        joint_speed_range: Range of the peak joint speed ω of the finger moves, rad/s (each
            joint of the opening and shaping and each finger's fastest closing joint peaks
            at ω).
        rest_range: Duration of the still hand before the reach, s.
        min_close: Shortest duration of a finger's closure, s (longer when its joints must
            move farther than ``joint_speed_range`` allows).
        carry_yaw_max: Largest yaw of the hand while carrying.
        carry_tilt_max: Largest tilt of the hand while carrying.
        duration_range: Range of the trajectory length, s.
    """

    trajectories_per_object: int = 25
    seed: int = 0
    fps: float = 30.0
    noise_sigma: float = 0.003
    noise_bias_sigma: float = 0.003
    noise_rotation_sigma: float = 0.01
    noise_joint_sigma: float = 0.01
    noise_bias_timescale: float = 1.0
    size_range: tuple[float, float] = (0.84, 1.09)
    lift_height_range: tuple[float, float] = (0.10, 0.25)
    object_x_range: tuple[float, float] = (0.45, 0.60)
    object_y_range: tuple[float, float] = (-0.10, 0.10)
    reach_distance_range: tuple[float, float] = (0.14, 0.24)
    reach_speed_range: tuple[float, float] = (0.4, 0.8)
    joint_speed_range: tuple[float, float] = (3.9, 4.3)
    rest_range: tuple[float, float] = (0.3, 0.8)
    min_close: float = 0.15
    carry_yaw_max: float = math.radians(25.0)
    carry_tilt_max: float = math.radians(20.0)
    duration_range: tuple[float, float] = (3.0, 6.0)

    def __post_init__(self) -> None:
        require(
            self.trajectories_per_object >= 1,
            "trajectories_per_object",
            self.trajectories_per_object,
            "an integer >= 1",
        )
        require(self.seed >= 0, "seed", self.seed, "an integer >= 0")
        require(self.fps > 0.0, "fps", self.fps, "a frame rate > 0")
        for key in (
            "noise_sigma",
            "noise_bias_sigma",
            "noise_rotation_sigma",
            "noise_joint_sigma",
            "carry_yaw_max",
            "carry_tilt_max",
        ):
            require(getattr(self, key) >= 0.0, key, getattr(self, key), "a value >= 0")
        require(
            self.noise_bias_timescale > 0.0,
            "noise_bias_timescale",
            self.noise_bias_timescale,
            "a time > 0 s",
        )
        require(self.min_close > 0.0, "min_close", self.min_close, "a duration > 0 s")
        for key in (
            "size_range",
            "lift_height_range",
            "object_x_range",
            "object_y_range",
            "reach_distance_range",
            "reach_speed_range",
            "joint_speed_range",
            "rest_range",
            "duration_range",
        ):
            low, high = getattr(self, key)
            require(low <= high, key, getattr(self, key), "a range [low, high] with low <= high")
        for key in ("size_range", "reach_speed_range", "joint_speed_range", "duration_range"):
            require(getattr(self, key)[0] > 0.0, key, getattr(self, key), "a range of values > 0")


def min_jerk(tau: np.ndarray) -> np.ndarray:
    """Minimum-jerk profile ``s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` for τ clipped to [0, 1]."""
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def demo_seed(seed: int, object_name: str, index: int) -> int:
    """64-bit seed of one trajectory from SHA-256 of ``"{seed}/{object_name}/{index}"``."""
    digest = hashlib.sha256(f"{seed}/{object_name}/{index}".encode()).digest()
    return int.from_bytes(digest[:8], "little")


def _slerp(start: np.ndarray, end: np.ndarray, s: np.ndarray) -> np.ndarray:
    """``start · exp(s · log(startᵀ end))`` for (T,) fractions; (T, 3, 3)."""
    rotvec = Rotation.from_matrix(start.T @ end).as_rotvec()
    return start @ Rotation.from_rotvec(s[:, None] * rotvec).as_matrix()


@dataclass(frozen=True, kw_only=True)
class _Timing:
    rest: float
    reach: float
    approach: float
    close: float
    hold: float
    lift: float
    end: float

    @property
    def starts(self) -> tuple[float, ...]:
        """Start times of reach, approach, close, hold, lift and the final hold."""
        return tuple(
            np.cumsum([self.rest, self.reach, self.approach, self.close, self.hold, self.lift])
        )


@dataclass(frozen=True, kw_only=True)
class _Motion:
    """Noise-free motion in the table frame.

    Wrist position (T, 3) and rotation (T, 3, 3), joints (T, 20), object model-frame origin
    (T, 3) and rotation (T, 3, 3), and the rise of the centre of mass.
    """

    wrist_pos: np.ndarray
    wrist_rot: np.ndarray
    joints: np.ndarray
    object_pos: np.ndarray
    object_rot: np.ndarray
    lift_height: float


def _plan(
    geom: ObjectGeometry,
    grasp: Grasp,
    object_pos: np.ndarray,
    config: SyntheticConfig,
    rng: np.random.Generator,
) -> tuple[_Timing, _Motion]:
    """One draw of the start pose, timing and lift of a demonstration of ``grasp``."""
    yaw = Rotation.from_euler("z", grasp.object_yaw).as_matrix()
    com = object_pos + yaw @ geom.com
    rot_g = yaw @ grasp.wrist_rot
    pos_g = object_pos + yaw @ grasp.wrist_pos
    pre = pos_g - rng.uniform(0.03, 0.06) * rot_g[:, 0]
    # Start: out from the centre of mass through the pre-grasp wrist, raised and turned a little.
    out = pre - com
    azimuth = np.arctan2(out[1], out[0]) + rng.uniform(-0.25, 0.25)
    elevation = np.clip(
        np.arctan2(out[2], np.hypot(out[0], out[1])) + rng.uniform(0.15, 0.6), 0.2, 1.2
    )
    direction = np.array(
        [
            np.cos(elevation) * np.cos(azimuth),
            np.cos(elevation) * np.sin(azimuth),
            np.sin(elevation),
        ]
    )
    start = (
        com + min(np.linalg.norm(out) + rng.uniform(*config.reach_distance_range), 0.38) * direction
    )
    rot_0 = rot_g @ Rotation.from_rotvec(rng.normal(size=3) * 0.2).as_matrix()
    reach = np.linalg.norm(pre - start)
    sideways = np.cross(_unit_horizontal(pre - start), [0.0, 0.0, 1.0])
    arc = reach * (
        rng.uniform(0.05, 0.15) * np.array([0.0, 0.0, 1.0]) + rng.uniform(-0.08, 0.08) * sideways
    )
    # The reach p(s) = p0 + s Δ + sin(πs) b, s = s(t/T), peaks at max_τ |Δ + π cos(πs) b| s'(τ)/T.
    tau = np.linspace(0.0, 1.0, 501)
    s = min_jerk(tau)
    profile = np.linalg.norm((pre - start) + np.pi * np.cos(np.pi * s)[:, None] * arc, axis=1)
    peak = float(np.max(profile * np.gradient(s, tau)))
    # The fingers: rest pose -> widest aperture -> preshape during the reach, then the closure.
    # A min-jerk move by Δq over T peaks at 1.875 |Δq| / T: every joint of the opening and the
    # shaping peaks at ω, the joints of a finger centred on one middle; every finger walks its
    # closing path with its fastest joint at ω. What has less to travel is done sooner.
    omega = rng.uniform(*config.joint_speed_range)
    rest_pose = _rest_pose(grasp, rng)
    widest = clip_joints(grasp.preshape + rng.uniform(0.2, 0.6) * (_FLAT_HAND - grasp.preshape))
    opening = _move_times(widest - rest_pose, omega)
    shaping = _move_times(grasp.preshape - widest, omega)
    spans = np.array([_path_joint_span(path) for path in grasp.paths])
    closing = np.maximum(config.min_close, _move_times(spans, omega))
    reach = max(0.4, peak / rng.uniform(*config.reach_speed_range), opening.max() + shaping.max())
    timing = _Timing(
        rest=rng.uniform(*config.rest_range),
        reach=reach,
        approach=rng.uniform(0.3, 0.5),
        close=float(closing.max()),
        hold=rng.uniform(0.1, 0.3),
        lift=rng.uniform(1.0, 2.0),
        end=0.0,
    )
    # Whole frames: ceil(total·fps) + 1 of them span [total, total + 1/fps) ⊂ duration_range.
    busy = timing.starts[-1]
    low, high = config.duration_range[0], config.duration_range[1] - 1.0 / config.fps
    total = float(np.clip(rng.uniform(low, high), max(low, busy + 0.2), high))
    timing = _Timing(**{**asdict(timing), "end": total - busy})

    t = np.arange(int(np.ceil(total * config.fps - 1e-9)) + 1) / config.fps
    t_reach, t_app, t_close, _, t_lift, _ = timing.starts
    s_reach = min_jerk((t - t_reach) / timing.reach)
    s_app = min_jerk((t - t_app) / timing.approach)
    s_lift = min_jerk((t - t_lift) / timing.lift)
    # Opening right after the reach starts, the widest aperture held, shaping just before the
    # approach, (T, 20); every finger's closure ends with the closing phase, (T, 5).
    s_open = _finger_moves(t, opening, start=t_reach)
    s_shape = _finger_moves(t, shaping, end=t_app)
    s_close = min_jerk((t[:, None] - (t_close + timing.close - closing)) / closing)

    wrist = start + s_reach[:, None] * (pre - start) + np.sin(np.pi * s_reach)[:, None] * arc
    wrist = wrist + s_app[:, None] * (pos_g - pre)
    rot = _slerp(rot_0, rot_g, s_reach)
    reaching = rest_pose + s_open * (widest - rest_pose) + s_shape * (grasp.preshape - widest)
    joints = np.where((t < t_close)[:, None], reaching, grasp.closing_joints(s_close))

    height = rng.uniform(*config.lift_height_range)
    shift = np.array([rng.uniform(-0.08, 0.0), rng.uniform(-0.05, 0.05), height])
    tilt_axis = rng.uniform(-np.pi, np.pi)
    carry = Rotation.from_rotvec(
        rng.uniform(-config.carry_yaw_max, config.carry_yaw_max) * np.array([0.0, 0.0, 1.0])
    ) * Rotation.from_rotvec(
        rng.uniform(0.0, config.carry_tilt_max)
        * np.array([np.cos(tilt_axis), np.sin(tilt_axis), 0.0])
    )
    turn = Rotation.from_rotvec(s_lift[:, None] ** 2 * carry.as_rotvec()).as_matrix()
    moved = com + s_lift[:, None] * shift
    motion = _Motion(
        wrist_pos=moved + np.einsum("tij,tj->ti", turn, wrist - com),
        wrist_rot=turn @ rot,
        joints=joints,
        object_pos=moved + turn @ (object_pos - com),
        object_rot=turn @ yaw @ geom.rest_rotation,
        lift_height=height,
    )
    return timing, motion


def _move_times(delta: np.ndarray, omega: float) -> np.ndarray:
    """Durations of min-jerk moves by ``delta`` (elementwise) that peak at ``omega``.

    ``T = 1.875 · |Δq| / ω``, the peak of ``Δq · s'(t/T) / T``; at least 0.1 s.
    """
    return np.maximum(0.1, 1.875 * np.abs(delta) / omega)


def _finger_moves(
    t: np.ndarray, durations: np.ndarray, *, start: float | None = None, end: float | None = None
) -> np.ndarray:
    """(T, 20) min-jerk fractions of one move per joint lasting (20,) ``durations``.

    The joints of a finger share the middle of their moves, that of its longest move, which
    starts at ``start`` (or ends at ``end``): ``s_j(t) = s((t − m_f + T_j/2) / T_j)``.
    """
    window = np.repeat(durations.reshape(-1, 4).max(axis=1), 4)
    middle = start + window / 2 if end is None else end - window / 2
    return min_jerk((t[:, None] - (middle - durations / 2)) / durations)


def _path_joint_span(path: np.ndarray) -> float:
    """``L · max_{k,j} |Δq_kj| / ‖Δq_k‖`` of a (K, 4) path of arc length L = Σ_k ‖Δq_k‖.

    Walked at a constant joint-space speed (:meth:`Grasp.closing_joints`), the fastest joint
    moves as fast as one joint moving by this much would.
    """
    steps = np.diff(path, axis=0)
    norms = np.linalg.norm(steps, axis=1)
    moving = norms > 0.0
    if not moving.any():
        return 0.0
    share = np.max(np.abs(steps[moving]) / norms[moving, None])
    return float(norms.sum() * share)


def _rest_pose(grasp: Grasp, rng: np.random.Generator) -> np.ndarray:
    """The still hand before the reach: between flat and splayed and loosely curled.

    ``q = F + c (C − F)`` for the flat splayed hand F, the curled hand C and a curl
    ``c ~ Beta(½, ½)`` (most hands rest near one end: open or curled); the DIPs follow the
    grasp's DIP/PIP ratios.
    """
    curl = rng.beta(0.5, 0.5)
    pose = _FLAT_HAND + curl * (_CURLED_HAND - _FLAT_HAND)
    return couple_dip(pose + rng.uniform(-0.05, 0.05, pose.shape), grasp.dip_ratios)


def _unit_horizontal(v: np.ndarray) -> np.ndarray:
    h = np.array([v[0], v[1], 0.0])
    return h / max(np.linalg.norm(h), 1e-9)


def _collision_free(
    geom: ObjectGeometry,
    hand: HandModel,
    motion: _Motion,
    object_pos: np.ndarray,
    object_yaw: float,
    until: int,
) -> bool:
    """Whether the hand stays clear of the object before frame ``until`` and above the table.

    The object must stay above the table too (its convex hull, 1 mm tolerance).
    """
    keypoints = hand.keypoints(motion.joints, motion.wrist_pos, motion.wrist_rot)
    if keypoints[..., 2].min() < -0.001:
        return False
    yaw = Rotation.from_euler("z", object_yaw).as_matrix()
    bones = segment_points(keypoints[:until], 8).reshape(until, -1, 3)
    palm = np.einsum("tij,pj->tpi", motion.wrist_rot[:until], hand.palm_points())
    palm = palm + motion.wrist_pos[:until, None]
    local = np.concatenate([bones, palm], axis=1) - object_pos
    if geom.signed_distance(local @ yaw).min() < 0.5 * FINGER_MARGIN:
        return False
    hull = geom.hull_vertices @ geom.rest_rotation  # model frame
    lowest = (
        np.einsum("tij,pj->tpi", motion.object_rot, hull)[..., 2] + motion.object_pos[:, None, 2]
    )
    return bool(lowest.min() > -0.001)


def generate_demonstration(
    object_name: str, index: int, config: SyntheticConfig | None = None
) -> Demonstration:
    """Demonstration ``index`` of ``object_name`` (deterministic in config, object and index).

    Raises:
        UnknownNameError: ``object_name`` is not one of the 20 objects.
        RuntimeError: no valid grasp or collision-free motion could be drawn.
    """
    config = config or SyntheticConfig()
    seed = demo_seed(config.seed, object_name, index)
    motion_rng, noise_rng = (
        np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2)
    )
    geom = object_geometry(object_name)
    object_pos = np.array(
        [
            motion_rng.uniform(*config.object_x_range),
            motion_rng.uniform(*config.object_y_range),
            geom.rest_height,
        ]
    )
    hand = HandModel(size=float(motion_rng.uniform(*config.size_range)))
    for _ in range(_MAX_TRIES):
        try:
            grasp = synthesize_grasp(object_name, hand, motion_rng)
        except RuntimeError:
            # Too big an object for this hand (the pitcher for the smallest): another subject.
            hand = HandModel(size=float(motion_rng.uniform(*config.size_range)))
            continue
        timing, motion = _plan(geom, grasp, object_pos, config, motion_rng)
        contact_start = int(np.ceil(timing.starts[2] * config.fps))
        if _collision_free(geom, hand, motion, object_pos, grasp.object_yaw, contact_start):
            break
    else:
        raise RuntimeError(
            f"No collision-free demonstration of {object_name} #{index} in {_MAX_TRIES} tries"
        )

    keypoints = hand.keypoints(motion.joints, motion.wrist_pos, motion.wrist_rot)
    contact_frame = _first_contact(geom, keypoints, object_pos, grasp.object_yaw)
    rise = motion.object_pos[:, 2] - geom.rest_height
    lift_frame = int(np.argmax(rise > 0.01))
    noisy = _noisy_keypoints(
        hand, motion.joints, motion.wrist_pos, motion.wrist_rot, config, noise_rng
    )
    return Demonstration(
        demo_id=f"synthetic/{object_name}/{index:04d}",
        object_name=object_name,
        keypoints=noisy,
        object_pos=motion.object_pos,
        object_quat=Rotation.from_matrix(motion.object_rot).as_quat(scalar_first=True),
        fps=config.fps,
        contact_frame=contact_frame,
        lift_frame=lift_frame,
        hand_side="right",
        source="synthetic",
        metadata={
            "grasp_type": grasp.grasp_type,
            "size_factor": f"{hand.size:.6f}",
            "seed": str(seed),
            "contacts": ",".join(grasp.contacts),
            "object_yaw": f"{grasp.object_yaw:.6f}",
            "lift_height": f"{motion.lift_height:.6f}",
            "generator_version": str(GENERATOR_VERSION),
        },
    )


def _first_contact(
    geom: ObjectGeometry, keypoints: np.ndarray, object_pos: np.ndarray, object_yaw: float
) -> int:
    """First frame at which a finger bone is within contact distance of the (resting) object."""
    yaw = Rotation.from_euler("z", object_yaw).as_matrix()
    bones = segment_points(keypoints, 8).reshape(len(keypoints), -1, 3)
    dist = geom.signed_distance((bones - object_pos) @ yaw).min(axis=1)
    return int(np.argmax(dist <= CONTACT_TOL + 0.0005))


def _white_plus_bias(
    shape: tuple[int, ...],
    white_sigma: float,
    bias_sigma: float,
    config: SyntheticConfig,
    rng: np.random.Generator,
) -> np.ndarray:
    """White Gaussian jitter plus an AR(1) bias along axis 0; zeros when both sigmas are 0."""
    white = rng.normal(0.0, 1.0, shape) * white_sigma
    rho = np.exp(-1.0 / (config.fps * config.noise_bias_timescale))
    steps = rng.normal(0.0, 1.0, shape) * bias_sigma
    bias = np.empty(shape)
    bias[0] = steps[0]
    for k in range(1, shape[0]):
        bias[k] = rho * bias[k - 1] + np.sqrt(1.0 - rho**2) * steps[k]
    return white + bias


def _noisy_keypoints(
    hand: HandModel,
    joints: np.ndarray,
    wrist_pos: np.ndarray,
    wrist_rot: np.ndarray,
    config: SyntheticConfig,
    rng: np.random.Generator,
) -> np.ndarray:
    """The hand model's keypoints at a noisy wrist pose and noisy joint angles (module docstring)."""
    frames = len(joints)
    position = _white_plus_bias(
        (frames, 3), config.noise_sigma, config.noise_bias_sigma, config, rng
    )
    rotation = _white_plus_bias(
        (frames, 3), config.noise_rotation_sigma, config.noise_rotation_sigma, config, rng
    )
    joint_noise = rng.normal(0.0, 1.0, joints.shape) * config.noise_joint_sigma
    turned = Rotation.from_rotvec(rotation).as_matrix() @ wrist_rot
    return hand.keypoints(joints + joint_noise, wrist_pos + position, turned)


def _generate_task(task: tuple[str, int, SyntheticConfig]) -> Demonstration:
    return generate_demonstration(*task)


def generate_dataset(
    objects: Sequence[str], config: SyntheticConfig | None = None, workers: int | None = None
) -> list[Demonstration]:
    """All ``config.trajectories_per_object`` demonstrations of each object, object by object.

    Args:
        objects: Object names.
        config: Data-set settings.
        workers: Processes (fork); default min(2, CPU count). The result does not depend on it.
    """
    config = config or SyntheticConfig()
    per_object = config.trajectories_per_object
    tasks = [(name, i, config) for name in objects for i in range(per_object)]
    workers = min(2, os.cpu_count() or 1) if workers is None else workers
    bar = tqdm(total=len(tasks), desc="synthetic demonstrations", unit="demo")
    with bar:
        if workers <= 1 or len(objects) <= 1:
            demos = []
            for task in tasks:
                demos.append(_generate_task(task))
                bar.update()
            return demos
        context = multiprocessing.get_context("fork")
        with context.Pool(workers) as pool:
            # Whole objects per chunk: each worker builds only its objects' distance grids.
            demos = []
            for demo in pool.imap(_generate_task, tasks, chunksize=max(1, per_object)):
                demos.append(demo)
                bar.update()
            return demos


def dataset_key(objects: Sequence[str], config: SyntheticConfig) -> str:
    """16 hex digits of SHA-256 of config (JSON, sorted keys), generator version and objects."""
    return content_key(
        {
            "config": asdict(config),
            "generator_version": GENERATOR_VERSION,
            "objects": object_key(objects),
        }
    )


def dataset_dir(objects: Sequence[str], config: SyntheticConfig) -> Path:
    """Cache folder of a data set: ``<cache>/human/synthetic/<key>``."""
    return cache_dir() / "human" / "synthetic" / dataset_key(objects, config)


def load_or_generate(
    objects: Sequence[str], config: SyntheticConfig | None = None, workers: int | None = None
) -> list[Demonstration]:
    """The cached data set of ``objects`` under ``config``, generated and cached on first use.

    The set lives in :func:`dataset_dir`, one ``.npz`` per demonstration and a
    ``manifest.json`` written last (atomically), so an interrupted run is regenerated.
    """
    config = config or SyntheticConfig()
    folder = dataset_dir(objects, config)
    manifest = folder / "manifest.json"
    if manifest.is_file():
        try:
            files = json.loads(manifest.read_text())["files"]
            return [load_demonstration(folder / name) for name in files]
        except (DataFormatError, KeyError, ValueError) as exc:
            log.warning("Synthetic data cache %s is unreadable (%s); regenerating", folder, exc)
    demos = generate_dataset(objects, config, workers)
    files = [f"{d.object_name}_{d.demo_id.rsplit('/', 1)[1]}.npz" for d in demos]
    for demo, name in zip(demos, files, strict=True):
        save_demonstration(demo, folder / name)
    tmp = manifest.with_name(f".manifest.{os.getpid()}.tmp")
    tmp.write_text(
        json.dumps(
            {
                "generator_version": GENERATOR_VERSION,
                "config": asdict(config),
                "objects": list(objects),
                "files": files,
            },
            indent=1,
            sort_keys=True,
        )
    )
    os.replace(tmp, manifest)
    return demos
