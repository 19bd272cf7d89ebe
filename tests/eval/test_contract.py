"""The method contract's old import path still works for one release, with a warning."""

from __future__ import annotations

import importlib
import sys

import pytest

from bench.eval import contract


def test_the_old_home_of_method_context_re_exports_it_with_a_deprecation_warning(monkeypatch):
    monkeypatch.delitem(sys.modules, "bench.eval.methods", raising=False)
    with pytest.warns(DeprecationWarning, match=r"import MethodContext, OpenLoopRetargeting and"):
        old = importlib.import_module("bench.eval.methods")
    assert old.MethodContext is contract.MethodContext
    assert old.OpenLoopRetargeting is contract.OpenLoopRetargeting
    assert old.training_keypoints is contract.training_keypoints
