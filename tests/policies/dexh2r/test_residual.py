"""DexH2R's actions: a zero residual is the Position primitive, the sum is clipped, the residual bounded."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from bench.embodiments import EMBODIMENTS
from bench.errors import SimulationUnstableError
from bench.eval.rollout import EvalConfig, run_episode
from bench.human.pipeline import prepare_data
from bench.policies.dexh2r import ResidualPolicyController, shape_catalog, training_tasks
from bench.policies.dexh2r import env as env_module
from bench.policies.dexh2r.env import ResidualEnv, reference_table
from bench.policies.dexh2r.residual import ResidualConfig, ResidualEpisode
from bench.policies.dexh2r.rewards import RewardConfig
from bench.scenes.table_top import Scene, make_scene
from tests.eval import FAST_DATA, FAST_SCENE

DEFAULT = RewardConfig()
NO_RESETS = replace(
    DEFAULT,
    **{
        name: replace(getattr(DEFAULT, name), threshold=math.inf)
        for name in ("fingertips", "smoothness", "reaching", "following")
    },
)
"""The default reward without reset thresholds: episodes run to the end of their hold steps."""


def first_task(embodiment: str):
    demo = prepare_data(embodiment, FAST_DATA).train[0]
    scene = make_scene(embodiment, demo.object_name, config=FAST_SCENE)
    [task], _ = training_tasks([demo], {demo.object_name: scene})
    return task, scene


@pytest.fixture(scope="module")
def leap():
    return first_task("leap_ur5e")


@pytest.fixture(scope="module", params=EMBODIMENTS.names())
def any_embodiment(request):
    return first_task(request.param)


def record_steps(scene: Scene, monkeypatch) -> dict[str, list[np.ndarray]]:
    """Records the targets handed to ``scene.step`` and the object pose after each step."""
    record: dict[str, list[np.ndarray]] = {"targets": [], "com": [], "quat": []}
    step = scene.step

    def recording_step(targets):
        record["targets"].append(np.array(targets, float))
        step(targets)
        com, quat = scene.object_pose()
        record["com"].append(com)
        record["quat"].append(quat)

    monkeypatch.setattr(scene, "step", recording_step)
    return record


def replay_primitive(task, start_pose: np.ndarray, steps: int) -> dict[str, np.ndarray]:
    """The Position primitive alone, from ``start_pose``, in a fresh scene."""
    scene = make_scene("leap_ur5e", task.demo.object_name, config=FAST_SCENE)
    scene.reset(start_pose)
    com, quat = [], []
    for t in range(steps):
        scene.step(task.primitive[min(t, len(task.primitive) - 1)])
        position, orientation = scene.object_pose()
        com.append(position)
        quat.append(orientation)
    return {"com": np.array(com), "quat": np.array(quat)}


def primitive_targets(task, steps: int) -> np.ndarray:
    return task.primitive[np.minimum(np.arange(steps), len(task.primitive) - 1)]


def test_zero_residual_env_rolls_the_primitive_out(leap, monkeypatch):
    task, _ = leap
    config = ResidualConfig(reward=NO_RESETS)
    env = ResidualEnv(
        "leap_ur5e", [task], shape_catalog(), config, FAST_SCENE, EvalConfig(), seed=3
    )
    env.reset(seed=3)
    scene = env._episode.scene
    start = scene.initial_object_pose.copy()  # the env's perturbed start
    assert not np.array_equal(start, task.object_pose)
    record = record_steps(scene, monkeypatch)
    zero = np.zeros(env.action_space.shape, np.float32)
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(zero)
        steps += 1
        if terminated or truncated:
            break
    assert (truncated, terminated, info["reset"]) == (True, False, None)
    assert steps == task.end_step + config.hold_steps + 1  # past the end: the last frame held
    np.testing.assert_array_equal(np.array(record["targets"]), primitive_targets(task, steps))
    replay = replay_primitive(task, start, steps)
    np.testing.assert_array_equal(np.array(record["com"]), replay["com"])
    np.testing.assert_array_equal(np.array(record["quat"]), replay["quat"])


def test_zero_residual_env_with_resets_matches_the_primitive_until_it_resets(leap, monkeypatch):
    task, _ = leap
    eval_config = EvalConfig(object_xy_noise=0.0, object_yaw_noise=0.0)
    env = ResidualEnv(
        "leap_ur5e", [task], shape_catalog(), ResidualConfig(), FAST_SCENE, eval_config
    )
    env.reset(seed=0)
    scene = env._episode.scene
    np.testing.assert_allclose(scene.initial_object_pose, task.object_pose, rtol=0, atol=1e-15)
    record = record_steps(scene, monkeypatch)
    done = False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.zeros(env.action_space.shape))
        done = terminated or truncated
    steps = len(record["targets"])
    np.testing.assert_array_equal(np.array(record["targets"]), primitive_targets(task, steps))
    replay = replay_primitive(task, scene.initial_object_pose, steps)
    np.testing.assert_array_equal(np.array(record["com"]), replay["com"])


def test_an_unstable_reference_replay_drops_only_the_fingertip_reset(leap, monkeypatch, caplog):
    task, _ = leap

    def unstable(*args):
        raise SimulationUnstableError("Simulation unstable at t=0.600 s: robot joint speed")

    monkeypatch.setattr(env_module, "reference_fingertips", unstable)
    env = ResidualEnv(
        "leap_ur5e", [task], shape_catalog(), ResidualConfig(), FAST_SCENE, EvalConfig()
    )
    env.warm_up()
    env.reset(seed=0)
    assert env._episode.reference_tips is None
    assert f"no fingertip reset for {task.demo.demo_id}: Simulation unstable" in caplog.text
    _, _, _, _, info = env.step(np.zeros(env.action_space.shape))
    assert info["reset"] != "fingertips"


def test_the_shared_reference_table_is_what_each_env_computes_itself(leap):
    task, scene = leap
    table = reference_table([task, task], {task.demo.object_name: scene}, 15, progress=False)
    env = ResidualEnv(
        "leap_ur5e", [task], shape_catalog(), ResidualConfig(), FAST_SCENE, EvalConfig()
    )
    env.warm_up()
    np.testing.assert_array_equal(table[0], env._reference_tips[0])
    np.testing.assert_array_equal(table[1], table[0])
    assert len(table[0]) == task.demo.lift_frame - 15 + 1  # up to and including t₀


class ZeroPolicy:
    """A policy whose residual is always zero; keeps the observations it saw."""

    def __init__(self, n: int):
        self.n = n
        self.observations: list[dict[str, np.ndarray]] = []

    def act(self, observation):
        self.observations.append(observation)
        return np.zeros(self.n)


class PrimitiveReplay:
    """The primitive alone as a controller."""

    name = "primitive"
    failures = 0

    def reset(self, task, scene):
        self.primitive = task.primitive

    def act(self, step, scene):
        return self.primitive[min(step, len(self.primitive) - 1)]


def test_controller_with_a_zero_policy_is_the_primitive_in_the_harness(leap, monkeypatch):
    task, scene = leap
    record = record_steps(scene, monkeypatch)
    policy = ZeroPolicy(scene.index.num_joints)
    controller = ResidualPolicyController(policy, ResidualConfig())
    result = run_episode(controller, scene, task, EvalConfig())
    residual = {k: np.array(v) for k, v in record.items()}
    for values in record.values():
        values.clear()
    reference = run_episode(PrimitiveReplay(), scene, task, EvalConfig())
    steps = len(residual["targets"])
    assert steps > task.end_step and steps == len(record["targets"])
    np.testing.assert_array_equal(residual["targets"], primitive_targets(task, steps))
    np.testing.assert_array_equal(residual["targets"], np.array(record["targets"]))
    np.testing.assert_array_equal(residual["com"], np.array(record["com"]))
    assert repr(result.score) == repr(reference.score)  # repr: NaN errors compare equal
    assert len(policy.observations) == steps
    assert "human_trajectory" in policy.observations[0] and "contacts" in policy.observations[0]


def test_no_prim_zero_residual_holds_the_home_pose(any_embodiment):
    task, scene = any_embodiment
    scene.reset(task.object_pose)
    config = ResidualConfig(primitives=False)
    episode = ResidualEpisode(task, scene, config, shape_catalog().index(scene.object_name))
    zero = np.zeros(scene.index.num_joints)
    for step in range(task.end_step + 3):
        np.testing.assert_array_equal(episode.targets_for(zero), scene.home)
        assert episode.step == step + 1


@pytest.mark.parametrize("primitives", [True, False])
def test_the_sum_is_clipped_to_the_joint_limits(any_embodiment, primitives):
    task, scene = any_embodiment
    scene.reset(task.object_pose)
    lower, upper = scene.index.lower, scene.index.upper
    config = ResidualConfig(residual_scale=1000.0, primitives=primitives)
    episode = ResidualEpisode(task, scene, config, shape_catalog().index(scene.object_name))
    n = scene.index.num_joints
    for _ in range(3):  # one step of 1000·v_max·dt reaches every limit
        np.testing.assert_array_equal(episode.targets_for(np.ones(n)), upper)
    np.testing.assert_array_equal(episode.targets_for(np.full(n, 1e6)), upper)
    for _ in range(3):
        np.testing.assert_array_equal(episode.targets_for(-np.ones(n)), lower)
    rng = np.random.default_rng(0)
    for _ in range(len(task.primitive) + 5):
        targets = episode.targets_for(rng.uniform(-5.0, 5.0, n))
        assert np.all(targets >= lower) and np.all(targets <= upper)


@pytest.mark.parametrize("primitives", [True, False])
def test_the_residual_per_step_is_at_most_its_scale(any_embodiment, primitives):
    task, scene = any_embodiment
    scene.reset(task.object_pose)
    config = ResidualConfig(primitives=primitives)
    episode = ResidualEpisode(task, scene, config, shape_catalog().index(scene.object_name))
    n = scene.index.num_joints
    v_max = scene.spec.velocity_limits(n)
    np.testing.assert_array_equal(episode.scale, 0.5 * v_max * scene.dt)
    rng = np.random.default_rng(1)
    lower, upper = scene.index.lower, scene.index.upper
    previous_targets = scene.home.copy()  # x_{−1}
    previous_primitive = scene.home.copy()  # q^p_{−1} := x_{−1}, so that δ_{−1} = 0
    previous_residual = np.zeros(n)
    for t in range(len(task.primitive) + 5):
        action = rng.uniform(-3.0, 3.0, n)  # beyond [−1, 1] too: clipped to it
        targets = episode.targets_for(action)
        residual = np.clip(action, -1.0, 1.0) * episode.scale  # a^r_t, |a^r_t| ≤ s
        np.testing.assert_array_equal(episode.residual_change, residual - previous_residual)
        primitive = task.primitive[min(t, len(task.primitive) - 1)] if primitives else 0.0
        step = (primitive - previous_primitive) if primitives else np.zeros(n)  # a^p_t
        # x_t − x_{t−1} = a^p_t + a^r_t where the sum is not clipped; the clip only shortens it
        change = targets - previous_targets
        inside = (targets > lower) & (targets < upper)
        np.testing.assert_allclose(change[inside], (step + residual)[inside], rtol=0, atol=1e-12)
        assert np.all(np.abs(change) <= np.abs(step + residual) + 1e-12)
        if not primitives:
            assert np.all(np.abs(change) <= episode.scale + 1e-12)
        previous_targets, previous_residual = targets, residual
        if primitives:
            previous_primitive = primitive


def test_a_full_residual_away_from_the_limits_moves_the_targets_by_the_scale(leap):
    task, scene = leap
    scene.reset(task.object_pose)
    episode = ResidualEpisode(
        task, scene, ResidualConfig(primitives=False), shape_catalog().index(scene.object_name)
    )
    n = scene.index.num_joints
    signs = np.where(scene.home > (scene.index.lower + scene.index.upper) / 2, -1.0, 1.0)
    targets = episode.targets_for(signs)  # towards the farther limit: nothing clipped
    np.testing.assert_allclose(targets - scene.home, signs * episode.scale, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(episode.targets_for(np.zeros(n)), targets)
