"""The observation normaliser of a training run, frozen: ``VecNormalize``'s statistics as data.

Stored as JSON with every finished policy (``normalizer.json``,
:mod:`bench.policies.ppo.storage`) and sent, in memory, to the rollout workers of
``collection="workers"`` (:mod:`bench.policies.ppo.worker_rollouts`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from stable_baselines3.common.vec_env import VecNormalize


class ObservationNormalizer:
    """x ↦ clip((x − μ)/√(σ² + ε), ±c) per state entry, with the training run's statistics."""

    def __init__(self, stats: Mapping[str, tuple[np.ndarray, np.ndarray]], clip: float, eps: float):
        self.stats = dict(stats)
        self.clip = clip
        self.eps = eps

    @classmethod
    def from_vec_normalize(cls, env: VecNormalize) -> ObservationNormalizer:
        rms = env.obs_rms
        return cls(
            {k: (r.mean.copy(), r.var.copy()) for k, r in rms.items()}, env.clip_obs, env.epsilon
        )

    def __call__(self, observation: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        out = {}
        for key, value in observation.items():
            if key in self.stats:
                mean, var = self.stats[key]
                value = np.clip((value - mean) / np.sqrt(var + self.eps), -self.clip, self.clip)
            out[key] = np.asarray(value, np.float32)
        return out
