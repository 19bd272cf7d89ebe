"""How much of the Position primitive's success survives DexH2R's initial exploration noise.

A freshly initialised PPO policy acts u_t = μ + σ·ε_t with μ ≈ 0 and σ = exp(log_std_init),
clipped to [−1, 1]. The residual accumulates (x_t = q^p_t + δ_t, δ_t = δ_{t−1} + s·u_t,
:mod:`bench.policies.dexh2r.residual`), so the noise is a random walk on the joint targets whose
spread after t steps is about s·σ·√t. This script rolls out ``ResidualEnv`` (training
demonstrations, the training resets and start noise) with μ = 0 for each σ and prints the
training episodes' SR_grasp, SR_follow and reset reasons: the success rate that PPO's first
iterations see. Each σ runs the same seeded sequence of tasks. With ``--no-primitives`` the
environment is the no-prim ablation's (x_t = x_{t−1} + s·u_t from the home pose), the start
of its training. Usage::

    python benchmarks/exploration_noise.py [--embodiment leap_ur5e] [--episodes 40]
        [--log-std -3 -2.5 -2] [--no-primitives]
"""

from __future__ import annotations

import argparse
import time
import warnings
from collections import Counter

import numpy as np

warnings.filterwarnings("ignore", message=".*DISPLAY.*")

from bench.eval.rollout import EvalConfig  # noqa: E402
from bench.human.pipeline import DataConfig, prepare_data  # noqa: E402
from bench.policies.dexh2r import DexH2RConfig, _make_env, training_tasks  # noqa: E402
from bench.scenes.table_top import SceneConfig, make_scene  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--embodiment", default="leap_ur5e")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--tasks", type=int, default=60, help="seeded subset of train tasks")
    parser.add_argument("--log-std", type=float, nargs="+", default=[-np.inf, -3.0, -2.5, -2.0])
    parser.add_argument("--collision", default="coacd", choices=("hull", "coacd"))
    parser.add_argument(
        "--no-primitives", action="store_true", help="the no_prim ablation's environment"
    )
    args = parser.parse_args()

    scene_config = SceneConfig(collision=args.collision)
    demos = list(prepare_data(args.embodiment, DataConfig()).train)
    picked = np.random.default_rng(0).choice(len(demos), min(args.tasks, len(demos)), False)
    demos = [demos[i] for i in sorted(picked)]
    scenes = {
        n: make_scene(args.embodiment, n, config=scene_config)
        for n in sorted({d.object_name for d in demos})
    }
    tasks, _ = training_tasks(demos, scenes)
    print(
        f"{args.embodiment}: {args.episodes} training episodes per σ over {len(tasks)} train "
        f"tasks, collision={args.collision}, primitives={not args.no_primitives}, zero-mean "
        "residual u = σ·ε clipped to [-1, 1]\n"
    )
    header = f"{'log_std':>8} {'σ':>7} {'SR_grasp':>9} {'SR_follow':>10} {'length':>7}  resets"
    print(header)
    print("-" * len(header))
    for log_std in args.log_std:
        env = _make_env(
            0,
            embodiment=args.embodiment,
            tasks=tasks,
            config=DexH2RConfig(primitives=not args.no_primitives).residual(),
            scene_config=scene_config,
            eval_config=EvalConfig(),
        )
        noise = np.random.default_rng(1)
        sigma = float(np.exp(log_std))
        env.reset(seed=0)
        grasp, follow, length, resets = [], [], [], Counter()
        start = time.perf_counter()
        while len(grasp) < args.episodes:
            u = np.clip(sigma * noise.standard_normal(env.action_space.shape), -1.0, 1.0)
            _, _, terminated, truncated, info = env.step(u.astype(np.float32))
            if terminated or truncated:
                metrics = info["episode_metrics"]
                grasp.append(metrics["sr_grasp"])
                follow.append(metrics["sr_follow"])
                length.append(metrics["length"])
                resets[info["reset"] or "end"] += 1
                env.reset()
        print(
            f"{log_std:>8.2f} {sigma:>7.3f} {np.mean(grasp):>9.1%} {np.mean(follow):>10.1%} "
            f"{np.mean(length):>7.1f}  {dict(sorted(resets.items()))}  "
            f"({time.perf_counter() - start:.0f} s)",
            flush=True,
        )


if __name__ == "__main__":
    main()
