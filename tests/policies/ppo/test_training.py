"""DexH2R training: a smoke run end to end, resume from a checkpoint, convergence, the normaliser.

The smoke run trains in the session's throw-away cache (``BENCH_CACHE_DIR``, set by
``tests/conftest.py`` to a pytest temporary folder, where the fast data is prepared once per
session) and records into a temporary results store; nothing goes to ``results/``.
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, replace
from functools import partial
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
from omegaconf import OmegaConf
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from bench.config import ConfigError, dataclass_from_cfg
from bench.eval.task import primitive_settings
from bench.harness.cells import BudgetConfig, Cell, Setup, run_cell
from bench.paths import CONF_DIR, cache_dir
from bench.policies import dexh2r as dexh2r_module
from bench.policies.dexh2r import DexH2RTraining
from bench.policies.ppo.storage import load_normalizer, load_policy_file, parameter_digest
from bench.policies.ppo.training import (
    ObservationNormalizer,
    TrainingSummary,
    converged_iteration,
    is_finished,
    load_summary,
    new_model,
    result_settings,
    training_scene,
)
from bench.provenance import code_commit, machine
from bench.results.store import ResultsStore
from bench.scenes.table_top import scene_settings
from tests.eval import FAST_DATA, FAST_SCENE
from tests.policies import TINY, TinyEnv, train_tiny

RUN_FILES = (
    "policy.pt",
    "normalizer.json",
    "curves.csv",
    "curves.png",
    "summary.json",
    "checkpoint.pt",
    "checkpoint_normalizer.npz",
    "checkpoint.json",
)


def smoke_budget() -> BudgetConfig:
    return dataclass_from_cfg(
        BudgetConfig, OmegaConf.load(CONF_DIR / "budget" / "smoke.yaml"), "budget"
    )


def test_smoke_training_end_to_end(tmp_path, monkeypatch):
    trainings = []
    train = dexh2r_module.train_ppo
    env_scenes = []

    def recording_train(run_dir, make_env, *args, **kwargs):
        trainings.append(run_dir)
        env_scenes.append(make_env(0).scene_config)
        return train(run_dir, make_env, *args, **kwargs)

    monkeypatch.setattr(dexh2r_module, "train_ppo", recording_train)
    budget = smoke_budget()
    training = budget.training["dexh2r"]
    assert (training["total_steps"], training["n_envs"], training["n_steps"]) == (256, 2, 64)
    setup = Setup(
        data=FAST_DATA,
        scene=FAST_SCENE,
        budget=budget,
        methods={"dexh2r": {"augmented_data": False}},  # the fast data: no augmentation
    )
    results = tmp_path / "results"
    cell = Cell(embodiment="leap_ur5e", method="dexh2r", split="test_seen", seed=0)
    rows = run_cell(cell, setup, "key", progress=False, results_dir=results)
    assert len(rows) == 2  # the smoke budget: 2 objects, 1 demonstration each
    assert {r["method"] for r in rows} == {"dexh2r"}
    assert len(trainings) == 1  # the second object's controller loads the trained run

    records = ResultsStore(results).load_training()
    assert len(records) == 1  # and records it once
    record = records.iloc[0]
    assert (record["method"], record["embodiment"], record["budget"]) == (
        "dexh2r",
        "leap_ur5e",
        "smoke",
    )
    assert (record["env_steps"], record["iterations"]) == (256, 2)  # 256 / (2 envs · 64)
    assert (results / "training" / f"{record['run']}.csv").is_file()
    assert (results / "training" / f"{record['run']}.png").is_file()

    run_dir = cache_dir() / "policies" / "dexh2r" / "leap_ur5e" / record["run"]
    assert trainings == [run_dir]
    # the training envs ran on the budget's training physics, the evaluation on the scene's
    assert env_scenes == [replace(FAST_SCENE, timestep=0.004, jacobian="sparse", collision="hull")]
    assert run_dir.is_relative_to(Path(os.environ["BENCH_CACHE_DIR"]))
    assert all((run_dir / name).is_file() for name in RUN_FILES)
    summary = load_summary(run_dir)
    assert (summary.env_steps, summary.iterations) == (256, 2)
    assert summary.train_s == pytest.approx(record["train_s"])
    # the training's provenance, in the run and in the record
    assert (summary.commit, summary.machine) == (code_commit(), machine())
    assert (record["commit"], record["created"]) == (summary.commit, summary.created)
    curves = pd.read_csv(run_dir / "curves.csv")
    assert curves["iteration"].tolist() == [1, 2]
    assert curves["env_steps"].tolist() == [128, 256]
    assert {"sr_grasp", "sr_follow", "reward/following", "reward/lift"} <= set(curves.columns)
    config = json.loads((run_dir / "config.json").read_text())
    assert config["method"]["augmented_data"] is False and config["seed"] == 0
    physics = {"timestep": 0.004, "jacobian": "sparse", "collision": "hull"}
    assert config["training"]["physics"] == physics  # in the run's key
    # the evaluation's scene, also in the key
    assert config["scene"] == json.loads(json.dumps(scene_settings(FAST_SCENE)))
    # and the primitive's retargeter settings: a changed primitive trains a new policy
    assert config["primitive"] == json.loads(json.dumps(primitive_settings(FAST_SCENE.control_dt)))
    normalizer = load_normalizer(run_dir / "normalizer.json")
    assert isinstance(normalizer, ObservationNormalizer)
    assert "object_index" not in normalizer.stats and "human_trajectory" in normalizer.stats


def test_a_run_writes_its_files_and_summary(tmp_path):
    summary = train_tiny(tmp_path, TINY)
    assert is_finished(tmp_path)
    assert all((tmp_path / name).is_file() for name in RUN_FILES)
    assert (summary.env_steps, summary.iterations, summary.unstable_episodes) == (128, 4, 0)
    assert summary == load_summary(tmp_path)
    curves = pd.read_csv(tmp_path / "curves.csv")
    assert curves["iteration"].tolist() == [1, 2, 3, 4]
    assert curves["env_steps"].tolist() == [32, 64, 96, 128]
    assert curves["episodes"].tolist() == [4, 4, 4, 4]  # 32 steps / 8 per episode
    assert curves["sr_grasp"].tolist() == [1.0] * 4
    assert json.loads((tmp_path / "checkpoint.json").read_text())["env_steps"] == 128


def test_an_interrupted_run_resumes_from_its_checkpoint(tmp_path):
    first = train_tiny(tmp_path, TINY)
    earlier = pd.read_csv(tmp_path / "curves.csv")
    for name in ("policy.pt", "summary.json"):  # interrupted after the last checkpoint
        (tmp_path / name).unlink()
    assert not is_finished(tmp_path)
    longer = replace(TINY, total_steps=192)
    summary = train_tiny(tmp_path, longer)
    assert summary.env_steps == 192
    curves = pd.read_csv(tmp_path / "curves.csv")
    assert summary.iterations == len(curves) == 6
    pd.testing.assert_frame_equal(curves.head(4), earlier)  # the earlier rows, then the new
    assert curves["iteration"].tolist() == [1, 2, 3, 4, 5, 6]
    assert curves["env_steps"].tolist() == [32, 64, 96, 128, 160, 192]
    assert summary.train_s >= first.train_s
    assert is_finished(tmp_path)


def test_the_workers_change_neither_the_numbers_nor_the_run_key(tmp_path):
    config = replace(TINY, n_envs=4, total_steps=256, checkpoint_every=10)
    setups = [
        (None, "processes"),
        (2, "processes"),
        (1, "processes"),
        (2, "threads"),
        (3, "threads"),
    ]
    runs = {
        f"{w}-{kind}": train_tiny(
            tmp_path / f"{w}-{kind}", replace(config, workers=w, worker_kind=kind)
        )
        for w, kind in setups
    }
    digests = {name: parameter_digest(tmp_path / name / "policy.pt") for name in runs}
    assert len(set(digests.values())) == 1
    curves = {
        name: pd.read_csv(tmp_path / name / "curves.csv").drop(columns="wall_s") for name in runs
    }
    assert all(frame.equals(curves["None-processes"]) for frame in curves.values())
    threaded = replace(config, workers=2, worker_kind="threads")
    assert result_settings(asdict(threaded)) == result_settings(asdict(config))
    assert not {"workers", "worker_kind"} & set(result_settings(asdict(config)))
    assert result_settings(None) is None


def test_training_physics_changes_only_the_fields_it_sets_and_keeps_old_keys():
    scene = FAST_SCENE
    config = dataclass_from_cfg(
        DexH2RTraining, {"physics": {"timestep": 0.004, "jacobian": "sparse"}}, "budget"
    )
    assert training_scene(config, scene, "dexh2r") == replace(
        scene, timestep=0.004, jacobian="sparse"
    )
    assert training_scene(DexH2RTraining(), scene, "dexh2r") == scene
    # the default physics stays out of run keys, so runs stored before it keep theirs
    assert "physics" not in result_settings(asdict(DexH2RTraining()))
    assert result_settings(asdict(config))["physics"]["timestep"] == 0.004


@pytest.mark.parametrize(
    ("physics", "message"),
    [
        (
            {"timestep": 0.003},
            r"budget\.training\.dexh2r\.physics\.timestep=0\.003 is not valid: expected a step "
            r"that divides control_dt=0\.1 s into a whole number of substeps\.",
        ),
        (
            {"timestep": -1.0},
            r"budget\.physics\.timestep=-1\.0 is not valid: expected null \(the scene's\) or a "
            r"physics step > 0 s\.",
        ),
        (
            {"jacobian": "banded"},
            r"budget\.physics\.jacobian='banded' is not valid: expected one of auto, dense, "
            r"sparse or null\.",
        ),
    ],
)
def test_a_bad_training_physics_names_the_key_and_the_valid_values(physics, message):
    with pytest.raises(ConfigError, match=message):
        config = dataclass_from_cfg(DexH2RTraining, {"physics": physics}, "budget")
        training_scene(config, FAST_SCENE, "dexh2r")


def test_a_zero_action_init_starts_at_a_zero_mean_and_stays_out_of_old_keys():
    env = VecNormalize(DummyVecEnv([partial(TinyEnv, 0)]), norm_obs_keys=["x"])
    zero = new_model(env, replace(TINY, action_init="zero"), seed=0, policy_kwargs={})
    orthogonal = new_model(env, TINY, seed=0, policy_kwargs={})
    observation = {k: v[None] for k, v in TinyEnv(0).observation_space.sample().items()}
    mean, _ = zero.policy.predict(observation, deterministic=True)
    assert np.array_equal(mean, np.zeros_like(mean))
    assert np.abs(orthogonal.policy.predict(observation, deterministic=True)[0]).max() > 0
    # the mean is zero, not the features: the actor still learns from the first gradient
    assert zero.policy.mlp_extractor.policy_net[0].weight.abs().sum() > 0
    assert "action_init" not in result_settings(asdict(TINY))
    assert result_settings(asdict(replace(TINY, action_init="zero")))["action_init"] == "zero"
    with pytest.raises(
        ConfigError, match=r"action_init='ones' is not valid: expected one of orthogonal, zero\."
    ):
        replace(TINY, action_init="ones")


def test_an_unknown_worker_kind_names_the_valid_ones(tmp_path):
    with pytest.raises(
        ConfigError, match=r"worker_kind='gpus' is not valid: expected processes or threads\."
    ):
        replace(TINY, n_envs=2, worker_kind="gpus")


def test_a_finished_run_is_not_trained_further(tmp_path):
    first = train_tiny(tmp_path, TINY)
    again = train_tiny(tmp_path, TINY)  # from its last checkpoint, nothing left to do
    assert (again.env_steps, again.iterations) == (first.env_steps, first.iterations)


def test_the_saved_normaliser_is_vec_normalizes(tmp_path):
    train_tiny(tmp_path, TINY)
    normalizer = load_normalizer(tmp_path / "normalizer.json")
    assert set(normalizer.stats) == {"x"}  # the index is left as it is
    env = VecNormalize(DummyVecEnv([partial(TinyEnv, 0)]), norm_obs_keys=["x"])
    with np.load(tmp_path / "checkpoint_normalizer.npz", allow_pickle=False) as data:
        env.obs_rms["x"].mean, env.obs_rms["x"].var = data["obs/x/mean"], data["obs/x/var"]
    observation = {"object_index": np.array([3.0], np.float32), "x": np.array([9.0, 5.0, -1.0])}
    normalized = normalizer(observation)
    expected = env.normalize_obs({k: v[None] for k, v in observation.items()})
    np.testing.assert_allclose(normalized["x"], expected["x"][0], rtol=1e-6)
    assert normalized["object_index"][0] == 3.0


def curves(sr_follow) -> pd.DataFrame:
    return pd.DataFrame({"iteration": np.arange(1, len(sr_follow) + 1), "sr_follow": sr_follow})


@pytest.mark.parametrize(
    ("sr_follow", "kwargs", "expected"),
    [
        # rolling means (window 5): 0, 0, 0, 0, 0, .2, .4, .6, .8, 1 → first ≥ 0.95·1 at 10
        ([0, 0, 0, 0, 0, 1, 1, 1, 1, 1], {}, 10),
        ([0, 0, 0, 0, 0, 1, 1, 1, 1, 1], {"fraction": 0.5}, 8),  # first ≥ 0.5: 0.6
        ([0, 0, 0, 0, 0, 1, 1, 1, 1, 1], {"window": 1}, 6),
        # window 2: 0, .25, .5, .5, .5, .75, 1, 1, 1 → final 1: first ≥ 0.95 at 7
        ([0, 0.5, 0.5, 0.5, 0.5, 1, 1, 1, 1], {"window": 2}, 7),
        # final rolling mean 0.5 (window 1): the first 0.5 at 2
        ([0, 0.5, 0.2, 0.5], {"window": 1}, 2),
        ([np.nan, 1.0, 1.0], {"window": 1}, 2),  # no episodes: 0
        ([0.0, 0.0, 0.0], {}, -1),
        ([np.nan, np.nan], {}, -1),
        ([], {}, -1),
    ],
)
def test_converged_iteration(sr_follow, kwargs, expected):
    assert converged_iteration(curves(np.array(sr_follow, float)), **kwargs) == expected


def test_converged_iteration_reports_the_iteration_column():
    frame = pd.DataFrame({"iteration": [11, 12, 13], "sr_follow": [0.0, 1.0, 1.0]})
    assert converged_iteration(frame, window=1) == 12


def test_converged_iteration_ignores_a_lucky_start_of_a_long_run():
    """100 iterations: a lucky 1.0 first, 49 at 0.1, then 50 at 0.5. The default window is 10
    (a tenth of the run) and counts full windows only: the mean reaches 0.95 · 0.5 once the window
    holds ten 0.5s, at iteration 60 (a 5-iteration mean from the first would say 1)."""
    sr_follow = np.array([1.0] + [0.1] * 49 + [0.5] * 50)
    assert converged_iteration(curves(sr_follow)) == 60


def test_summary_record_values_carry_the_trainings_provenance():
    summary = TrainingSummary(
        train_s=1.0,
        iterations=2,
        env_steps=8,
        converged_iteration=-1,
        unstable_episodes=0,
        final_sr_grasp=0.0,
        final_sr_follow=0.0,
        commit="abc",
        fingerprint="0123456789abcdef",
        machine="vm",
        created="2026-12-17T00:00:00+00:00",
    )
    values = summary.record_values("run1", "dexh2r")
    assert values == {
        "run": "run1",
        "method": "dexh2r",
        "train_s": 1.0,
        "iterations": 2,
        "converged_iteration": -1,
        "env_steps": 8,
        "fingerprint": "0123456789abcdef",
        "commit": "abc",
        "machine": "vm",
        "created": "2026-12-17T00:00:00+00:00",
    }
    legacy = replace(summary, commit="", fingerprint="", machine="", created="")
    assert "commit" not in legacy.record_values("run1", "dexh2r")
    assert legacy.record_values("run1", "dexh2r")["fingerprint"] == "unknown"  # cached before


def test_a_critic_warm_up_holds_the_actor_then_frees_it(tmp_path):
    zero = replace(TINY, action_init="zero")
    held = train_tiny(tmp_path / "held", replace(zero, critic_warmup_steps=TINY.total_steps))
    assert held.env_steps == TINY.total_steps
    policy = load_policy_file(tmp_path / "held" / "policy.pt")
    assert not policy.action_net.weight.any() and not policy.action_net.bias.any()
    assert torch.equal(policy.log_std, torch.full_like(policy.log_std, TINY.log_std_init))
    fresh = new_model(
        VecNormalize(DummyVecEnv([partial(TinyEnv, 0)]), norm_obs_keys=["x"]),
        zero,
        seed=0,
        policy_kwargs={},
    )
    assert not torch.equal(policy.value_net.weight, fresh.policy.value_net.weight)  # it learned
    # held for the first half only: the actor learns in the second
    train_tiny(tmp_path / "half", replace(zero, critic_warmup_steps=TINY.total_steps // 2))
    assert load_policy_file(tmp_path / "half" / "policy.pt").action_net.weight.any()
    assert "critic_warmup_steps" not in result_settings(asdict(zero))
    with pytest.raises(
        ConfigError,
        match=r"critic_warmup_steps=-1 is not valid: expected an integer >= 0 \(env steps\)\.",
    ):
        replace(TINY, critic_warmup_steps=-1)
