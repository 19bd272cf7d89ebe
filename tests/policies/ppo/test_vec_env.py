from functools import partial

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3.common.vec_env import SubprocVecEnv

from bench.policies.ppo.vec_env import GroupedSubprocVecEnv, ThreadedVecEnv, env_groups


class CountingEnv(gym.Env):
    """Dict observations from a seeded random walk; episodes end at random lengths."""

    observation_space = spaces.Dict(
        {"walk": spaces.Box(-np.inf, np.inf, (3,)), "count": spaces.Box(0, np.inf, (1,))}
    )
    action_space = spaces.Box(-1.0, 1.0, (3,))

    def __init__(self, offset: int):
        self.offset = offset
        self.walk = np.zeros(3)
        self.count = 0

    def _obs(self) -> dict[str, np.ndarray]:
        return {"walk": self.walk.astype(np.float32), "count": np.array([self.count], np.float32)}

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.walk = self.np_random.normal(size=3) + self.offset
        self.count = 0
        return self._obs(), {"start": float(self.walk[0])}

    def step(self, action):
        self.walk = self.walk + action + self.np_random.normal(size=3)
        self.count += 1
        terminated = bool(self.np_random.random() < 0.15)
        truncated = self.count >= 6
        return self._obs(), float(self.walk.sum()), terminated, truncated, {"n": self.count}

    def scaled_offset(self, factor: float) -> float:
        return factor * self.offset


def make_fns(n_envs: int) -> list:
    return [lambda i=i: CountingEnv(i) for i in range(n_envs)]


def rollout(venv, steps: int = 25) -> list:
    venv.seed(7)
    out = [venv.reset(), list(venv.reset_infos)]
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, venv.num_envs, 3))
    for action in actions:
        obs, rewards, dones, infos = venv.step(action)
        out += [obs, rewards, dones, infos, list(venv.reset_infos)]
    venv.close()
    return out


def assert_same(a, b):
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for key in a:
            assert_same(a[key], b[key])
    elif isinstance(a, list | tuple):
        assert len(a) == len(b)
        for x, y in zip(a, b, strict=True):
            assert_same(x, y)
    else:
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("workers", [1, 2, 3, 5])
def test_grouped_env_returns_what_subproc_vec_env_returns(workers: int):
    expected = rollout(SubprocVecEnv(make_fns(5), start_method="fork"))
    assert sum(dones.sum() for dones in expected[4::5]) >= 10  # episodes did end
    assert_same(rollout(GroupedSubprocVecEnv(make_fns(5), workers)), expected)


@pytest.mark.parametrize("threads", [1, 2, 5])
def test_threaded_env_returns_what_subproc_vec_env_returns(threads: int):
    expected = rollout(SubprocVecEnv(make_fns(5), start_method="fork"))
    assert_same(rollout(ThreadedVecEnv(make_fns(5), threads)), expected)


def test_threaded_env_refuses_more_threads_than_envs():
    with pytest.raises(ValueError, match="threads must be between 1 and n_envs = 2, got 3"):
        ThreadedVecEnv(make_fns(2), threads=3)


@pytest.mark.parametrize(
    "make_venv",
    [partial(GroupedSubprocVecEnv, workers=2), partial(ThreadedVecEnv, threads=2)],
    ids=["grouped", "threaded"],
)
def test_methods_and_attributes_reach_their_envs(make_venv):
    venv = make_venv(make_fns(5))
    try:
        assert venv.env_method("scaled_offset", 2.0, indices=[4, 0, 2]) == [8.0, 0.0, 4.0]
        venv.set_attr("offset", 10, indices=[3])
        assert venv.get_attr("offset") == [0, 1, 2, 10, 4]
        assert venv.has_attr("offset")
        assert not venv.has_attr("no_such_attribute")
        assert venv.env_is_wrapped(gym.Wrapper) == [False] * 5
    finally:
        venv.close()


def test_env_groups_are_contiguous_and_balanced():
    assert env_groups(5, 2) == [range(0, 2), range(2, 5)]
    assert env_groups(4, 4) == [range(i, i + 1) for i in range(4)]
    with pytest.raises(ValueError, match="workers must be between 1 and n_envs = 4, got 5"):
        env_groups(4, 5)
