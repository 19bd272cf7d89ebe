"""Embodiments as data: an :class:`EmbodimentSpec` from its YAML config.

An embodiment is ``conf/embodiment/<name>.yaml`` (or a file of a user's config folder on Hydra's
search path): every field of :class:`EmbodimentSpec`, the fingers as a list of
:class:`FingerSpec` mappings, plus the job keys of :data:`JOB_KEYS`. The built-in embodiments are
such files; a job whose ``embodiment`` node names an embodiment nobody registered yet registers
it from the node (:func:`embodiment_from_cfg`), so a new hand or arm needs no Python.

Types are strict (:func:`bench.config.matches`): numbers become floats where the spec holds
floats and lists become tuples, so a spec read from YAML equals (and prints as) the one
written in Python.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import MISSING, fields, replace
from pathlib import Path
from typing import Any, get_args, get_origin, get_type_hints

import yaml
from omegaconf import DictConfig, OmegaConf

from bench.config import ConfigError, describe, matches
from bench.embodiments.spec import FINGER_ORDER, EmbodimentSpec, FingerSpec
from bench.errors import UnknownNameError

JOB_KEYS = ("menagerie_root",)
"""Keys of an embodiment's YAML that configure the job, not the embodiment."""


def spec_from_mapping(values: Mapping[str, Any], group: str = "embodiment") -> EmbodimentSpec:
    """The :class:`EmbodimentSpec` of ``values`` (a YAML mapping; :data:`JOB_KEYS` ignored).

    Raises:
        ConfigError: an unknown or missing field, a value of the wrong type, or fingers that
            are not distinct human fingers, thumb first; each names ``<group>.<field>``.
    """
    spec_values = {k: v for k, v in values.items() if k not in JOB_KEYS}
    kwargs = _fields_of(EmbodimentSpec, spec_values, group, exclude=("fingers",))
    fingers = spec_values.get("fingers")
    if not isinstance(fingers, list | tuple) or not fingers:
        raise ConfigError(
            f"{group}.fingers={fingers!r} is not valid: expected a list of fingers (mappings "
            f"of {', '.join(f.name for f in fields(FingerSpec))}), thumb first."
        )
    kwargs["fingers"] = tuple(
        FingerSpec(**_fields_of(FingerSpec, finger, f"{group}.fingers[{i}]"))
        for i, finger in enumerate(fingers)
    )
    names = [f.name for f in kwargs["fingers"]]
    if names[0] != "thumb" or len(set(names)) != len(names):
        raise ConfigError(
            f"{group}.fingers: names {names} are not valid: expected distinct names of "
            f"{', '.join(FINGER_ORDER)}, thumb first."
        )
    return EmbodimentSpec(**kwargs)


def _fields_of(cls: type, values: Any, group: str, exclude: tuple[str, ...] = ()) -> dict[str, Any]:
    """The keyword arguments of dataclass ``cls`` in ``values``, checked and converted."""
    if not isinstance(values, Mapping):
        raise ConfigError(f"{group}={values!r} is not valid: expected a mapping.")
    declared = {f.name: f for f in fields(cls)}
    unknown = sorted(set(values) - set(declared))
    if unknown:
        raise ConfigError(
            f"Unknown key(s) {group}.{f', {group}.'.join(unknown)}. Valid {group} keys: "
            f"{', '.join([*sorted(declared), *(JOB_KEYS if cls is EmbodimentSpec else ())])}."
        )
    missing = [
        name
        for name, f in declared.items()
        if name not in values and f.default is MISSING and f.default_factory is MISSING
    ]
    if missing:
        raise ConfigError(f"{group}: missing key(s) {', '.join(missing)}.")
    hints = get_type_hints(cls)
    kwargs = {}
    for name, value in values.items():
        if name in exclude:
            continue
        if not matches(value, hints[name]):
            raise ConfigError(
                f"{group}.{name}={value!r} is not valid: expected {describe(hints[name])}."
            )
        kwargs[name] = _converted(value, hints[name])
    return kwargs


def _converted(value: Any, hint: Any) -> Any:
    """``value`` (of type ``hint`` by :func:`matches`) with lists as tuples, numbers as floats."""
    origin, args = get_origin(hint), get_args(hint)
    if value is None:
        return None
    if hint is float:
        return float(value)
    if origin is tuple:
        items = args[:1] * len(value) if len(args) == 2 and args[1] is Ellipsis else args
        return tuple(_converted(v, a) for v, a in zip(value, items, strict=True))
    if origin is dict:
        return {str(k): _converted(v, args[1]) for k, v in value.items()}
    if args:  # X | None
        return _converted(value, next(a for a in args if a is not type(None)))
    return value


def spec_from_file(path: Path) -> EmbodimentSpec:
    """The embodiment of YAML file ``path``; its ``name`` must be the file's stem.

    Raises:
        ConfigError: malformed YAML, or a field :func:`spec_from_mapping` rejects (named with
            the file).
    """
    try:
        values = yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: malformed YAML: {exc}") from exc
    group = f"{path.name}: embodiment"
    if not isinstance(values, Mapping):
        raise ConfigError(f"{group} is not a mapping.")
    if values.get("name") != path.stem:
        raise ConfigError(
            f"{group}.name={values.get('name')!r} is not valid: expected the file's name, "
            f"{path.stem!r}."
        )
    return spec_from_mapping(values, group)


def embodiment_from_cfg(node: DictConfig | Mapping[str, Any]) -> EmbodimentSpec:
    """The embodiment a job's ``embodiment`` node describes, registered if it is new.

    A node that only names an embodiment (``name`` and :data:`JOB_KEYS`) is looked up; one
    that describes it (a user's YAML) must match the registered embodiment of that name, if
    any, field for field: a changed hand is another embodiment and needs a name of its own
    (its cells, data and caches are keyed by its spec). A new name on a registered
    embodiment's fields (``embodiment.name=foo``) is an unknown name, not a new hand.

    Raises:
        ConfigError: a field is invalid (:func:`spec_from_mapping`) or differs from the
            registered embodiment of the same name.
        UnknownNameError: the node only names an embodiment, which is not registered, or
            gives a registered embodiment another name.
    """
    from bench.embodiments import EMBODIMENTS
    from bench.embodiments.home import refuse_home_in_collision, with_home

    values = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node
    assert isinstance(values, Mapping)
    name = values.get("name")
    if not isinstance(name, str) or not name:
        raise ConfigError(f"embodiment.name={name!r} is not valid: expected a non-empty string.")
    if set(values) <= {"name", *JOB_KEYS}:
        return EMBODIMENTS.get(name)
    spec = spec_from_mapping(values)
    if name not in EMBODIMENTS:
        renamed = [n for n in EMBODIMENTS.names() if replace(EMBODIMENTS.get(n), name=name) == spec]
        if renamed:  # `embodiment.name=foo`: a typo of a name, not a new hand
            raise UnknownNameError("embodiment", name, EMBODIMENTS.names())
        root = values.get("menagerie_root")
        if spec.home_arm is not None:
            refuse_home_in_collision(spec, root)
        return EMBODIMENTS.register(name, with_home(spec, root))
    registered = EMBODIMENTS.get(name)
    if spec.home_arm is None and registered.home_arm is not None:
        spec = with_home(spec, values.get("menagerie_root"))  # as it was registered (cached)
    changed = [f.name for f in fields(spec) if getattr(spec, f.name) != getattr(registered, f.name)]
    if changed:
        raise ConfigError(
            f"embodiment {name!r}: embodiment.{', embodiment.'.join(changed)} differ(s) from the "
            f"registered {name!r}. A changed hand or arm is another embodiment: give its YAML "
            "another name (conf/embodiment/<new name>.yaml)."
        )
    return registered
