"""One ``python -m bench`` job: plan its cells, reuse finished ones, run the rest, summarise.

A job evaluates one embodiment on the cells method × split (× its seed). Every name is
checked before any cell starts. A cell already in the results store is read back, not
recomputed; a crashing cell is recorded with its traceback and the job goes on.
"""

from __future__ import annotations

import json
import logging
import os
import time
import traceback
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import pandas as pd
from omegaconf import DictConfig, OmegaConf

from bench.config import ConfigError, dataclass_from_cfg, expand_selection
from bench.embodiments import EMBODIMENTS
from bench.embodiments.calibration import (
    PalmCorrespondence,
    calibration_path,
    load_calibration,
    save_calibration,
)
from bench.embodiments.config import embodiment_from_cfg
from bench.embodiments.spec import EmbodimentSpec
from bench.errors import BenchError, DataFormatError
from bench.eval.calibration import fit_calibration
from bench.eval.rollout import EvalConfig
from bench.fingerprint import code_fingerprint
from bench.harness.cells import SPLIT_SETS, SPLITS, BudgetConfig, Cell, Setup, cell_config, run_cell
from bench.harness.logger import logger_config
from bench.harness.methods import (
    METHOD_SETS,
    check_method_options,
    known_methods,
    method_configs,
    resolve_methods,
)
from bench.human.pipeline import DataConfig, data_from_cfg, prepare_data
from bench.paths import CONF_DIR, REPO_ROOT, file_lock
from bench.provenance import code_commit, now_utc
from bench.results.stats import metric_means
from bench.results.store import ResultsStore, cell_key
from bench.scenes.table_top import SceneConfig

log = logging.getLogger(__name__)

CellStatus = Literal["computed", "reused", "failed", "not_run"]
INTERRUPTED_EXIT = 130
"""Exit status of a job or sweep ended by Ctrl-C (128 + SIGINT), after its summary."""


def resolve_splits(selection: str | list[str]) -> tuple[str, ...]:
    """Split names of ``selection`` (a split, ``test``, or a list).

    Raises:
        ConfigError: an unknown split; the message lists the valid ones.
    """
    valid = ", ".join([*SPLITS, *SPLIT_SETS])
    return expand_selection(
        selection,
        SPLIT_SETS,
        SPLITS,
        lambda item: ConfigError(f"Unknown split '{item}'. Valid splits: {valid}."),
    )


def _plain(node: Any) -> Any:
    return OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node


def compose_job(overrides: list[str]) -> DictConfig:
    """The job config ``python -m bench <overrides>`` would run (Hydra's compose API).

    Raises:
        hydra.errors.HydraException: an override Hydra cannot apply (its own message).
    """
    from hydra import compose, initialize_config_dir

    with initialize_config_dir(str(CONF_DIR), version_base=None):
        return compose("config", overrides=list(overrides))


def setup_from_cfg(cfg: DictConfig) -> Setup:
    """The typed :class:`Setup` of a job config; ConfigError on bad keys or values."""
    return Setup(
        data=data_from_cfg(cfg.data, cfg.get("objects")),
        scene=dataclass_from_cfg(SceneConfig, cfg.scene, "scene"),
        eval=dataclass_from_cfg(EvalConfig, cfg.eval, "eval"),
        budget=dataclass_from_cfg(BudgetConfig, cfg.budget, "budget"),
        variant=str(cfg.variant),
        methods=method_configs(_plain(cfg.get("methods", {})) or {}),
    )


TOP_LEVEL_KEYS = (
    "embodiment",
    "data",
    "objects",
    "scene",
    "eval",
    "budget",
    "logger",
    "methods",
    "variant",
    "method",
    "split",
    "seed",
    "sweep_name",
    "results_dir",
    "recompute",
    "strict",
    "videos",
)
"""The keys of a job config (``conf/config.yaml``); ``+sweep`` and ``+ablation`` set some of them."""


def check_top_level(cfg: DictConfig) -> None:
    """Rejects unknown top-level keys (``+foo=bar``) and ill-typed job keys.

    Raises:
        ConfigError: naming the key, its value and what is valid.
    """
    unknown = sorted(set(cfg.keys()) - set(TOP_LEVEL_KEYS))
    if unknown:
        raise ConfigError(
            f"Unknown config key(s) {', '.join(unknown)} (a typo, or a +key= override?). "
            f"Valid top-level keys: {', '.join(TOP_LEVEL_KEYS)}; +sweep=..., +ablation=... and "
            "+methods.<plugin>=... add config."
        )
    seed = cfg.seed
    if not isinstance(seed, int) or isinstance(seed, bool) or seed < 0:
        raise ConfigError(f"seed={seed!r} is not valid: expected an integer >= 0.")
    for key in ("recompute", "strict"):
        value = cfg.get(key, False)
        if not isinstance(value, bool):
            raise ConfigError(f"{key}={value!r} is not valid: expected true or false.")
    videos = cfg.get("videos", 0)
    if not isinstance(videos, int) or isinstance(videos, bool) or videos < 0:
        raise ConfigError(
            f"videos={videos!r} is not valid: expected an integer >= 0 (episodes filmed per cell)."
        )
    for key in ("sweep_name", "results_dir", "variant"):
        if not isinstance(cfg.get(key), str) or not cfg.get(key):
            raise ConfigError(f"{key}={cfg.get(key)!r} is not valid: expected a non-empty string.")
    embodiment_from_cfg(cfg.embodiment)  # its fields checked; a new one registered
    data_from_cfg(
        cfg.data, cfg.get("objects")
    )  # the object set checked (and registered) before a split names its objects
    root = cfg.embodiment.get("menagerie_root")
    if root is not None and not isinstance(root, str):
        raise ConfigError(
            f"embodiment.menagerie_root={root!r} is not valid: expected a folder or null."
        )
    logger_config(cfg.get("logger"))


def calibrated(spec: EmbodimentSpec, cfg: DictConfig) -> PalmCorrespondence:
    """The palm calibration of ``spec``; one that has no calibration file and none cached (a
    new embodiment's YAML) is fitted now, as ``python -m bench.calibrate`` would fit it on the
    job's data and scene (train split only), and cached (:func:`calibration_path`).

    Raises:
        CalibrationError: a calibration file is malformed, or the fit has no train data.
    """
    path = calibration_path(spec)
    if path.is_file() or spec.calibration is not None:
        return load_calibration(spec)
    with file_lock(path.with_suffix(".lock")):
        if not path.is_file():
            log.info("%s has no palm calibration: fitting it (cached at %s)", spec.name, path)
            data = replace(dataclass_from_cfg(DataConfig, cfg.data, "data"), augment=False)
            calibration, _ = fit_calibration(
                spec,
                prepare_data(spec.name, data),
                dataclass_from_cfg(SceneConfig, cfg.scene, "scene"),
                data_source=data.source,
                commit=code_commit(),
                created=now_utc(),
            )
            save_calibration(calibration, path)
    return load_calibration(spec)


def plan_cells(cfg: DictConfig) -> list[Cell]:
    """The cells of a job config, every key and name checked (ConfigError, UnknownNameError) and
    the embodiment's palm calibration loaded (CalibrationError), before any cell runs."""
    check_top_level(cfg)
    embodiment = str(cfg.embodiment.name)
    calibrated(EMBODIMENTS.get(embodiment), cfg)
    methods = resolve_methods(_plain(cfg.method))
    splits = resolve_splits(_plain(cfg.split))
    if not methods:
        raise ConfigError(
            f"method={_plain(cfg.method)!r} selects no method. Valid methods: "
            f"{', '.join([*known_methods(), *METHOD_SETS])}."
        )
    if not splits:
        raise ConfigError(
            f"split={_plain(cfg.split)!r} selects no split. Valid splits: "
            f"{', '.join([*SPLITS, *SPLIT_SETS])}."
        )
    methods_cfg = method_configs(_plain(cfg.get("methods")) or {})
    budget_cfg = _plain(cfg.get("budget")) or {}
    for method in dict.fromkeys([*methods, *methods_cfg]):  # configured ones too: no typo waits
        if method not in known_methods():
            raise ConfigError(
                f"methods.{method} configures no registered method. Valid methods: "
                f"{', '.join(known_methods())}."
            )
        check_method_options(method, methods_cfg.get(method) or {}, budget_cfg)
    seed = int(cfg.seed)
    return [
        Cell(embodiment=embodiment, method=m, split=s, seed=seed) for m in methods for s in splits
    ]


def results_root(path: str | os.PathLike[str]) -> Path:
    """The store folder: ``path``, relative paths taken from the checkout's root."""
    path = Path(path).expanduser()
    return path if path.is_absolute() else REPO_ROOT / path


@dataclass(frozen=True)
class CellOutcome:
    """What became of one cell in a job.

    ``stale``: a reused cell computed by other code (another fingerprint) and not verified at
    this one. ``quarantined``: the cell's file was unreadable and moved aside (then recomputed).
    """

    cell: Cell
    key: str
    status: CellStatus
    message: str = ""
    wall_s: float = 0.0
    stale: bool = False
    quarantined: bool = False


@dataclass
class JobReport:
    """The outcomes of a job's cells and the episode rows of the finished ones."""

    outcomes: list[CellOutcome] = field(default_factory=list)
    rows: pd.DataFrame | None = None
    interrupted: bool = False

    @property
    def failed(self) -> list[CellOutcome]:
        return [o for o in self.outcomes if o.status == "failed"]

    def to_json(self) -> dict[str, Any]:
        return {
            "cells": [
                {
                    "key": o.key,
                    "status": o.status,
                    "message": o.message,
                    "wall_s": round(o.wall_s, 2),
                    "stale": o.stale,
                    "quarantined": o.quarantined,
                    **o.cell.__dict__,
                }
                for o in self.outcomes
            ]
        }


def run_job(
    cells: list[Cell],
    setup: Setup,
    store: ResultsStore,
    *,
    recompute: bool = False,
    strict: bool = False,
    progress: bool = True,
    videos: int = 0,
    video_dir: Path | None = None,
) -> JobReport:
    """Runs (or reuses) every cell; never raises for one cell's crash.

    A stored cell is reused unless ``recompute``; with ``strict`` only if it was computed or
    verified at this code's fingerprint. An unreadable cell file is quarantined
    (:meth:`ResultsStore.quarantine`) and the cell recomputed. The first ``videos`` episodes
    of every computed cell are filmed into ``video_dir`` (a reused cell was not run:
    ``python -m bench.replay`` films its episodes).
    """
    code_commit()  # cached now: records name the tree the job started from, not a later edit
    fingerprint = code_fingerprint()
    report = JobReport()
    keys: list[str] = []
    try:
        for cell in cells:
            _run_or_reuse(
                cell,
                setup,
                store,
                report,
                keys,
                recompute=recompute,
                strict=strict,
                fingerprint=fingerprint,
                progress=progress,
                videos=videos,
                video_dir=video_dir,
            )
    except KeyboardInterrupt:
        report.interrupted = True
        for cell in cells[len(report.outcomes) :]:
            report.outcomes.append(CellOutcome(cell, cell_key(cell_config(cell, setup)), "not_run"))
        log.warning(
            "interrupted: %d cell(s) not run", sum(o.status == "not_run" for o in report.outcomes)
        )
    done = {o.key for o in report.outcomes if o.status in ("computed", "reused")}
    frames = [store.load_cell(k) for k in keys if k in done]
    report.rows = pd.concat(frames, ignore_index=True) if frames else None
    return report


def _run_or_reuse(
    cell: Cell,
    setup: Setup,
    store: ResultsStore,
    report: JobReport,
    keys: list[str],
    *,
    recompute: bool,
    strict: bool,
    fingerprint: str,
    progress: bool,
    videos: int,
    video_dir: Path | None,
) -> None:
    """Appends the outcome of one cell to ``report`` (:func:`run_job`)."""
    config = cell_config(cell, setup)
    key = cell_key(config)
    keys.append(key)
    start = time.perf_counter()
    quarantined = False
    found = False
    if not recompute:
        try:
            found = store.has_cell(key)
        except DataFormatError as exc:
            moved = store.quarantine(key, str(exc))
            log.warning("cell %s (%s): %s; moved to %s", key, _describe(cell), exc, moved)
            quarantined = True
    if found:
        stale = not store.is_current(key, fingerprint)
        if not (stale and strict):
            report.outcomes.append(CellOutcome(cell, key, "reused", stale=stale))
            log.info(
                "cell %s (%s) found in the store; reused%s",
                key,
                _describe(cell),
                f" (computed by other code: {store.cell_fingerprint(key)})" if stale else "",
            )
            return
    try:
        rows = run_cell(
            cell,
            setup,
            key,
            progress=progress,
            results_dir=store.root,
            videos=videos,
            video_dir=video_dir,
        )
        store.write_cell(key, rows, config, fingerprint)
    except Exception as exc:  # one bad cell must not lose the others
        error = _traceback(exc)
        store.write_failure(key, config, error)
        log.error("cell %s (%s) failed:\n%s", key, _describe(cell), error)
        message = f"{type(exc).__name__}: {exc}"
        report.outcomes.append(
            CellOutcome(
                cell,
                key,
                "failed",
                message,
                time.perf_counter() - start,
                quarantined=quarantined,
            )
        )
        return
    wall = time.perf_counter() - start
    report.outcomes.append(CellOutcome(cell, key, "computed", wall_s=wall, quarantined=quarantined))


def _describe(cell: Cell) -> str:
    return f"{cell.embodiment} {cell.method} {cell.split} seed {cell.seed}"


def _traceback(exc: BaseException) -> str:
    return "".join(traceback.format_exception(exc))


def summary_table(rows: pd.DataFrame) -> str:
    """Per embodiment, method and split: episodes, SR_grasp, SR_follow, E_p, E_r, failures."""
    header = (
        "embodiment",
        "method",
        "split",
        "episodes",
        "SR_grasp",
        "SR_follow",
        "E_p m",
        "E_r rad",
        "failures",
    )
    lines = []
    for (embodiment, method, split), group in rows.groupby(
        ["embodiment", "method", "split"], sort=True
    ):
        means = metric_means(group)
        counts = group.failure[group.failure != "none"].value_counts()
        lines.append(
            (
                embodiment,
                method,
                split,
                str(len(group)),
                f"{100 * means['sr_grasp']:.1f}%",
                f"{100 * means['sr_follow']:.1f}%",
                "--" if pd.isna(means["e_p"]) else f"{means['e_p']:.3f}",
                "--" if pd.isna(means["e_r"]) else f"{means['e_r']:.3f}",
                ", ".join(f"{k} {v}" for k, v in counts.items()) or "-",
            )
        )
    widths = [max(len(r[i]) for r in [header, *lines]) for i in range(len(header))]
    left = {0, 1, 2, 8}

    def fmt(row: tuple[str, ...]) -> str:
        return "  ".join(
            c.ljust(w) if i in left else c.rjust(w)
            for i, (c, w) in enumerate(zip(row, widths, strict=True))
        ).rstrip()

    return "\n".join([fmt(header), "  ".join("-" * w for w in widths), *map(fmt, lines)])


def report_text(report: JobReport, setup: Setup) -> str:
    """The job's table, then its cells' statuses and the metric definitions."""
    parts = []
    if report.rows is not None and len(report.rows):
        parts.append(summary_table(report.rows))
    counts = {
        s: sum(o.status == s for o in report.outcomes)
        for s in ("computed", "reused", "failed", "not_run")
    }
    parts.append(
        f"\ncells: {counts['computed']} computed, {counts['reused']} reused from the store, "
        f"{counts['failed']} failed"
        + (f", {counts['not_run']} not run (interrupted)" if report.interrupted else "")
    )
    stale = [o for o in report.outcomes if o.stale]
    if stale:
        parts.append(
            f"{len(stale)} reused cell(s) were computed by other code (another fingerprint) and "
            "are not verified at this one: `python -m bench.verify` checks them, strict=true "
            "recomputes them."
        )
        parts += [f"  STALE {_describe(o.cell)} [{o.key}]" for o in stale]
    quarantined = [o for o in report.outcomes if o.quarantined]
    if quarantined:
        parts.append(
            f"{len(quarantined)} unreadable cell file(s) moved to quarantine/ and recomputed: "
            + ", ".join(o.key for o in quarantined)
        )
    parts += [f"FAILED {_describe(o.cell)} [{o.key}]: {o.message}" for o in report.failed]
    c = setup.eval.criteria
    parts.append(
        f"\nSR_grasp: COM >= {c.lift_height:g} m above rest with thumb + another finger touching, "
        f"within {setup.eval.window_s:g} s. SR_follow: held so and within {c.follow_tolerance:g} m "
        "of the demonstrated COM from the grasp to the demonstration's end. E_p (m), E_r (rad): "
        "mean post-grasp errors over SR_follow episodes."
    )
    return "\n".join(parts)


SWEEP_ID_VARIABLE = "BENCH_SWEEP_ID"
"""Environment variable naming the sweep a job belongs to (set by the sweep callback)."""


def write_status(path: Path, report: JobReport, results_dir: Path | None = None) -> None:
    """The job's cell statuses as JSON, with its sweep's id and store (read by the sweep
    summary and its combined table)."""
    status = {
        "sweep_id": os.environ.get(SWEEP_ID_VARIABLE),
        "results_dir": None if results_dir is None else str(results_dir),
        **report.to_json(),
    }
    path.write_text(json.dumps(status, indent=2))


def job_line(report: JobReport, label: str) -> str:
    """One line for a sweep's output: job ``label`` (its overrides) and its cells by status."""
    counts = {
        s: sum(o.status == s for o in report.outcomes)
        for s in ("computed", "reused", "failed", "not_run")
    }
    stale = sum(o.stale for o in report.outcomes)
    return (
        f"job {label}: {counts['computed']} computed, {counts['reused']} reused"
        + (f" ({stale} STALE)" if stale else "")
        + f", {counts['failed']} failed"
        + (f", {counts['not_run']} not run" if counts["not_run"] else "")
    )


def recorded_cell_seconds(store: ResultsStore) -> dict[tuple[str, str], float]:
    """Median wall time of a stored cell (sum of its episodes' ``wall_s``) per (embodiment,
    method), and per (``*``, method) over every embodiment: what a sweep's estimate uses."""
    try:
        rows = store.load()
    except BenchError:  # an unreadable file: no estimate, the sweep reports it when it meets it
        return {}
    if rows.empty:
        return {}
    cells = rows.groupby(["cell", "embodiment", "method"], as_index=False)["wall_s"].sum()
    seconds = {
        (e, m): float(g["wall_s"].median()) for (e, m), g in cells.groupby(["embodiment", "method"])
    }
    seconds |= {("*", m): float(g["wall_s"].median()) for m, g in cells.groupby("method")}
    return seconds


def estimate_seconds(
    cells: list[Cell], recorded: Mapping[tuple[str, str], float]
) -> tuple[float, int]:
    """Estimated wall time of computing ``cells`` from ``recorded`` cell times, and how many
    of them had no recorded time to go by (left out of the estimate)."""
    total, unknown = 0.0, 0
    for cell in cells:
        value = recorded.get((cell.embodiment, cell.method), recorded.get(("*", cell.method)))
        if value is None:
            unknown += 1
        else:
            total += value
    return total, unknown


def sweep_progress(
    statuses: list[Mapping[str, Any]], planned: int, to_compute: int, started: float
) -> str:
    """One line: cells done of ``planned``, by status, the compute rate and the ETA of the
    ``to_compute`` cells the plan found missing from the store."""
    cells = [c for s in statuses for c in s["cells"]]
    counts = {s: sum(c["status"] == s for c in cells) for s in ("computed", "reused", "failed")}
    minutes = max(time.time() - started, 1e-9) / 60.0
    ran = counts["computed"] + counts["failed"]
    left = max(to_compute - ran, 0)
    rate = ran / minutes
    eta = f"{left / rate:.0f} min" if rate > 0 else "--"
    return (
        f"sweep progress: {len(cells)}/{planned} cells ({counts['computed']} computed, "
        f"{counts['reused']} reused, {counts['failed']} failed) in {minutes:.1f} min, "
        f"{rate:.2f} cells/min computed, {left} to go, ETA {eta}"
    )


def combined_table(statuses: list[Mapping[str, Any]]) -> str:
    """The summary table of every finished cell of a sweep (from the jobs' stores)."""
    frames = []
    for status in statuses:
        if not status.get("results_dir"):
            continue
        store = ResultsStore(Path(status["results_dir"]))
        frames += [
            store.load_cell(c["key"])
            for c in status["cells"]
            if c["status"] in ("computed", "reused")
        ]
    return summary_table(pd.concat(frames, ignore_index=True)) if frames else ""


def summarize_sweep(statuses: list[Mapping[str, Any]]) -> str:
    """One line per status over all jobs of a sweep, then the failed cells."""
    cells = [c for s in statuses for c in s["cells"]]
    counts = {
        s: sum(c["status"] == s for c in cells) for s in ("computed", "reused", "failed", "not_run")
    }
    stale = sum(bool(c.get("stale")) for c in cells)
    quarantined = sum(bool(c.get("quarantined")) for c in cells)
    lines = [
        f"sweep: {len(cells)} cells: {counts['computed']} computed, {counts['reused']} reused"
        + (f" ({stale} computed by other code: STALE)" if stale else "")
        + f", {counts['failed']} failed"
        + (f", {quarantined} unreadable and recomputed" if quarantined else "")
        + (f", {counts['not_run']} not run (interrupted)" if counts["not_run"] else "")
    ]
    for c in cells:
        if c["status"] == "failed":
            lines.append(
                f"  FAILED {c['embodiment']} {c['method']} {c['split']} seed {c['seed']} [{c['key']}]: {c['message']}"
            )
    return "\n".join(lines)
