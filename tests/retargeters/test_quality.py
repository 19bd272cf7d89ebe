"""Quality metrics: keypoint error against the α-scaled human targets, smoothness, summaries."""

from __future__ import annotations

import numpy as np
import pytest

from bench.human.demonstration import Demonstration
from bench.retargeters.position import PositionRetargeter
from bench.retargeters.quality import (
    joint_acceleration,
    joint_velocity,
    keypoint_error,
    summarize,
)

from . import OBJECT, human_trajectory, kinematics, object_position, scene, smooth_joint_trajectory

EMBODIMENT = "shadow_ur10e"


def test_keypoint_error_is_zero_at_the_exact_answer_and_alpha_times_a_human_offset() -> None:
    kin = kinematics(EMBODIMENT)
    q = smooth_joint_trajectory(EMBODIMENT, 4, move_arm=True)
    humans = human_trajectory(EMBODIMENT, q)
    o = np.tile(object_position(EMBODIMENT), (len(q), 1))
    np.testing.assert_allclose(keypoint_error(kin, q, humans, o), 0.0, atol=1e-12)
    shifted = humans.copy()
    shifted[:, list(kin.spec.human_keypoint_indices)] += [0.01, 0.0, 0.0]
    np.testing.assert_allclose(keypoint_error(kin, q, shifted, o), kin.spec.alpha * 0.01)
    unscaled = [
        np.linalg.norm(kin.keypoints(q_t) - h[list(kin.spec.human_keypoint_indices)], axis=1).mean()
        for q_t, h in zip(q, shifted, strict=True)
    ]
    np.testing.assert_allclose(keypoint_error(kin, q, shifted, o, alpha=1.0), unscaled)
    retargeter = PositionRetargeter(kin)
    np.testing.assert_array_equal(
        keypoint_error(retargeter, q, shifted, o), keypoint_error(kin, q, shifted, o)
    )


def test_smoothness_of_polynomial_trajectories() -> None:
    t = np.arange(11)[:, None] * 0.1
    ramp = np.hstack([2.0 * t, -2.0 * t])
    assert joint_velocity(ramp, 0.1) == pytest.approx(2.0)
    assert joint_acceleration(ramp, 0.1) == pytest.approx(0.0, abs=1e-9)
    assert joint_acceleration(3.0 * t**2, 0.1) == pytest.approx(6.0)
    assert joint_velocity(ramp[:1], 0.1) == 0.0 and joint_acceleration(ramp[:2], 0.1) == 0.0


def test_summarize_a_position_retargeting() -> None:
    kin = kinematics(EMBODIMENT)
    q_true = smooth_joint_trajectory(EMBODIMENT, 12, move_arm=True)
    frames = len(q_true)
    demo = Demonstration(
        demo_id="test/exact",
        object_name=OBJECT,
        keypoints=human_trajectory(EMBODIMENT, q_true),
        object_pos=np.tile(object_position(EMBODIMENT), (frames, 1)),
        object_quat=np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1)),
        fps=10.0,
        contact_frame=0,
        lift_frame=0,
    )
    result = PositionRetargeter(kin).retarget(demo, scene(EMBODIMENT).home)
    summary = summarize(result, kin, demo)
    assert summary["failures"] == 0
    assert 0.0 < summary["median_solve_time_s"] < 0.1
    assert summary["keypoint_error_m"] < 0.01
    assert summary["joint_velocity_rms"] == pytest.approx(joint_velocity(result.q, 0.1))
    assert summary["joint_acceleration_rms"] == pytest.approx(joint_acceleration(result.q, 0.1))
    assert summary["joint_velocity_rms"] > 0.0
