"""Kinematic retargeters: one registry, one module per method, plugins by entry point.

A module of this package registers its retargeter when imported (``RETARGETERS.register``),
and every module here is imported with the package, so a new method is one new module (plus
its ``conf/retargeter/<name>.yaml``). A third-party package registers a retargeter factory
``f(kinematics, **config) -> Retargeter`` in the ``bench.retargeters`` entry-point group;
``make_retargeter`` finds it by name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from bench.errors import PluginError
from bench.registry import Registry, import_modules
from bench.retargeters.base import Retargeter, RetargeterConfig, RetargetingFailure, RetargetResult
from bench.retargeters.kinematics import RobotKinematics

RetargeterFactory = Callable[..., Retargeter]
RETARGETERS: Registry[RetargeterFactory] = Registry("retargeter", "bench.retargeters")


def make_retargeter(name: str, kinematics: RobotKinematics, **config: Any) -> Retargeter:
    """Builds the retargeter registered as ``name``; UnknownNameError lists every registered name.

    Raises:
        PluginError: a plugin's factory raised; the message names the plugin.
    """
    factory = RETARGETERS.get(name)
    try:
        retargeter = factory(kinematics, **config)
    except Exception as exc:
        raise PluginError(f"retargeter '{name}' ({factory!r}) failed to build: {exc!r}") from exc
    if not isinstance(retargeter, Retargeter):
        raise PluginError(
            f"retargeter '{name}' returned {type(retargeter).__name__}, not a bench Retargeter"
        )
    return retargeter


__all__ = [
    "RETARGETERS",
    "RetargetResult",
    "Retargeter",
    "RetargeterConfig",
    "RetargetingFailure",
    "RobotKinematics",
    "make_retargeter",
]

import_modules(__name__, __path__)  # each method's module registers it: a new one is picked up
