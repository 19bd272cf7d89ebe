"""PPO training of a policy with checkpoints, resume and learning curves (stable-baselines3).

A run lives in one folder: ``checkpoint.pt``, ``checkpoint_normalizer.npz`` and
``checkpoint.json`` (written every ``checkpoint_every`` iterations: the model and optimiser,
the observation normaliser's statistics, steps and accumulated wall time), ``curves.csv`` (one
row per PPO iteration: env steps, episodes finished, their mean SR_grasp and SR_follow,
unstable episodes and each reward term's mean episode sum) and, at the end, ``policy.pt``,
``normalizer.json``, ``curves.png`` and ``summary.json``. A run interrupted after a checkpoint
resumes from it. No file of a run is a pickle (:mod:`bench.policies.ppo.storage`).

Environments run in parallel in ``fork`` worker processes (:mod:`bench.policies.ppo.vec_env`), the
start method that works inside Hydra's joblib (loky) workers (``research/harness.md``).
"""

from __future__ import annotations

import json
import logging
import os
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import numpy as np
import pandas as pd
import torch
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import MultiInputActorCriticPolicy
from stable_baselines3.common.vec_env import DummyVecEnv, VecEnv, VecNormalize
from tqdm import tqdm

from bench.config import ConfigError, InvalidValue, require, without_left_out
from bench.eval.metrics import curve_window
from bench.fingerprint import code_fingerprint
from bench.policies.ppo.normalizer import ObservationNormalizer
from bench.policies.ppo.storage import (
    load_normalizer,
    load_policy_file,
    restore_training_state,
    save_normalizer,
    save_policy,
    save_training_state,
)
from bench.policies.ppo.vec_env import GroupedSubprocVecEnv, ThreadedVecEnv
from bench.policies.ppo.worker_rollouts import ALGORITHMS
from bench.provenance import code_commit, machine, now_utc
from bench.scenes.table_top import SceneConfig

log = logging.getLogger(__name__)

UNNORMALIZED_KEYS = ("object_index",)
"""State entries the observation normaliser leaves as they are (indices, not measurements)."""

EXECUTION_FIELDS = ("workers", "worker_kind")
"""PPO settings that change how fast a run trains, never its numbers (left out of its keys)."""


@dataclass(frozen=True, kw_only=True)
class TrainingPhysics:
    """Physics of the training envs where it differs from the scene's; evaluation keeps the scene's.

    Every field left None is the scene's (``conf/scene``). A policy trained on cheaper physics
    is still evaluated on the benchmark's, so the comparison with the other methods stays
    fair; ``benchmarks/training_physics.py`` measures what each setting saves, and
    ``docs/performance.md`` shows a policy trained on it against one trained on the scene's.

    Attributes:
        timestep: Physics step (s); it must divide the control period. Fewer substeps per
            control step: 4 ms takes 25 instead of 2 ms's 50.
        jacobian: MuJoCo's constraint Jacobian, ``dense`` or ``sparse`` (``auto``: dense below
            60 DoFs). The same constraints; sparse is faster for these models.
        collision: ``hull`` or ``coacd`` object collision.
    """

    timestep: float | None = None
    jacobian: Literal["auto", "dense", "sparse"] | None = None
    collision: Literal["coacd", "hull"] | None = None

    def __post_init__(self) -> None:
        require(
            self.timestep is None or self.timestep > 0,
            "timestep",
            self.timestep,
            "null (the scene's) or a physics step > 0 s",
        )


DEFAULTS_LEFT_OUT: dict[str, Any] = {
    "collection": "lockstep",
    "action_init": "orthogonal",
    "critic_warmup_steps": 0,
    "physics": asdict(TrainingPhysics()),
}
"""Settings added after runs were stored, left out of the keys at the value those runs used,
so that their keys stand."""


def result_settings(training: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """A training config's entries without :data:`EXECUTION_FIELDS` and without those of
    :data:`DEFAULTS_LEFT_OUT` at their default (None stays None)."""
    if training is None:
        return None
    kept = {k: v for k, v in training.items() if k not in EXECUTION_FIELDS}
    return without_left_out(kept, DEFAULTS_LEFT_OUT)


@dataclass(frozen=True, kw_only=True)
class PPOConfig:
    """PPO settings (a budget's ``training.<method>`` entry).

    Attributes:
        total_steps: Environment steps to train for.
        n_envs: Parallel environments (on workers when > 1).
        workers: Workers stepping them (None: one per CPU core, at most n_envs), so that
            ``budget=paper``'s 1024 fit in a few.
        worker_kind: ``"processes"`` (fork workers, each stepping a fixed group of envs in
            turn) or ``"threads"`` (every env in the training process, a pool of threads
            taking the next env to step) (:mod:`bench.policies.ppo.vec_env`). ``workers`` and
            ``worker_kind`` are speed only: the numbers do not depend on them, so they stay
            out of the run and cell keys (:data:`EXECUTION_FIELDS`).
        collection: Who runs the policy while collecting a rollout: ``"lockstep"`` (SB3's
            PPO: this process, one policy pass for all envs per step, every env waiting for
            the slowest) or ``"workers"`` (each worker process runs it on its own envs for the
            whole rollout; processes only; :mod:`bench.policies.ppo.worker_rollouts`). The
            numbers differ between the two (not with the worker count), so ``"workers"`` is
            part of the keys; every stored run used ``"lockstep"``.
        n_steps: Steps per environment per iteration (the paper's horizon length, 32);
            the batch of an iteration is n_envs · n_steps (the paper's 32768).
        batch_size: Minibatch size of the gradient steps.
        n_epochs: Passes over each batch.
        learning_rate, gamma, gae_lambda, clip_range, ent_coef: PPO's.
        log_std_init: Initial log std of the Gaussian policy: small, so that the residual
            starts near zero (its mean starts at 0 with ``action_init="zero"``). DexH2R's
            residual accumulates, so its noise is a random walk on the joint targets;
            ``benchmarks/exploration_noise.py`` measures what each value leaves of the
            primitive's success (−3 keeps half of it on LEAP, −2 a fifth).
        action_init: The actor's output layer at the start: ``orthogonal`` (SB3's, gain 0.01:
            small outputs of either sign) or ``zero`` (weights and bias 0: the first policy's
            mean action is exactly 0, so a residual policy starts as its primitive). A
            residual that accumulates turns the small orthogonal outputs into a drift of the
            joint targets: on LEAP test_seen (seed 0, 35 episodes) an untrained DexH2R policy
            grasped 14.3 %, a zero residual 28.6 %, Position's own value.
        critic_warmup_steps: Env steps during which only the critic (and the shared encoders)
            learn: the actor's output layer and log std are held, so that with
            ``action_init="zero"`` the policy stays exactly its primitive while the value
            function fits the returns. 0: none (PPO as usual). The first policy updates then
            follow advantages of a fitted critic rather than of an untrained one.
        net_arch: Hidden sizes of the actor and critic MLPs after the encoders.
        checkpoint_every: Iterations between checkpoints.
        torch_threads: Threads torch uses for the gradient steps.
        physics: The training envs' physics (:class:`TrainingPhysics`; default: the scene's).
    """

    total_steps: int = 1_000_000
    n_envs: int = 2
    workers: int | None = None
    worker_kind: str = "processes"
    collection: str = "lockstep"
    n_steps: int = 512
    batch_size: int = 256
    n_epochs: int = 5
    learning_rate: float = 1e-4
    gamma: float = 0.99
    gae_lambda: float = 0.95
    clip_range: float = 0.2
    ent_coef: float = 0.0
    log_std_init: float = -3.0
    action_init: Literal["orthogonal", "zero"] = "orthogonal"
    critic_warmup_steps: int = 0
    net_arch: tuple[int, ...] = (256, 128)
    checkpoint_every: int = 10
    torch_threads: int = 2
    physics: TrainingPhysics = field(default_factory=TrainingPhysics)

    def __post_init__(self) -> None:
        for key in ("total_steps", "n_envs", "n_steps", "batch_size", "n_epochs"):
            require(getattr(self, key) >= 1, key, getattr(self, key), "an integer >= 1")
        require(
            self.critic_warmup_steps >= 0,
            "critic_warmup_steps",
            self.critic_warmup_steps,
            "an integer >= 0 (env steps)",
        )
        for key in ("checkpoint_every", "torch_threads"):
            require(getattr(self, key) >= 1, key, getattr(self, key), "an integer >= 1")
        require(
            self.workers is None or self.workers >= 1,
            "workers",
            self.workers,
            "an integer >= 1, or null (one per core)",
        )
        require(
            self.worker_kind in ("processes", "threads"),
            "worker_kind",
            self.worker_kind,
            "processes or threads",
        )
        require(
            self.collection in ALGORITHMS,
            "collection",
            self.collection,
            " or ".join(ALGORITHMS),
        )
        require(self.learning_rate > 0, "learning_rate", self.learning_rate, "a rate > 0")
        require(0 < self.gamma <= 1, "gamma", self.gamma, "a discount in (0, 1]")
        require(0 <= self.gae_lambda <= 1, "gae_lambda", self.gae_lambda, "a value in [0, 1]")
        require(self.clip_range > 0, "clip_range", self.clip_range, "a range > 0")
        require(self.ent_coef >= 0, "ent_coef", self.ent_coef, "a weight >= 0")
        require(
            self.action_init in ("orthogonal", "zero"),
            "action_init",
            self.action_init,
            "one of orthogonal, zero",
        )
        require(
            len(self.net_arch) > 0 and min(self.net_arch) >= 1,
            "net_arch",
            list(self.net_arch),
            "a non-empty list of layer sizes >= 1",
        )


def training_scene(training: PPOConfig, scene: SceneConfig, method: str) -> SceneConfig:
    """The scene config of ``method``'s training envs: ``scene`` with ``training.physics``'s
    non-None fields.

    Raises:
        ConfigError: a training physics the scene rejects (a timestep that doesn't divide
            its control period), named ``budget.training.<method>.physics.<key>``.
    """
    changes = {k: v for k, v in asdict(training.physics).items() if v is not None}
    try:
        return replace(scene, **changes)
    except InvalidValue as exc:
        raise ConfigError(f"budget.training.{method}.physics.{exc}") from exc


@dataclass(frozen=True)
class TrainingSummary:
    """What a finished run reports (for table_time and the closing notes).

    ``commit``, ``fingerprint``, ``machine`` and ``created`` are the provenance of the training itself (the job's
    commit, the machine, the UTC time it finished), so that a job reusing the cached policy
    publishes when and where it was trained; they are empty for runs cached before they were
    recorded.
    """

    train_s: float
    iterations: int
    env_steps: int
    converged_iteration: int
    unstable_episodes: int
    final_sr_grasp: float
    final_sr_follow: float
    commit: str = ""
    fingerprint: str = ""
    machine: str = ""
    created: str = ""

    def record_values(self, run: str, method: str) -> dict[str, Any]:
        """The run's entries of a training record (``MethodContext.training_record``)."""
        provenance = {"commit": self.commit, "machine": self.machine, "created": self.created}
        return {
            "run": run,
            "method": method,
            "train_s": self.train_s,
            "iterations": self.iterations,
            "converged_iteration": self.converged_iteration,
            "env_steps": self.env_steps,
            "fingerprint": self.fingerprint or "unknown",  # runs cached before fingerprints
            **{key: value for key, value in provenance.items() if value},
        }


class TrainedPolicy:
    """A finished run's policy: deterministic actions for raw states."""

    def __init__(self, policy: MultiInputActorCriticPolicy, normalizer: ObservationNormalizer):
        self.policy = policy
        self.normalize = normalizer

    def act(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        action, _ = self.policy.predict(self.normalize(observation), deterministic=True)
        return np.asarray(action, float)


RUN_RESULT_FILES = ("policy.pt", "normalizer.json", "summary.json")
"""The files of a finished run."""


def load_policy(run_dir: Path) -> TrainedPolicy:
    """The finished policy of ``run_dir`` (``policy.pt`` and ``normalizer.json``)."""
    return TrainedPolicy(
        load_policy_file(run_dir / "policy.pt"), load_normalizer(run_dir / "normalizer.json")
    )


def is_finished(run_dir: Path) -> bool:
    """The run has its final policy and summary."""
    return all((run_dir / f).exists() for f in RUN_RESULT_FILES)


def converged_iteration(
    curves: pd.DataFrame, fraction: float = 0.95, window: int | None = None
) -> int:
    """First iteration whose rolling mean of SR_follow reaches ``fraction`` of its final value.

    The mean is over ``window`` iterations (default: a tenth of the run, at least 5, at most
    all of it), and only full windows count, so that a lucky start of a long, noisy run is not
    taken for convergence. −1 if the final mean is 0.
    """
    if curves.empty:
        return -1
    size = curve_window(len(curves), window)
    smooth = curves["sr_follow"].fillna(0.0).rolling(size, min_periods=size).mean()
    final = float(smooth.iloc[-1])
    if not final > 0.0:
        return -1
    return int(curves["iteration"].iloc[int(np.argmax(smooth.to_numpy() >= fraction * final))])


def plot_curves(curves: pd.DataFrame, path: Path, title: str) -> None:
    """Success rates and reward terms over env steps, as a PNG."""
    figure = Figure(figsize=(10, 4), layout="constrained")
    FigureCanvasAgg(figure)
    success, rewards = figure.subplots(1, 2)
    steps = curves["env_steps"]
    for column, label in (("sr_grasp", "SR_grasp"), ("sr_follow", "SR_follow")):
        success.plot(steps, curves[column].rolling(5, min_periods=1).mean(), label=label)
    success.set(xlabel="env steps", ylabel="training episodes (rolling mean of 5 iterations)")
    success.set_ylim(-0.02, 1.02)
    success.legend()
    for column in [c for c in curves.columns if c.startswith("reward/")]:
        rewards.plot(steps, curves[column], label=column.removeprefix("reward/"))
    rewards.set(xlabel="env steps", ylabel="mean episode sum")
    rewards.legend(fontsize="small")
    figure.suptitle(title)
    figure.savefig(path, dpi=100)


class _Monitor(BaseCallback):
    """Per-iteration curves, checkpoints and a progress bar."""

    def __init__(
        self, run_dir: Path, config: PPOConfig, elapsed: float, rows: list[dict], bar: tqdm
    ):
        super().__init__()
        self.run_dir = run_dir
        self.config = config
        self.elapsed = elapsed
        self.rows = rows
        self.bar = bar
        self.started = time.perf_counter()
        self.episodes: list[dict[str, float]] = []

    def wall_s(self) -> float:
        return self.elapsed + time.perf_counter() - self.started

    def _on_step(self) -> bool:
        for info in self.locals["infos"]:
            if "episode_metrics" in info:
                self.episodes.append(info["episode_metrics"])
        self.bar.update(self.training_env.num_envs)
        return True

    def _on_rollout_end(self) -> None:
        hold_actor(self.model.policy, self.num_timesteps <= self.config.critic_warmup_steps)
        iteration = len(self.rows) + 1
        row: dict[str, float] = {
            "iteration": iteration,
            "env_steps": int(self.num_timesteps),
            "wall_s": round(self.wall_s(), 2),
            "episodes": len(self.episodes),
        }
        if self.episodes:
            frame = pd.DataFrame(self.episodes)
            row.update({k: float(v) for k, v in frame.mean().items() if k != "unstable"})
            row["unstable"] = int(frame["unstable"].sum())
        self.rows.append(row)
        self.episodes = []
        self.bar.set_postfix(
            follow=f"{row.get('sr_follow', float('nan')):.2f}",
            grasp=f"{row.get('sr_grasp', float('nan')):.2f}",
        )
        _log_to_wandb(row)
        if iteration % self.config.checkpoint_every == 0:
            save_checkpoint(self.run_dir, self.model, self.rows, self.wall_s())


def _log_to_wandb(row: Mapping[str, float]) -> None:
    """Logs ``row`` to the active wandb run, if any (``logger=wandb``)."""
    wandb = sys.modules.get("wandb")
    if wandb is not None and getattr(wandb, "run", None) is not None:
        wandb.log({f"train/{k}": v for k, v in row.items()})


def save_checkpoint(run_dir: Path, model: PPO, rows: list[dict], wall_s: float) -> None:
    """Model, optimiser, normaliser statistics, curves and progress, each written atomically."""
    save_training_state(run_dir, model)
    pd.DataFrame(rows).to_csv(run_dir / "curves.tmp.csv", index=False)
    (run_dir / "checkpoint.tmp.json").write_text(
        json.dumps({"env_steps": int(model.num_timesteps), "wall_s": wall_s, "rows": len(rows)})
    )
    for name in ("checkpoint.pt", "checkpoint_normalizer.npz", "curves.csv", "checkpoint.json"):
        stem, suffix = name.split(".", 1)
        (run_dir / f"{stem}.tmp.{suffix}").replace(run_dir / name)


WORKER_KINDS = {"processes": GroupedSubprocVecEnv, "threads": ThreadedVecEnv}
"""``PPOConfig.worker_kind`` -> the vectorised env class running the workers."""


def make_vec_env(
    make_env: Callable[[int], gym.Env],
    n_envs: int,
    seed: int,
    workers: int | None = None,
    worker_kind: str = "processes",
    *,
    in_workers: bool = False,
) -> VecEnv:
    """``n_envs`` environments seeded ``seed, seed+1, …``: in this process when one (unless
    ``in_workers``), else on ``workers`` ``fork`` processes or threads (``worker_kind``; default:
    one per CPU core, at most ``n_envs``). The numbers depend on neither
    (:mod:`bench.policies.ppo.vec_env`)."""
    if worker_kind not in WORKER_KINDS:
        raise ValueError(f"unknown worker_kind '{worker_kind}'; valid: {', '.join(WORKER_KINDS)}")
    fns = [partial(make_env, seed + i) for i in range(n_envs)]
    if n_envs == 1 and not in_workers:
        return DummyVecEnv(fns)
    if workers is None:
        workers = min(n_envs, os.cpu_count() or 1)
    return WORKER_KINDS[worker_kind](fns, workers)


def normalized_env(venv: VecEnv, config: PPOConfig) -> VecNormalize:
    """``venv`` with its observations (all entries but :data:`UNNORMALIZED_KEYS`) and rewards
    normalised by running statistics."""
    keys = [k for k in venv.observation_space.spaces if k not in UNNORMALIZED_KEYS]
    return VecNormalize(venv, norm_obs_keys=keys, gamma=config.gamma)


def hold_actor(policy: MultiInputActorCriticPolicy, held: bool) -> None:
    """Holds (or frees) the actor's output layer and log std for the next update: held, their
    gradients are not computed and the optimiser leaves them as they are."""
    for parameter in (*policy.action_net.parameters(), policy.log_std):
        parameter.requires_grad_(not held)


def new_model(
    env: VecNormalize, config: PPOConfig, *, seed: int, policy_kwargs: Mapping[str, Any]
) -> PPO:
    """A fresh PPO model of ``config`` (its :attr:`~PPOConfig.collection`'s class) on ``env``,
    its actor's output layer set to :attr:`~PPOConfig.action_init`."""
    model = ALGORITHMS[config.collection](
        "MultiInputPolicy",
        env,
        learning_rate=config.learning_rate,
        n_steps=config.n_steps,
        batch_size=config.batch_size,
        n_epochs=config.n_epochs,
        gamma=config.gamma,
        gae_lambda=config.gae_lambda,
        clip_range=config.clip_range,
        ent_coef=config.ent_coef,
        policy_kwargs={
            **policy_kwargs,
            "log_std_init": config.log_std_init,
            "net_arch": {"pi": list(config.net_arch), "vf": list(config.net_arch)},
        },
        seed=seed,
        device="cpu",
        verbose=0,
    )
    if config.action_init == "zero":
        with torch.no_grad():
            model.policy.action_net.weight.zero_()
            model.policy.action_net.bias.zero_()
    return model


def train_ppo(
    run_dir: Path,
    make_env: Callable[[int], gym.Env],
    config: PPOConfig,
    *,
    seed: int,
    policy_kwargs: Mapping[str, Any],
    title: str,
    progress: bool = True,
) -> TrainingSummary:
    """Trains (or resumes) the run in ``run_dir``; writes the final policy, curves and summary.

    Args:
        run_dir: The run's folder (created).
        make_env: ``seed -> env``; must be picklable for the worker processes.
        config: PPO settings.
        seed: Seeds PPO, torch and the environments.
        policy_kwargs: Extra ``MultiInputPolicy`` arguments (the features extractor).
        title: Title of the learning-curve figure.
    """
    if config.collection == "workers" and config.worker_kind != "processes":
        raise ValueError(
            f"collection 'workers' runs on worker processes; got worker_kind "
            f"'{config.worker_kind}' (valid: processes)"
        )
    run_dir.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(config.torch_threads)
    venv = make_vec_env(
        make_env,
        config.n_envs,
        seed,
        config.workers,
        config.worker_kind,
        in_workers=config.collection == "workers",
    )
    rows: list[dict] = []
    elapsed = 0.0
    env = normalized_env(venv, config)
    model = new_model(env, config, seed=seed, policy_kwargs=policy_kwargs)
    if (run_dir / "checkpoint.json").exists():
        progress_state = json.loads((run_dir / "checkpoint.json").read_text())
        restore_training_state(run_dir, model)
        rows = pd.read_csv(run_dir / "curves.csv").to_dict("records")[: progress_state["rows"]]
        elapsed = float(progress_state["wall_s"])
        log.info("resuming %s at %d env steps", run_dir, model.num_timesteps)
    remaining = max(0, config.total_steps - model.num_timesteps)
    bar = tqdm(
        total=config.total_steps,
        initial=model.num_timesteps,
        desc=title,
        unit="step",
        file=sys.stderr,
        disable=not progress,
    )
    monitor = _Monitor(run_dir, config, elapsed, rows, bar)
    try:
        if remaining:
            model.learn(remaining, callback=monitor, reset_num_timesteps=False)
    finally:
        bar.close()
    wall_s = monitor.wall_s()
    env.close()
    curves = pd.DataFrame(rows)
    for column in ("sr_grasp", "sr_follow"):  # absent while no episode has finished
        if column not in curves:
            curves[column] = np.nan
    curves.to_csv(run_dir / "curves.csv", index=False)
    plot_curves(curves, run_dir / "curves.png", title)
    save_policy(run_dir / "policy.pt", model.policy)
    save_normalizer(run_dir / "normalizer.json", ObservationNormalizer.from_vec_normalize(env))
    last = curves.tail(5)
    summary = TrainingSummary(
        train_s=wall_s,
        iterations=len(rows),
        env_steps=int(model.num_timesteps),
        converged_iteration=converged_iteration(curves),
        unstable_episodes=int(curves["unstable"].sum()) if "unstable" in curves else 0,
        final_sr_grasp=float(last["sr_grasp"].mean()) if "sr_grasp" in last else float("nan"),
        final_sr_follow=float(last["sr_follow"].mean()) if "sr_follow" in last else float("nan"),
        **training_provenance(),
    )
    (run_dir / "summary.json").write_text(json.dumps(asdict(summary), indent=2))
    return summary


def training_provenance() -> dict[str, str]:
    """Commit (the job's, cached when it started), code fingerprint, machine and UTC time, for
    a finished run."""
    return {
        "commit": code_commit(),
        "fingerprint": code_fingerprint(),
        "machine": machine(),
        "created": now_utc(),
    }


def load_summary(run_dir: Path) -> TrainingSummary:
    """The summary of a finished run."""
    return TrainingSummary(**json.loads((run_dir / "summary.json").read_text()))
