"""A tiny env and PPO config for training tests that need no scene."""

from __future__ import annotations

from functools import partial
from pathlib import Path

import gymnasium as gym
import numpy as np

from bench.policies.ppo.training import PPOConfig, TrainingSummary, train_ppo


class TinyEnv(gym.Env):
    """Episodes of 8 steps on a Dict state with an index entry; reports episode metrics."""

    def __init__(self, seed: int):
        self.observation_space = gym.spaces.Dict(
            {
                "object_index": gym.spaces.Box(-np.inf, np.inf, (1,), np.float32),
                "x": gym.spaces.Box(-np.inf, np.inf, (3,), np.float32),
            }
        )
        self.action_space = gym.spaces.Box(-1.0, 1.0, (2,), np.float32)
        self._rng = np.random.default_rng(seed)
        self._t = 0

    def _observation(self):
        return {
            "object_index": np.array([3.0], np.float32),
            "x": self._rng.normal(5.0, 2.0, 3).astype(np.float32),
        }

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return self._observation(), {}

    def step(self, action):
        self._t += 1
        reward = -float(np.square(action).sum())
        done = self._t >= 8
        info = {}
        if done:
            info["episode_metrics"] = {
                "sr_grasp": 1.0,
                "sr_follow": float(reward > -0.5),
                "length": 8.0,
                "unstable": 0.0,
                "reward/tiny": reward,
            }
        return self._observation(), reward, False, done, info


TINY = PPOConfig(
    total_steps=128,
    n_envs=1,
    n_steps=32,
    batch_size=32,
    n_epochs=1,
    checkpoint_every=1,
    net_arch=(16,),
    torch_threads=1,
)


def train_tiny(run_dir: Path, config: PPOConfig) -> TrainingSummary:
    return train_ppo(
        run_dir, partial(TinyEnv), config, seed=0, policy_kwargs={}, title="tiny", progress=False
    )
