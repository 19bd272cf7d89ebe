"""Turning Hydra config nodes into bench's typed ``kw_only`` dataclass configs."""

from __future__ import annotations

import math
import types
from collections.abc import Callable, Mapping, Sequence
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any, Literal, TypeVar, Union, get_args, get_origin, get_type_hints

import yaml
from omegaconf import DictConfig, OmegaConf

from bench.errors import BenchError

T = TypeVar("T")


class ConfigError(BenchError, ValueError):
    """A config value is invalid (unknown key, value outside its allowed set, missing folder)."""


class InvalidValue(ConfigError):
    """A config field's value is out of range; :func:`dataclass_from_cfg` adds the group.

    Raised by the ``__post_init__`` of config dataclasses through :func:`require`.
    """

    def __init__(self, key: str, value: Any, expected: str):
        self.key, self.value, self.expected = key, value, expected
        super().__init__(f"{key}={value!r} is not valid: expected {expected}.")


def require(ok: bool, key: str, value: Any, expected: str) -> None:
    """Raises :class:`InvalidValue` for ``key=value`` unless ``ok``."""
    if not ok:
        raise InvalidValue(key, value, expected)


def _to_tuples(value: Any) -> Any:
    if isinstance(value, list):
        return tuple(_to_tuples(v) for v in value)
    return value


def describe(hint: Any) -> str:
    """What a value of type ``hint`` looks like in a config, in words."""
    origin, args = get_origin(hint), get_args(hint)
    if origin in (Union, types.UnionType):
        return " or ".join("null" if a is type(None) else describe(a) for a in args)
    if origin is Literal:
        return "one of " + ", ".join(map(str, args))
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return f"a list of {describe(args[0])}s"
        return f"a list of {len(args)}: " + ", ".join(describe(a) for a in args)
    words = {bool: "true or false", int: "an integer", float: "a number", str: "a string"}
    if hint in words:
        return words[hint]
    if origin is dict or hint is dict or is_dataclass(hint):
        return "a mapping"
    return getattr(hint, "__name__", str(hint))


def matches(value: Any, hint: Any) -> bool:
    """Whether ``value`` (a YAML value) is of type ``hint``: bools are not numbers, an integer
    is a number, a list stands for a tuple, numbers must be finite."""
    origin, args = get_origin(hint), get_args(hint)
    if hint is Any:
        return True
    if origin in (Union, types.UnionType):
        return any(matches(value, a) for a in args)
    if hint is type(None):
        return value is None
    if origin is Literal:
        return value in args
    if hint is bool:
        return isinstance(value, bool)
    if hint is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if hint is float:
        return (
            isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)
        )
    if hint is str:
        return isinstance(value, str)
    if origin is tuple:
        if not isinstance(value, list | tuple):
            return False
        if len(args) == 2 and args[1] is Ellipsis:
            return all(matches(v, args[0]) for v in value)
        return len(value) == len(args) and all(
            matches(v, a) for v, a in zip(value, args, strict=True)
        )
    if origin is dict or hint is dict or is_dataclass(hint):
        return isinstance(value, Mapping) or (is_dataclass(hint) and isinstance(value, hint))
    return True


def dataclass_from_cfg(cls: type[T], node: DictConfig | dict[str, Any] | None, group: str) -> T:
    """An instance of dataclass ``cls`` from config ``node`` (YAML lists become tuples).

    Keys absent from ``node`` keep the dataclass defaults; a nested dataclass field takes a
    nested mapping.

    Raises:
        ConfigError: an unknown key (the message lists the valid ones, prefixed by ``group``),
            a value of the wrong type (:func:`matches`; a Literal field's value outside its
            choices), or one that the dataclass's ``__post_init__`` rejects (:func:`require`).
    """
    if node is None:
        return cls()
    values = (
        OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else dict(node)
    )
    assert isinstance(values, dict)
    known = {f.name for f in fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(values) - known)
    if unknown:
        raise ConfigError(
            f"Unknown {group} config key(s) {', '.join(unknown)}. Valid {group} keys: {', '.join(sorted(known))}."
        )
    hints = get_type_hints(cls)
    kwargs = {}
    for key, value in values.items():
        hint = hints[key]
        if not matches(value, hint):
            raise ConfigError(f"{group}.{key}={value!r} is not valid: expected {describe(hint)}.")
        if is_dataclass(hint) and isinstance(value, dict):
            kwargs[key] = dataclass_from_cfg(hint, value, f"{group}.{key}")
        else:
            kwargs[key] = _to_tuples(value)
    try:
        return cls(**kwargs)
    except InvalidValue as exc:
        raise ConfigError(f"{group}.{exc}") from exc
    except ConfigError:
        raise
    except (TypeError, ValueError) as exc:  # a __post_init__ check of a plugin or older config
        raise ConfigError(f"{group}: {exc}") from exc


def without_left_out(values: Mapping[str, Any], left_out: Mapping[str, Any]) -> dict[str, Any]:
    """``values`` without the entries of ``left_out`` that hold their listed value: fields added
    after results were stored stay out of keys at the value those results used."""
    return {k: v for k, v in values.items() if not (k in left_out and left_out[k] == v)}


def expand_selection(
    selection: str | Sequence[str],
    sets: Mapping[str, Sequence[str]],
    known: Sequence[str],
    unknown: Callable[[str], Exception],
) -> tuple[str, ...]:
    """The names of ``selection`` (a name, a set's name, or a list of either), in order, once each.

    Raises:
        The exception ``unknown(item)`` for an item that is neither a known name nor a set.
    """
    items = [selection] if isinstance(selection, str) else list(selection)
    names: list[str] = []
    for item in map(str, items):
        if item in sets:
            names += sets[item]
        elif item in known:
            names.append(item)
        else:
            raise unknown(item)
    return tuple(dict.fromkeys(names))


def check_yaml_files(*roots: Path) -> None:
    """Parses every ``*.yaml`` under ``roots``; the first malformed one is one line.

    Raises:
        ConfigError: ``<file>:<line>:<column>: <problem>`` for a file that is not valid YAML.
    """
    for root in roots:
        for path in sorted(Path(root).rglob("*.yaml")):
            try:
                yaml.safe_load(path.read_text())
            except yaml.YAMLError as exc:
                mark = getattr(exc, "problem_mark", None)
                where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark else str(path)
                problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
                raise ConfigError(f"{where}: malformed YAML: {problem}") from exc
