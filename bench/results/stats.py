"""Group statistics of episode rows: success rates, tracking errors and bootstrap intervals.

A group is a set of episode rows (one embodiment, method, split, ...), pooled over seeds. With
``n`` episodes and per-episode indicators ``g_i = sr_grasp``, ``f_i = sr_follow``:

- ``SR_grasp = (1/n) Σ g_i`` and ``SR_follow = (1/n) Σ f_i``;
- ``E_p = mean{e_p_i : f_i}`` and ``E_r = mean{e_r_i : f_i}`` (the errors are NaN unless the
  episode followed its trajectory), NaN when no episode of the group succeeded.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Final

import numpy as np
import pandas as pd
import scipy.stats

from bench.eval.metrics import curve_window  # noqa: F401 (re-exported)

METRICS: Final = ("sr_grasp", "sr_follow", "e_p", "e_r")
"""The paper's four metrics, in the order of its tables."""

RATE_METRICS: Final = frozenset({"sr_grasp", "sr_follow"})
"""Metrics that are success rates (higher is better); the others are errors (lower is better)."""


def bootstrap_ci(
    values: object,
    *,
    statistic: Callable[..., object] = np.mean,
    confidence: float = 0.95,
    resamples: int = 2000,
    seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of ``statistic`` over ``values``.

    Draws ``B = resamples`` samples ``x*_b`` of size ``n`` with replacement from the ``n``
    values (the episodes), computes ``θ*_b = statistic(x*_b)`` and returns the
    ``α/2`` and ``1 − α/2`` quantiles of ``{θ*_b}``, with ``α = 1 − confidence``
    (:func:`scipy.stats.bootstrap`, ``method="percentile"``). The resampling is seeded, so
    equal inputs give equal intervals.

    Args:
        values: One-dimensional numbers (bools count as 0/1), at least one.
        statistic: Reduces a sample; must accept ``axis`` (``np.mean``, ``np.median``, ...).
        confidence: Coverage of the interval, in (0, 1).
        resamples: Bootstrap samples ``B``.
        seed: Seed of the resampling.

    Returns:
        ``(low, high)``; ``(θ, θ)`` with ``θ = statistic(values)`` when there is a single
        value or all values are equal (every resample is then the sample itself).

    Raises:
        ValueError: ``values`` is empty or not one-dimensional.
    """
    sample = np.asarray(values, dtype=float)
    if sample.ndim != 1 or sample.size == 0:
        raise ValueError(f"bootstrap_ci needs a non-empty 1-D sample, got shape {sample.shape}")
    if np.all(sample == sample[0]):
        point = float(statistic(sample))
        return point, point
    result = scipy.stats.bootstrap(
        (sample,),
        statistic,
        n_resamples=resamples,
        confidence_level=confidence,
        method="percentile",
        rng=np.random.default_rng(seed),
    )
    interval = result.confidence_interval
    return float(interval.low), float(interval.high)


@dataclass(frozen=True)
class Estimate:
    """One metric of one group.

    Attributes:
        value: The metric (a fraction for success rates, m or rad for errors); NaN when
            ``n == 0``.
        n: How many values it averages: the group's episodes for a success rate, its
            successful episodes for an error.
        ci: 95 % percentile bootstrap interval over episodes, for success rates of groups of
            at least two episodes; ``None`` otherwise.
    """

    value: float
    n: int
    ci: tuple[float, float] | None = None

    @property
    def half_width(self) -> float | None:
        """``(high − low) / 2`` of :attr:`ci`, or ``None``."""
        return None if self.ci is None else (self.ci[1] - self.ci[0]) / 2


def metric_means(rows: pd.DataFrame) -> dict[str, float]:
    """The four metrics of a group of episode rows without CIs: SR means over every row,
    E_p and E_r means over the rows that have them (the SR_follow episodes); NaN if none."""
    return {metric: metric_values(rows, metric).mean() for metric in METRICS}


def metric_values(rows: pd.DataFrame, metric: str) -> pd.Series:
    """The values a metric averages: every row for SR, the non-NaN ones for E_p and E_r."""
    values = rows[metric].astype(float)
    return values if metric in RATE_METRICS else values.dropna()


def summarize(rows: pd.DataFrame) -> dict[str, Estimate]:
    """The four metrics of a group of episode rows (see the module docstring).

    Args:
        rows: Episode rows with the columns ``sr_grasp``, ``sr_follow``, ``e_p``, ``e_r``.

    Returns:
        Metric name (:data:`METRICS`) → :class:`Estimate`.
    """
    out: dict[str, Estimate] = {}
    for metric in METRICS:
        values = metric_values(rows, metric).to_numpy()
        ci = bootstrap_ci(values) if metric in RATE_METRICS and values.size >= 2 else None
        value = float(values.mean()) if values.size else float("nan")
        out[metric] = Estimate(value=value, n=int(values.size), ci=ci)
    return out
