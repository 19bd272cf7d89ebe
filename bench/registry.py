"""A small typed registry, one per kind (embodiment, object set, retargeter, policy).

Our own modules fill a registry by calling :meth:`Registry.register`; third-party
packages extend it through the entry-point group named at construction, e.g.::

    [project.entry-points."bench.retargeters"]
    my_retargeter = "my_pkg.module:factory"

Entry points are loaded lazily, on the first lookup that needs them.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable, Iterable, Iterator
from importlib.metadata import entry_points
from typing import Generic, TypeVar

from bench.errors import DuplicateNameError, PluginError, UnknownNameError

T = TypeVar("T")


class Registry(Generic[T]):
    """Maps names to entries of one kind.

    Args:
        kind: What the entries are, used in error messages ("embodiment").
        entry_point_group: Entry-point group scanned for third-party entries,
            or None for a registry closed to plugins.
    """

    def __init__(self, kind: str, entry_point_group: str | None = None):
        self.kind = kind
        self.entry_point_group = entry_point_group
        self._entries: dict[str, T] = {}
        self._plugins_loaded = entry_point_group is None

    def register(self, name: str, entry: T) -> T:
        """Adds ``entry`` under ``name``; raises DuplicateNameError if taken."""
        if name in self._entries:
            raise DuplicateNameError(f"{self.kind} '{name}' is already registered.")
        self._entries[name] = entry
        return entry

    def decorator(self, name: str) -> Callable[[T], T]:
        """Registers the decorated object under ``name``."""

        def wrap(entry: T) -> T:
            return self.register(name, entry)

        return wrap

    def _load_plugins(self) -> None:
        if self._plugins_loaded:
            return
        self._plugins_loaded = True
        for ep in entry_points(group=self.entry_point_group):
            if ep.name in self._entries:
                continue
            try:
                entry = ep.load()
            except Exception as exc:  # a broken plugin must be named, not crash opaquely
                raise PluginError(
                    f"{self.kind} plugin '{ep.name}' ({ep.value}) failed to load: {exc!r}"
                ) from exc
            self._entries[ep.name] = entry

    def get(self, name: str) -> T:
        """Returns the entry for ``name``; raises UnknownNameError listing the valid names."""
        if name not in self._entries:
            self._load_plugins()
        if name not in self._entries:
            raise UnknownNameError(self.kind, name, self._entries)
        return self._entries[name]

    def names(self) -> list[str]:
        """Sorted names of every entry, plugins included."""
        self._load_plugins()
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        self._load_plugins()
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())


def import_modules(package: str, path: Iterable[str]) -> None:
    """Imports every module of ``package`` (its ``__path__``) in name order, so that the
    modules that register an entry at import time fill their registry."""
    for module in sorted(pkgutil.iter_modules(path), key=lambda m: m.name):
        importlib.import_module(f"{package}.{module.name}")
