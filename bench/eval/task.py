"""An evaluation task: one human demonstration made ready for one embodiment's scene.

Every method is evaluated on the same task, so all see the same time base and targets:

1. the demonstration is resampled to the control rate (10 Hz);
2. it is raised by Δz = (α − 1)·h₀ (h₀ the height of the object's model origin above its
   lowest point at the start orientation): the scene's object is the human's scaled by α
   about that origin, so without the shift a scaled object would start inside the table;
   hand keypoints move with it, keeping the hand–object relative pose;
3. the Position retargeter (DexH2R's primitive, at :func:`primitive_settings`: its defaults
   at the control rate) retargets it from the robot's home pose, and
   where that trajectory exceeds the joint velocity limits the time is stretched
   (:func:`~bench.human.timebase.stretch_to_velocity_limits`) and the demonstration warped
   the same way, as the paper interpolates robot trajectories to the velocity limits;
4. the demonstrated object trajectory becomes per-step targets of the centre of mass,
   ĉ_t = p_t + R(q_t)·c (c the scaled COM offset in the model frame), and orientation q_t.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from bench.human.demonstration import Demonstration
from bench.human.timebase import resample, stretch_to_velocity_limits, warp_demonstration
from bench.objects import center_of_mass_offset, rest_height
from bench.retargeters.base import fill_keypoint_gaps
from bench.retargeters.kinematics import RobotKinematics
from bench.retargeters.position import PositionConfig, PositionRetargeter


@dataclass(frozen=True)
class Task:
    """A demonstration in the scene's frame and time base.

    Attributes:
        demo: The demonstration at the control rate, raised and time-warped (step t = frame t).
        primitive: (T, n) Position-retargeting joint targets on that time base (DexH2R's a^p).
        object_pose: (7,) start pose of the object's model frame (x, y, z, qw, qx, qy, qz).
        target_com: (T, 3) demonstrated centre of mass per step.
        target_quat: (T, 4) demonstrated orientation per step, wxyz.
    """

    demo: Demonstration
    primitive: np.ndarray
    object_pose: np.ndarray
    target_com: np.ndarray
    target_quat: np.ndarray

    @property
    def end_step(self) -> int:
        """Last control step of the demonstration."""
        return self.demo.num_frames - 1


def raise_for_scale(demo: Demonstration, scale: float) -> Demonstration:
    """``demo`` shifted up by Δz = (scale − 1)·h₀ so the scaled object rests where the real one did."""
    h0 = rest_height(demo.object_name, 1.0, demo.object_quat[0])
    lift = np.array([0.0, 0.0, (scale - 1.0) * h0])
    return demo.with_updates(keypoints=demo.keypoints + lift, object_pos=demo.object_pos + lift)


def com_targets(demo: Demonstration, scale: float) -> np.ndarray:
    """ĉ_t = p_t + R(q_t)·c for the object scaled by ``scale``: (T, 3)."""
    w, x, y, z = demo.object_quat.T
    rotations = Rotation.from_quat(np.stack([x, y, z, w], axis=1))
    return demo.object_pos + rotations.apply(center_of_mass_offset(demo.object_name, scale))


def primitive_settings(dt: float) -> dict[str, Any]:
    """The Position retargeter's settings for the primitive and time base (its defaults at the
    control rate 1/dt); also part of the run keys of policies trained on the primitive."""
    return asdict(PositionConfig(control_rate=1.0 / dt))


def build_task(
    demo: Demonstration, kinematics: RobotKinematics, home: np.ndarray, *, scale: float, dt: float
) -> Task:
    """Steps 1–4 of the module docstring for ``demo`` on the embodiment of ``kinematics``.

    Raises:
        DataFormatError: the demonstration has unrecoverable gaps in its keypoints.
    """
    placed = raise_for_scale(resample(fill_keypoint_gaps(demo), 1.0 / dt), scale)
    position = PositionRetargeter(kinematics, **primitive_settings(dt))
    raw = position.retarget(placed, home).q
    v_max = kinematics.spec.velocity_limits(kinematics.num_joints)
    primitive, times = stretch_to_velocity_limits(raw, dt, v_max)
    # resampling interpolates between frames: a joint held at a limit could overshoot it by
    # an ulp, which the env's clip then turns into a drift of the residual's correction
    primitive = np.clip(primitive, kinematics.index.lower, kinematics.index.upper)
    warped = warp_demonstration(placed, times, dt) if len(times) > 1 else placed
    return Task(
        demo=warped,
        primitive=primitive,
        object_pose=np.concatenate([warped.object_pos[0], warped.object_quat[0]]),
        target_com=com_targets(warped, scale),
        target_quat=warped.object_quat.copy(),
    )
