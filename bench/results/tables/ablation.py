"""The component ablations of DexH2R: the variants each sub-table compares, and the table."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Final

import pandas as pd

from bench.results.tables import latex
from bench.results.tables.selection import (
    DEFAULT_VARIANT,
    EMBODIMENTS,
    SPLITS,
    TableDataError,
    display_name,
    matched_seeds,
    one_budget,
    where,
)

ABLATIONS: Final = (
    (
        "a) Ablation studies on staging pipeline.",
        "table:pipeline",
        {"default": "Ours", "no_aug": "w/o data aug", "no_prim": "w/o prim actions"},
    ),
    (
        "b) Ablation studies on residual policy.",
        "table:residual",
        {"default": "Ours", "no_contact": "w/o contacts", "no_dense_reward": "w/o dense reward"},
    ),
)
"""The ablation sub-tables: caption, label, variant → row label."""


ABLATION_LABELS: Final = {v: label for *_, labels in ABLATIONS for v, label in labels.items()}
"""Variant → row label over both ablation sub-tables, in table order."""


ABLATION_VARIANTS: Final = tuple(v for v in ABLATION_LABELS if v != DEFAULT_VARIANT)
"""The component-ablation variants, in table order."""


def select_ablation(
    df: pd.DataFrame,
    embodiment: str,
    split: str,
    caller: str,
    budget: str | None = None,
    *,
    variants: Sequence[str] = ABLATION_VARIANTS,
) -> pd.DataFrame:
    """The ``dexh2r`` rows of the component ablations ``variants`` and of the default, on the
    seeds of those ablation rows only (:func:`matched_seeds`).

    Raises:
        TableDataError: no row has one of ``variants``.
    """
    rows = where(df, method="dexh2r", embodiment=embodiment, split=split)
    studied = where(rows, variant=variants)
    if studied.empty:
        raise TableDataError(
            f"{caller}: no dexh2r rows with variants {', '.join(variants)} for "
            f"embodiment {embodiment}, split {split} in the results"
        )
    rows = where(rows, variant=[DEFAULT_VARIANT, *variants])
    rows = one_budget(rows, budget, caller, deciding=studied)
    return matched_seeds(rows, where(rows, variant=variants))


def ablation_panels(
    df: pd.DataFrame, embodiment: str, split: str, caller: str, budget: str | None = None
) -> list[tuple[tuple[str, str, dict[str, str]], pd.DataFrame]]:
    """``(sub_table, rows)`` for each entry of :data:`ABLATIONS` with rows of its ablation
    variants: :func:`select_ablation` of those variants, so that each sub-table compares the
    default on the seeds its own ablations ran. The budget is chosen once, over all ablation
    rows.

    Raises:
        TableDataError: no row has an ablation variant.
    """
    every = select_ablation(df, embodiment, split, caller, budget)
    chosen = str(every["budget"].iloc[0])
    present = set(every["variant"])
    panels = []
    for sub_table in ABLATIONS:
        studied = [v for v in sub_table[-1] if v != DEFAULT_VARIANT and v in present]
        if studied:
            rows = select_ablation(df, embodiment, split, caller, chosen, variants=studied)
            panels.append((sub_table, rows))
    return panels


def table_ablation(
    df: pd.DataFrame,
    embodiment: str = "leap_ur5e",
    split: str = "test_unseen",
    *,
    budget: str | None = None,
) -> str:
    """The paper's two ablation sub-tables of ``dexh2r`` (see :data:`ABLATIONS`).

    a) Ours / w/o data aug / w/o prim actions; b) Ours / w/o contacts / w/o dense reward, each
    on ``embodiment`` and ``split``. Each sub-table's "Ours" is the default on the seeds its
    own ablation variants ran (:func:`ablation_panels`); the caption names each row's seeds
    where they differ. Variants without rows are left out, and so is a sub-table with none of
    its ablation variants. Best per sub-table column in bold.

    Raises:
        TableDataError: no row has one of the ablation variants.
    """
    panels, seeds, shown = [], {}, []
    header = [latex.row(["Method", *latex.METRIC_HEADERS.values()])]
    for (sub_caption, label, labels), rows in ablation_panels(
        df, embodiment, split, "table_ablation", budget
    ):
        groups = latex.summaries(rows, ["variant"])
        variants = [v for v in labels if v in groups]
        bold = latex.best_metrics({v: groups[v] for v in variants})
        block = [latex.row([labels[v], *latex.metric_cells(groups[v], bold[v])]) for v in variants]
        tabular = latex.tabular(
            "ccccc", r"\linewidth", header, [block], r"\cmidrule(lr){1-1} \cmidrule(lr){2-5}"
        )
        panels.append(latex.minipage(sub_caption, label, tabular))
        letter = sub_caption.split()[0]
        for j, (v, row_seeds) in enumerate(latex.seeds_per_row(rows, "variant", labels).items()):
            seeds[f"{letter} {labels[v]}" if j == 0 else labels[v]] = row_seeds
        shown.append(rows)
    rows = pd.concat(shown)
    rows = rows[~rows.index.duplicated()]  # the default's rows shared by both sub-tables
    hand = latex.latex_escape(display_name(embodiment, EMBODIMENTS))
    on = latex.latex_escape(display_name(split, SPLITS).lower())
    caption = (
        rf"Ablation studies of the two stages ({hand}, {on}, "
        rf"{latex.budget_text(rows, per_row='variant')}). "
        rf"{latex.CELL_NOTE} {latex.BOLD_NOTE}{latex.seeds_note(seeds)}"
    )
    return latex.document(rows, df, "table", caption, "table:ablation", latex.join_panels(panels))
