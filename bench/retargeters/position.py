"""Position retargeting, DexH2R's primitive (paper Sec. III-B, Eq. 3-4).

With the embodiment's scale α and object position o (the YCB model-frame origin; the
robot scene's object is scaled by α about that frame, so scaled keypoints land on the
scaled object's surface), each frame solves over all robot joints q (arm and hand)

    min_q ½ Σ_k ‖α(h_k − o) − (f_k(q) − o)‖² + μ ‖q − q_{t−1}‖²
    s.t.  q_min ≤ q ≤ q_max,  |q − q_{t−1}| ≤ d,

for the N = 2·n_fingers keypoints (fingertips, then finger middles; human MANO indices
``spec.human_keypoint_indices``). The residual is f_k(q) − t_k with t_k = o + α(h_k − o),
minimised by a few damped Gauss-Newton QPs warm-started from q_{t−1}
(:mod:`bench.retargeters.qp`). The step bound is d = step_factor · v_max / f with
``RetargeterConfig.step_factor = 1.2``: the paper sets d "slightly larger than v_max / f"
to absorb timing jitter.

The pull toward the previous solution keeps the optimiser from following perception jitter
frame by frame. It is dex-retargeting's ``norm_delta`` (4e-3 in its PositionOptimizer, the
implementation the paper cites for this baseline; 0 gives Eq. 3 as written), converted to this
objective's units: the reference weighs ‖q − q_{t−1}‖² against the mean SmoothL1_β loss over
the 3N keypoint coordinates, ½e²/(3Nβ) per squared error below β = 0.02 m, where this
objective has ½e², so the same relative pull is μ = 3Nβ · norm_delta (1.92e-3 for N = 8,
2.4e-3 for N = 10).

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

REFERENCE_HUBER_DELTA = 0.02
"""β of dex-retargeting's PositionOptimizer loss (m): sets the units of ``norm_delta``."""


def pull_weight(norm_delta: float, num_keypoints: int) -> float:
    """μ = 3Nβ · norm_delta: dex-retargeting's pull weight in this objective's units."""
    return 3 * num_keypoints * REFERENCE_HUBER_DELTA * norm_delta


def scaled_targets(
    keypoints: np.ndarray, object_pos: np.ndarray, indices: Sequence[int], alpha: float
) -> np.ndarray:
    """t_k = o + α(h_k − o) for the MANO ``indices``: (..., 21, 3), (..., 3) -> (..., N, 3)."""
    o = np.asarray(object_pos, float)[..., None, :]
    return o + alpha * (np.asarray(keypoints, float).take(indices, axis=-2) - o)


@dataclass(frozen=True, kw_only=True)
class PositionConfig(GaussNewtonConfig):
    """Settings of :class:`PositionRetargeter`.

    Attributes:
        norm_delta: Weight of ‖q − q_{t−1}‖² in dex-retargeting's units (against its mean
            SmoothL1 loss); the objective's weight is μ = 3Nβ · norm_delta (module docstring).
            4e-3 = dex-retargeting's default, 0 = Eq. 3 as written.
    """

    norm_delta: float = 4e-3

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.norm_delta < 0:
            raise ValueError(f"norm_delta must be >= 0, got {self.norm_delta}")


class PositionRetargeter(GaussNewtonRetargeter):
    """The DexH2R primitive: α-scaled keypoint positions about the object, all joints.

    Args:
        kinematics: FK and Jacobians of the embodiment.
        **options: Fields of :class:`PositionConfig` (iterations=3, tolerance, damping=1e-4,
            solver="daqp", hand_only, control_rate, step_factor).
    """

    name = "position"
    config_class = PositionConfig
    params: PositionConfig

    def __init__(self, kinematics: RobotKinematics, **options: Any):
        super().__init__(kinematics, self.config_class(**options))
        self.human_indices = self.spec.human_keypoint_indices
        self.pull = pull_weight(self.params.norm_delta, len(self.human_indices))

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

        return self._minimise(
            residuals, jacobian, self.q_prev, active, anchor_weight=2.0 * self.pull
        )


RETARGETERS.register("position", PositionRetargeter)
