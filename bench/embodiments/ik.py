"""Arm inverse kinematics for the palm site, with mink (QP-based differential IK).

Each iteration solves ``min_v ||J v - e||² + λ||v||² + posture`` subject to joint
limits (mink's ConfigurationLimit), with every non-arm DoF (hand, object) frozen
by an equality constraint, and integrates ``q ← q ⊕ v dt``.
"""

from __future__ import annotations

from dataclasses import dataclass

import mink
import mujoco
import numpy as np

from bench.embodiments.compose import HAND_PREFIX, RobotIndex


@dataclass(frozen=True)
class IKResult:
    """Outcome of :func:`solve_palm_ik`.

    Attributes:
        arm_q: Arm joint angles found, (num_arm,).
        position_error: Palm-site position error (m).
        rotation_error: Palm-site rotation error (rad, geodesic).
        converged: Both errors below the tolerances.
    """

    arm_q: np.ndarray
    position_error: float
    rotation_error: float
    converged: bool


class PalmIK:
    """Reusable palm-pose IK over one compiled model.

    Args:
        model: A compiled scene model.
        index: The embodiment's addresses in it.
        orientation_cost: Weight of the orientation task relative to position (1.0).
        posture_cost: Weight pulling arm joints toward the seed (regularisation).
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        index: RobotIndex,
        orientation_cost: float = 0.5,
        posture_cost: float = 1e-3,
    ):
        self.model = model
        self.index = index
        self.configuration = mink.Configuration(model)
        self.palm_task = mink.FrameTask(
            HAND_PREFIX + "palm_center",
            "site",
            position_cost=1.0,
            orientation_cost=orientation_cost,
        )
        self.posture_task = mink.PostureTask(model, cost=posture_cost)
        arm_dofs = set(index.dof_adr[: index.num_arm].tolist())
        self.freeze = mink.DofFreezingTask(
            model, dof_indices=[d for d in range(model.nv) if d not in arm_dofs]
        )
        self.limits = [mink.ConfigurationLimit(model)]

    def solve(
        self,
        qpos: np.ndarray,
        target_pos: np.ndarray,
        target_quat: np.ndarray,
        *,
        iterations: int = 300,
        pos_tol: float = 1e-3,
        rot_tol: float = 1e-2,
        dt: float = 0.05,
    ) -> IKResult:
        """Arm joints that put the palm site at ``target_pos`` with orientation ``target_quat`` (wxyz).

        ``qpos`` is a full model qpos used as seed (hand and object stay as given). A QP that
        finds no solution stops the iterations early; the best iterate is returned.
        """
        cfg = self.configuration
        lo, hi = self.model.jnt_range[:, 0], self.model.jnt_range[:, 1]
        q = np.asarray(qpos, float).copy()
        arm_adr = self.index.qpos_adr[: self.index.num_arm]
        limited = self.model.jnt_limited.astype(bool)
        for j in np.flatnonzero(limited):
            adr = self.model.jnt_qposadr[j]
            if self.model.jnt_type[j] in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
                q[adr] = np.clip(q[adr], lo[j], hi[j])
        cfg.update(q)
        self.posture_task.set_target(q)
        self.palm_task.set_target(
            mink.SE3.from_rotation_and_translation(
                mink.SO3(np.asarray(target_quat, float)), np.asarray(target_pos, float)
            )
        )
        best = (np.inf, q[arm_adr].copy(), np.inf, np.inf)
        for _ in range(iterations):
            err = self.palm_task.compute_error(cfg)
            pos_err, rot_err = float(np.linalg.norm(err[:3])), float(np.linalg.norm(err[3:]))
            score = pos_err + 0.1 * rot_err
            if score < best[0]:
                best = (score, cfg.q[arm_adr].copy(), pos_err, rot_err)
            if pos_err < pos_tol and rot_err < rot_tol:
                break
            try:
                velocity = mink.solve_ik(
                    cfg,
                    [self.palm_task, self.posture_task],
                    dt,
                    "daqp",
                    damping=1e-3,
                    limits=self.limits,
                    constraints=[self.freeze],
                )
            except mink.NoSolutionFound:
                break
            cfg.integrate_inplace(velocity, dt)
        _, arm_q, pos_err, rot_err = best
        return IKResult(
            arm_q=arm_q,
            position_error=pos_err,
            rotation_error=rot_err,
            converged=pos_err < pos_tol and rot_err < rot_tol,
        )

    def solve_multi_seed(
        self,
        qpos: np.ndarray,
        target_pos: np.ndarray,
        target_quat: np.ndarray,
        seeds: int = 8,
        rng_seed: int = 0,
        **kwargs: float,
    ) -> IKResult:
        """Like :meth:`solve`, from ``qpos`` and from ``seeds`` random arm configurations; the best result wins.

        Random seeds are drawn uniformly in the arm's limits (±π for unlimited joints), deterministically.
        """
        rng = np.random.default_rng(rng_seed)
        lo, hi = self.index.lower[: self.index.num_arm], self.index.upper[: self.index.num_arm]
        best = self.solve(qpos, target_pos, target_quat, **kwargs)
        for _ in range(seeds):
            if best.converged:
                break
            q = np.asarray(qpos, float).copy()
            q[self.index.qpos_adr[: self.index.num_arm]] = rng.uniform(lo, hi)
            result = self.solve(q, target_pos, target_quat, **kwargs)
            if (
                result.position_error + 0.1 * result.rotation_error
                < best.position_error + 0.1 * best.rotation_error
            ):
                best = result
        return best
