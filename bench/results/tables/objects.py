"""The per-object table: one method on one embodiment, a row per test object and an overall row."""

from __future__ import annotations

import pandas as pd

from bench.results.stats import METRICS, summarize
from bench.results.tables import latex
from bench.results.tables.selection import (
    DEFAULT_VARIANT,
    EMBODIMENTS,
    METHODS,
    SPLITS,
    TableDataError,
    display_name,
    one_budget,
    ordered,
    where,
)


def table_objects(
    df: pd.DataFrame,
    embodiment: str = "leap_ur5e",
    method: str | None = None,
    *,
    budget: str | None = None,
) -> str:
    """The paper's "Performance of our method on different objects" table.

    Rows: the objects of each test split (sorted by name) and an ``Overall`` row per split (all
    its episodes), set in bold as in the paper; columns: the four metrics of ``method`` on
    ``embodiment``, default variant. ``method=None`` takes ``dexh2r`` if present, else the
    method with the highest SR_follow over all splits (ties: table order).

    Raises:
        TableDataError: no default-variant rows for ``embodiment`` (and ``method``).
    """
    caller = "table_objects"
    candidates = where(df, variant=DEFAULT_VARIANT, embodiment=embodiment)
    if method is not None:
        candidates = where(candidates, method=method)
    if candidates.empty:
        of = "" if method is None else f" of method {method}"
        raise TableDataError(
            f"{caller}: no default-variant rows{of} for embodiment {embodiment} in the results"
        )
    rows = one_budget(candidates, budget, caller)
    chosen = method or _leading_method(rows)
    rows = where(rows, method=chosen)
    blocks = []
    for split in ordered(rows["split"], SPLITS):
        in_split = where(rows, split=split)
        objects = sorted(in_split["object"].unique())
        block = []
        for i, obj in enumerate(objects):
            first = latex.multirow(len(objects) + 1, latex.split_cell(split)) if i == 0 else ""
            estimates = summarize(where(in_split, object=obj))
            block.append(
                latex.row([first, latex.latex_escape(obj), *latex.metric_cells(estimates)])
            )
        block.append(latex.row(["", "Overall", *latex.metric_cells(summarize(in_split), METRICS)]))
        blocks.append(block)
    header = [latex.row([r"\multicolumn{2}{c}{Objects}", *latex.METRIC_HEADERS.values()])]
    name = latex.latex_escape(display_name(chosen, METHODS))
    hand = latex.latex_escape(display_name(embodiment, EMBODIMENTS))
    caption = (
        rf"Performance of {name} on different objects ({hand}, {latex.budget_text(rows)}). "
        rf"{latex.CELL_NOTE} Overall rows in bold."
    )
    body = latex.tabular("c|c|cccc", r"\columnwidth", header, blocks)
    return latex.document(rows, df, "table", caption, "table:ablation_obj", body)


def _leading_method(rows: pd.DataFrame) -> str:
    """``dexh2r`` if present, else the method with the highest SR_follow (ties: table order)."""
    methods = ordered(rows["method"], METHODS)
    if "dexh2r" in methods:
        return "dexh2r"
    rates = rows.groupby("method")["sr_follow"].mean()
    return max(methods, key=lambda m: (rates[m], -methods.index(m)))
