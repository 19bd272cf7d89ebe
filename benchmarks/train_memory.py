"""Memory of DexH2R's vectorised training environments, with compiled scene models shared or not.

Every training environment keeps a scene per object of its tasks, and a compiled scene model
takes 20–74 MB (Allegro to LEAP, nearly all of it visual meshes). With
``make_scene(share_model=True)`` (what training and evaluation use) the scenes of one
embodiment, object and config share one model: the parent's scenes, built before the workers
fork, serve every environment in every worker, each with data of its own. The baseline is the behaviour without it: every scene
compiles a model of its own (``share_model`` made a no-op for the baseline runs).

Each setup is measured in a fresh child process, one at a time: the training's scenes built in
the parent (as ``dexh2r.train`` does) for the first train demonstration of every train object
(memory grows with the objects, a compiled model each, not with the tasks; ``--demos N``: a
draw of N instead), then ``make_vec_env(n_envs, workers, worker_kind)``, every env warmed up
(:meth:`ResidualEnv.warm_up`: all its scenes and reference rollouts) and reset. Memory is the
PSS (proportional set size: private pages plus a share of the shared ones, from
``/proc/PID/smaps_rollup``) summed over the parent and its workers; ``start s`` is the wall
time from the first scene to the reset envs. The table also checks that both runs give the
same first observations.

Usage: ``python benchmarks/train_memory.py [--embodiment leap_ur5e] [--demos N]
[--setups 4x2 8x2 4x2t]`` (``NxW``: N envs in W worker processes, ``4x2`` the cpu budget's;
``NxWt``: N envs in this process on W threads, ``worker_kind="threads"``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import subprocess
import sys
import time
import warnings
from pathlib import Path

import mujoco
import numpy as np

warnings.filterwarnings("ignore", message=".*DISPLAY.*")

from train_speed import training_setup  # noqa: E402  (same folder)

from bench.policies.ppo.training import make_vec_env  # noqa: E402
from bench.scenes import table_top  # noqa: E402


class NeverShared(dict):
    """A stand-in for the shared-model table that keeps nothing: every scene compiles its own."""

    def __setitem__(self, key: object, value: object) -> None:
        pass


def pss_mb(pid: int) -> float:
    """Proportional set size of process ``pid`` in MB."""
    for line in Path(f"/proc/{pid}/smaps_rollup").read_text().splitlines():
        if line.startswith("Pss:"):
            return int(line.split()[1]) / 1024
    raise RuntimeError(f"no Pss line in /proc/{pid}/smaps_rollup")


def parse_setup(setup: str) -> tuple[int, int, str]:
    """``NxW`` (processes) or ``NxWt`` (threads) -> (envs, workers, worker kind)."""
    kind = "threads" if setup.endswith("t") else "processes"
    n_envs, workers = map(int, setup.removesuffix("t").split("x"))
    return n_envs, workers, kind


def measure(embodiment: str, demos: int | None, setup: str, shared: bool) -> dict:
    """PSS (MB) of the parent and its workers with every env warmed up, and the setup's facts."""
    if not shared:
        table_top._SHARED_MODELS = NeverShared()  # type: ignore[assignment]
    start = time.perf_counter()
    scenes, tasks, make_env = training_setup(embodiment, demos)
    n_envs, workers, kind = parse_setup(setup)
    venv = make_vec_env(make_env, n_envs, seed=0, workers=workers, worker_kind=kind)
    venv.env_method("warm_up")
    observations = venv.reset()
    seconds = time.perf_counter() - start
    pids = [os.getpid(), *(process.pid for process in getattr(venv, "processes", []))]
    memory = sum(pss_mb(pid) for pid in pids)
    digest = hashlib.sha256()
    for key in sorted(observations):
        digest.update(np.ascontiguousarray(observations[key]).tobytes())
    venv.close()
    model_mb = [mujoco.mj_sizeModel(scene.model) / 2**20 for scene in scenes.values()]
    return {
        "pss_mb": memory,
        "seconds": seconds,
        "objects": len(scenes),
        "tasks": len(tasks),
        "model_mb": float(np.mean(model_mb)),
        "observations": digest.hexdigest(),
    }


def run_child(args: argparse.Namespace, setup: str, shared: bool) -> dict:
    """:func:`measure` in a fresh interpreter (its JSON on the last line)."""
    command = [sys.executable, __file__, "--embodiment", args.embodiment, "--child", setup]
    command += ["--demos", str(args.demos)] if args.demos else []
    command += ["--shared"] if shared else []
    output = subprocess.run(command, check=True, capture_output=True, text=True).stdout
    return json.loads(output.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--embodiment", default="leap_ur5e")
    parser.add_argument(
        "--demos", type=int, default=None, help="train demonstrations (one per object)"
    )
    parser.add_argument("--setups", nargs="+", default=["4x2", "8x2"], metavar="NxW")
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)  # a setup
    parser.add_argument("--shared", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(measure(args.embodiment, args.demos, args.child, args.shared)))
        return

    header = (
        f"{'envs in workers':<16} {'per-scene MB':>12} {'shared MB':>10} {'ratio':>6} "
        f"{'start s':>8} {'shared s':>9}  same observations"
    )
    rows = []
    for setup in args.setups:
        baseline, shared = run_child(args, setup, False), run_child(args, setup, True)
        n_envs, workers, kind = parse_setup(setup)
        label = f"{n_envs} in {workers}" + (" threads" if kind == "threads" else "")
        rows.append(
            f"{label:<16} {baseline['pss_mb']:>12.0f} {shared['pss_mb']:>10.0f} "
            f"{baseline['pss_mb'] / shared['pss_mb']:>5.1f}x {baseline['seconds']:>8.1f} "
            f"{shared['seconds']:>9.1f}  "
            f"{'yes' if baseline['observations'] == shared['observations'] else 'NO'}"
        )
    print(
        f"{args.embodiment}: {shared['tasks']} training tasks on {shared['objects']} objects, "
        f"compiled scene model {shared['model_mb']:.0f} MB (mean, mj_sizeModel); "
        f"{os.cpu_count()} CPUs\n"
    )
    print("PSS of the parent and its workers, every env warmed up:")
    print(header)
    print("-" * len(header))
    print("\n".join(rows))


if __name__ == "__main__":
    main()
