"""Cells: one (embodiment, method, split, seed) evaluation, its resolved config and its run.

A cell loads the prepared human data of its embodiment without the augmented copies (the
test splits and the original train demonstrations do not depend on augmentation, which only
learned methods need: they prepare it from ``MethodContext.data_config``), picks the split's demonstrations
(all of them, or the budget's fixed subset), builds each object's scene once, and rolls the
method out on every demonstration (:func:`bench.eval.rollout.run_episode`), one episode
record per demonstration (:data:`bench.results.schema.COLUMNS`).
"""

from __future__ import annotations

import hashlib
import shutil
import sys
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from itertools import groupby
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from bench.embodiments import EMBODIMENTS
from bench.embodiments.calibration import load_calibration
from bench.errors import BenchError, DataFormatError
from bench.eval.contract import MethodContext, TrainingRecorder
from bench.eval.film import EpisodeRecording, film_file, save_film
from bench.eval.rollout import (
    Controller,
    EpisodeObserver,
    EpisodeResult,
    EvalConfig,
    failed_episode,
    run_episode,
    start_pose,
)
from bench.eval.selection import (  # noqa: F401 (SPLIT_SETS re-exported)
    SPLIT_SETS,
    SPLITS,
    BudgetConfig,
    select_demonstrations,
)
from bench.eval.task import build_task
from bench.fingerprint import code_fingerprint
from bench.harness.methods import make_controller, method_entry, method_origin, training_seed
from bench.human.demonstration import Demonstration
from bench.human.pipeline import DataConfig, PreparedData, data_settings, prepare_data
from bench.policies.ppo.training import result_settings
from bench.provenance import code_commit, machine, now_utc
from bench.results.schema import SCHEMA_VERSION
from bench.results.store import ResultsStore
from bench.retargeters.kinematics import RobotKinematics
from bench.scenes.table_top import Scene, SceneConfig, make_scene, scene_settings


class EmptyCellError(BenchError, ValueError):
    """A cell would evaluate zero episodes."""


@dataclass(frozen=True, kw_only=True)
class Cell:
    """What one cell evaluates."""

    embodiment: str
    method: str
    split: str
    seed: int


@dataclass(frozen=True, kw_only=True)
class Setup:
    """Everything a cell's numbers depend on besides the :class:`Cell` itself.

    Attributes:
        data, scene, eval, budget: The typed config groups.
        variant: ``default`` or the ablation's name.
        methods: Config of each method by name (what ``make_controller`` gets).
    """

    data: DataConfig = field(default_factory=DataConfig)
    scene: SceneConfig = field(default_factory=SceneConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    budget: BudgetConfig = field(default_factory=BudgetConfig)
    variant: str = "default"
    methods: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)


def cell_config(cell: Cell, setup: Setup) -> dict[str, Any]:
    """The resolved config of ``cell``: every value its numbers depend on (its store key's input).

    Raises:
        CalibrationError: the embodiment's palm calibration is missing or malformed.
    """
    spec = EMBODIMENTS.get(cell.embodiment)
    entry = method_entry(cell.method)
    method_config = dict(setup.methods.get(cell.method, {}))
    config = {
        "cell": asdict(cell),
        "embodiment_spec": repr(spec),
        # the palm correspondence of the wrist-tracking retargeters, part of the embodiment
        "calibration": load_calibration(spec).key(),
        "method_config": method_config,
        "method_origin": method_origin(cell.method),
        "data": data_settings(setup.data),
        "scene": scene_settings(setup.scene),
        "eval": asdict(setup.eval),
        "budget": {
            "name": setup.budget.name,
            "max_objects": setup.budget.max_objects,
            "max_per_object": setup.budget.max_per_object,
            # only this method's sizes, without the speed-only settings
            "training": result_settings(setup.budget.training.get(cell.method)),
        },
        "variant": setup.variant,
    }
    map_seed = training_seed(entry, method_config, cell.seed) if entry.needs_training_data else None
    if map_seed is not None:  # the seed a learned retargeter's map is trained with
        config["training_seed"] = map_seed
    return config


def _demo_seed(seed: int, demo_id: str) -> list[int]:
    return [seed, int(hashlib.sha256(demo_id.encode()).hexdigest()[:8], 16)]


def episode_record(
    cell: Cell, setup: Setup, key: str, demo: Demonstration, result: EpisodeResult
) -> dict[str, Any]:
    s, quality = result.score, result.quality
    return {
        "cell": key,
        "embodiment": cell.embodiment,
        "method": cell.method,
        "split": cell.split,
        "seed": cell.seed,
        "variant": setup.variant,
        "budget": setup.budget.name,
        "object": demo.object_name,
        "demo_id": demo.demo_id,
        "sr_grasp": s.sr_grasp,
        "sr_follow": s.sr_follow,
        "e_p": s.e_p,
        "e_r": s.e_r,
        "failure": s.failure,
        "message": result.message,
        "grasp_step": s.grasp_step,
        "end_step": result.end_step,
        "max_lift": s.max_lift,
        "method_failures": result.method_failures,
        "wall_s": result.wall_s,
        "target_penetration_steps": -1 if quality is None else quality.penetration_steps,
        "target_max_penetration": np.nan if quality is None else quality.max_penetration,
        "target_limit_violations": -1 if quality is None else quality.limit_violations,
        "target_roughness": np.nan if quality is None else quality.roughness,
        "commit": code_commit(),
        "machine": machine(),
        "created": "",  # stamped when the cell finishes
        "schema_version": SCHEMA_VERSION,
    }


@dataclass(frozen=True)
class ObjectRun:
    """What a cell's episodes on one object share: the scene, its kinematics, the method."""

    scene: Scene
    kinematics: RobotKinematics
    controller: Controller


def object_run(
    cell: Cell,
    setup: Setup,
    object_name: str,
    prepared: PreparedData,
    results_dir: Path | None = None,
) -> ObjectRun:
    """The scene of ``object_name`` for ``cell`` (its compiled model shared) and the cell's
    method built for it (``results_dir``: where a learned method records its training)."""
    scene = make_scene(cell.embodiment, object_name, config=setup.scene, share_model=True)
    kinematics = RobotKinematics(scene.model, scene.index, scene.spec)
    context = MethodContext(
        kinematics=kinematics,
        data=prepared,
        data_config=setup.data,
        seed=cell.seed,
        budget=asdict(setup.budget),
        scene_config=setup.scene,
        eval_config=setup.eval,
        variant=setup.variant,
        record_training=None
        if results_dir is None
        else training_recorder(cell, setup, results_dir),
    )
    controller = make_controller(cell.method, setup.methods.get(cell.method, {}), context)
    return ObjectRun(scene, kinematics, controller)


def training_recorder(cell: Cell, setup: Setup, results_dir: Path) -> TrainingRecorder:
    """The callback through which ``cell``'s learned method records its trainings in the store
    at ``results_dir`` (:func:`publish_training`)."""

    def record(values: Mapping[str, Any], run_dir: Path) -> None:
        publish_training(ResultsStore(results_dir), run_dir, training_record(cell, setup, values))

    return record


def training_record(cell: Cell, setup: Setup, values: Mapping[str, Any]) -> dict[str, Any]:
    """A training record (:data:`bench.results.schema.TRAINING_COLUMNS`): the run's ``values``
    (``TrainingSummary.record_values``; its provenance wins) over the cell's embodiment,
    variant, budget and seed and this code's provenance."""
    return {
        "embodiment": cell.embodiment,
        "variant": setup.variant,
        "budget": setup.budget.name,
        "seed": cell.seed,
        "commit": code_commit(),
        "fingerprint": code_fingerprint(),
        "machine": machine(),
        "created": now_utc(),
        "schema_version": SCHEMA_VERSION,
        **values,
    }


def publish_training(store: ResultsStore, run_dir: Path, record: Mapping[str, Any]) -> None:
    """Writes a run's training record and copies its curves (CSV, PNG) into ``store``.

    Runs are content-addressed (the key is ``run_dir``'s name), so a record already stored
    under the run's key describes this very training: it is kept (with its own commit and
    date), not rewritten by a later job that reuses the cached policy.
    """
    key = run_dir.name
    if store.has_training(key):
        return
    store.write_training(key, record)
    curves = store.curves_path(key)
    shutil.copyfile(run_dir / "curves.csv", curves)
    shutil.copyfile(run_dir / "curves.png", curves.with_suffix(".png"))


def evaluate_demonstration(
    cell: Cell,
    setup: Setup,
    run: ObjectRun,
    demo: Demonstration,
    observer: EpisodeObserver | None = None,
) -> EpisodeResult:
    """One episode of ``cell``: ``demo`` made a task on the run's scene, the object's start
    perturbed by the noise seeded with (cell seed, demo id), the method rolled out (and shown
    to ``observer``)."""
    rng = np.random.default_rng(_demo_seed(cell.seed, demo.demo_id))
    scene = run.scene
    try:
        task = build_task(demo, run.kinematics, scene.home, scale=scene.object_scale, dt=scene.dt)
    except DataFormatError as exc:
        return failed_episode("method_failure", -1, str(exc))
    pose = start_pose(task, scene, setup.eval, rng)
    return run_episode(run.controller, scene, task, setup.eval, pose, observer)


def run_cell(
    cell: Cell,
    setup: Setup,
    key: str,
    *,
    progress: bool = True,
    results_dir: Path | None = None,
    videos: int = 0,
    video_dir: Path | None = None,
) -> list[dict[str, Any]]:
    """Evaluates ``cell``; returns its episode records (``key`` is its store key).

    ``results_dir`` is the store a learned method records its training in. The first
    ``videos`` episodes are filmed into ``video_dir`` (:func:`bench.eval.film.save_film`;
    filming records the physics state and renders it afterwards: the numbers are the same).

    Raises:
        EmptyCellError: no demonstration to evaluate (a cell is never stored empty).
        BenchError: the data, an asset or the method's construction failed (the cell crashes;
            per-episode failures are records, not exceptions).
    """
    prepared = prepare_data(cell.embodiment, replace(setup.data, augment=False))
    demos = select_demonstrations(prepared.split(cell.split), setup.budget)
    subset = method_entry(cell.method).select_demonstrations
    if subset is not None:  # a method may evaluate a subset of its own (ViViDex-SP)
        demos = subset(demos, asdict(setup.budget))
    if not demos:
        raise EmptyCellError(
            f"{cell.embodiment} {cell.split}: no demonstration to evaluate "
            f"({len(prepared.split(cell.split))} in the split before the budget's selection; "
            f"data source {setup.data.source!r}, object set {setup.data.objects!r}). Check the "
            "data folder, the object set (objects=...), data.filter and data.split, or "
            "budget.max_objects / max_per_object."
        )
    rows: list[dict[str, Any]] = []
    bar = tqdm(
        total=len(demos),
        desc=f"{cell.embodiment} {cell.method} {cell.split} seed {cell.seed}",
        unit="episode",
        file=sys.stderr,
        disable=not progress,
    )
    name = f"{cell.embodiment}_{cell.method}_{cell.split}_seed{cell.seed}"
    for object_name, group in groupby(demos, key=lambda d: d.object_name):
        run = object_run(cell, setup, object_name, prepared, results_dir)
        for demo in group:
            bar.set_postfix_str(object_name)
            recording = EpisodeRecording() if video_dir and len(rows) < videos else None
            result = evaluate_demonstration(cell, setup, run, demo, recording)
            if recording is not None and video_dir is not None:
                label = f"{cell.method} on {cell.embodiment}, {demo.demo_id}"
                save_film(recording, result.score, label, film_file(video_dir, name, demo.demo_id))
            rows.append(episode_record(cell, setup, key, demo, result))
            bar.update()
    bar.close()
    created = now_utc()
    for row in rows:
        row["created"] = created
    return rows
