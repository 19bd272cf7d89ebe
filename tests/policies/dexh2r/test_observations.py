"""DexH2R's state: the encoder input sizes of the paper per embodiment, goal windows, object keypoints."""

from __future__ import annotations

import numpy as np
import pytest

from bench.embodiments import EMBODIMENTS
from bench.eval.rollout import EvalConfig
from bench.human.pipeline import prepare_data
from bench.policies.dexh2r import shape_catalog, training_tasks
from bench.policies.dexh2r.env import ResidualEnv
from bench.policies.dexh2r.observations import (
    FUTURE_FRAMES,
    future_window,
    object_keypoint_track,
    observation_sizes,
)
from bench.policies.dexh2r.residual import ResidualConfig
from bench.scenes.table_top import make_scene
from tests.eval import FAST_DATA, FAST_SCENE

PAPER_SIZES = {
    # human trajectory 12 frames · N keypoints · 3 (N = 8 four-finger hands, 10 Shadow), follow
    # distances 11 · 6 · 3, object poses 18 + 3 + 9, hand-object 3 per jointed hand link,
    # contacts one per finger, joints arm + hand.
    "leap_ur5e": {
        "object_index": 1,
        "object_scale": 1,
        "human_trajectory": 288,
        "joints": 22,  # UR5e 6 + LEAP 16
        "object_poses": 30,
        "follow_distances": 198,
        "hand_object": 48,
        "contacts": 4,
    },
    "allegro_gen3": {
        "object_index": 1,
        "object_scale": 1,
        "human_trajectory": 288,
        # The paper's table gives 22 (a 6-joint arm); our Kinova Gen3 has 7 joints: 7 + 16.
        "joints": 23,
        "object_poses": 30,
        "follow_distances": 198,
        "hand_object": 48,
        "contacts": 4,
    },
    "shadow_ur10e": {
        "object_index": 1,
        "object_scale": 1,
        "human_trajectory": 360,
        "joints": 30,  # UR10e 6 + Shadow 24
        "object_poses": 30,
        "follow_distances": 198,
        "hand_object": 72,
        "contacts": 5,
    },
}


PAPER_SIZES |= {f"{name}_left": sizes for name, sizes in PAPER_SIZES.items()}  # mirror images


def test_the_table_covers_the_registry():
    assert sorted(PAPER_SIZES) == sorted(EMBODIMENTS.names())


def tiny_tasks(embodiment: str):
    """The task of the first train demonstration (fast data)."""
    demo = prepare_data(embodiment, FAST_DATA).train[0]
    scene = make_scene(embodiment, demo.object_name, config=FAST_SCENE)
    tasks, excluded = training_tasks([demo], {demo.object_name: scene})
    assert len(tasks) == 1 and not excluded
    return tasks


@pytest.fixture(scope="module", params=EMBODIMENTS.names())
def embodiment_tasks(request):
    return request.param, tiny_tasks(request.param)


def make_env(embodiment, tasks, **config) -> ResidualEnv:
    return ResidualEnv(
        embodiment,
        tasks,
        shape_catalog(),
        ResidualConfig(**config),
        FAST_SCENE,
        EvalConfig(),
        seed=0,
    )


def test_observation_sizes_are_the_papers_encoder_inputs(embodiment_tasks):
    """Sizes of the paper's encoder table; joints 23 for Allegro + Gen3, where the paper's arm gives 22."""
    embodiment, tasks = embodiment_tasks
    env = make_env(embodiment, tasks)
    observation, info = env.reset(seed=0)
    assert info == {}
    assert observation_sizes(observation) == PAPER_SIZES[embodiment]
    assert {k: v.dtype for k, v in observation.items()} == dict.fromkeys(
        PAPER_SIZES[embodiment], np.dtype(np.float32)
    )
    assert {k: s.shape for k, s in env.observation_space.items()} == {
        k: (n,) for k, n in PAPER_SIZES[embodiment].items()
    }
    assert env.action_space.shape == (PAPER_SIZES[embodiment]["joints"],)
    assert observation["object_index"][0] == shape_catalog().index(tasks[0].demo.object_name)
    assert observation_sizes(env.step(np.zeros(env.action_space.shape))[0]) == observation_sizes(
        observation
    )


def test_without_contacts_the_state_has_no_contact_entry(embodiment_tasks):
    embodiment, tasks = embodiment_tasks
    env = make_env(embodiment, tasks, contacts=False)
    observation, _ = env.reset(seed=0)
    expected = {k: n for k, n in PAPER_SIZES[embodiment].items() if k != "contacts"}
    assert observation_sizes(observation) == expected
    assert "contacts" not in env.observation_space.spaces


def test_future_window_counts_from_step_plus_start():
    series = np.arange(10) * 10
    np.testing.assert_array_equal(future_window(series, 2, 0, 3), [20, 30, 40])
    np.testing.assert_array_equal(future_window(series, 2, 1, 3), [30, 40, 50])


def test_future_window_clamps_to_the_last_frame():
    series = np.arange(10) * 10
    np.testing.assert_array_equal(future_window(series, 7, 1, 4), [80, 90, 90, 90])
    np.testing.assert_array_equal(future_window(series, 9, 0, 3), [90, 90, 90])
    np.testing.assert_array_equal(future_window(series, 20, 1, 2), [90, 90])  # past the end


def test_future_window_keeps_the_frame_shape():
    series = np.arange(5 * 6 * 3, dtype=float).reshape(5, 6, 3)
    window = future_window(series, 3, 1, FUTURE_FRAMES)
    assert window.shape == (FUTURE_FRAMES, 6, 3)
    np.testing.assert_array_equal(window[0], series[4])
    np.testing.assert_array_equal(window[-1], series[4])


def test_keypoint_track_of_the_identity_is_com_plus_minus_l_along_the_axes():
    com = np.array([[0.1, 0.2, 0.3], [0.5, -0.5, 0.0]])
    quat = np.array([[1.0, 0.0, 0.0, 0.0], [1.0, 0.0, 0.0, 0.0]])
    track = object_keypoint_track(com, quat, 0.05)
    assert track.shape == (2, 6, 3)
    order = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])
    for t in range(2):  # +x, −x, +y, −y, +z, −z
        np.testing.assert_array_equal(track[t], com[t] + 0.05 * order)


def test_keypoint_track_turns_with_the_object():
    # 90° about z: the object's x axis is the table's y, its y axis the table's −x.
    s = np.sqrt(0.5)
    track = object_keypoint_track(np.zeros((1, 3)), np.array([[s, 0.0, 0.0, s]]), 0.1)
    expected = 0.1 * np.array([[0, 1, 0], [0, -1, 0], [-1, 0, 0], [1, 0, 0], [0, 0, 1], [0, 0, -1]])
    np.testing.assert_allclose(track[0], expected, atol=1e-15)


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.0])
@pytest.mark.parametrize("name", ["002_master_chef_can", "011_banana"])
def test_keypoint_track_matches_the_scene_at_rest(name, yaw):
    scene = make_scene("leap_ur5e", name, config=FAST_SCENE)
    scene.reset(np.array([0.6, 0.05, yaw]))
    com, quat = scene.object_pose()
    track = object_keypoint_track(com[None], quat[None], scene.config.keypoint_distance)
    np.testing.assert_allclose(track[0], scene.object_keypoints(), rtol=0, atol=1e-12)
