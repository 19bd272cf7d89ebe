"""The paper's method names: one list, registered under those names, in the tables' order."""

from __future__ import annotations

from bench.eval.method_names import DISPLAY_NAMES, KINEMATIC_METHODS, RL_METHODS
from bench.policies import POLICIES
from bench.retargeters import RETARGETERS


def test_every_paper_method_is_registered_as_its_kind_and_named_in_table_order():
    assert all(name in RETARGETERS for name in KINEMATIC_METHODS)
    assert all(name in POLICIES for name in RL_METHODS)
    assert list(DISPLAY_NAMES) == [*KINEMATIC_METHODS, *RL_METHODS]
