"""``python -m bench.tables``: regenerate the paper's tables, the report and the figures.

Reads the results store (``--results``, default ``<repo>/results``), writes every table it has
rows for as ``<out>/<name>.tex`` (``--out``, default ``<repo>/paper_tables``), the side-by-side
report ``<out>/report.md`` against ``<repo>/paper_tables/paper_reported.csv`` and the figures
(``--figures``, default ``<out>/figures``). Prints one line per file written and one per output
skipped, with the reason. Exit status 0 when table_simulation was written, 1 otherwise (an
empty or unreadable store, a cell stored twice under different keys, or no default-variant
rows).
"""

from __future__ import annotations

import argparse
import shlex
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import pandas as pd

from bench.errors import BenchError, DataFormatError
from bench.fingerprint import code_fingerprint
from bench.paths import REPO_ROOT
from bench.results.figures import (
    plot_ablation,
    plot_failures,
    plot_learning_curves,
    plot_success,
    plot_switching,
)
from bench.results.report import load_reported, side_by_side, studies_side_by_side
from bench.results.store import ResultsStore, load_curves, load_results, load_training
from bench.results.tables import (
    SWITCHING_COLUMN,
    TableDataError,
    table_ablation,
    table_objects,
    table_simulation,
    table_switching,
    table_time,
)

REPORTED_CSV = REPO_ROOT / "paper_tables" / "paper_reported.csv"


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m bench.tables",
        description="Regenerate the paper's LaTeX tables, report and figures from the results.",
    )
    parser.add_argument(
        "--results", type=Path, default=REPO_ROOT / "results", help="results store folder"
    )
    parser.add_argument(
        "--out", type=Path, default=REPO_ROOT / "paper_tables", help="folder of tables and report"
    )
    parser.add_argument("--figures", type=Path, help="figures folder (default <out>/figures)")
    parser.add_argument("--budget", help="budget of the rows used (default: most thorough)")
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the exit status (see the module docstring)."""
    arguments = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(arguments)
    command = shlex.join(["python", "-m", "bench.tables", *arguments])
    store = ResultsStore(args.results)
    try:
        episodes = with_switching_steps(load_results(args.results), store)
        training = load_training(args.results)
        curves = load_curves(args.results, training["run"])
    except BenchError as exc:
        print(f"error: cannot read the results store {args.results}: {exc}", file=sys.stderr)
        return 1
    clashes = clashing_cells(episodes)
    if clashes:
        print(
            f"error: {len(clashes)} cell(s) of {args.results} are stored more than once under "
            f"different keys, so their episodes would count twice: {'; '.join(clashes[:3])}"
            f"{' ...' if len(clashes) > 3 else ''}. `python -m bench.verify --results-dir "
            f"{args.results} --migrate` re-keys cells that only a legacy option moved; remove "
            "the other copies you do not want.",
            file=sys.stderr,
        )
        return 1
    episodes = with_currency(episodes, store)
    if episodes.empty:
        print(
            f"error: no episode rows in {args.results}; fill it with "
            "`python -m bench +sweep=table_simulation`",
            file=sys.stderr,
        )
        return 1
    budget = args.budget
    tex = f"% regenerate: {command}\n"
    tables: dict[str, Callable[[], str]] = {
        "table_simulation": lambda: table_simulation(episodes, budget),
        "table_objects": lambda: table_objects(episodes, budget=budget),
        "table_ablation": lambda: table_ablation(episodes, budget=budget),
        "table_switching": lambda: table_switching(episodes, budget=budget),
        "table_time": lambda: table_time(training, budget=budget),
    }
    written = {
        name: _produce(args.out / f"{name}.tex", lambda path, make=make: _text(path, tex + make()))
        for name, make in tables.items()
    }
    reported = load_reported(REPORTED_CSV)
    _produce(
        args.out / "report.md",
        lambda path: _text(
            path,
            f"<!-- regenerate: {command} -->\n"
            + side_by_side(episodes, reported, budget=budget)
            + studies_side_by_side(episodes, reported, budget=budget),
        ),
    )
    figures = args.figures or args.out / "figures"
    _produce(figures / "success.png", lambda path: plot_success(episodes, path, budget=budget))
    _produce(figures / "switching.png", lambda path: plot_switching(episodes, path, budget=budget))
    _produce(figures / "failures.png", lambda path: plot_failures(episodes, path, budget=budget))
    _produce(figures / "ablation.png", lambda path: plot_ablation(episodes, path, budget=budget))
    _produce(
        figures / "learning_curves.png",
        lambda path: plot_learning_curves(training, curves, path, budget=budget),
    )
    return 0 if written["table_simulation"] else 1


def with_currency(episodes: pd.DataFrame, store: ResultsStore) -> pd.DataFrame:
    """``episodes`` with a ``current`` column: its cell was computed, or verified, at this
    code's fingerprint (:meth:`~bench.results.store.ResultsStore.is_current`); tables and the
    report mark the rows of other cells. Prints how many cells that is."""
    fingerprint = code_fingerprint()
    cells = episodes["cell"].unique() if len(episodes) else []
    current = {key: store.is_current(key, fingerprint) for key in cells}
    stale = sum(not value for value in current.values())
    if stale:
        print(
            f"note: {stale} of {len(current)} cells were computed by other code and are not "
            f"verified at this code ({fingerprint}); their rows are marked †"
        )
    return episodes.assign(current=episodes["cell"].map(current).astype(bool))


IDENTITY = ("embodiment", "method", "split", "seed", "variant", "budget")
"""What a table row counts a cell by: one cell per identity, or its episodes count twice."""


def clashing_cells(episodes: pd.DataFrame) -> list[str]:
    """``identity: key, key`` for every identity (:data:`IDENTITY`) held by several cells (one
    computed with other settings, or stored before a key change and computed again)."""
    keys = episodes.groupby(list(IDENTITY), sort=True)["cell"].unique()
    return [
        f"{' '.join(map(str, identity))}: {', '.join(sorted(cells))}"
        for identity, cells in keys.items()
        if len(cells) > 1
    ]


def with_switching_steps(episodes: pd.DataFrame, store: ResultsStore) -> pd.DataFrame:
    """``episodes`` with the ``switching_step`` column the switching-step study reads
    (:data:`~bench.results.tables.SWITCHING_COLUMN`): each DexH2R cell's
    ``methods.dexh2r.switching_step`` from its stored config, −1 for other methods' rows.

    Raises:
        DataFormatError: a DexH2R cell's stored config has no switching step (names the file).
    """
    steps = {}
    for key in episodes.loc[episodes["method"] == "dexh2r", "cell"].unique():
        step = (store.cell_config(key).get("method_config") or {}).get("switching_step")
        if step is None:
            raise DataFormatError(
                f"{store.cell_path(key)}: the cell's stored config has no "
                "method_config.switching_step"
            )
        steps[key] = int(step)
    column = episodes["cell"].map(steps).fillna(-1).astype("int64")
    return episodes.assign(**{SWITCHING_COLUMN: column})


def _produce(path: Path, make: Callable[[Path], object]) -> bool:
    """Runs ``make(path)`` and prints ``wrote <path>``, or ``skipped <path>: <why>`` when the
    results have no rows for it (:class:`~bench.results.tables.TableDataError`)."""
    try:
        make(path)
    except TableDataError as exc:
        print(f"skipped {path}: {exc}")
        return False
    print(f"wrote {path}")
    return True


def _text(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)


if __name__ == "__main__":
    sys.exit(main())
