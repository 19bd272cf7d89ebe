"""What an embodiment (a right or left hand mounted on an arm) declares.

The paper's keypoints are two per finger, the fingertip and the finger's middle
("dip") link, so ``N = 2 * n_fingers`` (8 for LEAP and Allegro, 10 for Shadow).
Robot keypoints are ordered fingertips first (thumb, index, middle, ring[, little])
then middles in the same finger order; the matching human keypoints in the
21-keypoint MANO order are ``human_keypoint_indices``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields
from typing import Literal

import numpy as np

from bench.keypoints import FINGER_MIDDLES, FINGERTIPS

FINGER_ORDER = ("thumb", "index", "middle", "ring", "little")
WORKSPACE_HALF_SIZE = (0.12, 0.2)
"""Half extents (m) of the default augmentation box around the object spot."""
MIRROR = np.diag([1.0, -1.0, 1.0])
"""The reflection y → −y that turns a right hand's scene into a left hand's."""


def mirrored_frame(rotation: np.ndarray, reflection: np.ndarray = MIRROR) -> np.ndarray:
    """The operator frame (columns x, y, z) of the mirror image of a hand with frame
    ``rotation``: y (thumb) and z (fingers) reflected, x = y × z, i.e. ``M R diag(−1, 1, 1)``."""
    return reflection @ np.asarray(rotation, float) @ np.diag([-1.0, 1.0, 1.0])


@dataclass(frozen=True, kw_only=True)
class FingerSpec:
    """One robot finger.

    Attributes:
        name: Which human finger it stands for (one of FINGER_ORDER).
        tip_body: Hand-model body carrying the fingertip keypoint.
        tip_offset: Fingertip keypoint in ``tip_body``'s frame (m): the pad centre.
        middle_body: Body whose origin is the finger's middle ("dip") keypoint.
        contact_bodies: Bodies whose geoms count as this finger touching the object.
    """

    name: str
    tip_body: str
    tip_offset: tuple[float, float, float]
    middle_body: str
    contact_bodies: tuple[str, ...]

    @property
    def human_tip(self) -> int:
        return FINGERTIPS[FINGER_ORDER.index(self.name)]

    @property
    def human_middle(self) -> int:
        return FINGER_MIDDLES[FINGER_ORDER.index(self.name)]


@dataclass(frozen=True, kw_only=True)
class EmbodimentSpec:
    """A dexterous hand on an arm, placed beside the table.

    Frames: the table frame has z up and its origin on the table top; the arm base sits
    at ``base_pos`` (on a pedestal above the table top, which physics.md found necessary
    so the wrist clears the table in low grasps).

    Attributes:
        name: Registry name.
        arm_robot, arm_file: Menagerie folder and XML of the arm; a robot of None makes the file
            an MJCF path of its own (absolute, or from the current directory).
        hand_robot, hand_file: Menagerie folder and XML of the hand, likewise.
        flange_site: Arm site the hand is mounted at (created if ``flange_site_pose`` is set).
        flange_site_pose: (body, pos, wxyz quat) of a flange site to create when the arm has none.
        mount_pos, mount_quat: Hand root pose in the flange-site frame (the mount transform).
        base_pos, base_quat: Arm base pose in the table frame.
        home_arm: Arm joint angles of the home keyframe (hand above the table); None: found by
            IK when the embodiment is registered (:func:`bench.embodiments.home.with_home`).
        home_hand: Hand joint angles of the home keyframe (open hand); zeros if None.
        fingers: Fingers, thumb first.
        palm_body, palm_offset, palm_quat: Body and pose of the palm-centre site used by IK,
            in the operator-frame convention: y = towards the thumb, z = wrist to fingertips,
            x = y × z (out of the palm of a right hand, out of the back of a left one, as the
            human wrist frame of :func:`bench.human.hand_frames.wrist_frame`).
        alpha: Robot/human hand scale of the paper (1.6 LEAP and Allegro, 1.2 Shadow).
        fingertip_span: Largest fingertip-to-fingertip distance at the home (open) hand, measured
            on the composed model (m), for the record (None: not measured); alpha itself
            follows the paper's standard values.
        arm_velocity_limits: Per arm joint velocity limit (rad/s), from the manufacturer.
        hand_velocity_limit: Velocity limit of every hand joint (rad/s).
        object_xy: Default object position on the table (table frame, m).
        workspace: ((x_min, x_max), (y_min, y_max)), the table-frame region (m) where
            augmentation samples object start positions (bench.human.augmentation); it
            surrounds ``object_xy``. None (the default): the ±0.12 × ±0.2 m box around
            ``object_xy`` (:data:`WORKSPACE_HALF_SIZE`), set when the spec is made.
        hand_kp_scale: Factor on the Menagerie hand position gains (and joint damping).
        settling_time: Documented PD settling time (s): a step of 0.2 rad on a hand joint or
            0.1 rad on an arm joint is tracked to within 10 % in this time (measured by
            tests/embodiments/test_embodiments.py).
        collision_excludes: Body pairs (unprefixed, arm or hand) whose contacts are excluded.
        limit_overrides: Joint range overrides (unprefixed joint name -> (lo, hi)),
            e.g. to bound unlimited continuous joints for IK.
        vector_middles: Vector retargeting also matches the palm → finger-middle vectors
            (dex-retargeting's Shadow config: tips and middles, 10 vectors); else tips only.
        calibration: Path of the palm-calibration JSON
            (:mod:`bench.embodiments.calibration`); None: the built-in
            ``bench/embodiments/calibrations/<name>.json``.
        side: Which hand: ``right`` or ``left``. A left embodiment is given left-hand
            demonstrations (right ones mirrored: :mod:`bench.human.mirroring`).
    """

    name: str
    arm_robot: str | None
    arm_file: str
    hand_robot: str | None
    hand_file: str
    flange_site: str
    mount_pos: tuple[float, float, float]
    mount_quat: tuple[float, float, float, float]
    base_pos: tuple[float, float, float]
    home_arm: tuple[float, ...] | None = None
    fingers: tuple[FingerSpec, ...]
    palm_body: str
    palm_offset: tuple[float, float, float]
    palm_quat: tuple[float, float, float, float]
    alpha: float
    fingertip_span: float | None = None
    arm_velocity_limits: tuple[float, ...]
    hand_velocity_limit: float
    object_xy: tuple[float, float]
    base_quat: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    flange_site_pose: (
        tuple[str, tuple[float, float, float], tuple[float, float, float, float]] | None
    ) = None
    home_hand: tuple[float, ...] | None = None
    hand_kp_scale: float = 1.0
    settling_time: float = 0.5
    collision_excludes: tuple[tuple[str, str], ...] = ()
    limit_overrides: dict[str, tuple[float, float]] = field(default_factory=dict)
    workspace: tuple[tuple[float, float], tuple[float, float]] | None = None
    vector_middles: bool = False
    calibration: str | None = None
    side: Literal["right", "left"] = "right"

    def __post_init__(self) -> None:
        if self.workspace is None:
            (x, y), (dx, dy) = self.object_xy, WORKSPACE_HALF_SIZE
            box = ((round(x - dx, 6), round(x + dx, 6)), (round(y - dy, 6), round(y + dy, 6)))
            object.__setattr__(self, "workspace", box)

    def __repr__(self) -> str:
        """The dataclass repr, without ``side`` when it is ``right``: cell, data and run keys
        hash this repr, and the right hands' keys stand as they were before left hands."""
        shown = [f for f in fields(self) if not (f.name == "side" and self.side == "right")]
        values = ", ".join(f"{f.name}={getattr(self, f.name)!r}" for f in shown)
        return f"{type(self).__qualname__}({values})"

    @property
    def num_fingers(self) -> int:
        return len(self.fingers)

    @property
    def num_keypoints(self) -> int:
        """N = 2 x n_fingers."""
        return 2 * len(self.fingers)

    def velocity_limits(self, num_joints: int) -> np.ndarray:
        """v_max (num_joints,) in rad/s: the arm's per-joint limits, then the hand's for the rest."""
        arm = np.asarray(self.arm_velocity_limits, float)
        return np.concatenate([arm, np.full(num_joints - len(arm), self.hand_velocity_limit)])

    @property
    def human_keypoint_indices(self) -> tuple[int, ...]:
        """MANO indices matching the robot keypoints: fingertips, then middles."""
        return tuple(f.human_tip for f in self.fingers) + tuple(
            f.human_middle for f in self.fingers
        )
