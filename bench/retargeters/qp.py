"""Gauss-Newton with box-constrained QP steps, shared by the Position, Vector and DexPilot retargeters.

Each retargeter supplies, at an iterate x of the optimised joints, its data cost C(x), residuals
r (m,) and row weights ω (m,), and on request their Jacobian J = ∂r/∂x (m, k), such that the
weighted squares ½ Σ_j ω_j r_j² model C about x (C = ½‖r‖² with ω = 1 for least squares;
for robust losses ω are the iteratively reweighted least squares weights, re-evaluated at
every iterate). The objective is

    E(x) = C(x) + ½ μ ‖x − x₀‖²,

x₀ the warm start q_{t−1}. One iteration solves the damped QP

    min_Δ ½ Σ_j ω_j (r_j + J_j Δ)² + ½ λ ‖Δ‖² + ½ μ ‖x + Δ − x₀‖²   s.t.  lb − x ≤ Δ ≤ ub − x,

i.e. ``P = Jᵀ diag(ω) J + (λ + μ) I``, ``c = Jᵀ diag(ω) r + μ (x − x₀)``, with qpsolvers'
backend (daqp by default, called directly), then backtracks x + tΔ, t = 1, ½, ¼, … until E
decreases (the linearisation of f and the IRLS model can overshoot on large steps). Trial
points need only E, so J is evaluated once per iteration, at its iterate x. λ (damping) is a
Levenberg-Marquardt term that keeps P positive definite where J is rank deficient. The box
[lb, ub] combines the joint limits with the per-frame step bound around q_{t−1}:
lb = max(q_min, q_{t−1} − d), ub = min(q_max, q_{t−1} + d), so every iterate is feasible, the
warm start included. With ``self_collision`` the QP also gets the linearised finger–finger
distance rows G Δ ≤ h of :class:`~bench.retargeters.collision.FingerCollisionAvoidance` at each
iterate (a backtracked step tΔ, t ≤ 1, keeps them, since h ≥ 0 where the fingers are apart; a
step with a row h < 0, which pushes overlapping fingers apart, is taken whole).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass

import daqp
import numpy as np
import qpsolvers

from bench.retargeters.base import Retargeter, RetargeterConfig, RetargetingFailure, step_box
from bench.retargeters.collision import FingerCollisionAvoidance
from bench.retargeters.kinematics import RobotKinematics

Residuals = Callable[[np.ndarray], tuple[float, np.ndarray, np.ndarray]]
"""``x -> (C(x), r (m,), ω (m,))``: data cost, residuals and row weights at an iterate."""

Jacobian = Callable[[], np.ndarray]
"""``() -> J (m, k)``: the Jacobian ∂r/∂x at the iterate of the latest :data:`Residuals` call."""

Constraints = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
"""``x -> (G (c, k), h (c,))``: inequality rows G Δ ≤ h of the step from the iterate x."""


@dataclass(frozen=True, kw_only=True)
class GaussNewtonConfig(RetargeterConfig):
    """Settings of the Gauss-Newton QP loop, on top of the shared retargeter settings.

    Attributes:
        iterations: Gauss-Newton iterations (QPs) per frame, warm-started from q_{t−1}.
        tolerance: Stop early once the step's largest entry is below this (rad or m).
        energy_tolerance: Stop early once an accepted step lowers E by less than this (NLopt's
            ``ftol_abs``, which dex-retargeting sets to 1e-5); 0 = off.
        damping: Levenberg-Marquardt damping λ on ‖Δ‖² (> 0).
        backtracks: Most step halvings per iteration before giving up on the frame's descent.
        solver: qpsolvers backend name.
        hand_only: Hold the arm at q_{t−1} and optimise the hand joints only
            (the hand-only subproblem, for timing and tests).
        self_collision: Keep the fingers apart: linearised finger–finger distance rows in
            every QP (:mod:`bench.retargeters.collision`); off by default, as in the papers.
        collision_margin: d_min, the distance kept between fingers (m).
        collision_detection: Finger pairs closer than this get a row (m).
    """

    iterations: int = 3
    tolerance: float = 1e-5
    energy_tolerance: float = 0.0
    damping: float = 1e-4
    backtracks: int = 6
    solver: str = "daqp"
    hand_only: bool = False
    self_collision: bool = False
    collision_margin: float = 0.002
    collision_detection: float = 0.02

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.iterations < 1:
            raise ValueError(f"iterations must be >= 1, got {self.iterations}")
        if self.energy_tolerance < 0:
            raise ValueError(f"energy_tolerance must be >= 0, got {self.energy_tolerance}")
        if self.damping <= 0:
            raise ValueError(
                f"damping must be > 0 (keeps the QP strictly convex), got {self.damping}"
            )
        if not 0 <= self.collision_margin < self.collision_detection:
            raise ValueError(
                f"need 0 <= collision_margin ({self.collision_margin}) < collision_detection "
                f"({self.collision_detection})"
            )
        if self.solver not in qpsolvers.available_solvers:
            raise ValueError(
                f"solver={self.solver!r} is not an installed QP solver; installed: "
                f"{', '.join(sorted(qpsolvers.available_solvers))}"
            )


@functools.cache
def _no_rows(n: int) -> np.ndarray:
    """The empty (0, n) constraint matrix of a box-only daqp problem (made once per size)."""
    return np.empty((0, n))


def solve_qp(
    P: np.ndarray,
    c: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    solver: str,
    G: np.ndarray | None = None,
    h: np.ndarray | None = None,
) -> np.ndarray | None:
    """``qpsolvers.solve_qp`` for a box-constrained QP (plus rows G Δ ≤ h): the minimiser, or
    None if none was found.

    For ``solver="daqp"`` this makes the call qpsolvers' daqp backend makes (``lb``/``ub`` as
    simple bounds, G's rows after them, success iff exitflag > 0) without its problem wrapping,
    which costs more than daqp's own solve on these small QPs.
    """
    rows = G is not None and len(G)
    if solver != "daqp":
        return qpsolvers.solve_qp(
            P, c, G if rows else None, h if rows else None, lb=lb, ub=ub, solver=solver
        )
    if not rows:
        x, _, exitflag, _ = daqp.solve(P, c, _no_rows(len(c)), ub, lb)
        return x if exitflag > 0 else None
    assert G is not None and h is not None
    upper = np.concatenate([ub, h])
    lower = np.concatenate([lb, np.full(len(h), -1e30)])
    sense = np.zeros(len(upper), dtype=np.intc)
    x, _, exitflag, _ = daqp.solve(P, c, np.ascontiguousarray(G), upper, lower, sense)
    return x if exitflag > 0 else None


def solve_box_qp(
    P: np.ndarray,
    c: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    solver: str,
    G: np.ndarray | None = None,
    h: np.ndarray | None = None,
) -> np.ndarray:
    """``argmin ½ΔᵀPΔ + cᵀΔ`` s.t. ``lb ≤ Δ ≤ ub`` (and ``G Δ ≤ h``).

    Raises:
        RetargetingFailure: the QP solver found no solution.
    """
    delta = solve_qp(P, c, lb, ub, solver, G, h)
    if delta is None:
        raise RetargetingFailure(f"QP solver '{solver}' returned no solution")
    return delta


def gauss_newton(
    residuals: Residuals,
    jacobian: Jacobian,
    x0: np.ndarray,
    lb: np.ndarray,
    ub: np.ndarray,
    config: GaussNewtonConfig,
    *,
    anchor_weight: float = 0.0,
    constraints: Constraints | None = None,
) -> np.ndarray:
    """Minimises E(x) (module docstring) over ``lb ≤ x ≤ ub`` from ``x0``.

    Args:
        residuals: Data cost, residuals and row weights at an iterate.
        jacobian: Their Jacobian at the latest iterate given to ``residuals``; called once per
            iteration, right after ``residuals`` saw the accepted iterate.
        x0: Warm start and anchor, inside the box.
        lb, ub: Box bounds on x.
        config: Iterations, tolerance, damping, backtracks, solver.
        anchor_weight: μ of the pull toward the warm start.
        constraints: Extra step rows G Δ ≤ h at each iterate (None: the box only).

    Raises:
        RetargetingFailure: a QP had no solution.
    """

    def anchored(x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        cost, r, w = residuals(x)
        offset = x - x0
        return cost + 0.5 * anchor_weight * float(offset @ offset), r, w

    evaluate = anchored if anchor_weight else residuals

    x = np.minimum(np.maximum(x0, lb), ub)
    energy, r, w = evaluate(x)
    for _ in range(config.iterations):
        J = jacobian()
        JW = J.T * w
        P = JW @ J
        P.reshape(-1)[:: len(x) + 1] += config.damping + anchor_weight  # a view of the diagonal
        c = JW @ r
        if anchor_weight:
            c += anchor_weight * (x - x0)
        G, h = constraints(x) if constraints is not None else (None, None)
        delta = solve_box_qp(P, c, lb - x, ub - x, config.solver, G, h)
        if np.abs(delta).max() < config.tolerance:
            break
        # a step that must separate overlapping geoms (a row with h < 0) is taken whole: the
        # energy knows nothing of the constraint, and halving it would undo the separation
        separating = h is not None and bool((h < 0).any())
        step = delta
        for _ in range(config.backtracks + 1):
            trial = x + step
            np.minimum(np.maximum(trial, lb, out=trial), ub, out=trial)
            trial_energy, trial_r, trial_w = evaluate(trial)
            if trial_energy < energy or separating:
                break
            step = step * 0.5  # Δ / 2^h, exactly
        else:
            break
        converged = not separating and energy - trial_energy < config.energy_tolerance
        x, energy, r, w = trial, trial_energy, trial_r, trial_w
        if converged:
            break
    return x


class GaussNewtonRetargeter(Retargeter):
    """A retargeter whose frame is one :func:`gauss_newton` solve over some of the joints.

    Args:
        kinematics: FK and Jacobians of the embodiment.
        params: Shared and Gauss-Newton settings.
    """

    def __init__(self, kinematics: RobotKinematics, params: GaussNewtonConfig):
        super().__init__(kinematics, params)
        self.params = params
        self.num_arm = kinematics.index.num_arm
        self.collision = (
            FingerCollisionAvoidance(
                kinematics, margin=params.collision_margin, detection=params.collision_detection
            )
            if params.self_collision
            else None
        )

    def _minimise(
        self,
        residuals: Residuals,
        jacobian: Jacobian,
        q_start: np.ndarray,
        active: slice,
        *,
        anchor_weight: float = 0.0,
    ) -> np.ndarray:
        """Minimises the cost of ``residuals`` (of all joints q) over the joints ``q[active]``.

        ``jacobian`` gives ∂r/∂q[active] at the latest q passed to ``residuals``. ``q_start``
        is first clipped into the limits ∩ step box around q_{t−1}; the other joints stay
        there, the active ones start there and are pulled toward it with weight
        μ = ``anchor_weight``.
        """
        assert self.q_prev is not None
        lb, ub = step_box(self.q_prev, self.lower, self.upper, self.max_step)
        q = np.minimum(np.maximum(q_start, lb), ub)

        def active_residuals(x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
            q[active] = x
            return residuals(q)

        constraints = None
        if self.collision is not None:
            collision = self.collision

            def constraints(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
                full = q.copy()
                full[active] = x
                return collision.rows(full, active)

        q[active] = gauss_newton(
            active_residuals,
            jacobian,
            q[active].copy(),
            lb[active],
            ub[active],
            self.params,
            anchor_weight=anchor_weight,
            constraints=constraints,
        )
        return q
