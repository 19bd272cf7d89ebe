"""Throughput of DexH2R's training environment and of PPO end to end, against raw physics.

Measured in one run on one embodiment, on the same tasks (train demonstrations with their
Position primitives), all with zero residual actions except the PPO row:

- raw physics: ``mj_step`` × substeps on the scene's model, with the servo targets of the
  environment's steps replayed (no observation, reward or bookkeeping);
- single env: ``ResidualEnv.step`` in this process (DummyVecEnv of 1);
- vectorised: ``SubprocVecEnv`` of 2 and of 4 ``fork`` workers on the 2 cores (lockstep
  workers wait for the slowest step, whose cost varies with contact; 4 keep both cores busy);
- PPO: ``train_ppo`` at the cpu budget's settings, env steps per second of wall time from the
  start (scene builds and each task's first reference rollout included).

Every env is warmed up first (:meth:`ResidualEnv.warm_up`: scenes and reference rollouts).

Targets (issue "DexH2R"): vectorised ≥ 1.8× single; env overhead ≤ 15 % over raw physics
(single env steps/s ≥ 0.85 × raw). Usage::

    python benchmarks/train_speed.py [--embodiment leap_ur5e] [--steps 2000] [--ppo-steps 4096]
"""

from __future__ import annotations

import argparse
import tempfile
import time
import warnings
from dataclasses import replace
from functools import partial
from pathlib import Path

import mujoco
import numpy as np
from omegaconf import OmegaConf

warnings.filterwarnings("ignore", message=".*DISPLAY.*")

from bench.config import dataclass_from_cfg  # noqa: E402
from bench.eval.rollout import EvalConfig  # noqa: E402
from bench.human.pipeline import DataConfig, prepare_data  # noqa: E402
from bench.paths import CONF_DIR  # noqa: E402
from bench.policies.dexh2r import (  # noqa: E402
    CATALOG,
    DexH2RConfig,
    DexH2RTraining,
    _make_env,
    shape_clouds,
    training_tasks,
)
from bench.policies.networks import DexH2RExtractor  # noqa: E402
from bench.policies.training import make_vec_env, train_ppo  # noqa: E402
from bench.scenes.table_top import SceneConfig, make_scene  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--embodiment", default="leap_ur5e")
    parser.add_argument("--demos", type=int, default=16)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--ppo-steps", type=int, default=4096)
    args = parser.parse_args()

    scene_config = SceneConfig()
    eval_config = EvalConfig()
    demos = list(prepare_data(args.embodiment, DataConfig()).train)
    rng = np.random.default_rng(0)
    demos = [demos[i] for i in sorted(rng.choice(len(demos), args.demos, replace=False))]
    scenes = {
        n: make_scene(args.embodiment, n, config=scene_config)
        for n in sorted({d.object_name for d in demos})
    }
    tasks, _ = training_tasks(demos, scenes)
    residual = DexH2RConfig().residual()
    make_env = partial(
        _make_env,
        embodiment=args.embodiment,
        tasks=tasks,
        config=residual,
        scene_config=scene_config,
        eval_config=eval_config,
    )

    # single env, recording the servo targets of every step for the raw-physics replay
    env = make_env(0)
    env.warm_up()  # every task's scene and reference rollout, outside the timed loops
    env.reset()
    replay: list[tuple[str, np.ndarray, np.ndarray]] = []
    zero = np.zeros(env.action_space.shape)
    start = time.perf_counter()
    for _ in range(args.steps):
        episode = env._episode
        before = (episode.scene.data.qpos.copy(), episode.scene.data.qvel.copy())
        _, _, terminated, truncated, _ = env.step(zero)
        replay.append((episode.scene.object_name, before, episode.targets.copy()))
        if terminated or truncated:
            env.reset()
    single = args.steps / (time.perf_counter() - start)

    # raw physics: the same states and targets, staged setpoints, mj_step only
    elapsed = 0.0
    for name, (qpos, qvel), targets in replay:
        scene = scenes[name]
        scene.data.qpos[:] = qpos
        scene.data.qvel[:] = qvel
        stages = scene.setpoints(scene.index.ctrl_map @ targets)
        tick = time.perf_counter()
        for ctrl, nstep in stages:
            scene.data.ctrl[scene.index.actuator_ids] = ctrl
            mujoco.mj_step(scene.model, scene.data, nstep=nstep)
        elapsed += time.perf_counter() - tick
    raw = len(replay) / elapsed

    vectorised = {}
    for workers in (2, 4):
        venv = make_vec_env(make_env, workers, 0)
        venv.env_method("warm_up")
        venv.reset()
        actions = np.zeros((workers, *env.action_space.shape))
        for _ in range(20):
            venv.step(actions)
        start = time.perf_counter()
        for _ in range(args.steps // workers):
            venv.step(actions)
        vectorised[workers] = workers * (args.steps // workers) / (time.perf_counter() - start)
        venv.close()

    cpu = OmegaConf.load(CONF_DIR / "budget" / "cpu.yaml").training.dexh2r
    training = replace(
        dataclass_from_cfg(DexH2RTraining, cpu, "budget.training.dexh2r"),
        total_steps=args.ppo_steps,
        checkpoint_every=10**6,
    )
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        train_ppo(
            Path(folder),
            make_env,
            training,
            seed=0,
            policy_kwargs={
                "features_extractor_class": DexH2RExtractor,
                "features_extractor_kwargs": {
                    "point_clouds": shape_clouds(next(iter(scenes.values())).object_scale)
                },
            },
            title="ppo",
            progress=False,
        )
        ppo = args.ppo_steps / (time.perf_counter() - start)

    print(f"\n{args.embodiment}, {len(tasks)} tasks, {len(CATALOG)} catalog objects")
    print(f"{'measure':<48}{'steps/s':>10}{'ratio':>10}  baseline")
    rows = [
        ("raw physics (mj_step x substeps)", raw, raw, "raw"),
        ("single env (ResidualEnv.step)", single, raw, "raw; target >= 0.85"),
        ("vectorised, 2 fork workers", vectorised[2], single, "single; target >= 1.8"),
        ("vectorised, 4 fork workers", vectorised[4], single, "single; target >= 1.8"),
        ("PPO end to end, startup included (cpu budget)", ppo, single, "single"),
    ]
    for label, value, base, note in rows:
        print(f"{label:<48}{value:>10.0f}{value / base:>10.2f}  {note}")


if __name__ == "__main__":
    main()
