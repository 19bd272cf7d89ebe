"""Kinematic quality of a retargeted trajectory: keypoint error, smoothness, solve time.

- Keypoint error at frame t: mean_k ‖f_k(q_t) − (o_t + α(h_t,k − o_t))‖ over the N robot
  keypoints and their MANO counterparts ``spec.human_keypoint_indices`` (the Position
  objective's targets, Eq. 3), in metres.
- Smoothness: RMS over frames and joints of the finite-difference joint velocity
  (q_{t+1} − q_t)/dt and acceleration (q_{t+1} − 2q_t + q_{t−1})/dt².
"""

from __future__ import annotations

from typing import Any

import numpy as np

from bench.human.demonstration import Demonstration
from bench.retargeters.base import Retargeter, RetargetResult
from bench.retargeters.kinematics import RobotKinematics
from bench.retargeters.position import scaled_targets


def keypoint_error(
    retargeter_or_kinematics: Retargeter | RobotKinematics,
    q: np.ndarray,
    keypoints: np.ndarray,
    object_pos: np.ndarray,
    alpha: float | None = None,
) -> np.ndarray:
    """Per-frame mean keypoint distance (T,) of ``q`` (T, n) to the α-scaled human keypoints.

    Args:
        retargeter_or_kinematics: Anything with the embodiment's kinematics.
        q: (T, n) joint angles.
        keypoints: (T, 21, 3) human keypoints.
        object_pos: (T, 3) object positions o_t.
        alpha: The scale; None = the embodiment's α.
    """
    kinematics = (
        retargeter_or_kinematics.kinematics
        if isinstance(retargeter_or_kinematics, Retargeter)
        else retargeter_or_kinematics
    )
    spec = kinematics.spec
    targets = scaled_targets(
        keypoints, object_pos, spec.human_keypoint_indices, spec.alpha if alpha is None else alpha
    )
    robot = np.stack([kinematics.keypoints(q_t) for q_t in np.asarray(q, float)])
    return np.linalg.norm(robot - targets, axis=-1).mean(axis=-1)


def joint_velocity(q: np.ndarray, dt: float) -> float:
    """RMS finite-difference joint velocity of ``q`` (T, n), (rad or m)/s; 0 for T < 2."""
    if len(q) < 2:
        return 0.0
    return float(np.sqrt(np.mean((np.diff(q, axis=0) / dt) ** 2)))


def joint_acceleration(q: np.ndarray, dt: float) -> float:
    """RMS finite-difference joint acceleration of ``q`` (T, n), (rad or m)/s²; 0 for T < 3."""
    if len(q) < 3:
        return 0.0
    return float(np.sqrt(np.mean((np.diff(q, n=2, axis=0) / dt**2) ** 2)))


def summarize(
    result: RetargetResult,
    retargeter_or_kinematics: Retargeter | RobotKinematics,
    demo: Demonstration,
) -> dict[str, Any]:
    """Median solve time (s), failures, mean keypoint error (m), RMS joint velocity and acceleration."""
    dt = 1.0 / demo.fps
    errors = keypoint_error(retargeter_or_kinematics, result.q, demo.keypoints, demo.object_pos)
    return {
        "median_solve_time_s": float(np.median(result.solve_times)),
        "failures": int(result.failures),
        "keypoint_error_m": float(errors.mean()),
        "joint_velocity_rms": joint_velocity(result.q, dt),
        "joint_acceleration_rms": joint_acceleration(result.q, dt),
    }
