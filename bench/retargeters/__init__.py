"""Kinematic retargeters: one registry, one module per method, plugins by entry point.

A third-party package registers a retargeter factory ``f(kinematics, **config) -> Retargeter``
in the ``bench.retargeters`` entry-point group; ``make_retargeter`` finds it by name.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from bench.errors import PluginError
from bench.registry import Registry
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

from bench.retargeters import dexpilot as _dexpilot  # noqa: E402,F401
from bench.retargeters import geort as _geort  # noqa: E402,F401
from bench.retargeters import position as _position  # noqa: E402,F401
from bench.retargeters import vector as _vector  # noqa: E402,F401
