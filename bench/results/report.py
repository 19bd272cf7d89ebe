"""Our table_simulation and DexH2R studies next to the paper's numbers, as Markdown.

The paper's numbers live in ``paper_tables/paper_reported.csv`` (long format, one value per
row; success rates as fractions, errors in m and rad, times in hours). For each cell
(embodiment, split, method, metric) of table_simulation, and each (variant, metric) of the
ablation and switching-step studies, the report shows ours, the paper's and
``Δ = ours − paper`` (in percentage points for success rates), with the 95 % bootstrap
interval of our success rates and the number ``n`` of values our number averages.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Final

import pandas as pd

from bench.errors import DataFormatError
from bench.results.stats import METRICS, RATE_METRICS, Estimate, summarize
from bench.results.tables import (
    ABLATION_LABELS,
    DEFAULT_VARIANT,
    EMBODIMENTS,
    METHODS,
    SPLITS,
    STALE_NOTE,
    TableDataError,
    configured_switching_step,
    display_name,
    ordered,
    seed_list,
    select_ablation,
    select_default,
    select_switching,
    stale_mark,
    where,
)

REPORTED_COLUMNS: Final = ("table", "embodiment", "split", "method", "variant", "object", "metric")
"""The text columns of the reported-numbers CSV; ``value`` (float) follows them."""

STUDIES: Final = (
    ("table_ablation", "leap_ur5e", "test_unseen"),
    ("table_switching", "leap_ur5e", "test_seen"),
)
"""The paper's DexH2R studies: (table, embodiment, split) of the rows it reports."""

METRIC_NAMES: Final = {
    "sr_grasp": "SR_grasp",
    "sr_follow": "SR_follow",
    "e_p": "E_p (m)",
    "e_r": "E_r (rad)",
}


def load_reported(path: str | os.PathLike[str]) -> pd.DataFrame:
    """Reads the paper's reported numbers (empty fields stay empty strings).

    Raises:
        DataFormatError: a column is missing or a value is not a number.
    """
    table = pd.read_csv(Path(path), dtype=str, keep_default_na=False)
    missing = [c for c in (*REPORTED_COLUMNS, "value") if c not in table.columns]
    if missing:
        raise DataFormatError(f"{path}: missing columns {', '.join(missing)}")
    try:
        return table.assign(value=table["value"].astype(float))
    except ValueError as exc:
        raise DataFormatError(f"{path}: a value is not a number ({exc})") from exc


def side_by_side(df: pd.DataFrame, reported: pd.DataFrame, *, budget: str | None = None) -> str:
    """Markdown comparing our table_simulation cells with the paper's.

    One section per (embodiment, split) that either side has; a row per method and metric.
    A method the paper lacks shows ``not in paper``, one we lack ``not run``.

    Args:
        df: Episode rows (default-variant rows of one budget are used, see
            :func:`bench.results.tables.select_default`).
        reported: As :func:`load_reported` returns.
        budget: Budget of our rows; ``None`` takes the most thorough present.

    Raises:
        TableDataError: no default-variant rows (of ``budget``).
    """
    rows = select_default(df, "report", budget)
    paper = where(reported, table="table_simulation")
    paper_values = {
        (r.embodiment, r.split, r.method, r.metric): float(r.value) for r in paper.itertuples()
    }
    ours = {key: summarize(group) for key, group in rows.groupby(["embodiment", "split", "method"])}
    seeds = ", ".join(str(s) for s in sorted(rows["seed"].unique()))
    lines = [
        "# table_simulation: ours versus the paper",
        "",
        f"Ours: budget {rows['budget'].iloc[0]}, {len(rows)} episodes (variant default), "
        f"seeds {seeds}; success rates pooled over seeds with the 95 % percentile bootstrap "
        "interval over episodes. Δ = ours − paper (percentage points for success rates). "
        "n: episodes averaged (for E_p, E_r: the episodes that followed their trajectory)."
        + (f" Methods {STALE_NOTE.format(mark='†')}." if stale_mark(rows) else ""),
    ]
    keys = set(ours) | {key[:3] for key in paper_values}
    for embodiment in ordered((k[0] for k in keys), EMBODIMENTS):
        for split in ordered((k[1] for k in keys if k[0] == embodiment), SPLITS):
            lines += [
                "",
                f"## {display_name(embodiment, EMBODIMENTS)}, {display_name(split, SPLITS)}",
                "",
                "| Method | Metric | Ours | 95 % CI | Paper | Δ | n |",
                "|---|---|---|---|---|---|---|",
            ]
            methods = ordered((k[2] for k in keys if k[:2] == (embodiment, split)), METHODS)
            for method in methods:
                mark = stale_mark(where(rows, embodiment=embodiment, split=split, method=method))
                name = display_name(method, METHODS) + (" †" if mark else "")
                for metric in METRICS:
                    estimate = ours.get((embodiment, split, method), {}).get(metric)
                    reported_value = paper_values.get((embodiment, split, method, metric))
                    lines.append(_line(name, metric, estimate, reported_value))
    return "\n".join(lines) + "\n"


def studies_side_by_side(
    df: pd.DataFrame, reported: pd.DataFrame, *, budget: str | None = None
) -> str:
    """Markdown comparing our DexH2R ablation and switching-step rows with the paper's.

    One section per entry of :data:`STUDIES`, on the paper's embodiment and split, with a row
    per variant and metric. Ours are the rows :func:`bench.results.tables.select_ablation` and
    :func:`~bench.results.tables.select_switching` give (the default on the seeds the study's
    variants ran), pooled over those seeds; a study without rows of ours shows ``not run``.

    Args:
        df: Episode rows.
        reported: As :func:`load_reported` returns.
        budget: Budget of our rows; ``None`` takes the most thorough of the study's variants.
    """
    lines: list[str] = []
    for table, embodiment, split in STUDIES:
        select = select_ablation if table == "table_ablation" else select_switching
        try:
            rows = select(df, embodiment, split, table, budget)
        except TableDataError:
            rows = df.iloc[:0]
        paper = where(reported, table=table, embodiment=embodiment, split=split)
        paper_values = {(r.variant, r.metric): float(r.value) for r in paper.itertuples()}
        ours = {variant: summarize(group) for variant, group in rows.groupby("variant")}
        variants = set(ours) | {variant for variant, _ in paper_values}
        labels = _study_labels(table, variants, rows)
        hand, on = display_name(embodiment, EMBODIMENTS), display_name(split, SPLITS)
        if len(rows):
            scope = f"budget {rows['budget'].iloc[0]}, {seed_list(rows['seed'].unique())}"
        else:
            scope = "not run"
        lines += [
            "",
            f"# {table}: ours versus the paper ({hand}, {on}, DexH2R)",
            "",
            f"Ours: {scope}; success rates pooled over seeds, as in `{table}.tex`.",
            "",
            "| Variant | Metric | Ours | 95 % CI | Paper | Δ | n |",
            "|---|---|---|---|---|---|---|",
        ]
        for variant, label in labels.items():
            for metric in METRICS:
                estimate = ours.get(variant, {}).get(metric)
                lines.append(_line(label, metric, estimate, paper_values.get((variant, metric))))
    return "\n".join(lines) + "\n"


def _study_labels(table: str, variants: set[str], rows: pd.DataFrame) -> dict[str, str]:
    """Variant → row label of a study, in the paper's row order: ablations as in
    table_ablation (unknown ones last, by name), switching steps ascending (the step a variant's
    ``rows`` ran with, else the one its config gives, :func:`configured_switching_step`)."""
    if table == "table_ablation":
        return {v: ABLATION_LABELS.get(v, v) for v in ordered(variants, ABLATION_LABELS)}
    ran = dict(zip(rows["variant"], rows["step"], strict=True)) if len(rows) else {}
    steps = {v: int(ran[v]) if v in ran else configured_switching_step(v) for v in variants}
    return {
        v: f"step {steps[v]}" + (" (default)" if v == DEFAULT_VARIANT else "")
        for v in sorted(variants, key=steps.__getitem__)
    }


def _line(label: str, metric: str, ours: Estimate | None, paper: float | None) -> str:
    """One Markdown row of ``label``: ours, its interval, the paper's value, the difference
    and ``n``."""
    name = label.replace("|", r"\|")
    if ours is None:
        cells = ["not run", "", _shown(metric, paper), "", ""]
    else:
        interval = (
            f"[{_shown(metric, ours.ci[0], unit=False)}, {_shown(metric, ours.ci[1], unit=False)}]"
            if ours.ci is not None
            else ""
        )
        mine = _shown(metric, ours.value) if ours.n else "--"
        if paper is None:
            theirs, delta = "not in paper", ""
        else:
            theirs = _shown(metric, paper)
            delta = _difference(metric, ours.value - paper) if ours.n else ""
        cells = [mine, interval, theirs, delta, str(ours.n)]
    return "| " + " | ".join([name, METRIC_NAMES[metric], *cells]) + " |"


def _shown(metric: str, value: float, *, unit: bool = True) -> str:
    """``32.0%`` for a success rate (``32.0`` without the unit), ``0.083`` for an error."""
    if metric in RATE_METRICS:
        return f"{100 * value:.1f}" + ("%" if unit else "")
    return f"{value:.3f}"


def _difference(metric: str, delta: float) -> str:
    """A signed difference: percentage points for success rates, three decimals otherwise."""
    return f"{100 * delta:+.1f}" if metric in RATE_METRICS else f"{delta:+.3f}"
