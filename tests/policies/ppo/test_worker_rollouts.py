"""Rollouts collected in the workers: what one worker records, and whole trainings with them."""

from __future__ import annotations

import pickle
from dataclasses import asdict, replace

import numpy as np
import pytest
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import DummyVecEnv

from bench.config import ConfigError
from bench.policies.ppo.normalizer import ObservationNormalizer
from bench.policies.ppo.storage import parameter_digest
from bench.policies.ppo.training import result_settings
from bench.policies.ppo.vec_env import WorkerGroup
from bench.policies.ppo.worker_rollouts import collect_group, merge_groups, noise_seed
from tests.policies import TINY, TinyEnv, train_tiny

WORKERS = replace(TINY, n_envs=4, total_steps=256, checkpoint_every=10, collection="workers")


def tiny_policy():
    model = PPO("MultiInputPolicy", DummyVecEnv([lambda: TinyEnv(0)]), seed=0, device="cpu")
    return model.policy


def test_a_worker_records_what_its_policy_did_on_each_env():
    policy = tiny_policy()
    normalize = ObservationNormalizer({"x": (np.full(3, 5.0), np.full(3, 4.0))}, 10.0, 1e-8)
    envs = [TinyEnv(10), TinyEnv(11)]
    group = WorkerGroup(start=2, envs=envs, reset_infos=[{}, {}])
    group.observations = [env.reset(seed=s)[0] for env, s in zip(envs, (10, 11), strict=True)]
    twins = [TinyEnv(10), TinyEnv(11)]  # replay the same envs outside the worker
    raw = [env.reset(seed=s)[0] for env, s in zip(twins, (10, 11), strict=True)]
    rollout = collect_group(group, pickle.dumps(policy), normalize, 10, seed=7, first_step=30)
    assert rollout.actions.shape == (10, 2, 2) and rollout.values.shape == (10, 2)
    for t in range(10):
        for i, twin in enumerate(twins):
            observation = normalize(raw[i])
            for key, value in observation.items():
                np.testing.assert_array_equal(rollout.observations[key][t, i], value)
            torch.manual_seed(noise_seed(7, 2 + i, 30 + t))  # env 2 + i of the run
            with torch.no_grad():
                action, value, log_prob = policy(policy.obs_to_tensor(observation)[0])
            np.testing.assert_array_equal(rollout.actions[t, i], action.numpy()[0])
            assert rollout.values[t, i] == float(value)
            assert rollout.log_probs[t, i] == float(log_prob)
            raw[i], reward, terminated, truncated, _ = twin.step(
                np.clip(action.numpy()[0], -1.0, 1.0)
            )
            assert rollout.rewards[t, i] == reward
            assert rollout.dones[t, i] == (terminated or truncated)
            if truncated:  # TinyEnv's episodes are truncated after 8 steps, then reset
                final = policy.obs_to_tensor(normalize(raw[i]))[0]
                with torch.no_grad():
                    assert rollout.terminal_values[t, i] == float(policy.predict_values(final))
                raw[i], _ = twin.reset()
            else:
                assert rollout.terminal_values[t, i] == 0.0
            for key, value in raw[i].items():
                np.testing.assert_array_equal(rollout.next_raw[key][t, i], value)
            assert "terminal_observation" not in rollout.infos[t][i]
    assert rollout.dones[:, 0].tolist() == [False] * 7 + [True, False, False]
    assert "episode_metrics" in rollout.infos[7][1]
    with torch.no_grad():
        last = [policy.predict_values(policy.obs_to_tensor(normalize(o))[0]) for o in raw]
    np.testing.assert_array_equal(rollout.last_values, [float(v) for v in last])
    merged = merge_groups([rollout, rollout])
    assert merged.actions.shape == (10, 4, 2) and len(merged.infos[7]) == 4
    np.testing.assert_array_equal(merged.rewards[:, 2:], rollout.rewards)


def test_the_worker_count_changes_no_number_and_lockstep_differs(tmp_path):
    setups = {"1": 1, "2": 2, "3": 3, "default": None}
    for name, workers in setups.items():
        train_tiny(tmp_path / name, replace(WORKERS, workers=workers))
    train_tiny(tmp_path / "lockstep", replace(WORKERS, collection="lockstep"))
    weights = {
        name: parameter_digest(tmp_path / name / "policy.pt") for name in (*setups, "lockstep")
    }
    assert len({weights[name] for name in setups}) == 1
    assert weights["lockstep"] != weights["1"]


def test_the_normaliser_sees_every_observation_in_step_order(tmp_path):
    """TinyEnv's states do not depend on the actions, so both collections must leave the same
    statistics: the workers' replay updates them batch by batch, as VecNormalize does."""
    config = replace(WORKERS, checkpoint_every=1)  # the statistics are in the checkpoint
    train_tiny(tmp_path / "workers", config)
    train_tiny(tmp_path / "lockstep", replace(config, collection="lockstep"))
    stats = {}
    for name in ("workers", "lockstep"):
        with np.load(tmp_path / name / "checkpoint_normalizer.npz", allow_pickle=False) as data:
            stats[name] = {k: data[f"obs/x/{k}"] for k in ("count", "mean", "var")}
    assert stats["workers"]["count"] == stats["lockstep"]["count"]
    assert round(float(stats["workers"]["count"])) == 256 + 4  # the steps and the first reset
    np.testing.assert_array_equal(stats["workers"]["mean"], stats["lockstep"]["mean"])
    np.testing.assert_array_equal(stats["workers"]["var"], stats["lockstep"]["var"])


def test_a_run_collected_in_workers_resumes_from_its_checkpoint(tmp_path):
    config = replace(WORKERS, total_steps=128, checkpoint_every=1)
    train_tiny(tmp_path, config)
    for name in ("policy.pt", "summary.json"):
        (tmp_path / name).unlink()
    summary = train_tiny(tmp_path, replace(config, total_steps=256))
    assert (summary.env_steps, summary.iterations) == (256, 2)


def test_collection_is_part_of_the_keys_except_at_lockstep():
    lockstep = replace(WORKERS, collection="lockstep")
    assert "collection" not in result_settings(asdict(lockstep))
    assert result_settings(asdict(WORKERS))["collection"] == "workers"
    assert result_settings(asdict(replace(WORKERS, workers=2))) == result_settings(asdict(WORKERS))


def test_an_unknown_collection_names_the_valid_ones():
    with pytest.raises(
        ConfigError, match=r"collection='gpu' is not valid: expected lockstep or workers\."
    ):
        replace(WORKERS, collection="gpu")


def test_workers_collection_refuses_threads(tmp_path):
    message = "collection 'workers' runs on worker processes; got worker_kind 'threads'"
    with pytest.raises(ValueError, match=message):
        train_tiny(tmp_path, replace(WORKERS, worker_kind="threads"))
