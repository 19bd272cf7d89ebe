"""Learned closed-loop policies (the RL methods): one registry, one module per method.

Every module of this package is imported with it, and a method's module registers its
:class:`~bench.eval.contract.MethodEntry` (its ``build(context, **config) -> Controller``, its
option classes, its demonstration subset), so a new policy is one new module (plus its
``conf/policy/<name>.yaml``). The evaluation harness rolls the built controller out exactly
like a retargeter (:mod:`bench.eval.rollout`), and builds the entry's ``config_class``
(``methods.<name>``) and ``training_class`` (``budget.training.<name>``) from the job's config
before any cell runs, so that a bad key or value stops the job up front.

Third-party packages register in the ``bench.policies`` entry-point group: an entry, or (the
older form, still read) a plain factory ``f(context, **config) -> Controller`` that may carry
``config_class``, ``training_class`` and ``select_demonstrations`` attributes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from bench.registry import Registry, import_modules

PolicyFactory = Callable[..., Any]
"""A plugin's plain factory ``f(context, **config) -> Controller`` (the older form)."""
POLICIES: Registry[Any] = Registry("policy", "bench.policies")
"""Name → :class:`~bench.eval.contract.MethodEntry` (or a plugin's :data:`PolicyFactory`)."""

__all__ = ["POLICIES", "PolicyFactory"]

import_modules(__name__, __path__)  # each method's module registers it: a new one is picked up
