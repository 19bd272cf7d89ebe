"""Augmentation tests on hand-built demonstrations: a rigid right hand descending onto an object and lifting it.

The hand is built in its own operator frame (x = palm normal, y = towards the thumb, z = wrist to
fingertips), so its wrist frame is known exactly wherever it is placed.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bench.embodiments import EMBODIMENTS
from bench.human import augmentation
from bench.human.augmentation import (
    AugmentationConfig,
    anchor_to_workspace,
    augment,
    check_feasible,
    palm_targets,
    plot_distribution,
    rigid_transform,
)
from bench.human.demonstration import Demonstration
from bench.human.hand_frames import palm_center, wrist_frame
from bench.scenes.table_top import Scene, SceneConfig, make_scene

EMBODIMENT = "leap_ur5e"
SPEC = EMBODIMENTS.get(EMBODIMENT)
OBJECT = "005_tomato_soup_can"
OBJECT_Z = 0.05

# A right hand in its operator frame (columns of the world rotation: palm normal, thumb, fingers).
_FINGER = lambda y, z0, dz: [(0.0, y, z0 + k * dz) for k in range(4)]  # noqa: E731
LOCAL_HAND = np.array(
    [
        (0.0, 0.0, 0.0),
        (0.005, 0.02, 0.02),
        (0.01, 0.04, 0.04),
        (0.01, 0.055, 0.06),
        (0.01, 0.065, 0.08),
        *_FINGER(0.025, 0.09, 0.028),
        *_FINGER(0.0, 0.095, 0.03),
        *_FINGER(-0.02, 0.09, 0.028),
        *_FINGER(-0.038, 0.08, 0.024),
    ]
)
PALM_DOWN = np.column_stack([(0.0, 0.0, -1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0)])
"""Palm down, thumb +y, fingers +x (the robots' home orientation)."""


def _place(rotation: np.ndarray, palm: np.ndarray) -> np.ndarray:
    """The hand with orientation ``rotation`` and palm centre at ``palm``, (21, 3)."""
    world = LOCAL_HAND @ rotation.T
    return world - palm_center(world) + palm


def _demo(
    xy: tuple[float, float] = SPEC.object_xy, demo_id: str = "test/0000", jump: bool = False
) -> Demonstration:
    """Descend 1.5 s from 20 cm above the object to 8 cm, hold 0.5 s, lift 10 cm in 1 s (30 fps)."""
    descend, hold, lift = 45, 15, 30
    num = descend + hold + lift
    obj = np.tile([xy[0], xy[1], OBJECT_Z], (num, 1))
    obj[descend + hold :, 2] += np.linspace(0.0, 0.1, lift)
    offset = np.empty((num, 3))
    offset[:descend] = np.linspace([-0.06, 0.0, 0.20], [-0.03, 0.0, 0.08], descend)
    offset[descend:] = [-0.03, 0.0, 0.08]
    turned = Rotation.from_euler("z", math.pi / 2).as_matrix() @ PALM_DOWN
    keypoints = np.stack(
        [
            _place(turned if jump and t >= descend + hold else PALM_DOWN, obj[t] + offset[t])
            for t in range(num)
        ]
    )
    quat = np.tile(Rotation.from_euler("z", 0.3).as_quat(scalar_first=True), (num, 1))
    return Demonstration(
        demo_id=demo_id,
        object_name=OBJECT,
        keypoints=keypoints,
        object_pos=obj,
        object_quat=quat,
        fps=30.0,
        contact_frame=descend,
        lift_frame=descend + hold,
        metadata={"subject": "test"},
    )


@pytest.fixture(scope="module")
def scene() -> Scene:
    return make_scene(EMBODIMENT, OBJECT, config=SceneConfig(collision="hull"))


@pytest.fixture()
def cache(monkeypatch: pytest.MonkeyPatch, tmp_path):
    monkeypatch.setenv("BENCH_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


def test_wrist_frame_of_a_right_hand_palm_down():
    keypoints = _place(PALM_DOWN, np.array([0.3, -0.1, 0.2]))
    origin, rotation = wrist_frame(keypoints)
    np.testing.assert_allclose(origin, keypoints[0])
    np.testing.assert_allclose(rotation[:, 0], [0, 0, -1], atol=1e-12)  # palm normal: down
    np.testing.assert_allclose(rotation[:, 1], [0, 1, 0], atol=1e-12)  # thumb side
    np.testing.assert_allclose(rotation[:, 2], [1, 0, 0], atol=1e-12)  # fingers
    # vectorised over frames, any orientation
    rotations = Rotation.random(5, random_state=1).as_matrix()
    hands = np.stack([_place(r, np.zeros(3)) for r in rotations])
    _, frames = wrist_frame(hands)
    np.testing.assert_allclose(frames, rotations, atol=1e-12)


def test_rigid_transform_keeps_the_hand_in_the_object_frame():
    demo = _demo()
    moved = rigid_transform(demo, (0.07, -0.12), 0.6)

    def in_object_frame(d: Demonstration) -> np.ndarray:
        rot = Rotation.from_quat(d.object_quat, scalar_first=True).as_matrix()
        return np.einsum("tji,tkj->tki", rot, d.keypoints - d.object_pos[:, None])

    np.testing.assert_allclose(in_object_frame(moved), in_object_frame(demo), atol=1e-9)
    np.testing.assert_allclose(
        moved.object_pos[0], demo.object_pos[0] + [0.07, -0.12, 0], atol=1e-12
    )
    yaw = (
        Rotation.from_quat(moved.object_quat[0], scalar_first=True)
        * Rotation.from_quat(demo.object_quat[0], scalar_first=True).inv()
    )
    np.testing.assert_allclose(yaw.as_rotvec(), [0, 0, 0.6], atol=1e-12)
    np.testing.assert_allclose(moved.keypoints[:, :, 2], demo.keypoints[:, :, 2], atol=1e-12)


def test_anchor_puts_the_mean_start_on_the_object_spot():
    demos = [_demo((0.1, -0.3), "a"), _demo((0.3, -0.1), "b")]
    anchored = anchor_to_workspace(demos, SPEC)
    starts = np.array([d.object_pos[0, :2] for d in anchored])
    np.testing.assert_allclose(starts.mean(axis=0), SPEC.object_xy, atol=1e-12)
    np.testing.assert_allclose(starts[1] - starts[0], [0.2, 0.2], atol=1e-12)


def test_palm_targets_scale_about_the_object():
    demo = _demo()
    positions, quats = palm_targets(demo, SPEC, step=3)
    centers, objects = palm_center(demo.keypoints[::3]), demo.object_pos[::3]
    assert positions.shape == (30, 3) and quats.shape == (30, 4)
    np.testing.assert_allclose(positions - objects, SPEC.alpha * (centers - objects), atol=1e-12)
    unscaled, _ = palm_targets(demo, replace(SPEC, alpha=1.0), step=3)
    np.testing.assert_allclose(unscaled, centers, atol=1e-12)
    expected = Rotation.from_matrix(PALM_DOWN).as_quat(scalar_first=True)
    np.testing.assert_allclose(np.abs(quats @ expected), 1.0, atol=1e-9)


def test_check_feasible_accepts_a_reachable_demo(scene: Scene):
    result = check_feasible(_demo(), scene, SPEC)
    assert result.feasible, result.reason
    assert result.max_position_error <= 0.02
    assert 0.0 < result.max_joint_step <= 1.2 * min(SPEC.arm_velocity_limits) * 0.1


def test_check_feasible_rejects_an_unreachable_demo(scene: Scene):
    far = rigid_transform(_demo(), (2.0, 0.0), 0.0)
    result = check_feasible(far, scene, SPEC)
    assert not result.feasible and result.failed_check == "position_error"
    assert "position error" in result.reason and "control step 0" in result.reason


def test_check_feasible_rejects_a_joint_jump(scene: Scene):
    result = check_feasible(_demo(jump=True), scene, SPEC)
    assert not result.feasible and result.failed_check == "joint_step", result.reason
    assert "joint step" in result.reason and "demo frame 60" in result.reason


CONFIG = AugmentationConfig(samples_per_demo=2, max_tries_per_demo=3, seed=7)


def test_augment_is_deterministic_cached_and_counted(cache, monkeypatch, tmp_path):
    unreachable = _demo(demo_id="test/far")
    unreachable = unreachable.with_updates(
        keypoints=unreachable.keypoints + np.array([0.0, 0.0, 2.0])
    )
    demos = [_demo(demo_id="test/b"), _demo((0.45, 0.0), "test/a"), unreachable]
    first = augment(demos, EMBODIMENT, CONFIG, workers=2)

    (x_lo, x_hi), (y_lo, y_hi) = SPEC.workspace
    assert [d.demo_id for d in first.demos] == [
        "test/a/aug00",
        "test/a/aug01",
        "test/b/aug00",
        "test/b/aug01",
    ]
    for d in first.demos:
        x, y = d.object_pos[0, :2]
        assert x_lo <= x <= x_hi and y_lo <= y <= y_hi
        assert d.metadata["subject"] == "test" and d.metadata["parent_id"] in ("test/a", "test/b")
        parent = next(p for p in demos if p.demo_id == d.metadata["parent_id"])
        redo = rigid_transform(
            parent, (float(d.metadata["dx"]), float(d.metadata["dy"])), float(d.metadata["yaw"])
        )
        np.testing.assert_array_equal(redo.keypoints, d.keypoints)
    counts = first.per_object[OBJECT]
    assert counts.accepted == len(first.demos) == first.accepted == 4
    assert counts.tried == first.tried == counts.accepted + sum(first.rejections.values())
    assert first.rejections.get("position_error", 0) == 3  # the unreachable demo, every try

    def fail(*args, **kwargs):
        raise AssertionError("check_feasible called on a cached augmentation")

    real = augmentation.check_feasible
    monkeypatch.setattr(augmentation, "check_feasible", fail)
    cached = augment(list(reversed(demos)), EMBODIMENT, CONFIG)
    assert cached.per_object == first.per_object and cached.rejections == first.rejections
    monkeypatch.setattr(augmentation, "check_feasible", real)

    monkeypatch.setenv("BENCH_CACHE_DIR", str(tmp_path / "fresh"))
    second = augment(demos, EMBODIMENT, CONFIG, workers=1)  # first ran on 2 worker processes
    for runs in (cached, second):
        assert [d.demo_id for d in runs.demos] == [d.demo_id for d in first.demos]
        for a, b in zip(runs.demos, first.demos, strict=True):
            np.testing.assert_array_equal(a.keypoints, b.keypoints)
            np.testing.assert_array_equal(a.object_quat, b.object_quat)
            assert a.metadata == b.metadata

    path = plot_distribution(
        anchor_to_workspace(demos, SPEC), first.demos, SPEC, tmp_path / "d.png"
    )
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
