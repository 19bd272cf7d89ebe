"""Evaluation throughput: episodes per second per kinematic retargeter and embodiment, and sweeps.

Part 1, per embodiment and kinematic method, on the first ``--objects`` objects of
``test_seen`` with ``--per-object`` demonstrations each (hull collision, the prepared data
and the GeoRT maps from the cache): every episode is run through the harness
(:func:`bench.eval.rollout.run_episode`: reset, the method's reset (retargeting), the rollout,
scoring) and timed; the control steps it simulated are counted. The baseline is the raw
physics of the same number of control steps (``mujoco.mj_step(model, data, nstep=substeps)``
from the task's start state, with the home targets), timed on the same scene right after.
``overhead`` = harness time / raw physics time: what retargeting, recording and scoring add.

Part 2 times ``python -m bench +sweep=table_simulation budget=smoke`` restricted to the
kinematic methods (``--sweep-budget`` to change), in a fresh temporary results store, and
then the same command again: the rerun finds every cell finished and must take under a minute.

Timings are wall clock on a machine that may be shared; the ratios pair each measurement
with its baseline in the same run.

Usage: ``python benchmarks/eval_speed.py [--objects 3] [--per-object 2] [--skip-sweep]
[--sweep-budget smoke]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
import warnings
from dataclasses import replace
from pathlib import Path

warnings.filterwarnings("ignore", message=r".*The DISPLAY environment variable is missing")

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from bench.eval.contract import MethodContext  # noqa: E402
from bench.eval.method_names import KINEMATIC_METHODS  # noqa: E402
from bench.eval.rollout import perturbed_pose, run_episode  # noqa: E402
from bench.eval.task import build_task  # noqa: E402
from bench.harness.cells import BudgetConfig, Setup, select_demonstrations  # noqa: E402
from bench.harness.methods import make_controller  # noqa: E402
from bench.human.pipeline import prepare_data  # noqa: E402
from bench.paths import REPO_ROOT  # noqa: E402
from bench.retargeters.kinematics import RobotKinematics  # noqa: E402
from bench.scenes.table_top import Scene, SceneConfig, make_scene  # noqa: E402

EMBODIMENT_NAMES = ("leap_ur5e", "allegro_gen3", "shadow_ur10e")
RERUN_TARGET_S = 60


def time_episodes(embodiment: str, method: str, objects: int, per_object: int) -> dict[str, float]:
    """Harness and raw-physics seconds over the chosen episodes, and their count and steps."""
    setup = Setup(scene=SceneConfig(collision="hull"))
    prepared = prepare_data(embodiment, replace(setup.data, augment=False))
    budget = BudgetConfig(max_objects=objects, max_per_object=per_object)
    demos = select_demonstrations(prepared.test_seen, budget)
    harness = physics = 0.0
    episodes = steps_total = 0
    for name in dict.fromkeys(d.object_name for d in demos):
        scene = make_scene(embodiment, name, config=setup.scene)
        kinematics = RobotKinematics(scene.model, scene.index, scene.spec)
        context = MethodContext(
            kinematics=kinematics, data=prepared, data_config=setup.data, seed=0, budget={}
        )
        controller = make_controller(method, setup.methods.get(method, {}), context)
        recorded: list[np.ndarray] = []
        step = scene.step

        def recording_step(targets, step=step, recorded=recorded):
            recorded.append(np.array(targets, float))
            step(targets)

        scene.step = recording_step
        for demo in (d for d in demos if d.object_name == name):
            task = build_task(demo, kinematics, scene.home, scale=scene.object_scale, dt=scene.dt)
            pose = perturbed_pose(
                task.object_pose, task.target_com[0], setup.eval, np.random.default_rng(0)
            )
            recorded.clear()
            start = time.perf_counter()
            run_episode(controller, scene, task, setup.eval, pose)
            harness += time.perf_counter() - start
            physics += replay_physics(scene, pose, recorded)
            episodes += 1
            steps_total += len(recorded)
    return {"episodes": episodes, "steps": steps_total, "harness": harness, "physics": physics}


def replay_physics(scene: Scene, pose: np.ndarray, targets: list[np.ndarray]) -> float:
    """Seconds of bare ``mj_step`` calls replaying the episode's targets (the same physics)."""
    scene.reset(pose)
    model, data, actuators = scene.model, scene.data, scene.index.actuator_ids
    ctrls = [
        scene.index.ctrl_map @ np.clip(t, scene.index.lower, scene.index.upper) for t in targets
    ]
    start = time.perf_counter()
    for ctrl in ctrls:
        for stage, nstep in scene.setpoints(ctrl):
            data.ctrl[actuators] = stage
            mujoco.mj_step(model, data, nstep=nstep)
    return time.perf_counter() - start


def time_command(command: list[str], env: dict[str, str]) -> tuple[float, int]:
    start = time.perf_counter()
    proc = subprocess.run(command, env=env, cwd=REPO_ROOT, capture_output=True, text=True)
    if proc.returncode:
        print(proc.stdout[-2000:], proc.stderr[-2000:], file=sys.stderr)
    return time.perf_counter() - start, proc.returncode


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--objects", type=int, default=3)
    parser.add_argument("--per-object", type=int, default=2)
    parser.add_argument("--skip-sweep", action="store_true")
    parser.add_argument("--sweep-budget", default="smoke")
    args = parser.parse_args()
    print(
        f"machine: {os.cpu_count()} CPUs; episodes: test_seen, {args.objects} objects x {args.per_object}"
    )
    print(
        f"{'embodiment':<14}{'method':<10}{'episodes':>9}{'steps':>7}{'episodes/s':>12}"
        f"{'physics ep/s':>14}{'overhead':>10}"
    )
    for embodiment in EMBODIMENT_NAMES:
        for method in KINEMATIC_METHODS:
            r = time_episodes(embodiment, method, args.objects, args.per_object)
            print(
                f"{embodiment:<14}{method:<10}{r['episodes']:>9}{r['steps']:>7}"
                f"{r['episodes'] / r['harness']:>12.2f}{r['episodes'] / r['physics']:>14.2f}"
                f"{r['harness'] / r['physics']:>9.2f}x",
                flush=True,
            )
    if args.skip_sweep:
        return
    with tempfile.TemporaryDirectory(prefix="bench_eval_speed_") as tmp:
        command = [
            sys.executable,
            "-m",
            "bench",
            "+sweep=table_simulation",
            f"budget={args.sweep_budget}",
            "method=" + ",".join(KINEMATIC_METHODS),
            f"results_dir={tmp}/results",
            f"hydra.sweep.dir={tmp}/sweep",
        ]
        env = dict(os.environ)
        first, status = time_command(command, env)
        second, status2 = time_command([*command[:-1], f"hydra.sweep.dir={tmp}/sweep2"], env)
        cells = len(list(Path(tmp, "results", "cells").glob("*.parquet")))
    print(
        f"\n+sweep=table_simulation budget={args.sweep_budget}, kinematic methods ({cells} cells):"
    )
    print(f"{'run':<26}{'wall s':>9}{'exit':>6}{'target':>16}")
    print(f"{'first (computes)':<26}{first:>9.1f}{status:>6}{'':>16}")
    print(f"{'rerun (all cells done)':<26}{second:>9.1f}{status2:>6}{f'< {RERUN_TARGET_S} s':>16}")
    print(f"rerun / first: {second / first:.3f}; rerun target met: {second < RERUN_TARGET_S}")


if __name__ == "__main__":
    main()
