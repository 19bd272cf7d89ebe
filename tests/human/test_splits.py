"""Train / test_seen / test_unseen splits: disjoint, deterministic, order-independent."""

from __future__ import annotations

import random

import numpy as np
import pytest

from bench.errors import UnknownNameError
from bench.human.demonstration import Demonstration
from bench.human.splits import SplitConfig, Splits, split_demonstrations
from bench.objects import SEEN_OBJECTS, UNSEEN_OBJECTS

PER_OBJECT = 25  # about as many as DexYCB has per object


def _demo(name: str, index: int) -> Demonstration:
    return Demonstration(
        demo_id=f"synthetic/{name}/{index:04d}",
        object_name=name,
        keypoints=np.zeros((1, 21, 3)),
        object_pos=np.zeros((1, 3)),
        object_quat=np.array([[1.0, 0.0, 0.0, 0.0]]),
        fps=30.0,
        contact_frame=0,
        lift_frame=0,
    )


@pytest.fixture(scope="module")
def demos() -> list[Demonstration]:
    names = (*SEEN_OBJECTS, *UNSEEN_OBJECTS)
    return [_demo(name, i) for name in names for i in range(PER_OBJECT)]


def _ids(split: tuple[Demonstration, ...]) -> list[str]:
    return [d.demo_id for d in split]


def test_splits_are_disjoint_and_cover_the_input(demos: list[Demonstration]):
    splits = split_demonstrations(demos)
    splits.assert_disjoint()
    every = _ids(splits.train) + _ids(splits.test_seen) + _ids(splits.test_unseen)
    assert sorted(every) == sorted(d.demo_id for d in demos)
    assert len(set(every)) == len(every)


def test_unseen_objects_only_in_test_unseen(demos: list[Demonstration]):
    splits = split_demonstrations(demos)
    assert {d.object_name for d in splits.test_unseen} == set(UNSEEN_OBJECTS)
    assert len(splits.test_unseen) == len(UNSEEN_OBJECTS) * PER_OBJECT
    seen_side = {d.object_name for d in splits.train + splits.test_seen}
    assert seen_side == set(SEEN_OBJECTS)


def test_twenty_percent_of_each_seen_object_is_test_seen(demos: list[Demonstration]):
    summary = split_demonstrations(demos).summary()
    assert summary["test_seen"]["objects"] == dict.fromkeys(sorted(SEEN_OBJECTS), 5)
    assert summary["train"]["objects"] == dict.fromkeys(sorted(SEEN_OBJECTS), 20)
    assert summary["test_unseen"]["count"] == 100
    assert summary["train"]["count"] + summary["test_seen"]["count"] == 25 * len(SEEN_OBJECTS)


def test_deterministic_and_independent_of_input_order(demos: list[Demonstration]):
    first = split_demonstrations(demos)
    shuffled = list(demos)
    random.Random(7).shuffle(shuffled)
    second = split_demonstrations(shuffled)
    for name in ("train", "test_seen", "test_unseen"):
        assert _ids(getattr(first, name)) == _ids(getattr(second, name))
        assert _ids(getattr(first, name)) == sorted(_ids(getattr(first, name)))


def test_a_seed_picks_other_test_demos_and_an_object_does_not_affect_another(
    demos: list[Demonstration],
):
    base = set(_ids(split_demonstrations(demos).test_seen))
    reseeded = set(_ids(split_demonstrations(demos, SplitConfig(seed=1)).test_seen))
    assert base != reseeded and len(base) == len(reseeded)
    can = "005_tomato_soup_can"
    alone = split_demonstrations([d for d in demos if d.object_name == can])
    assert set(_ids(alone.test_seen)) == {i for i in base if f"/{can}/" in i}


def test_small_objects_get_at_least_one_test_demo():
    name = SEEN_OBJECTS[0]
    two = split_demonstrations([_demo(name, 0), _demo(name, 1)])
    assert (len(two.train), len(two.test_seen)) == (1, 1)
    one = split_demonstrations([_demo(name, 0)])
    assert (len(one.train), len(one.test_seen)) == (1, 0)
    none = split_demonstrations([_demo(name, i) for i in range(5)], SplitConfig(test_fraction=0.0))
    assert len(none.test_seen) == 0


def test_assert_disjoint_names_the_overlap():
    a, b = _demo(SEEN_OBJECTS[0], 0), _demo(SEEN_OBJECTS[0], 1)
    splits = Splits(train=(a, b), test_seen=(b,), test_unseen=())
    with pytest.raises(ValueError, match=r"train & test_seen: synthetic/.*/0001"):
        splits.assert_disjoint()


def test_duplicate_ids_and_unknown_objects_are_refused():
    a = _demo(SEEN_OBJECTS[0], 0)
    with pytest.raises(ValueError, match="Duplicate demo ids: synthetic/"):
        split_demonstrations([a, a])
    with pytest.raises(UnknownNameError):
        split_demonstrations([a.with_updates(object_name="000_nothing")])
    with pytest.raises(ValueError, match="test_fraction"):
        SplitConfig(test_fraction=1.5)
