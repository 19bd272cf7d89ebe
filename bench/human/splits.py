"""Train / test splits: unseen objects held out, a fixed share of each seen object's demos for testing.

DexH2R leaves 4 of the 20 DexYCB objects out as unseen test objects and trains on the others
(:data:`~bench.objects.UNSEEN_OBJECTS`). Demonstrations of a seen object with ``n`` demos are
split by a rule that depends only on their ids, the object and the seed: sort the ids, permute
them with ``numpy.random.default_rng(h)``, ``h`` the first 8 bytes of
``sha256("<seed>:<object>")``, and send the first ``n_test`` to ``test_seen``, where
``n_test = ⌊f·n + ½⌋`` (rounded half up), raised to 1 when ``f > 0`` and ``n ≥ 2``.
"""

from __future__ import annotations

import hashlib
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from bench.config import require
from bench.human.demonstration import Demonstration
from bench.objects import UNSEEN_OBJECTS, object_spec

TEST_SPLITS = ("test_seen", "test_unseen")
"""The test splits, held-out demonstrations of the seen objects and those of the unseen ones."""
SPLIT_NAMES = ("train", *TEST_SPLITS)
"""Every split, the one place their names are spelled (the harness and the tables use these)."""


@dataclass(frozen=True, kw_only=True)
class SplitConfig:
    """How demonstrations are split.

    Attributes:
        test_fraction: Share ``f`` of each seen object's demonstrations that goes to ``test_seen``.
        seed: Seed of the per-object permutations.
        unseen_objects: Objects whose demonstrations all go to ``test_unseen``.
    """

    test_fraction: float = 0.2
    seed: int = 0
    unseen_objects: tuple[str, ...] = UNSEEN_OBJECTS

    def __post_init__(self) -> None:
        require(
            0.0 <= self.test_fraction <= 1.0,
            "test_fraction",
            self.test_fraction,
            "a fraction in [0, 1]",
        )
        require(self.seed >= 0, "seed", self.seed, "an integer >= 0")
        for name in self.unseen_objects:
            object_spec(name)


@dataclass(frozen=True, kw_only=True)
class Splits:
    """The three splits, each sorted by demo id."""

    train: tuple[Demonstration, ...]
    test_seen: tuple[Demonstration, ...]
    test_unseen: tuple[Demonstration, ...]

    def _named(self) -> dict[str, tuple[Demonstration, ...]]:
        return {name: getattr(self, name) for name in SPLIT_NAMES}

    def summary(self) -> dict[str, dict[str, object]]:
        """Per split ``{"count": n, "objects": {object: n}}``, objects sorted by name."""
        return {
            name: {
                "count": len(demos),
                "objects": dict(sorted(Counter(d.object_name for d in demos).items())),
            }
            for name, demos in self._named().items()
        }

    def assert_disjoint(self) -> None:
        """Raises ValueError naming the demo ids found in more than one split."""
        ids = {name: {d.demo_id for d in demos} for name, demos in self._named().items()}
        overlaps = [
            f"{a} & {b}: {', '.join(sorted(ids[a] & ids[b]))}"
            for a, b in combinations(ids, 2)
            if ids[a] & ids[b]
        ]
        if overlaps:
            raise ValueError(f"Splits overlap ({'; '.join(overlaps)})")


def _object_rng(seed: int, name: str) -> np.random.Generator:
    digest = hashlib.sha256(f"{seed}:{name}".encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))


def _test_count(n: int, fraction: float) -> int:
    count = int(np.floor(fraction * n + 0.5))
    return max(count, 1) if fraction > 0.0 and n >= 2 else count


def split_demonstrations(
    demos: Iterable[Demonstration], config: SplitConfig | None = None
) -> Splits:
    """Splits ``demos`` into train, test_seen and test_unseen (see the module docstring).

    The result depends on the set of demonstrations only, not on their order.

    Raises:
        ValueError: two demonstrations share a demo id.
        UnknownNameError: a demonstration's object is not one of the 20 YCB objects.
    """
    config = config or SplitConfig()
    by_object: dict[str, dict[str, Demonstration]] = {}
    ids_seen: set[str] = set()
    duplicates: set[str] = set()
    for demo in demos:
        object_spec(demo.object_name)
        if demo.demo_id in ids_seen:
            duplicates.add(demo.demo_id)
        ids_seen.add(demo.demo_id)
        by_object.setdefault(demo.object_name, {})[demo.demo_id] = demo
    if duplicates:
        raise ValueError(f"Duplicate demo ids: {', '.join(sorted(duplicates))}")
    train: list[Demonstration] = []
    test_seen: list[Demonstration] = []
    test_unseen: list[Demonstration] = []
    for name, group in by_object.items():
        ids = sorted(group)
        if name in config.unseen_objects:
            test_unseen.extend(group[i] for i in ids)
            continue
        order = _object_rng(config.seed, name).permutation(len(ids))
        n_test = _test_count(len(ids), config.test_fraction)
        test_seen.extend(group[ids[i]] for i in order[:n_test])
        train.extend(group[ids[i]] for i in order[n_test:])

    def by_id(split: list[Demonstration]) -> tuple[Demonstration, ...]:
        return tuple(sorted(split, key=lambda d: d.demo_id))

    return Splits(train=by_id(train), test_seen=by_id(test_seen), test_unseen=by_id(test_unseen))
