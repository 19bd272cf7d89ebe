"""Throughput of DexH2R's training environment and of PPO end to end, against raw physics.

Measured in one run on one embodiment, on the same tasks (train demonstrations with their
Position primitives), all with zero residual actions except the rollout and PPO rows:

- compute loop: a loop of small numpy products that stays in a core's cache, in one process
  and in two at once: how far the machine's two cores scale on their own (a shared VM's
  second core can be much less than a core);
- raw physics: ``mj_step`` × substeps on the scene's model, with the servo targets of the
  environment's steps replayed (no observation, reward or bookkeeping);
- single env: ``ResidualEnv.step`` in this process (DummyVecEnv of 1);
- independent copies: 2 forked copies of the single env stepping on their own (no pipes, no
  waiting for each other);
- round trip: the time of a tiny request to a worker process and its answer (``get_attr``),
  back to back and after both sides slept 5 ms: the wake-ups and pipe transfers that a
  lockstep step pays on top of stepping (without pickling its actions and answers);
- vectorised: n envs in w ``fork`` worker processes on the 2 cores (``make_vec_env``; each
  worker steps its group of envs in turn, and the workers wait for each other every step, so
  a batch takes as long as its slowest group, whose cost varies with contact): 2 in 2, 4 in 4
  (one env per process, as ``SubprocVecEnv``), 4 in 2, 8 in 2 and 16 in 2; and n envs in this
  process on w threads (``worker_kind="threads"``: a free thread takes the next env to step,
  MuJoCo releasing the GIL in ``mj_step``): 2 on 2, 4 on 2 and 8 on 2;
- one core: the same n envs (same seeds, so the same tasks and states) in one worker process,
  stepped one after the other, for n = 2, 4, 8, 16. Each vectorised measure is given against
  the single env and against these, which have its envs and work but one core: the second
  ratio is the workers' own speed-up, without what the env count alone costs (the envs'
  data leaving the core's cache, their mix of tasks);
- rollouts: ``collection="workers"``'s collection alone (:func:`collect_group` in every
  worker, an untrained cpu-budget policy in each, no per-step waiting), 4 and 8 envs in 2
  workers and in 1 (the same envs, steps and noise), and the single env's rollout (the same
  env and its policy, in 1 worker): a rollout step includes the policy's pass, so its
  baselines are these, not the single env;
- PPO: ``train_ppo`` at the cpu budget's settings (4 envs), env steps per second of wall time
  from the start (scene builds and each task's first reference rollout included), in a child
  process per run, the setups taking turns ``--ppo-rounds`` times: libgomp's default wait
  policy (idle OpenMP threads spin a while before they sleep; OMP_WAIT_POLICY unset, and the
  child loads torch before bench) with 4 workers; ``OMP_WAIT_POLICY=PASSIVE`` (what importing
  bench sets) with 4 workers; PASSIVE with 2 workers; PASSIVE with 2 threads; and PASSIVE
  with 2 workers collecting (``collection="workers"``). Every run of a collection must train
  the same policy (the sha256 of its weights is compared).

Every env is warmed up first (:meth:`ResidualEnv.warm_up`: scenes and reference rollouts).
The env measures take turns in ``--rounds`` rounds of ``--steps / --rounds`` steps each (the
raw replay right after the single-env block it replays), so a slow spell of a shared machine
hits every measure; each ratio is taken within a round, and the table gives the median rate,
the median ratio and the range of the per-round ratios.

Targets (issue "DexH2R"): vectorised ≥ 1.8× single (both ratios shown; for the rollouts,
the single env's rollout and the same envs' in 1 worker); env overhead ≤ 15 %
over raw physics (single env steps/s ≥ 0.85 × raw). Usage::

    python benchmarks/train_speed.py [--embodiment leap_ur5e] [--steps 2000] [--rounds 3]
        [--ppo-steps 4096] [--ppo-rounds 2 (0: no PPO measures)]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import pickle
import subprocess
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from dataclasses import replace
from functools import partial
from pathlib import Path
from typing import Any, Final

import mujoco
import numpy as np
from omegaconf import OmegaConf
from stable_baselines3.common.vec_env import VecEnv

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
from bench.policies.dexh2r.env import ResidualEnv  # noqa: E402
from bench.policies.dexh2r.networks import DexH2RExtractor  # noqa: E402
from bench.policies.ppo.normalizer import ObservationNormalizer  # noqa: E402
from bench.policies.ppo.storage import parameter_digest  # noqa: E402
from bench.policies.ppo.training import make_vec_env, new_model, normalized_env, train_ppo  # noqa: E402
from bench.policies.ppo.vec_env import GroupedSubprocVecEnv  # noqa: E402
from bench.policies.ppo.worker_rollouts import collect_group  # noqa: E402
from bench.scenes.table_top import Scene, SceneConfig, make_scene  # noqa: E402

VECTORISED: Final = (
    (2, 2, "processes"),
    (4, 4, "processes"),
    (4, 2, "processes"),
    (8, 2, "processes"),
    (16, 2, "processes"),
    (2, 2, "threads"),
    (4, 2, "threads"),
    (8, 2, "threads"),
)
"""The vectorised measures: (environments, workers, ``PPOConfig.worker_kind``)."""

ONE_CORE: Final = (2, 4, 8, 16)
"""Env counts also stepped by one worker process, one env after the other (one core), with
the seeds, hence the tasks and states, of the vectorised measures of as many envs."""

PPO_SETUPS: Final = {
    "libgomp default wait, 4 envs in 4 workers": (None, 4, "processes", "lockstep"),
    "OMP_WAIT_POLICY=PASSIVE, 4 envs in 4 workers": ("PASSIVE", 4, "processes", "lockstep"),
    "OMP_WAIT_POLICY=PASSIVE, 4 envs in 2 workers": ("PASSIVE", 2, "processes", "lockstep"),
    "OMP_WAIT_POLICY=PASSIVE, 4 envs on 2 threads": ("PASSIVE", 2, "threads", "lockstep"),
    "PASSIVE, 4 envs in 2 workers, collection=workers": ("PASSIVE", 2, "processes", "workers"),
}
"""The PPO measures: label -> (OMP_WAIT_POLICY, None: unset; workers; worker kind;
collection)."""

ROLLOUTS: Final = (4, 8)
"""Env counts of the rollout measures (``collection="workers"``), in 2 workers and in 1."""

ROUND_TRIPS: Final = 200
"""Requests per round-trip measure."""

SINGLE_ROLLOUT: Final = "rollouts 1 in 1"
"""The single env's rollout measure: the single env's seed and task, its policy in 1 worker."""

CHILD: Final = (
    "import runpy, sys, torch; sys.argv = sys.argv[1:]; "
    "runpy.run_path(sys.argv[0], run_name='__main__')"
)
"""``python -c`` code that runs this script with torch loaded first, so that libgomp sees the
child's own OMP_WAIT_POLICY (bench, imported first, would set PASSIVE where it is unset)."""


Replay = list[tuple[str, tuple[np.ndarray, np.ndarray], np.ndarray]]
"""Per env step: the object's name, the start state (qpos, qvel) and the servo targets."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--embodiment", default="leap_ur5e")
    parser.add_argument("--demos", type=int, default=16)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--ppo-steps", type=int, default=4096)
    parser.add_argument("--rounds", type=int, default=3, help="turns of every env measure")
    parser.add_argument(
        "--ppo-rounds", type=int, default=2, help="turns of each PPO setup (0: none)"
    )
    parser.add_argument("--ppo-only", type=int, default=0, help=argparse.SUPPRESS)  # workers
    parser.add_argument("--ppo-kind", default="processes", help=argparse.SUPPRESS)
    parser.add_argument("--ppo-collection", default="lockstep", help=argparse.SUPPRESS)
    args = parser.parse_args()

    if args.ppo_only:  # a child of ppo_rate: its rate on the last line
        scenes, _, make_env = training_setup(args.embodiment, args.demos)
        rate = ppo_steps_per_s(
            scenes, make_env, args.ppo_steps, args.ppo_only, args.ppo_kind, args.ppo_collection
        )
        print(*rate)
        return
    # PPO first, in child processes, while this one holds no data
    ppo: dict[str, list[float]] = {label: [] for label in PPO_SETUPS}
    digests: dict[str, set[str]] = {}  # collection -> the trained weights' digests
    for _ in range(args.ppo_rounds):
        for label, (policy, workers, kind, collection) in PPO_SETUPS.items():
            rate, digest = ppo_rate(args, policy, workers, kind, collection)
            ppo[label].append(rate)
            digests.setdefault(collection, set()).add(digest)

    scenes, tasks, make_env = training_setup(args.embodiment, args.demos)
    env = make_env(0)
    env.warm_up()  # every task's scene and reference rollout, outside the timed loops
    env.reset()
    zero = np.zeros(env.action_space.shape)
    venvs: dict[str, VecEnv] = {
        str((n, w, kind)): make_vec_env(make_env, n, 0, w, kind) for n, w, kind in VECTORISED
    }
    venvs |= {f"one core {n}": make_vec_env(make_env, n, 0, 1) for n in ONE_CORE}
    venvs |= {
        f"rollouts {n} in {w}": make_vec_env(make_env, n, 0, w, in_workers=True)
        for n in ROLLOUTS
        for w in (2, 1)
    }
    venvs[SINGLE_ROLLOUT] = make_vec_env(make_env, 1, 0, 1, in_workers=True)
    policy_bytes, normalize = untrained_policy(venvs[f"rollouts {ROLLOUTS[0]} in 2"], scenes)
    for venv in venvs.values():
        venv.env_method("warm_up")
        venv.reset()
        for _ in range(20):
            venv.step(np.zeros((venv.num_envs, *env.action_space.shape)))

    # the measures take turns, round after round, so that a slow spell of a shared machine
    # hits all of them; the ratios are taken within each round
    per_round = max(1, args.steps // args.rounds)
    names = ("kernel 1", "kernel 2", "raw", "single", "independent", *venvs)
    rates: dict[str, list[float]] = {name: [] for name in names}
    for round_index in range(args.rounds):
        single, replay = single_env_rate(env, zero, per_round)
        rates["single"].append(single)
        rates["raw"].append(raw_physics_rate(scenes, replay))
        rates["independent"].append(independent_rate(env, zero, per_round))
        rates["kernel 1"].append(kernel_rate())
        rates["kernel 2"].append(forked_total(kernel_rate, 2))
        for name, venv in venvs.items():
            if name.startswith("rollouts"):
                assert isinstance(venv, GroupedSubprocVecEnv)
                first_step = round_index * per_round  # the same noise in 1 and in 2 workers
                rate = rollout_rate(venv, policy_bytes, normalize, per_round, first_step)
            else:
                rate = vectorised_rate(venv, per_round)
            rates[name].append(rate)
    round_trips = {pause: round_trip_us(venvs["one core 2"], pause) for pause in (0.0, 0.005)}
    for venv in venvs.values():
        venv.close()

    print(
        f"\n{args.embodiment}, {len(tasks)} tasks, {len(CATALOG)} catalog objects, "
        f"{args.rounds} rounds of {per_round} steps per measure"
    )
    column = f"{'ratio':>7}{'ratio range':>12}  {'baseline':<28}"
    print(f"{'measure':<48}{'steps/s':>9}{column}{column}")
    vectorised = "; target >= 1.8"
    rows: list[tuple[str, str, list[tuple[str, str]]]] = [
        ("compute loop, 1 process (iterations/s)", "kernel 1", [("kernel 1", "")]),
        ("compute loop, 2 processes at once", "kernel 2", [("kernel 1", "; the cores' bound")]),
        ("raw physics (mj_step x substeps)", "raw", [("raw", "")]),
        ("single env (ResidualEnv.step)", "single", [("raw", "; target >= 0.85")]),
        ("2 env copies in 2 processes, no lockstep", "independent", [("single", "")]),
        *(
            (f"{n} envs in 1 process (one core)", f"one core {n}", [("single", "")])
            for n in ONE_CORE
        ),
        *(
            (
                f"vectorised, {n} envs {'in' if kind == 'processes' else 'on'} {w} {kind}",
                str((n, w, kind)),
                [("single", vectorised)]
                + ([(f"one core {n}", vectorised)] if n in ONE_CORE else []),
            )
            for n, w, kind in VECTORISED
        ),
        ("rollouts, single env in 1 worker, policy in it", SINGLE_ROLLOUT, [("single", "")]),
        *(
            row
            for n in ROLLOUTS
            for row in (
                (
                    f"rollouts, {n} envs in 1 worker, policy in it",
                    f"rollouts {n} in 1",
                    [("single", "")],
                ),
                (
                    f"rollouts, {n} envs in 2 workers, policy in them",
                    f"rollouts {n} in 2",
                    [(SINGLE_ROLLOUT, vectorised), (f"rollouts {n} in 1", vectorised)],
                ),
            )
        ),
    ]
    for label, name, baselines in rows:
        columns = (ratio_columns(rates, name, base, target) for base, target in baselines)
        print(f"{label:<48}{np.median(rates[name]):>9.0f}" + "".join(columns))
    print(
        f"round trip to a worker (get_attr): {round_trips[0.0]:.0f} us back to back, "
        f"{round_trips[0.005]:.0f} us after 5 ms asleep (medians of {ROUND_TRIPS})"
    )
    if not args.ppo_rounds:
        return
    single = float(np.median(rates["single"]))
    baseline = np.array(next(iter(ppo.values())))
    print(f"PPO end to end, startup included (cpu budget; --ppo-steps {args.ppo_steps}):")
    for label, runs in ppo.items():
        ratios = np.array(runs) / baseline
        print(
            f"  {label:<46}{np.median(runs):>9.0f}{np.median(ratios):>7.2f}"
            f"{f'{ratios.min():.2f}-{ratios.max():.2f}':>14}  the first "
            f"({np.median(runs) / single:.2f} x single env)"
        )
    for collection, found in digests.items():
        same = "yes" if len(found) == 1 else f"no: {len(found)} different"
        print(f"  the same policy from every {collection} run (sha256 of its weights): {same}")


def extractor_kwargs(scenes: dict[str, Scene]) -> dict[str, Any]:
    """DexH2R's policy arguments: its features extractor, with the catalog's clouds."""
    return {
        "features_extractor_class": DexH2RExtractor,
        "features_extractor_kwargs": {
            "point_clouds": shape_clouds(next(iter(scenes.values())).object_scale)
        },
    }


def cpu_training() -> DexH2RTraining:
    """The cpu budget's DexH2R training settings."""
    cpu = OmegaConf.load(CONF_DIR / "budget" / "cpu.yaml").training.dexh2r
    return dataclass_from_cfg(DexH2RTraining, cpu, "budget.training.dexh2r")


def untrained_policy(venv: VecEnv, scenes: dict[str, Scene]) -> tuple[bytes, ObservationNormalizer]:
    """A fresh cpu-budget policy on ``venv``, pickled, and its (initial) normaliser: what a
    training's first ``collection="workers"`` rollout sends to the workers."""
    config = cpu_training()
    env = normalized_env(venv, config)
    model = new_model(env, config, seed=0, policy_kwargs=extractor_kwargs(scenes))
    return pickle.dumps(model.policy), ObservationNormalizer.from_vec_normalize(env)


def rollout_rate(
    venv: GroupedSubprocVecEnv,
    policy_bytes: bytes,
    normalize: ObservationNormalizer,
    steps: int,
    first_step: int,
) -> float:
    """Env steps/s of one rollout of about ``steps`` env steps collected by ``venv``'s workers
    (:func:`~bench.policies.ppo.worker_rollouts.collect_group`), the answers' transfer included."""
    n_steps = max(1, steps // venv.num_envs)
    start = time.perf_counter()
    venv.run_in_workers(collect_group, policy_bytes, normalize, n_steps, 0, first_step)
    return venv.num_envs * n_steps / (time.perf_counter() - start)


def ratio_columns(rates: dict[str, list[float]], name: str, base: str, note: str) -> str:
    """Median and range of the per-round ratios ``rates[name] / rates[base]``, then ``base``
    and ``note`` (its target), padded to one column of the table."""
    ratios = np.array(rates[name]) / np.array(rates[base])
    spread = f"{ratios.min():.2f}-{ratios.max():.2f}"
    return f"{np.median(ratios):>7.2f}{spread:>12}  {f'{base}{note}':<28}"


def training_setup(
    embodiment: str, num_demos: int | None, scene_config: SceneConfig | None = None
) -> tuple[dict[str, Scene], list, partial[ResidualEnv]]:
    """``num_demos`` train demonstrations (a fixed draw; None: the first of each object):
    their scenes (``scene_config``, default the benchmark's), tasks and env factory."""
    scene_config = scene_config or SceneConfig()
    demos = list(prepare_data(embodiment, DataConfig()).train)
    if num_demos is None:
        demos = list({d.object_name: d for d in reversed(demos)}.values())
    else:
        rng = np.random.default_rng(0)
        demos = [demos[i] for i in sorted(rng.choice(len(demos), num_demos, replace=False))]
    scenes = {
        n: make_scene(embodiment, n, config=scene_config, share_model=True)
        for n in sorted({d.object_name for d in demos})
    }
    tasks, _ = training_tasks(demos, scenes)
    make_env = partial(
        _make_env,
        embodiment=embodiment,
        tasks=tasks,
        config=DexH2RConfig().residual(),
        scene_config=scene_config,
        eval_config=EvalConfig(),
    )
    return scenes, tasks, make_env


def ppo_steps_per_s(
    scenes: dict[str, Scene],
    make_env: partial[ResidualEnv],
    steps: int,
    workers: int,
    worker_kind: str,
    collection: str,
) -> tuple[float, str]:
    """Env steps/s of ``train_ppo`` for ``steps`` steps at the cpu budget's settings on
    ``workers`` processes or threads, collecting with ``collection``, and the sha256 of the
    trained weights. PPO rounds ``steps`` up to whole rollouts of n_steps × n_envs; the rate
    counts the steps it ran."""
    training = replace(
        cpu_training(),
        total_steps=steps,
        checkpoint_every=10**6,
        workers=workers,
        worker_kind=worker_kind,
        collection=collection,
    )
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        summary = train_ppo(
            Path(folder),
            make_env,
            training,
            seed=0,
            policy_kwargs=extractor_kwargs(scenes),
            title="ppo",
            progress=False,
        )
        rate = summary.env_steps / (time.perf_counter() - start)
        return rate, parameter_digest(Path(folder) / "policy.pt")


def ppo_rate(
    args: argparse.Namespace,
    wait_policy: str | None,
    workers: int,
    worker_kind: str,
    collection: str,
) -> tuple[float, str]:
    """:func:`ppo_steps_per_s` in a child process whose OMP_WAIT_POLICY is ``wait_policy``."""
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    if wait_policy is not None:
        env["OMP_WAIT_POLICY"] = wait_policy
    command = [sys.executable, "-c", CHILD, __file__, "--ppo-only", str(workers)]
    command += ["--ppo-kind", worker_kind, "--ppo-collection", collection]
    command += ["--embodiment", args.embodiment, "--demos", str(args.demos)]
    command += ["--ppo-steps", str(args.ppo_steps)]
    child = subprocess.run(command, env=env, capture_output=True, text=True, check=True)
    rate, digest = child.stdout.split()[-2:]
    return float(rate), digest


def single_env_rate(env: ResidualEnv, action: np.ndarray, steps: int) -> tuple[float, Replay]:
    """Steps/s of ``env.step(action)`` in this process, and the steps for
    :func:`raw_physics_rate`."""
    replay = []
    start = time.perf_counter()
    for _ in range(steps):
        episode = env._episode
        before = (episode.scene.data.qpos.copy(), episode.scene.data.qvel.copy())
        _, _, terminated, truncated, _ = env.step(action)
        replay.append((episode.scene.object_name, before, episode.targets.copy()))
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start), replay


def raw_physics_rate(scenes: dict[str, Scene], replay: Replay) -> float:
    """Steps/s of the staged ``mj_step`` calls alone, from the same states and targets, on
    ``scenes`` (copies of the env's, so that its episodes are left as they are)."""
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
    return len(replay) / elapsed


def forked_total(work: Callable[[int], float], copies: int) -> float:
    """The sum of ``work(i)`` for i < ``copies``, run at once in forked processes."""
    context = mp.get_context("fork")
    queue = context.Queue()
    processes = [context.Process(target=lambda i=i: queue.put(work(i))) for i in range(copies)]
    for process in processes:
        process.start()
    total = sum(queue.get() for _ in processes)
    for process in processes:
        process.join()
    return total


def independent_rate(env: ResidualEnv, action: np.ndarray, steps: int, copies: int = 2) -> float:
    """Summed steps/s of ``copies`` forked copies of ``env``, each reset with its own seed and
    stepped ``steps`` times on its own: no pipes and no waiting for each other."""

    def run(seed: int) -> float:
        env.reset(seed=seed)
        return single_env_rate(env, action, steps)[0]

    return forked_total(run, copies)


def kernel_rate(_: int = 0, seconds: float = 1.0) -> float:
    """Iterations/s of a compute loop that stays in a core's cache (8 × 8 products in numpy,
    no MuJoCo): what one core does alone, or each of two at once."""
    matrix = np.full((8, 8), 0.1)
    iterations = 0
    start = time.perf_counter()
    while time.perf_counter() - start < seconds:
        for _ in range(100):
            matrix = np.tanh(matrix @ matrix)
        iterations += 100
    return iterations / (time.perf_counter() - start)


def round_trip_us(venv: VecEnv, pause: float) -> float:
    """Median µs of ``ROUND_TRIPS`` tiny requests to ``venv``'s first worker (``get_attr``),
    each after both processes slept ``pause`` s."""
    times = []
    for _ in range(ROUND_TRIPS):
        time.sleep(pause)
        start = time.perf_counter()
        venv.get_attr("render_mode", indices=[0])
        times.append(time.perf_counter() - start)
    return float(np.median(times)) * 1e6


def vectorised_rate(venv: VecEnv, steps: int) -> float:
    """Env steps/s of ``venv`` (lockstep workers, zero actions), about ``steps`` in all."""
    batches = max(1, steps // venv.num_envs)
    actions = np.zeros((venv.num_envs, *venv.action_space.shape))
    start = time.perf_counter()
    for _ in range(batches):
        venv.step(actions)
    return venv.num_envs * batches / (time.perf_counter() - start)


if __name__ == "__main__":
    main()
