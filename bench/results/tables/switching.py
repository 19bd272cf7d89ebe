"""The switching-step study of DexH2R: its rows, one per switching step, and the table."""

from __future__ import annotations

from typing import Final

import pandas as pd
from omegaconf import OmegaConf

from bench.paths import CONF_DIR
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

SWITCHING_COLUMN: Final = "switching_step"
"""The column the study reads its steps from: each DexH2R cell's ``methods.dexh2r.switching_step``
as stored in the cell's config (``python -m bench.tables`` adds it, see
:func:`bench.tables.with_switching_steps`), −1 for rows of other methods."""

SWITCHING_PREFIX: Final = "switch_"
"""Variants of the study are named ``switch_<name>`` (``conf/variant/switch_*.yaml``)."""


def configured_switching_step(variant: str) -> int:
    """The step the configs give ``variant``: ``methods.dexh2r.switching_step`` of
    ``conf/variant/<variant>.yaml``, else the method's own (``conf/policy/dexh2r.yaml``).

    For variants that have no stored rows (a study row the paper reports that was not run).
    """
    variant_file = CONF_DIR / "variant" / f"{variant}.yaml"
    if variant_file.is_file():
        step = OmegaConf.select(OmegaConf.load(variant_file), "methods.dexh2r.switching_step")
        if step is not None:
            return int(step)
    return int(OmegaConf.load(CONF_DIR / "policy" / "dexh2r.yaml").switching_step)


def select_switching(
    df: pd.DataFrame, embodiment: str, split: str, caller: str, budget: str | None = None
) -> pd.DataFrame:
    """The ``dexh2r`` rows of the switching-step study, with a ``step`` column.

    The study's rows are variants ``switch_*`` and ``default``, the latter on the seeds of the
    ``switch_*`` rows only (:func:`matched_seeds`). A row's step is the one its cell ran with,
    the :data:`SWITCHING_COLUMN` read from the cell's stored config, never the variant's name.

    Raises:
        TableDataError: no row has a ``switch_*`` variant, or ``df`` has no
            :data:`SWITCHING_COLUMN`.
    """
    if SWITCHING_COLUMN not in df:
        raise TableDataError(
            f"{caller}: the rows have no {SWITCHING_COLUMN} column; read them with "
            "bench.tables.with_switching_steps, which takes it from each cell's stored config"
        )
    rows = where(df, method="dexh2r", embodiment=embodiment, split=split)
    switched = rows[rows["variant"].str.startswith(SWITCHING_PREFIX)]
    if switched.empty:
        raise TableDataError(
            f"{caller}: no dexh2r rows with variants {SWITCHING_PREFIX}* for embodiment "
            f"{embodiment}, split {split} in the results"
        )
    rows = where(rows, variant=[DEFAULT_VARIANT, *switched["variant"].unique()])
    rows = one_budget(rows, budget, caller, deciding=switched).assign(
        step=lambda frame: frame[SWITCHING_COLUMN]
    )
    return matched_seeds(rows, rows[rows["variant"] != DEFAULT_VARIANT])


def table_switching(
    df: pd.DataFrame,
    embodiment: str = "leap_ur5e",
    split: str = "test_seen",
    *,
    budget: str | None = None,
) -> str:
    """The paper's switching-step table: ``dexh2r`` for each switching step.

    Rows: the steps present in ascending order (the steps the cells of variants ``switch_*``
    and ``default`` ran with, :func:`select_switching`), on the seeds the ``switch_*`` variants
    ran (the caption names each row's seeds where they differ); best per column in bold.

    Raises:
        TableDataError: no row has a ``switch_*`` variant.
    """
    rows = select_switching(df, embodiment, split, "table_switching", budget)
    groups = latex.summaries(rows, ["step"])
    steps = sorted(groups)
    bold = latex.best_metrics(groups)
    block = [
        latex.row([str(step), *latex.metric_cells(groups[step], bold[step])]) for step in steps
    ]
    header = [latex.row(["Switching step", *latex.METRIC_HEADERS.values()])]
    hand = latex.latex_escape(display_name(embodiment, EMBODIMENTS))
    on = latex.latex_escape(display_name(split, SPLITS).lower())
    seeds = {f"step {k}": v for k, v in latex.seeds_per_row(rows, "step", steps).items()}
    defaults = sorted(rows.loc[rows["variant"] == DEFAULT_VARIANT, "step"].unique())
    default_note = "".join(f"; step {step} is the default" for step in defaults)
    caption = (
        rf"DexH2R with different switching steps ({hand}, {on}, "
        rf"{latex.budget_text(rows, per_row='step')}{default_note}). "
        rf"{latex.CELL_NOTE} {latex.BOLD_NOTE}"
        f"{latex.seeds_note(seeds)}"
    )
    body = latex.tabular("c|cccc", r"\columnwidth", header, [block])
    return latex.document(rows, df, "table", caption, "table:switching", body)
