"""Position retargeting, DexH2R's primitive (paper Sec. III-B, Eq. 3-4).

With the embodiment's scale α and object position o (the YCB model-frame origin; the
robot scene's object is scaled by α about that frame, so scaled keypoints land on the
scaled object's surface), each frame solves over all robot joints q (arm and hand)

    min_q Σ_k ‖α(h_k − o) − (f_k(q) − o)‖²   s.t.  q_min ≤ q ≤ q_max,  |q − q_{t−1}| ≤ d,

for the N = 2·n_fingers keypoints (fingertips, then finger middles; human MANO indices
``spec.human_keypoint_indices``). The residual is f_k(q) − t_k with t_k = o + α(h_k − o),
minimised by a few damped Gauss-Newton QPs warm-started from q_{t−1}
(:mod:`bench.retargeters.qp`). The step bound is d = step_factor · v_max / f with
``RetargeterConfig.step_factor = 1.2``: the paper sets d "slightly larger than v_max / f"
to absorb timing jitter.

Unlike dex-retargeting's offline Position optimiser (SmoothL1 on unscaled keypoints, a
free 6-DoF dummy wrist and a gradient-only step regulariser), this is the paper's
scaled squared error with a hard step bound, and the wrist pose comes from the real arm.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from bench.retargeters import RETARGETERS
from bench.retargeters.kinematics import RobotKinematics
from bench.retargeters.qp import GaussNewtonConfig, GaussNewtonRetargeter


def scaled_targets(
    keypoints: np.ndarray, object_pos: np.ndarray, indices: Sequence[int], alpha: float
) -> np.ndarray:
    """t_k = o + α(h_k − o) for the MANO ``indices``: (..., 21, 3), (..., 3) -> (..., N, 3)."""
    o = np.asarray(object_pos, float)[..., None, :]
    return o + alpha * (np.asarray(keypoints, float).take(indices, axis=-2) - o)


@dataclass(frozen=True, kw_only=True)
class PositionConfig(GaussNewtonConfig):
    """Settings of :class:`PositionRetargeter`: the Gauss-Newton loop's (no extra terms)."""


class PositionRetargeter(GaussNewtonRetargeter):
    """The DexH2R primitive: α-scaled keypoint positions about the object, all joints.

    Args:
        kinematics: FK and Jacobians of the embodiment.
        **options: Fields of :class:`PositionConfig` (iterations=3, tolerance, damping=1e-4,
            solver="daqp", hand_only, control_rate, step_factor).
    """

    name = "position"
    params: PositionConfig

    def __init__(self, kinematics: RobotKinematics, **options: Any):
        super().__init__(kinematics, PositionConfig(**options))
        self.human_indices = self.spec.human_keypoint_indices

    def solve(self, keypoints: np.ndarray, object_pos: np.ndarray) -> np.ndarray:
        assert self.q_prev is not None
        targets = scaled_targets(keypoints, object_pos, self.human_indices, self.spec.alpha)
        weights = np.ones(targets.size)
        active = slice(self.num_arm, None) if self.params.hand_only else slice(None)

        def residuals(q: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
            r = (self.kinematics.keypoints(q) - targets).ravel()
            return 0.5 * float(r @ r), r, weights

        def jacobian() -> np.ndarray:
            return self.kinematics.keypoint_jacobians(active).reshape(targets.size, -1)

        return self._minimise(residuals, jacobian, self.q_prev, active)


RETARGETERS.register("position", PositionRetargeter)
