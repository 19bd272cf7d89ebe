"""An example bench retargeter plugin: damped least squares on the α-scaled fingertips.

The arm follows the human wrist (:class:`bench.retargeters.wrist.WristTracker`); the hand
joints q_h then take a few damped least-squares (Levenberg-Marquardt) steps toward the
fingertip targets t_f = o + α(h_f − o) of the Position retargeter (o the object position,
α the embodiment's scale), fingertips only:

    Δq_h = J_hᵀ (J_h J_hᵀ + λ² I)⁻¹ (t − f(q)),   q_h ← clip(q_h + Δq_h, q_min, q_max),

with f the robot fingertips and J_h their Jacobian in the hand joints. The bench base class
then clips each frame to the joint limits and the per-frame step bound.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bench.retargeters import Retargeter, RetargeterConfig, RobotKinematics
from bench.retargeters.position import scaled_targets
from bench.retargeters.wrist import WristTracker


class ScaledFingertipRetargeter(Retargeter):
    """Damped least-squares fingertip retargeter; the arm follows the human wrist.

    Args:
        kinematics: FK and Jacobians of the embodiment.
        iterations: Damped least-squares steps per frame.
        damping: λ (m): larger is slower but steadier near singular poses.
        **config: Fields of :class:`bench.retargeters.RetargeterConfig` (control_rate,
            step_factor).
    """

    name = "my_scaled_position"

    def __init__(
        self,
        kinematics: RobotKinematics,
        *,
        iterations: int = 5,
        damping: float = 0.03,
        **config: Any,
    ):
        super().__init__(kinematics, RetargeterConfig(**config))
        self.iterations = iterations
        self.damping = damping
        self.num_arm = kinematics.index.num_arm
        self.tips = [f.human_tip for f in self.spec.fingers]
        self.wrist = WristTracker(kinematics, alpha=self.spec.alpha)

    def solve(self, keypoints: np.ndarray, object_pos: np.ndarray) -> np.ndarray:
        assert self.q_prev is not None
        q = self.q_prev.copy()
        q[: self.num_arm] = self.wrist.arm_targets(keypoints, object_pos, self.q_prev)
        targets = scaled_targets(keypoints, object_pos, self.tips, self.spec.alpha)
        count, hand = len(self.tips), slice(self.num_arm, None)
        for _ in range(self.iterations):
            points, jacobians = self.kinematics.keypoints_and_jacobians(q)
            error = (targets - points[:count]).ravel()
            J = jacobians[:count, :, hand].reshape(3 * count, -1)
            step = J.T @ np.linalg.solve(J @ J.T + self.damping**2 * np.eye(len(error)), error)
            q[hand] = np.clip(q[hand] + step, self.lower[hand], self.upper[hand])
        return q


def factory(kinematics: RobotKinematics, **config: Any) -> ScaledFingertipRetargeter:
    """The entry point: bench calls ``factory(kinematics, **config)``."""
    return ScaledFingertipRetargeter(kinematics, **config)
