"""Figures of the results as PNG files (matplotlib's Agg canvas, no display needed).

Success rates are pooled over seeds; error bars are the 95 % percentile bootstrap interval
over episodes (:func:`bench.results.stats.bootstrap_ci`), absent for single-episode groups.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Final

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from bench.eval.metrics import curve_window
from bench.results.schema import FAILURE_REASONS
from bench.results.stats import Estimate, summarize
from bench.results.tables import (
    ABLATION_VARIANTS,
    DEFAULT_VARIANT,
    EMBODIMENTS,
    METHODS,
    SPLITS,
    TableDataError,
    ablation_panels,
    display_name,
    one_budget,
    ordered,
    seed_list,
    select_default,
    select_switching,
    where,
)

RATES: Final = {"sr_grasp": "SR$_{grasp}$", "sr_follow": "SR$_{follow}$"}
"""The success rates plotted, with their legend labels."""


def plot_success(
    df: pd.DataFrame, path: str | os.PathLike[str], *, budget: str | None = None
) -> Path:
    """Grouped bars of SR_grasp and SR_follow per method; a panel per split and embodiment.

    Default-variant rows of one budget (see :func:`bench.results.tables.select_default`).

    Returns:
        ``path``.

    Raises:
        TableDataError: no default-variant rows.
    """
    rows = select_default(df, "plot_success", budget)
    splits = ordered(rows["split"], SPLITS)
    embodiments = ordered(rows["embodiment"], EMBODIMENTS)
    methods = ordered(rows["method"], METHODS)
    fig, axes = _figure(len(splits), len(embodiments), (4.0, 3.2))
    for i, split in enumerate(splits):
        for j, embodiment in enumerate(embodiments):
            groups = where(rows, split=split, embodiment=embodiment)
            estimates = [summarize(where(groups, method=m)) for m in methods]
            names = [display_name(m, METHODS) for m in methods]
            title = f"{display_name(embodiment, EMBODIMENTS)}, {display_name(split, SPLITS)}"
            _rate_bars(axes[i][j], count_labels(names, estimates), estimates, title)
    axes[0][0].legend()
    return _save(fig, path)


def count_labels(names: list[str], estimates: list[dict[str, Estimate]]) -> list[str]:
    """``"Position (99)"``: each bar group's name and episode count, ``"DexH2R (not run)"`` for
    none, so a missing bar is not read as 0 % and a 4-episode bar not as a 99-episode one."""
    return [
        f"{name} ({e['sr_grasp'].n or 'not run'})" for name, e in zip(names, estimates, strict=True)
    ]


def plot_ablation(
    df: pd.DataFrame,
    path: str | os.PathLike[str],
    *,
    embodiment: str = "leap_ur5e",
    budget: str | None = None,
) -> Path:
    """Grouped bars of SR_grasp and SR_follow of ``dexh2r`` per component ablation (the rows of
    ``table_ablation``); a panel per split that has ablation rows, with each sub-table's bars on
    the seeds its ablations ran (:func:`bench.results.tables.ablation_panels`). Where the
    sub-tables' "Ours" ran different seeds, each has its bar, its label naming its seeds.

    Returns:
        ``path``.

    Raises:
        TableDataError: no ablation rows on ``embodiment``.
    """
    studied = where(df, method="dexh2r", embodiment=embodiment, variant=ABLATION_VARIANTS)
    splits = ordered(studied["split"], SPLITS)
    if not splits:
        raise TableDataError(
            f"plot_ablation: no dexh2r rows with variants {', '.join(ABLATION_VARIANTS)} for "
            f"embodiment {embodiment} in the results"
        )
    fig, axes = _figure(1, len(splits), (5.0, 3.4))
    for j, split in enumerate(splits):
        panels = ablation_panels(df, embodiment, split, "plot_ablation", budget)
        ours = {frozenset(where(rows, variant=DEFAULT_VARIANT)["seed"]) for _, rows in panels}
        names, estimates = [], []
        for (*_, labels), rows in panels:
            present = set(rows["variant"])
            for variant in [v for v in labels if v in present]:
                group = where(rows, variant=variant)
                name = labels[variant]
                if variant == DEFAULT_VARIANT and len(ours) > 1:
                    name = f"{name}, {seed_list(group['seed'].unique())}"
                elif variant == DEFAULT_VARIANT and names:
                    continue  # the same "Ours" as the first sub-table's
                names.append(name)
                estimates.append(summarize(group))
        title = f"DexH2R, {display_name(embodiment, EMBODIMENTS)}, {display_name(split, SPLITS)}"
        _rate_bars(axes[0][j], count_labels(names, estimates), estimates, title)
    axes[0][0].legend()
    return _save(fig, path)


def plot_switching(
    df: pd.DataFrame,
    path: str | os.PathLike[str],
    *,
    embodiment: str = "leap_ur5e",
    split: str = "test_seen",
    budget: str | None = None,
) -> Path:
    """SR_grasp and SR_follow of ``dexh2r`` versus the switching step (the paper's figure).

    Returns:
        ``path``.

    Raises:
        TableDataError: no ``switch_*`` rows (see :func:`bench.results.tables.select_switching`).
    """
    rows = select_switching(df, embodiment, split, "plot_switching", budget)
    steps = sorted(rows["step"].unique())
    estimates = [summarize(rows[rows["step"] == step]) for step in steps]
    fig, axes = _figure(1, 1, (5.0, 3.5))
    ax = axes[0][0]
    for metric, label in RATES.items():
        column = [e[metric] for e in estimates]
        ax.errorbar(
            steps,
            [100 * e.value for e in column],
            yerr=_error_bars(column),
            marker="o",
            capsize=3,
            label=label,
        )
    ax.set_xticks(steps)
    ax.set_xlabel("switching step")
    ax.set_ylabel("success rate (%)")
    ax.set_ylim(0, 100)
    ax.set_title(f"DexH2R, {display_name(embodiment, EMBODIMENTS)}, {display_name(split, SPLITS)}")
    ax.legend()
    return _save(fig, path)


def plot_failures(
    df: pd.DataFrame, path: str | os.PathLike[str], *, budget: str | None = None
) -> Path:
    """Stacked bars of the share of each failure reason per method; a panel per embodiment.

    Reasons in :data:`bench.results.schema.FAILURE_REASONS` order (any other value after
    them, sorted); default-variant rows of one budget, both splits pooled.

    Returns:
        ``path``.

    Raises:
        TableDataError: no default-variant rows.
    """
    rows = select_default(df, "plot_failures", budget)
    embodiments = ordered(rows["embodiment"], EMBODIMENTS)
    methods = ordered(rows["method"], METHODS)
    reasons = ordered(rows["failure"], dict.fromkeys(FAILURE_REASONS, ""))
    fig, axes = _figure(1, len(embodiments), (4.0, 3.2))
    x = np.arange(len(methods))
    for j, embodiment in enumerate(embodiments):
        ax = axes[0][j]
        on_hand = where(rows, embodiment=embodiment)
        shares = pd.crosstab(on_hand["method"], on_hand["failure"], normalize="index")
        shares = shares.reindex(index=methods, columns=reasons, fill_value=0.0).fillna(0.0)
        bottom = np.zeros(len(methods))
        for reason in reasons:
            heights = 100 * shares[reason].to_numpy()
            ax.bar(x, heights, 0.7, bottom=bottom, label=reason)
            bottom += heights
        ax.set_xticks(x, [display_name(m, METHODS) for m in methods], rotation=30, ha="right")
        ax.set_ylim(0, 100)
        ax.set_ylabel("episodes (%)")
        ax.set_title(display_name(embodiment, EMBODIMENTS))
    axes[0][-1].legend(title="failure", fontsize="small")
    return _save(fig, path)


def plot_learning_curves(
    training: pd.DataFrame,
    curves: Mapping[str, pd.DataFrame],
    path: str | os.PathLike[str],
    *,
    budget: str | None = None,
) -> Path:
    """SR_grasp and SR_follow of DexH2R's training episodes over env steps, a line per policy.

    A column per embodiment, a row per rate. Each line is one ``dexh2r`` training record of one
    budget (``run`` → its learning curve in ``curves``): solid for the default variant, dashed
    for an ablation, smoothed by a rolling mean over w = max(5, iterations / 10) iterations
    (:func:`~bench.eval.metrics.curve_window`, as ``converged_iteration``; partial windows at
    the start).

    Returns:
        ``path``.

    Raises:
        TableDataError: no ``dexh2r`` training record has a learning curve.
    """
    caller = "plot_learning_curves"
    records = where(training, method="dexh2r")
    records = records[records["run"].isin(list(curves))]
    if records.empty:
        raise TableDataError(
            f"{caller}: no dexh2r training records with learning curves in the results"
        )
    records = one_budget(records, budget, caller)
    records = records.assign(ablation=records["variant"] != DEFAULT_VARIANT).sort_values(
        ["ablation", "variant", "seed"]
    )
    embodiments = ordered(records["embodiment"], EMBODIMENTS)
    fig, axes = _figure(len(RATES), len(embodiments), (4.0, 3.0))
    colors = colormaps["tab20"].colors  # distinct for up to 20 runs per embodiment
    for j, embodiment in enumerate(embodiments):
        for k, record in enumerate(where(records, embodiment=embodiment).itertuples()):
            curve = curves[record.run]
            window = curve_window(len(curve))
            name = f"seed {record.seed}"
            for i, metric in enumerate(RATES):
                axes[i][j].plot(
                    curve["env_steps"] / 1000,
                    100 * curve[metric].rolling(window, min_periods=1).mean(),
                    color=colors[k % len(colors)],
                    linestyle="--" if record.ablation else "-",
                    label=f"{record.variant}, {name}" if record.ablation else name,
                )
        for i, label in enumerate(RATES.values()):
            ax = axes[i][j]
            ax.set_ylim(0, 100)
            ax.set_xlabel("env steps (thousands)")
            ax.set_ylabel(f"training {label} (%)")
            ax.set_title(display_name(embodiment, EMBODIMENTS))
        # one legend per embodiment, in the empty upper part of the top panel (the rates stay
        # far below 100 % at these budgets); the lower panel has the same runs and colours
        axes[0][j].legend(fontsize="x-small", ncol=2, loc="upper left")
    return _save(fig, path)


def _rate_bars(
    ax: Axes, labels: list[str], estimates: list[dict[str, Estimate]], title: str
) -> None:
    """SR_grasp and SR_follow bars side by side per group, with their intervals as error bars."""
    x = np.arange(len(labels))
    width = 0.8 / len(RATES)
    for k, (metric, label) in enumerate(RATES.items()):
        column = [e[metric] for e in estimates]
        ax.bar(
            x + (k - (len(RATES) - 1) / 2) * width,
            [100 * e.value for e in column],
            width,
            yerr=_error_bars(column),
            capsize=3,
            label=label,
        )
    ax.set_xticks(x, labels, rotation=30, ha="right")
    ax.set_ylim(0, 100)
    ax.set_title(title)
    ax.set_ylabel("success rate (%)")


def _figure(rows: int, cols: int, panel: tuple[float, float]) -> tuple[Figure, list[list[Axes]]]:
    """A figure with a ``rows × cols`` grid of axes, each ``panel`` inches."""
    fig = Figure(figsize=(panel[0] * cols, panel[1] * rows), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.subplots(rows, cols, squeeze=False)
    return fig, [list(row) for row in grid]


def _error_bars(estimates: Sequence[Estimate]) -> np.ndarray:
    """Asymmetric error bars (2 × n, percent) from the intervals; 0 where there is none."""
    below = [e.value - e.ci[0] if e.ci is not None else 0.0 for e in estimates]
    above = [e.ci[1] - e.value if e.ci is not None else 0.0 for e in estimates]
    return 100 * np.clip(np.array([below, above]), 0.0, None)


def _save(fig: Figure, path: str | os.PathLike[str]) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=150)
    return path
