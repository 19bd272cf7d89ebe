"""Which demonstrations a cell evaluates: the test splits and a budget's fixed subset of them.

Part of the protocol, so that every method (and a learned method choosing its own training
and evaluation trajectories) sees the same demonstrations in the same order.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from itertools import groupby
from typing import Any

import numpy as np

from bench.config import require
from bench.human.demonstration import Demonstration
from bench.human.splits import TEST_SPLITS

SPLITS = TEST_SPLITS
"""The splits a cell may evaluate (:data:`bench.human.splits.TEST_SPLITS`)."""
SPLIT_SETS: Mapping[str, tuple[str, ...]] = {"test": SPLITS}
"""``split=test`` stands for both test splits."""


@dataclass(frozen=True, kw_only=True)
class BudgetConfig:
    """How much to evaluate and train (config group ``budget``).

    Attributes:
        name: ``smoke`` (CI), ``cpu`` (a 2-core machine) or ``paper`` (the paper's scale).
        max_objects: Evaluate only the first N objects of each split (sorted by name); None: all.
        max_per_object: Evaluate at most N demonstrations per object, evenly spaced through the
            object's demonstrations sorted by id (a fixed subset, the same for every method and
            seed); None: all.
        training: Training sizes of the learned methods, by method name.
    """

    name: str = "cpu"
    max_objects: int | None = None
    max_per_object: int | None = 3
    training: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for key in ("max_objects", "max_per_object"):
            value = getattr(self, key)
            require(value is None or value >= 1, key, value, "an integer >= 1, or null for all")


def select_demonstrations(
    demos: tuple[Demonstration, ...], budget: BudgetConfig
) -> list[Demonstration]:
    """The budget's fixed subset of ``demos``, ordered by object then id."""
    ordered = sorted(demos, key=lambda d: (d.object_name, d.demo_id))
    groups = [list(g) for _, g in groupby(ordered, key=lambda d: d.object_name)]
    if budget.max_objects is not None:
        groups = groups[: budget.max_objects]
    chosen = []
    for group in groups:
        n = len(group) if budget.max_per_object is None else min(budget.max_per_object, len(group))
        picks = np.linspace(0, len(group) - 1, n).round().astype(int) if n else []
        chosen += [group[i] for i in dict.fromkeys(picks)]
    return chosen
