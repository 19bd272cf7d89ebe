"""``python -m bench.verify``: recompute stored cells at the current code and compare exactly.

For each selected cell of a store (default: every kinematic cell) the stored config is
rebuilt into a :class:`~bench.harness.cells.Setup`, the cell is evaluated again, and its records
are compared with the stored ones on every column but the timing and provenance ones
(``wall_s``, ``commit``, ``machine``, ``created``). A cell is

- ``verified``: every record equal; the store notes that this code's fingerprint reproduces
  it (:meth:`~bench.results.store.ResultsStore.mark_verified`), so that jobs and tables count
  it as current;
- ``differs``: the episodes that differ are listed (demo id, column, stored → now);
- ``moved``: the current code would store this cell under another key (its config, its
  calibration or its embodiment changed): it can no longer be reused, and is not recomputed;
- ``broken``: its config cannot be rebuilt, or the evaluation raised.

``--migrate`` recomputes nothing: it re-keys the cells whose key changed only because their
stored method config holds an option no code reads any more (:data:`LEGACY_OPTIONS`), keeping
their records and provenance, so that a store does not hold such a cell twice.

Exit status 0 when every selected cell is verified (or ``--migrate`` ran), 1 otherwise, 2 for
a bad command line.
RL cells are recomputed from the policies in the bench cache (``--method rl``); a policy that
is not cached is trained first, which takes hours at budget ``cpu``.

    python -m bench.verify [--results-dir results] [--method kinematic] [--embodiment NAME]
                           [--limit N] [--workers N] [--dry-run] [--migrate]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from functools import partial
from typing import Any, Literal

import numpy as np
import pandas as pd

from bench.config import ConfigError, dataclass_from_cfg
from bench.errors import BenchError
from bench.eval.rollout import EvalConfig
from bench.fingerprint import code_fingerprint
from bench.harness.cells import BudgetConfig, Cell, Setup, cell_config, run_cell
from bench.harness.job import results_root
from bench.harness.methods import resolve_methods
from bench.human.pipeline import DataConfig
from bench.objects import OBJECT_SETS, OBJECTS, object_key
from bench.results.store import ResultsStore, cell_key
from bench.scenes.table_top import SceneConfig, scene_models_kept

IGNORED_COLUMNS = ("wall_s", "commit", "machine", "created")
"""Record columns that name when, where and how fast a cell ran, not what it measured."""

Verdict = Literal["verified", "differs", "moved", "broken"]


@dataclass
class CellCheck:
    """The outcome of recomputing one stored cell."""

    key: str
    cell: Cell | None
    verdict: Verdict
    details: list[str] = field(default_factory=list)
    wall_s: float = 0.0

    def line(self) -> str:
        what = (
            f"{self.cell.embodiment} {self.cell.method} {self.cell.split} seed {self.cell.seed}"
            if self.cell
            else "?"
        )
        return f"{self.verdict.upper():8} {what} [{self.key}] ({self.wall_s:.0f} s)"


def setup_from_record(config: dict[str, Any]) -> tuple[Cell, Setup]:
    """The cell and setup a stored cell config (:func:`~bench.harness.cells.cell_config`) names.

    Raises:
        ConfigError: the stored config no longer builds (a field was removed or retyped).
    """
    cell = Cell(**config["cell"])
    budget = config["budget"]
    training = {cell.method: budget["training"]} if budget.get("training") else {}
    setup = Setup(
        data=_stored_data(config["data"]),
        scene=dataclass_from_cfg(SceneConfig, config["scene"], "scene"),
        eval=dataclass_from_cfg(EvalConfig, config["eval"], "eval"),
        budget=BudgetConfig(
            name=budget["name"],
            max_objects=budget["max_objects"],
            max_per_object=budget["max_per_object"],
            training=training,
        ),
        variant=config["variant"],
        methods={cell.method: _current_options(config["method_config"])},
    )
    return cell, setup


def _stored_data(stored: dict[str, Any]) -> DataConfig:
    """The :class:`DataConfig` of a stored cell's data entry (:func:`data_settings`): a set's
    objects stand for the registered set that has them (a job's ``objects=...`` registers a
    set of one's own).

    Raises:
        ConfigError: no registered set has the stored objects.
    """
    values = dict(stored)
    objects = values.pop("objects", None)
    data = dataclass_from_cfg(DataConfig, values, "data")
    if objects is None:
        return data
    for name in OBJECT_SETS.names():
        if object_key(OBJECT_SETS.get(name)) == objects:
            return replace(data, objects=name)
    defined = [o["name"] if isinstance(o, dict) else o for o in objects]
    raise ConfigError(
        f"the cell evaluated an object set of its own ({', '.join(defined)}), and no registered "
        "set has those objects (and meshes): name the cell by the job's overrides, with its "
        "objects=<set> and hydra.searchpath, not by its key."
    )


LEGACY_OPTIONS = ("_target_",)
"""Method-config keys that older cells stored and no code reads: the retargeter YAMLs carried
a ``_target_`` until the registry alone built methods. A cell rebuilt without them has another
key at the current code, so :func:`verify_cell` reports it ``moved``; replays run it."""


def _current_options(options: dict[str, Any]) -> dict[str, Any]:
    return {key: value for key, value in options.items() if key not in LEGACY_OPTIONS}


def migrate_cell(store: ResultsStore, key: str) -> str | None:
    """Re-keys cell ``key`` if only :data:`LEGACY_OPTIONS` moved it; returns its new key.

    The cell's records, provenance and fingerprint are stored under the key the current code
    gives its config without those options, and the old file is removed (only removed when the
    store already holds the new key's cell, computed since). A cell moved by anything else (a
    calibration, an embodiment) is left as it is: None.
    """
    config = store.cell_config(key)
    options = config.get("method_config") or {}
    if not any(name in options for name in LEGACY_OPTIONS):
        return None
    current = {**config, "method_config": _current_options(options)}
    cell, setup = setup_from_record(config)
    new_key = cell_key(cell_config(cell, setup))
    if cell_key(current) != new_key:
        return None
    if not store.has_cell(new_key):
        rows = store.load_cell(key).assign(cell=new_key).to_dict("records")
        store.write_cell(new_key, rows, current, store.cell_fingerprint(key))
    store.cell_path(key).unlink()
    return new_key


def compare_records(stored: pd.DataFrame, now: pd.DataFrame, limit: int = 10) -> list[str]:
    """The differences between two cells' records, one line each (at most ``limit``).

    Records are matched by ``demo_id``; floats must be equal bit for bit (NaN equals NaN).
    """
    if list(stored["demo_id"]) != list(now["demo_id"]):
        gone = sorted(set(stored["demo_id"]) - set(now["demo_id"]))
        new = sorted(set(now["demo_id"]) - set(stored["demo_id"]))
        return [f"episodes differ: {len(gone)} stored only {gone[:3]}, {len(new)} new {new[:3]}"]
    lines = []
    columns = [c for c in stored.columns if c not in IGNORED_COLUMNS and c in now.columns]
    for column in columns:
        a, b = stored[column].to_numpy(), now[column].to_numpy()
        if a.dtype.kind == "f" and b.dtype.kind == "f":
            equal = (a == b) | (np.isnan(a) & np.isnan(b))
        else:
            equal = a == b
        for i in np.flatnonzero(~equal):
            was, now_ = (getattr(v, "item", lambda v=v: v)() for v in (a[i], b[i]))
            lines.append(f"{stored['demo_id'].iloc[i]}: {column} {was!r} -> {now_!r}")
    return lines[:limit] + ([f"... {len(lines) - limit} more"] if len(lines) > limit else [])


def verify_cell(store: ResultsStore, key: str, *, dry_run: bool = False) -> CellCheck:
    """Recomputes stored cell ``key`` and compares it (see the module docstring)."""
    start = time.perf_counter()
    try:
        cell, setup = setup_from_record(store.cell_config(key))
    except (BenchError, KeyError, TypeError) as exc:
        return CellCheck(key, None, "broken", [f"config does not rebuild: {exc!r}"])
    try:
        current = cell_key(cell_config(cell, setup))
    except BenchError as exc:
        return CellCheck(key, cell, "broken", [str(exc)])
    if current != key:
        return CellCheck(key, cell, "moved", [f"the current code stores this cell as {current}"])
    if dry_run:
        return CellCheck(key, cell, "verified" if store.is_current(key) else "differs")
    try:
        rows = run_cell(cell, setup, key, progress=False, results_dir=None)
    except Exception as exc:  # one cell must not stop the others
        return CellCheck(key, cell, "broken", [f"{type(exc).__name__}: {exc}"])
    details = compare_records(store.load_cell(key), pd.DataFrame(rows))
    wall = time.perf_counter() - start
    if details:
        return CellCheck(key, cell, "differs", details, wall)
    store.mark_verified(key, code_fingerprint())
    return CellCheck(key, cell, "verified", [], wall)


def migrate(store: ResultsStore, keys: Sequence[str]) -> int:
    """``--migrate``: :func:`migrate_cell` over ``keys``, a line per re-keyed cell; exit 0."""
    moved = 0
    for key in keys:
        try:
            new_key = migrate_cell(store, key)
        except BenchError as exc:
            print(f"    {key}: not migrated ({exc})")
            continue
        if new_key is not None:
            moved += 1
            print(f"MIGRATED {key} -> {new_key}")
    print(f"migrate: {moved} of {len(keys)} cells re-keyed ({', '.join(LEGACY_OPTIONS)} dropped)")
    return 0


def stored_cells(
    store: ResultsStore, methods: Sequence[str], embodiment: str | None
) -> list[tuple[str, str]]:
    """(key, embodiment) of the store's finished cells of ``methods`` (and ``embodiment``), by
    key; an unreadable cell is always selected, with embodiment "" (it is reported broken)."""
    selected = []
    for path in sorted(store.cells_dir.glob("*.parquet")):
        try:
            cell = Cell(**store.cell_config(path.stem)["cell"])
        except BenchError:
            selected.append((path.stem, ""))
            continue
        if cell.method in methods and embodiment in (None, cell.embodiment):
            selected.append((path.stem, cell.embodiment))
    return selected


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.verify", description=__doc__)
    parser.add_argument("--results-dir", default="results", help="the store (default: results)")
    parser.add_argument("--method", default="kinematic", help="a method, a set or a,b,c")
    parser.add_argument("--embodiment", default=None, help="only this embodiment's cells")
    parser.add_argument("--limit", type=int, default=None, help="at most this many cells")
    parser.add_argument(
        "--workers", type=int, default=1, help="cells recomputed at once (0: one per core)"
    )
    parser.add_argument(
        "--dry-run", action="store_true", help="check keys and fingerprints, recompute nothing"
    )
    parser.add_argument(
        "--migrate",
        action="store_true",
        help="re-key the cells only a legacy option moved (their records kept), recompute nothing",
    )
    args = parser.parse_args(argv)
    try:
        methods = resolve_methods(args.method.split(","))
        if args.limit is not None and args.limit < 1:
            raise BenchError(f"--limit={args.limit} is not valid: expected an integer >= 1.")
        if args.workers < 0:
            raise BenchError(f"--workers={args.workers} is not valid: expected an integer >= 0.")
        root = results_root(args.results_dir)
        if not (root / "cells").is_dir():
            raise BenchError(f"{root} holds no cells/ folder: not a results store.")
        store = ResultsStore(root)
        selected = stored_cells(store, methods, args.embodiment)[: args.limit]
        # by embodiment, so that a worker's consecutive cells reuse its compiled scenes
        cells = [key for key, _ in sorted(selected, key=lambda pair: pair[1])]
    except BenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.migrate:
        return migrate(store, cells)
    fingerprint = code_fingerprint()
    workers = args.workers or os.cpu_count() or 1
    print(
        f"verify: {len(cells)} cell(s) of {root} at code {fingerprint}, {workers} worker(s)",
        flush=True,
    )
    checks = []
    start = time.perf_counter()
    check = partial(verify_cell, store, dry_run=args.dry_run)
    with (
        scene_models_kept(len(OBJECTS)),  # a worker compiles each scene of its embodiment once
        ProcessPoolExecutor(workers, mp_context=mp.get_context("fork")) as pool,
    ):
        futures = [pool.submit(check, key) for key in cells] if workers > 1 else []
        results = (f.result() for f in as_completed(futures)) if futures else map(check, cells)
        for i, result in enumerate(results, 1):
            checks.append(result)
            elapsed = time.perf_counter() - start
            eta = elapsed / i * (len(cells) - i)
            print(
                f"[{i}/{len(cells)}, {elapsed:.0f} s, ETA {eta:.0f} s] {result.line()}", flush=True
            )
            for detail in result.details:
                print(f"    {detail}", flush=True)
    counts = {v: sum(c.verdict == v for c in checks) for v in ("verified", "differs", "moved")}
    broken = len(checks) - sum(counts.values())
    print(
        f"verify: {len(checks)} cells: {counts['verified']} verified, {counts['differs']} differ, "
        f"{counts['moved']} moved (another key at this code), {broken} broken; "
        f"{time.perf_counter() - start:.0f} s"
    )
    return 0 if counts["verified"] == len(checks) else 1


if __name__ == "__main__":
    sys.exit(main())
