"""Learned closed-loop policies (the RL methods): one registry, one module per method.

Every module of this package is imported with it, and a method's module registers its
factory, so a new policy is one new module (plus its ``conf/policy/<name>.yaml``).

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

from bench.registry import Registry, import_modules

PolicyFactory = Callable[..., Any]
POLICIES: Registry[PolicyFactory] = Registry("policy", "bench.policies")

__all__ = ["POLICIES", "PolicyFactory"]

import_modules(__name__, __path__)  # each method's module registers it: a new one is picked up
