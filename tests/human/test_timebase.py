"""Resampling demonstrations and stretching joint trajectories to velocity limits."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bench.human.demonstration import Demonstration
from bench.human.timebase import resample, stretch_to_velocity_limits, warp_demonstration

SPIN = 1.2  # rad/s about a fixed axis
AXIS = np.array([0.2, -0.5, 0.8]) / np.linalg.norm([0.2, -0.5, 0.8])
VELOCITY = np.array([0.1, -0.05, 0.2])  # m/s of every point


def _quat_at(t: np.ndarray) -> np.ndarray:
    xyzw = Rotation.from_rotvec(np.outer(t, SPIN * AXIS)).as_quat()
    return xyzw[:, [3, 0, 1, 2]]


def _demo(frames: int, fps: float = 30.0, contact: int = 4, lift: int = 9) -> Demonstration:
    """Every point moving at VELOCITY and the object turning at SPIN: linear in time, exactly."""
    t = np.arange(frames) / fps
    base = np.random.default_rng(0).normal(scale=0.1, size=(21, 3))
    return Demonstration(
        demo_id="timebase",
        object_name="005_tomato_soup_can",
        keypoints=base + t[:, None, None] * VELOCITY,
        object_pos=np.array([0.5, 0.1, 0.0]) + t[:, None] * VELOCITY,
        object_quat=_quat_at(t),
        fps=fps,
        contact_frame=contact,
        lift_frame=lift,
        metadata={"subject": "s1"},
    )


def test_resample_30_to_10_hz_keeps_every_third_frame():
    demo = _demo(31)  # 1 s
    out = resample(demo, 10.0)
    assert out.num_frames == 11 and out.fps == 10.0
    np.testing.assert_allclose(out.keypoints, demo.keypoints[::3], atol=1e-12)
    np.testing.assert_allclose(out.object_pos, demo.object_pos[::3], atol=1e-12)
    np.testing.assert_allclose(out.object_quat, demo.object_quat[::3], atol=1e-9)
    np.testing.assert_array_equal(out.keypoints[[0, -1]], demo.keypoints[[0, -1]])
    assert out.metadata == demo.metadata and out.duration == pytest.approx(demo.duration)


def test_resample_30_to_15_hz_halves_and_interpolates():
    demo = _demo(31, contact=3, lift=9)
    out = resample(demo, 15.0)
    assert out.num_frames == 16
    t = np.arange(16) / 15.0
    np.testing.assert_allclose(out.object_pos, np.array([0.5, 0.1, 0.0]) + t[:, None] * VELOCITY)
    # Slerp between frames of a constant-rate rotation lands on the rotation at that time.
    np.testing.assert_allclose(out.object_quat, _quat_at(t), atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(out.object_quat, axis=1), 1.0, atol=1e-12)
    # contact at 0.1 s → frame 2 (2/15 s); lift at 0.3 s → frame 5 (1/3 s).
    assert (out.contact_frame, out.lift_frame) == (2, 5)


def test_resample_maps_annotations_to_the_first_frame_at_or_after_them():
    out = resample(_demo(31, contact=4, lift=9), 10.0)
    # contact at 4/30 s → 0.2 s (frame 2); lift at 9/30 = 0.3 s → frame 3.
    assert (out.contact_frame, out.lift_frame) == (2, 3)
    last = resample(_demo(32, contact=30, lift=31), 10.0)  # lift at 1.033 s, past the grid's end
    assert last.num_frames == 11 and (last.contact_frame, last.lift_frame) == (10, 10)


def test_resample_keeps_quaternion_sign_convention():
    demo = _demo(31)
    flipped = demo.with_updates(object_quat=-demo.object_quat)
    out = resample(flipped, 10.0)
    assert np.all(np.einsum("ij,ij->i", out.object_quat, -demo.object_quat[::3]) > 0.999)


def test_resample_rejects_a_non_positive_rate():
    with pytest.raises(ValueError, match="rate_hz"):
        resample(_demo(31), 0.0)


DT = 0.1
V_MAX = np.array([1.0, 2.0])


def _max_step_ratio(q: np.ndarray) -> float:
    return float(np.max(np.abs(np.diff(q, axis=0)) / (V_MAX * DT)))


def test_trajectory_within_limits_is_unchanged():
    q = np.cumsum(np.full((8, 2), 0.05) * [1.0, -3.0], axis=0)  # steps 0.05 and 0.15 < 0.1, 0.2
    q_new, times = stretch_to_velocity_limits(q, DT, V_MAX)
    np.testing.assert_array_equal(q_new, q)
    np.testing.assert_allclose(times, np.arange(8) * DT, atol=1e-15)


def test_a_jump_of_twice_the_limit_is_stretched_twofold():
    q = np.array([[0.0, 0.0], [0.1, 0.1], [0.3, 0.2], [0.4, 0.2]])  # step 2: 0.2 = 2 · 1.0 · 0.1
    q_new, times = stretch_to_velocity_limits(q, DT, V_MAX)
    np.testing.assert_allclose(times, [0.0, 0.1, 0.3, 0.4])
    np.testing.assert_allclose(np.diff(times), [DT, 2 * DT, DT])
    np.testing.assert_allclose(q_new, [[0.0, 0.0], [0.1, 0.1], [0.2, 0.15], [0.3, 0.2], [0.4, 0.2]])
    assert np.all(np.abs(np.diff(q_new, axis=0)) <= V_MAX * DT + 1e-9)


def test_every_output_step_respects_the_limits():
    rng = np.random.default_rng(3)
    q = np.cumsum(rng.normal(scale=0.3, size=(40, 2)), axis=0)
    assert _max_step_ratio(q) > 2.0
    q_new, times = stretch_to_velocity_limits(q, DT, V_MAX)
    assert np.all(np.abs(np.diff(q_new, axis=0)) <= V_MAX * DT + 1e-9)
    np.testing.assert_array_equal(q_new[[0, -1]], q[[0, -1]])
    assert len(q_new) == int(np.ceil(times[-1] / DT - 1e-9)) + 1
    # q_new samples the path through the original frames at their new time stamps.
    grid = np.arange(len(q_new)) * DT
    for i in range(q.shape[1]):
        np.testing.assert_allclose(q_new[:, i], np.interp(grid, times, q[:, i]), atol=1e-9)


def test_stretch_rejects_bad_inputs():
    with pytest.raises(ValueError, match="v_max"):
        stretch_to_velocity_limits(np.zeros((5, 2)), DT, np.ones(3))
    with pytest.raises(ValueError, match="positive"):
        stretch_to_velocity_limits(np.zeros((5, 2)), DT, np.array([1.0, 0.0]))


def test_warp_demonstration_stays_in_step_with_the_stretched_trajectory():
    demo = resample(_demo(31), 10.0)  # 11 frames at the control rate
    q = np.zeros((demo.num_frames, 2))
    q[6:, 0] = 0.3  # a 3x jump between frames 5 and 6
    q_new, times = stretch_to_velocity_limits(q, DT, V_MAX)
    warped = warp_demonstration(demo, times, DT)
    assert warped.num_frames == len(q_new) == demo.num_frames + 2
    assert warped.fps == pytest.approx(10.0)
    # Frames up to 5 keep their time; the rest are 0.2 s late, and the jump spans 3 frames.
    np.testing.assert_allclose(warped.object_pos[:6], demo.object_pos[:6])
    np.testing.assert_allclose(warped.object_pos[8:], demo.object_pos[6:])
    np.testing.assert_allclose(warped.object_quat[8:], demo.object_quat[6:], atol=1e-9)
    np.testing.assert_allclose(
        warped.object_pos[6], demo.object_pos[5] + (demo.object_pos[6] - demo.object_pos[5]) / 3
    )
    assert (warped.contact_frame, warped.lift_frame) == (demo.contact_frame, demo.lift_frame)
    late = demo.with_updates(lift_frame=7)
    assert warp_demonstration(late, times, DT).lift_frame == 9


def test_warp_rejects_times_of_the_wrong_shape_or_order():
    demo = resample(_demo(31), 10.0)
    with pytest.raises(ValueError, match="strictly increasing"):
        warp_demonstration(demo, np.arange(5) * DT, DT)
    with pytest.raises(ValueError, match="strictly increasing"):
        warp_demonstration(demo, np.zeros(demo.num_frames), DT)
