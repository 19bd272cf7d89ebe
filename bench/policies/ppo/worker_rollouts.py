"""PPO whose rollouts are collected by the worker processes, each running the policy on its envs.

SB3's PPO runs the policy in the training process and steps every env once per policy pass,
so each of the n_steps steps of a rollout waits for the slowest env, and the env workers idle
while the policy runs (``benchmarks/train_speed.py``). With ``PPOConfig.collection =
"workers"`` each worker of a :class:`~bench.policies.ppo.vec_env.GroupedSubprocVecEnv` receives the
policy once per rollout and runs all n_steps steps of its own envs, the policy included; the
training process waits once per rollout, not once per step.

What changes against SB3's loop, and what does not:

- The observation normaliser's statistics are frozen during a rollout: each worker normalises
  with those at the rollout's start, x ↦ clip((x − μ)/√(σ² + ε), ±c). Afterwards the training
  process updates them with every step's observations of all envs, in step order, as
  ``VecNormalize`` would have, and it normalises the rewards the same way (discounted returns
  R ← γR + r, reset at episode ends; r ↦ clip(r/√(Var R + ε), ±c)).
- The policy runs on one env at a time, and env i's action noise at step t comes from its own
  seed (the run's seed, i, t), so the numbers depend on neither the worker count nor the order
  in which workers finish; they do differ from ``collection="lockstep"``'s.
- Timeouts are bootstrapped as SB3 does (r ← r + γV(s_T) on truncation), V computed by the
  worker from the normalised final observation.
- Callbacks see every step, in order, but only once the rollout is back: the progress bar
  and the curves advance once per rollout.
"""

from __future__ import annotations

import pickle
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.buffers import RolloutBuffer
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from bench.policies.ppo.normalizer import ObservationNormalizer
from bench.policies.ppo.vec_env import GroupedSubprocVecEnv, WorkerGroup, step_env

Normalize = Callable[[Mapping[str, np.ndarray]], dict[str, np.ndarray]]
"""A state's raw entries -> the normalised float32 entries the policy takes."""


@dataclass
class GroupRollout:
    """One worker's rollout of its k envs over T steps (arrays indexed [t, env]).

    Attributes:
        observations: The normalised states the policy acted on, per key (T, k, ...).
        next_raw: The raw states after each step (after an auto-reset, the reset's), per key.
        actions: The sampled, unclipped actions (T, k, a).
        values: V(s_t) (T, k).
        log_probs: log π(a_t | s_t) (T, k).
        rewards: The raw rewards (T, k).
        dones: Episode ends (T, k).
        terminal_values: γ-free V of the final state where an episode was truncated, else 0.
        infos: Per step, the envs' infos (without their final observations).
        last_values: V of the states after the last step (k,).
    """

    observations: dict[str, np.ndarray]
    next_raw: dict[str, np.ndarray]
    actions: np.ndarray
    values: np.ndarray
    log_probs: np.ndarray
    rewards: np.ndarray
    dones: np.ndarray
    terminal_values: np.ndarray
    infos: list[list[dict]]
    last_values: np.ndarray


STEP_FIELDS = (
    "observations",
    "next_raw",
    "actions",
    "values",
    "log_probs",
    "rewards",
    "dones",
    "terminal_values",
    "infos",
)
"""The per-step entries of :class:`GroupRollout`."""


def noise_seed(seed: int, env_index: int, step: int) -> int:
    """The torch seed of env ``env_index``'s action noise at global step ``step`` of a run."""
    return int(np.random.SeedSequence([seed, env_index, step]).generate_state(1)[0])


def _value(policy: ActorCriticPolicy, observation: Mapping[str, np.ndarray]) -> float:
    with torch.no_grad():
        return float(policy.predict_values(policy.obs_to_tensor(observation)[0])[0, 0])


def collect_group(
    group: WorkerGroup,
    policy_bytes: bytes,
    normalize: Normalize,
    n_steps: int,
    seed: int,
    first_step: int,
) -> GroupRollout:
    """Runs the pickled policy on ``group``'s envs for ``n_steps`` steps (in a worker).

    Env ``group.start + i``'s action noise at step t is seeded by
    :func:`noise_seed` (``seed``, its index, ``first_step + t``).
    """
    torch.set_num_threads(1)
    policy: ActorCriticPolicy = pickle.loads(policy_bytes)
    policy.set_training_mode(False)
    box = policy.action_space
    assert isinstance(box, spaces.Box)
    columns: dict[str, list[list[Any]]] = {name: [] for name in STEP_FIELDS}  # [t][env]
    for t in range(n_steps):
        for column in columns.values():
            column.append([])
        for i, env in enumerate(group.envs):
            observation = normalize(group.observations[i])
            torch.manual_seed(noise_seed(seed, group.start + i, first_step + t))
            with torch.no_grad():
                action, value, log_prob = policy(policy.obs_to_tensor(observation)[0])
            action = action.numpy()[0]
            answer = step_env(env, np.clip(action, box.low, box.high), group.reset_infos[i])
            next_raw, reward, done, info, group.reset_infos[i] = answer
            final = info.pop("terminal_observation", None)
            truncated = done and final is not None and info.get("TimeLimit.truncated", False)
            group.observations[i] = next_raw
            entries = {
                "observations": observation,
                "next_raw": next_raw,
                "actions": action,
                "values": float(value),
                "log_probs": float(log_prob),
                "rewards": float(reward),
                "dones": bool(done),
                "terminal_values": _value(policy, normalize(final)) if truncated else 0.0,
                "infos": info,
            }
            for name, entry in entries.items():
                columns[name][-1].append(entry)
    keys = list(group.observations[0])
    return GroupRollout(
        **{
            name: {k: np.array([[obs[k] for obs in step] for step in columns[name]]) for k in keys}
            for name in ("observations", "next_raw")
        },
        **{
            name: np.array(columns[name])
            for name in ("actions", "values", "log_probs", "rewards", "dones", "terminal_values")
        },
        infos=columns["infos"],
        last_values=np.array([_value(policy, normalize(obs)) for obs in group.observations]),
    )


def merge_groups(parts: list[GroupRollout]) -> GroupRollout:
    """The workers' rollouts as one, their envs side by side in env order."""

    def join(arrays: list[np.ndarray]) -> np.ndarray:
        return np.concatenate(arrays, axis=1)

    keys = parts[0].observations
    return GroupRollout(
        observations={k: join([p.observations[k] for p in parts]) for k in keys},
        next_raw={k: join([p.next_raw[k] for p in parts]) for k in keys},
        actions=join([p.actions for p in parts]),
        values=join([p.values for p in parts]),
        log_probs=join([p.log_probs for p in parts]),
        rewards=join([p.rewards for p in parts]),
        dones=join([p.dones for p in parts]),
        terminal_values=join([p.terminal_values for p in parts]),
        infos=[[info for p in parts for info in p.infos[t]] for t in range(len(parts[0].infos))],
        last_values=np.concatenate([p.last_values for p in parts]),
    )


class WorkerRolloutPPO(PPO):
    """PPO collecting each rollout in the workers of its ``GroupedSubprocVecEnv``
    (module docstring); training, saving and loading are PPO's."""

    def collect_rollouts(
        self,
        env: VecEnv,
        callback: BaseCallback,
        rollout_buffer: RolloutBuffer,
        n_rollout_steps: int,
    ) -> bool:
        if not (isinstance(env, VecNormalize) and isinstance(env.venv, GroupedSubprocVecEnv)):
            raise TypeError(
                "collection='workers' needs a VecNormalize over a GroupedSubprocVecEnv, "
                f"got {type(env).__name__}"
            )
        self.policy.set_training_mode(False)
        rollout_buffer.reset()
        callback.on_rollout_start()
        first_step = self.num_timesteps // env.num_envs
        parts = env.venv.run_in_workers(
            collect_group,
            pickle.dumps(self.policy),
            ObservationNormalizer.from_vec_normalize(env),
            n_rollout_steps,
            self.seed or 0,
            first_step,
        )
        rollout = merge_groups(parts)
        dones = np.zeros(env.num_envs, bool)
        for t in range(n_rollout_steps):
            if env.training:
                for key in env.obs_rms:
                    env.obs_rms[key].update(rollout.next_raw[key][t])
                env._update_reward(rollout.rewards[t])
            rewards = env.normalize_reward(rollout.rewards[t])
            dones, infos = rollout.dones[t], rollout.infos[t]
            env.returns[dones] = 0
            rewards = rewards + self.gamma * rollout.terminal_values[t]
            self.num_timesteps += env.num_envs
            callback.update_locals({"infos": infos, "dones": dones, "rewards": rewards})
            if not callback.on_step():
                return False
            self._update_info_buffer(infos, dones)
            rollout_buffer.add(
                {k: v[t] for k, v in rollout.observations.items()},
                rollout.actions[t],
                rewards,
                self._last_episode_starts,
                torch.as_tensor(rollout.values[t]),
                torch.as_tensor(rollout.log_probs[t]),
            )
            self._last_episode_starts = dones
        rollout_buffer.compute_returns_and_advantage(
            last_values=torch.as_tensor(rollout.last_values), dones=dones
        )
        callback.on_rollout_end()
        return True


ALGORITHMS: dict[str, type[PPO]] = {"lockstep": PPO, "workers": WorkerRolloutPPO}
"""``PPOConfig.collection`` -> the PPO class collecting its rollouts."""
