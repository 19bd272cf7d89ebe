"""DexH2R's training envs on the cpu budget's training physics against the benchmark's physics.

``budget.training.dexh2r.physics`` (:class:`~bench.policies.ppo.training.TrainingPhysics`) makes
the training envs cheaper; evaluation keeps the benchmark's physics. Measured in one run, per
embodiment, on the same train demonstrations with their Position primitives:

- env: ``ResidualEnv.step`` with a zero residual in this process, steps/s;
- PPO: SB3's PPO at the cpu budget's settings (4 envs in 2 worker processes, lockstep), env
  steps per second of wall time from the start (the workers' start and scene builds included),
  and where a PPO iteration's time goes: ``env.step`` (the workers stepping the envs, pipes
  included, and the normaliser), the policy's forward passes while collecting, the rest of the
  collection (SB3's buffer and callbacks) and the update (``PPO.train``: n_epochs passes of
  minibatch gradient steps), each a share of the iterations' time.

The two physics take turns in ``--rounds`` rounds, so that a slow spell of a shared machine
hits both; the table gives the median rates and the median and range of the per-round ratios
(training physics over the benchmark's). Target (issue "DexH2R that learns its margin"): both
ratios ≥ 2. Usage::

    python benchmarks/training_physics.py [--embodiments leap_ur5e ...] [--demos 16]
        [--steps 600] [--ppo-steps 4096] [--rounds 3] [--physics timestep=0.004,collision=hull]

``--physics`` measures another training physics than the cpu budget's (``TrainingPhysics``
fields, comma-separated ``key=value``).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
from train_speed import cpu_training, extractor_kwargs, training_setup

from bench.config import dataclass_from_cfg
from bench.embodiments import EMBODIMENTS
from bench.policies.ppo.training import (
    TrainingPhysics,
    make_vec_env,
    new_model,
    normalized_env,
    training_scene,
)
from bench.scenes.table_top import SceneConfig


def env_rate(make_env, steps: int) -> float:
    """Steps/s of ``steps`` zero-residual ``ResidualEnv.step`` calls (resets included)."""
    env = make_env(0)
    env.warm_up()
    env.reset(seed=0)
    action = np.zeros(env.action_space.shape)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


class Stopwatch:
    """Accumulated wall time of the calls of the methods it wraps, by label."""

    def __init__(self) -> None:
        self.seconds: dict[str, float] = {}

    def wrap(self, owner: object, method: str, label: str) -> None:
        inner = getattr(owner, method)

        def timed(*args, **kwargs):
            start = time.perf_counter()
            try:
                return inner(*args, **kwargs)
            finally:
                self.seconds[label] = self.seconds.get(label, 0.0) + time.perf_counter() - start

        setattr(owner, method, timed)


def ppo_profile(scenes, make_env, steps: int) -> dict[str, float]:
    """PPO at the cpu budget's settings for ``steps`` env steps: the env steps/s from the start
    and the shares of the iterations' time (see the module docstring)."""
    config = cpu_training()
    start = time.perf_counter()
    venv = make_vec_env(make_env, config.n_envs, 0, 2, "processes")
    env = normalized_env(venv, config)
    model = new_model(env, config, seed=0, policy_kwargs=extractor_kwargs(scenes))
    watch = Stopwatch()
    watch.wrap(model, "collect_rollouts", "collect")
    watch.wrap(model, "train", "update")
    watch.wrap(env, "step", "env")
    watch.wrap(model.policy, "forward", "policy")
    model.learn(steps)
    total = time.perf_counter() - start
    env.close()
    t = watch.seconds
    iterations = t["collect"] + t["update"]
    return {
        "steps/s": model.num_timesteps / total,
        "env": t["env"] / iterations,
        "policy": t["policy"] / iterations,
        "buffer": (t["collect"] - t["env"] - t["policy"]) / iterations,
        "update": t["update"] / iterations,
        "setup": (total - iterations) / total,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--embodiments", nargs="*", default=None, help="default: all")
    parser.add_argument("--demos", type=int, default=16)
    parser.add_argument("--steps", type=int, default=600, help="env steps per env measure")
    parser.add_argument("--ppo-steps", type=int, default=4096, help="0: no PPO measure")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--physics", default=None, help="default: the cpu budget's")
    args = parser.parse_args()
    training = cpu_training()
    if args.physics:
        pairs = dict(item.split("=", 1) for item in args.physics.split(","))
        values = {k: float(v) if k == "timestep" else v for k, v in pairs.items()}
        physics = dataclass_from_cfg(TrainingPhysics, values, "physics")
        training = replace(training, physics=physics)
    physics = {
        "benchmark": SceneConfig(),
        "training": training_scene(training, SceneConfig(), "dexh2r"),
    }
    print(f"training physics: {training.physics}")
    print(
        f"{'embodiment':13} {'measure':5} {'benchmark/s':>11} {'training/s':>10} "
        f"{'ratio':>6} {'range':>10}"
    )
    for embodiment in args.embodiments or EMBODIMENTS.names():
        setups = {k: training_setup(embodiment, args.demos, c) for k, c in physics.items()}
        rates: dict[tuple[str, str], list[float]] = {}
        profiles: dict[str, list[dict[str, float]]] = {}
        for _ in range(args.rounds):
            for name, (scenes, _, make_env) in setups.items():
                rates.setdefault(("env", name), []).append(env_rate(make_env, args.steps))
                if args.ppo_steps:
                    profile = ppo_profile(scenes, make_env, args.ppo_steps)
                    rates.setdefault(("PPO", name), []).append(profile["steps/s"])
                    profiles.setdefault(name, []).append(profile)
        for measure in ("env", "PPO") if args.ppo_steps else ("env",):
            base = np.array(rates[(measure, "benchmark")])
            cheap = np.array(rates[(measure, "training")])
            ratio = cheap / base
            print(
                f"{embodiment:13} {measure:5} {np.median(base):11.0f} {np.median(cheap):10.0f} "
                f"{np.median(ratio):6.2f} {f'{ratio.min():.2f}-{ratio.max():.2f}':>10}",
                flush=True,
            )
        for name, runs in profiles.items():
            shares = {k: np.median([run[k] for run in runs]) for k in runs[0] if k != "steps/s"}
            cells = ", ".join(f"{k} {100 * v:.0f}%" for k, v in shares.items())
            print(f"{embodiment:13} PPO iteration, {name} physics: {cells}", flush=True)


if __name__ == "__main__":
    main()
