"""Learned closed-loop policies (the RL methods): one registry, one module per method.

A policy factory ``f(context: bench.eval.contract.MethodContext, **config) -> Controller``
is registered under the method's name, by our modules or by third-party packages in the
``bench.policies`` entry-point group; the evaluation harness rolls the returned controller
out exactly like a retargeter (:mod:`bench.eval.rollout`). A factory may carry
``config_class`` (the ``kw_only`` dataclass of its options, ``methods.<name>``) and
``training_class`` (that of ``budget.training.<name>``): the harness builds both from the
job's config before any cell runs, so that a bad key or value stops the job up front.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from bench.registry import Registry

PolicyFactory = Callable[..., Any]
POLICIES: Registry[PolicyFactory] = Registry("policy", "bench.policies")

__all__ = ["POLICIES", "PolicyFactory"]

from bench.policies import dexh2r as _dexh2r  # noqa: E402,F401
from bench.policies import vividex_sp as _vividex_sp  # noqa: E402,F401
