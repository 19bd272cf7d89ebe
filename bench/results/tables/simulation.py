"""The paper's main table (Table I): every method on seen and unseen objects, per embodiment."""

from __future__ import annotations

import pandas as pd

from bench.results.stats import METRICS
from bench.results.tables import latex
from bench.results.tables.selection import (
    EMBODIMENTS,
    METHODS,
    SPLITS,
    display_name,
    ordered,
    select_default,
    where,
)


def table_simulation(df: pd.DataFrame, budget: str | None = None) -> str:
    r"""The paper's main table: test set × method rows, one column group per embodiment.

    Only ``variant == "default"`` rows. Cells as in the module docstring; the best method per
    (test set, embodiment, metric) is bold. A method without episodes for an embodiment and
    test set shows ``--``.

    Raises:
        TableDataError: no default-variant rows (of ``budget``).
    """
    rows = select_default(df, "table_simulation", budget)
    embodiments = ordered(rows["embodiment"], EMBODIMENTS)
    groups = latex.summaries(rows, ["split", "method", "embodiment"])
    blocks = []
    for split in ordered(rows["split"], SPLITS):
        methods = ordered(where(rows, split=split)["method"], METHODS)
        bold = {
            emb: latex.best_metrics(
                {m: groups.get((split, m, emb), latex.NO_DATA) for m in methods}
            )
            for emb in embodiments
        }
        block = []
        for i, method in enumerate(methods):
            cells = [latex.multirow(len(methods), latex.split_cell(split)) if i == 0 else ""]
            mark = latex.stale_mark(where(rows, split=split, method=method))
            cells.append(latex.latex_escape(display_name(method, METHODS)) + mark)
            for emb in embodiments:
                cells += latex.metric_cells(
                    groups.get((split, method, emb), latex.NO_DATA), bold[emb][method]
                )
            block.append(latex.row(cells))
        blocks.append(block)
    width = len(METRICS)
    header = [
        latex.row(
            [r"\multicolumn{2}{c}{}"]
            + [
                rf"\multicolumn{{{width}}}{{|c}}{{{latex.latex_escape(display_name(e, EMBODIMENTS))}}}"
                for e in embodiments
            ]
        ),
        r"\midrule",
        latex.row(
            ["Test set", "Method", *[latex.METRIC_HEADERS[m] for m in METRICS] * len(embodiments)]
        ),
    ]
    spec = "c|c|" + "|".join(["c" * width] * len(embodiments))
    caption = (
        rf"Quantitative results on seen and unseen objects ({latex.budget_text(rows)}). "
        rf"{latex.CELL_NOTE} Best per test set, embodiment and metric in bold (ties all bold)."
        rf"{_subset_text(rows)}"
        + (
            " " + latex.STALE_NOTE.format(mark=r"$\dagger$").replace("`", "").capitalize() + "."
            if latex.stale_mark(rows)
            else ""
        )
    )
    body = latex.tabular(spec, r"\textwidth", header, blocks)
    return latex.document(rows, df, "table*", caption, "table:simulation", body)


def _subset_text(rows: pd.DataFrame) -> str:
    """`` Evaluated on fewer episodes ...: ViViDex-SP 24 of 126 (seed 0).`` for each method with
    fewer episodes than the most evaluated method in some (test set, embodiment) where it ran (a
    per-cell subset such as ViViDex-SP's ``max_trajectories``, or fewer seeds); "of" sums those
    maxima, the parenthesis names the method's seeds (per embodiment where they differ). Empty
    when no method has fewer."""
    counts = rows.groupby(["split", "embodiment", "method"]).size()
    most = counts.groupby(level=["split", "embodiment"]).transform("max")
    ran = counts.groupby(level="method").sum()
    possible = most.groupby(level="method").sum()
    fewer = [
        f"{latex.latex_escape(display_name(m, METHODS))} {int(ran[m])} of {int(possible[m])} "
        f"({latex.seeds_text(rows[rows['method'] == m])})"
        for m in ordered(ran.index, METHODS)
        if ran[m] < possible[m]
    ]
    if not fewer:
        return ""
    return (
        " Evaluated on fewer episodes than the most evaluated method of the same test set and "
        "embodiment (a seeded subset of each cell's demonstrations, or fewer seeds): "
        f"{', '.join(fewer)}."
    )
