"""Vector retargeting (AnyTeleop, Qin et al. 2023; dex-retargeting's ``VectorOptimizer``).

The hand joints q_h minimise, with the arm held where :class:`WristTracker` puts it,

    L(q_h) = Σ_i w_i · SmoothL1_β(‖r_i(q) − r̂_i‖) / M + norm_delta · ‖q_h − q_h,t−1‖²,

    SmoothL1_β(e) = ½ e² / β  if e < β,  else  e − ½ β,

over M robot vectors r_i(q) = p_task_i(q) − p_origin_i(q) between the "links" 0 = the palm
correspondence origin (the calibrated frame that stands for the human palm,
:mod:`bench.embodiments.calibration`), 1..F = fingertips (thumb first) and, where the embodiment
says so (``vector_middles``), F+1..2F = finger middles. Plain Vector uses the palm→tip vectors
with w_i = 1 (as the reference's Allegro and LEAP configs), and for Shadow the palm→tip and
palm→middle vectors (the reference's Shadow config, 10 vectors); β = 0.02 and r̂_i = s·v_i,
v_i = c(h) → h_task_i on the human hand, s = α (the reference's ``scaling_factor``: 1.6 Allegro
and LEAP, 1.2 Shadow). The human origin is the palm centre c(h)
(:func:`bench.human.hand_frames.palm_center`), and the robot origin is the point
:mod:`bench.retargeters.wrist` puts on α-scaled c(h), so origin and arm target agree and a
vector target ends where Position's keypoint target does: p_corr + α(h_k − c) = o + α(h_k − o)
when p_corr = o + α(c − o). Vectors are compared in the table frame with the arm at its tracked
pose, where the correspondence frame equals the human operator frame (the reference compares
them in the wrist frame; the two agree whenever the palm reaches its target orientation).

Solver: iteratively reweighted Gauss-Newton QPs (:mod:`bench.retargeters.qp`). At the iterate
the SmoothL1 terms become weighted squares with ω_i = w_i · ρ'(e_i) / (e_i M), ρ'(e)/e = 1/β
for e < β and 1/e beyond, which matches the gradient of L there. The regulariser toward
q_{t−1} (dex-retargeting's ``norm_delta`` = 4e-3) is added to the objective itself, unlike
the reference, which adds 2·norm_delta·(q − q_{t−1}) to the gradient only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from bench.human.hand_frames import palm_center
from bench.retargeters import RETARGETERS
from bench.retargeters.kinematics import RobotKinematics
from bench.retargeters.qp import GaussNewtonConfig, GaussNewtonRetargeter
from bench.retargeters.wrist import WristTracker


@dataclass(frozen=True, kw_only=True)
class VectorConfig(GaussNewtonConfig):
    """Settings of :class:`VectorRetargeter` (dex-retargeting defaults).

    Attributes:
        huber_delta: β of the SmoothL1 loss on each vector's error norm (m).
        norm_delta: Weight of ‖q_h − q_h,t−1‖² (added to the objective).
        energy_tolerance: Stop a frame's iterations once a step lowers L by less than this
            (1e-5: dex-retargeting's NLopt ``ftol_abs``, on the same objective).
        scaling: s multiplying the human vectors; None = the embodiment's α.
        middles: Add the palm → finger-middle vectors; None = the embodiment's choice
            (``EmbodimentSpec.vector_middles``: Shadow, as dex-retargeting's Shadow config).
    """

    huber_delta: float = 0.02
    norm_delta: float = 4e-3
    energy_tolerance: float = 1e-5
    scaling: float | None = None
    middles: bool | None = None


def smooth_l1(errors: np.ndarray, beta: float) -> np.ndarray:
    """SmoothL1_β(e) = ½e²/β below β, e − ½β above (``torch.nn.SmoothL1Loss``)."""
    return np.where(errors < beta, 0.5 * errors**2 / beta, errors - 0.5 * beta)


def smooth_l1_weights(errors: np.ndarray, beta: float) -> np.ndarray:
    """IRLS weights ρ'(e)/e of SmoothL1_β: 1/β below β, 1/e above."""
    return 1.0 / np.maximum(errors, beta)


class VectorRetargeter(GaussNewtonRetargeter):
    """Palm→fingertip vectors, hand joints only; the arm follows the human wrist.

    Args:
        kinematics: FK and Jacobians of the embodiment.
        **options: Fields of the config class (:class:`VectorConfig` here). With
            ``hand_only=True`` the arm is held at q_{t−1} instead of tracking the wrist.
    """

    name = "vector"
    config_class: ClassVar[type[VectorConfig]] = VectorConfig
    params: VectorConfig

    def __init__(self, kinematics: RobotKinematics, **options: Any):
        super().__init__(kinematics, self.config_class(**options))
        self.scaling = self.spec.alpha if self.params.scaling is None else self.params.scaling
        self.wrist = (
            None if self.params.hand_only else WristTracker(kinematics, alpha=self.spec.alpha)
        )
        kinematics.correspondence  # noqa: B018 (fail at build time, not on the first frame)
        # links: 0 the correspondence origin, 1..F the tips, F+1..2F the middles
        self.human_links = np.array(self.spec.human_keypoint_indices)
        self.origins, self.tasks = self.link_pairs(self.num_links)
        used = int(max(self.origins.max(), self.tasks.max()))
        self.link_sites = kinematics.index.keypoint_sites[:used]
        self._links = np.zeros((used + 1, 3))  # link points: the origin, then the sites
        self._hand_joints = slice(self.num_arm, None)
        num_hand = kinematics.num_joints - self.num_arm
        self._link_jacobians = np.zeros((used + 1, 3, num_hand))  # row 0: the origin's
        self._origin_moves = kinematics.palm_moves_with(self._hand_joints)
        self._origin_arm: bytes | None = None  # the arm q (as bytes) of the origin in _links

    @property
    def num_links(self) -> int:
        """Robot links besides the palm: the F tips, and the F middles with palm → middle
        vectors (``middles``, by default the embodiment's ``vector_middles``)."""
        middles = self.params.middles
        return self.spec.num_fingers * (
            2 if (self.spec.vector_middles if middles is None else middles) else 1
        )

    @staticmethod
    def link_pairs(num_fingers: int) -> tuple[np.ndarray, np.ndarray]:
        """(origin, task) link indices of the vectors: palm (0) → each link 1..num_fingers.

        Called with 2F where the embodiment adds the palm → middle vectors (links F+1..2F).
        """
        return np.zeros(num_fingers, int), np.arange(1, num_fingers + 1)

    def human_vectors(self, keypoints: np.ndarray) -> np.ndarray:
        """Unscaled human vectors v_i = h_task_i − h_origin_i, (M, 3)."""
        links = np.vstack([palm_center(keypoints), keypoints[self.human_links]])
        return links[self.tasks] - links[self.origins]

    def reference(self, keypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Reference vectors r̂ (M, 3) and weights w (M,) for one frame: s·v_i, 1.

        Subclasses with per-frame state (DexPilot's projection) update it here.
        """
        return self.scaling * self.human_vectors(keypoints), np.ones(len(self.tasks))

    def robot_vectors(self, q: np.ndarray) -> np.ndarray:
        """Robot vectors r_i(q), (M, 3).

        Where the hand joints do not move the palm, the origin is recomputed only when the arm
        joints change (a frame's iterates share it)."""
        kin, points = self.kinematics, self._links
        arm = q[: self.num_arm].tobytes()
        if self._origin_moves or arm != self._origin_arm:
            points[0] = kin.correspondence_point(q)
            self._origin_arm = None if self._origin_moves else arm
        else:
            kin.set_q(q)
        points[1:] = kin.data.site_xpos[self.link_sites]
        return points[self.tasks] - points[self.origins]

    def vector_jacobians(self) -> np.ndarray:
        """∂r_i/∂q_h (M, 3, k) w.r.t. the k hand joints, at the q of the latest
        :meth:`robot_vectors` call. The correspondence origin is fixed to the palm: its rows
        are zero unless hand joints move the palm (Shadow's wrist)."""
        kin, jacobians = self.kinematics, self._link_jacobians
        if self._origin_moves:
            jacobians[0] = kin.correspondence_jacobian(self._hand_joints)
        jacobians[1:] = kin.site_jacobians(self.link_sites, self._hand_joints)
        return jacobians[self.tasks] - jacobians[self.origins]

    def solve(self, keypoints: np.ndarray, object_pos: np.ndarray) -> np.ndarray:
        assert self.q_prev is not None
        keypoints = np.asarray(keypoints, float)
        q_start = self.q_prev.copy()
        if self.wrist is not None:
            q_start[: self.num_arm] = self.wrist.arm_targets(keypoints, object_pos, self.q_prev)
        targets, weights = self.reference(keypoints)
        beta, count = self.params.huber_delta, len(targets)
        active = self._hand_joints

        def residuals(q: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
            errors = self.robot_vectors(q) - targets
            norms = np.linalg.norm(errors, axis=1)
            cost = float(weights @ smooth_l1(norms, beta)) / count
            omega = weights * smooth_l1_weights(norms, beta) / count
            return cost, errors.ravel(), np.repeat(omega, 3)

        def jacobian() -> np.ndarray:
            return self.vector_jacobians().reshape(3 * count, -1)

        return self._minimise(
            residuals, jacobian, q_start, active, anchor_weight=2.0 * self.params.norm_delta
        )


RETARGETERS.register("vector", VectorRetargeter)
