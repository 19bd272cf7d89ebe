"""Which rows a table uses: known names in table order, filters, one budget, matched seeds."""

from __future__ import annotations

from collections.abc import Collection, Iterable, Mapping
from typing import Final

import numpy as np
import pandas as pd

from bench.errors import BenchError
from bench.eval.method_names import DISPLAY_NAMES
from bench.human.splits import TEST_SPLITS

METHODS: Final = DISPLAY_NAMES
"""Known method name → display name, in table order (unknown methods follow, sorted)."""


EMBODIMENTS: Final = {
    "leap_ur5e": "LEAP Hand",
    "allegro_gen3": "Allegro Hand",
    "shadow_ur10e": "Shadow Hand",
    "leap_ur5e_left": "LEAP Hand (left)",
    "allegro_gen3_left": "Allegro Hand (left)",
    "shadow_ur10e_left": "Shadow Hand (left)",
}
"""Known embodiment name → display name, in table order (a new embodiment: its name)."""


SPLITS: Final = dict(zip(TEST_SPLITS, ("Seen objects", "Unseen objects"), strict=True))
"""Known test split → display name, in table order."""


BUDGETS: Final = ("paper", "cpu", "smoke")
"""Budgets from the most to the least thorough."""


DEFAULT_VARIANT: Final = "default"


class TableDataError(BenchError, ValueError):
    """The results hold no rows for a table (or figure); the message names what is missing."""


def display_name(name: str, known: Mapping[str, str]) -> str:
    """The display name of a known method, embodiment or split; other names verbatim."""
    return known.get(name, name)


def ordered(names: Iterable[str], known: Mapping[str, str]) -> list[str]:
    """The distinct ``names``: known ones in ``known``'s order, then the others sorted."""
    present = set(names)
    return [n for n in known if n in present] + sorted(present - set(known))


def where(df: pd.DataFrame, **conditions: str | Collection[str]) -> pd.DataFrame:
    """Rows whose column equals the value (a string) or is one of the values (a collection)."""
    mask = np.ones(len(df), dtype=bool)
    for column, value in conditions.items():
        values = [value] if isinstance(value, str) else list(value)
        mask &= df[column].isin(values).to_numpy()
    return df[mask]


def one_budget(
    rows: pd.DataFrame,
    budget: str | None,
    caller: str,
    deciding: pd.DataFrame | None = None,
) -> pd.DataFrame:
    """The rows of ``budget``; when ``None``, of the most thorough budget of ``deciding``.

    Args:
        rows: The candidate rows.
        budget: A budget name, or ``None`` to choose one.
        caller: Names the table in error messages.
        deciding: The rows whose budgets are candidates (default ``rows``): a study picks the
            budget of its variant rows, not of the default rows it compares them with.

    Raises:
        TableDataError: no row (of ``deciding``) has ``budget``.
    """
    decide = rows if deciding is None else deciding
    present = ordered(decide["budget"], dict.fromkeys(BUDGETS, ""))
    chosen = present[0] if budget is None and present else budget
    if chosen not in present:
        raise TableDataError(
            f"{caller}: no rows of budget {budget} (budgets present: {', '.join(present)})"
        )
    return rows[rows["budget"] == chosen]


def select_default(df: pd.DataFrame, caller: str, budget: str | None = None) -> pd.DataFrame:
    """The default-variant episode rows of one budget.

    Raises:
        TableDataError: there are none.
    """
    candidates = where(df, variant=DEFAULT_VARIANT)
    if candidates.empty:
        raise TableDataError(f"{caller}: no rows with variant default in the results")
    return one_budget(candidates, budget, caller)


def matched_seeds(rows: pd.DataFrame, studied: pd.DataFrame) -> pd.DataFrame:
    """``rows`` on the seeds of ``studied`` only.

    A study compares its variants with the default on the same seeds: the default usually ran
    more seeds than the variants, and pooling those would compare different training runs.
    """
    return rows[rows["seed"].isin(studied["seed"].unique())]
