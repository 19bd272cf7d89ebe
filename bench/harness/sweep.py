"""Hydra callback of the sweeps: names checked before any job starts, a summary at the end.

``on_multirun_start`` collects every value a sweep gives to ``method``, ``split``,
``embodiment`` and ``embodiment.name`` (from the command line and the sweep file's
``hydra.sweeper.params``) and rejects an unknown one before the launcher starts a single job. ``on_multirun_end``
reads the ``status.json`` each job of this sweep wrote and prints one summary of all cells, failed
and unavailable ones listed; it exits with status 1 when any cell failed (the jobs themselves
finish normally, so one bad cell never stops the sweep). Sweeps started in the same second
share a sweep directory, so each sweep gives its jobs an id (``BENCH_SWEEP_ID`` in their
environment, written into their ``status.json``) and summarises only its own.
"""

from __future__ import annotations

import json
import os
import sys
import time
import uuid
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.global_hydra import GlobalHydra
from hydra.core.override_parser.overrides_parser import OverridesParser
from hydra.experimental.callback import Callback
from omegaconf import DictConfig, OmegaConf

from bench.embodiments import EMBODIMENTS
from bench.errors import BenchError
from bench.harness.cells import cell_config
from bench.harness.job import (
    SWEEP_ID_VARIABLE,
    combined_table,
    estimate_seconds,
    plan_cells,
    recorded_cell_seconds,
    resolve_splits,
    results_root,
    setup_from_cfg,
    summarize_sweep,
    sweep_progress,
)
from bench.harness.methods import resolve_methods
from bench.results.store import ResultsStore, cell_key


def sweep_values(config: DictConfig, key: str) -> list[Any]:
    """Every value ``key`` takes in the sweep (command line and sweeper params), or its config value."""
    params = config.hydra.sweeper.get("params") or {}
    if isinstance(params, DictConfig):
        params = OmegaConf.to_container(params, resolve=False)
    texts = [*config.hydra.overrides.task, *(f"{k}={v}" for k, v in params.items())]
    values: list[Any] = []
    for override in OverridesParser.create().parse_overrides(texts):
        if override.get_key_element().lstrip("+~") != key:
            continue
        if override.is_sweep_override():
            values += list(override.sweep_iterator())
        else:
            values.append(override.value())
    if values:
        return values
    node = OmegaConf.select(config, key)
    return [OmegaConf.to_container(node) if isinstance(node, DictConfig) else node]


class SweepCallback(Callback):
    """Validates a sweep's names up front and prints its summary at the end.

    ``composed`` turns true once Hydra has composed the config of a run or sweep (it calls
    ``on_run_start`` or ``on_multirun_start`` then), so :func:`bench.cli.main` can tell a
    config Hydra rejected from a job that failed.
    """

    composed = False

    def on_run_start(self, config: DictConfig, **kwargs: Any) -> None:
        SweepCallback.composed = True

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        SweepCallback.composed = True
        os.environ[SWEEP_ID_VARIABLE] = uuid.uuid4().hex  # inherited by the launcher's jobs
        try:
            for value in sweep_values(config, "method"):
                resolve_methods(value)
            for value in sweep_values(config, "split"):
                resolve_splits(value)
            for value in sweep_values(config, "embodiment.name"):
                EMBODIMENTS.get(str(value))
            for value in sweep_values(config, "embodiment"):  # the group's options
                if isinstance(value, str):
                    EMBODIMENTS.get(value)
            plan = plan_sweep(config)
        except BenchError as exc:
            # Hydra turns a callback's exception into a warning and goes on; SystemExit stops it.
            print(f"error: {exc}", file=sys.stderr, flush=True)
            sys.exit(2)
        print(plan.text(), flush=True)
        write_plan(config.hydra.sweep.dir, plan)

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        statuses = sweep_statuses(config.hydra.sweep.dir)
        table = combined_table(statuses)
        if table:
            print(table, flush=True)
        print(summarize_sweep(statuses), flush=True)
        if any(c["status"] == "failed" for s in statuses for c in s["cells"]):
            sys.exit(1)


@dataclass(frozen=True)
class SweepPlan:
    """What a sweep will do, found before its first job starts (:func:`plan_sweep`)."""

    jobs: int
    cells: int
    stored: int
    estimate_s: float
    unestimated: int

    def text(self) -> str:
        to_compute = self.cells - self.stored
        estimated = to_compute - self.unestimated
        estimate = (
            f"about {self.estimate_s / 60:.1f} min of evaluation for {estimated} of them from the "
            "cell times recorded in the store (training not included)"
            if estimated
            else "no recorded cell times to estimate from"
        )
        if estimated and self.unestimated:
            estimate += f" ({self.unestimated} with no recorded time)"
        return (
            f"sweep plan: {self.jobs} job(s), {self.cells} cells: {self.stored} in the store, "
            f"{to_compute} to compute; {estimate}"
        )


def job_configs(config: DictConfig) -> list[DictConfig]:
    """The config of every job of the sweep, composed as the basic sweeper composes them
    (its parameters, then the command line's overrides, expanded to their product)."""
    params = config.hydra.sweeper.get("params") or {}
    if isinstance(params, DictConfig):
        params = OmegaConf.to_container(params, resolve=False)
    texts = [*(f"{k}={v}" for k, v in params.items()), *config.hydra.overrides.task]
    overrides = OverridesParser.create().parse_overrides(texts)
    loader = GlobalHydra.instance().config_loader()
    return [
        loader.load_sweep_config(config, list(job))
        for batch in BasicSweeper.split_arguments(overrides, None)
        for job in batch
    ]


def plan_sweep(config: DictConfig) -> SweepPlan:
    """Every job's cells checked as a single job checks them (ConfigError, UnknownNameError,
    CalibrationError: before any job starts), counted against the store, and estimated.

    Raises:
        BenchError: a job's config is invalid; the message names the job's overrides.
    """
    cells, stored, missing = 0, 0, []
    recorded: dict[str, dict] = {}
    jobs = job_configs(config)
    for composed in jobs:
        overrides = " ".join(composed.hydra.overrides.task)
        job = OmegaConf.masked_copy(composed, [k for k in composed if k != "hydra"])
        try:
            planned = plan_cells(job)
            setup = setup_from_cfg(job)
        except BenchError as exc:
            raise type(exc)(f"{exc} (job: {overrides})") from exc
        root = results_root(job.results_dir)
        store = ResultsStore(root)
        if str(root) not in recorded:
            recorded[str(root)] = recorded_cell_seconds(store)
        for cell in planned:
            cells += 1
            if not job.recompute and store.cell_path(cell_key(cell_config(cell, setup))).is_file():
                stored += 1
            else:
                missing.append((str(root), cell))
    seconds, unknown = 0.0, 0
    for root, cell in missing:
        value, lacking = estimate_seconds([cell], recorded[root])
        seconds, unknown = seconds + value, unknown + lacking
    return SweepPlan(len(jobs), cells, stored, seconds, unknown)


def plan_path(sweep_dir: str | os.PathLike[str]) -> Path:
    """``<sweep dir>/sweep_plan.<sweep id>.json``: the plan the jobs' progress lines read."""
    return Path(sweep_dir) / f"sweep_plan.{os.environ.get(SWEEP_ID_VARIABLE)}.json"


def write_plan(sweep_dir: str | os.PathLike[str], plan: SweepPlan) -> None:
    path = plan_path(sweep_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({**asdict(plan), "started": time.time()}))


def progress_line(sweep_dir: str | os.PathLike[str]) -> str:
    """The sweep's progress so far (:func:`~bench.harness.job.sweep_progress`), for a job that
    just finished; empty when the sweep has no plan (started by an older bench)."""
    path = plan_path(sweep_dir)
    if not path.is_file():
        return ""
    plan = json.loads(path.read_text())
    to_compute = plan["cells"] - plan["stored"]
    return sweep_progress(sweep_statuses(sweep_dir), plan["cells"], to_compute, plan["started"])


def sweep_statuses(sweep_dir: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """The ``status.json`` of every job of this process's sweep under ``sweep_dir``."""
    sweep_id = os.environ.get(SWEEP_ID_VARIABLE)
    return [
        status
        for p in sorted(Path(sweep_dir).rglob("status.json"))
        if (status := json.loads(p.read_text())).get("sweep_id") == sweep_id
    ]


def sweep_summary(sweep_dir: str | os.PathLike[str]) -> str:
    """The summary of this process's sweep so far (:func:`summarize_sweep`)."""
    return summarize_sweep(sweep_statuses(sweep_dir))
