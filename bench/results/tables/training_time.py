"""The training-time table of DexH2R policies, per embodiment and with/without primitives."""

from __future__ import annotations

import pandas as pd

from bench.results.tables import latex
from bench.results.tables.selection import (
    DEFAULT_VARIANT,
    EMBODIMENTS,
    TableDataError,
    display_name,
    matched_seeds,
    one_budget,
    where,
)


def table_time(
    training: pd.DataFrame, embodiment: str = "leap_ur5e", *, budget: str | None = None
) -> str:
    """The paper's training-time table of ``dexh2r`` policies.

    a) per embodiment (variant ``default``); b) with and without primitive actions (variants
    ``default`` and ``no_prim``) on ``embodiment``, both on the seeds ``no_prim`` ran
    (:func:`matched_seeds`), left out without ``no_prim`` records.
    Training time: mean of ``train_s`` over seeds, in hours with two decimals (``16.53h``);
    iterations to converge: mean of the known ``converged_iteration`` (``≥ 0``) over seeds,
    rounded, ``--`` when none is known.

    Raises:
        TableDataError: no ``dexh2r`` record with variant ``default`` or ``no_prim``.
    """
    caller = "table_time"
    candidates = where(training, method="dexh2r", variant=[DEFAULT_VARIANT, "no_prim"])
    if candidates.empty:
        raise TableDataError(
            f"{caller}: no dexh2r training records with variant default or no_prim in the results"
        )
    rows = one_budget(candidates, budget, caller)
    header = [latex.row(["Policy", "Training Time", "Iterations for converge"])]
    panels = []
    default = where(rows, variant=DEFAULT_VARIANT)
    if not default.empty:
        block = [
            latex.row([latex.latex_escape(display_name(emb, EMBODIMENTS)), *_time_cells(records)])
            for emb, records in latex.grouped(default, "embodiment", EMBODIMENTS)
        ]
        tabular = latex.tabular("c|cc", r"\linewidth", header, [block])
        panels.append(
            latex.minipage(
                "a) Time performance of our method across different embodiments.",
                "table:timea",
                tabular,
            )
        )
    without = where(rows, embodiment=embodiment, variant="no_prim")
    if not without.empty:
        on_hand = matched_seeds(where(rows, embodiment=embodiment), without)
        labels = {DEFAULT_VARIANT: "w prim", "no_prim": "w/o prim"}
        block = [
            latex.row([label, *_time_cells(where(on_hand, variant=v))])
            for v, label in labels.items()
            if not where(on_hand, variant=v).empty
        ]
        tabular = latex.tabular("c|cc", r"\linewidth", header, [block])
        hand = latex.latex_escape(display_name(embodiment, EMBODIMENTS))
        panels.append(
            latex.minipage(
                f"b) With ('w prim') and without ('w/o prim') primitive actions ({hand}, "
                f"{latex.seed_list(without['seed'].unique())}).",
                "table:timeb",
                tabular,
            )
        )
    caption = (
        rf"Training time and iterations to converge of DexH2R policies ({latex.budget_text(rows, 'policies')}; "
        r"means over seeds)."
    )
    return latex.document(rows, training, "table", caption, "table:time", latex.join_panels(panels))


def _time_cells(records: pd.DataFrame) -> list[str]:
    """Training time (``16.53h``) and iterations to converge of a group of records."""
    hours = records["train_s"].mean() / 3600
    known = records.loc[records["converged_iteration"] >= 0, "converged_iteration"]
    iterations = f"{round(known.mean()):d}" if len(known) else "--"
    return [f"{hours:.2f}h", iterations]
