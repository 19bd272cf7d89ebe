"""Methods as the harness sees them: one lookup of declared entries, sets of names, controllers.

Every method is a :class:`~bench.eval.contract.MethodEntry` (:func:`method_entry`): a
registered policy's entry (:data:`bench.policies.POLICIES`, closed loop), or the entry of a
registered retargeter (:data:`bench.retargeters.RETARGETERS`, rolled out open loop). What a
method gets to build itself is the protocol's contract (:mod:`bench.eval.contract`). Method
sets name groups for the command line: ``method=kinematic`` runs the four kinematic retargeters.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import fields, is_dataclass
from importlib.metadata import entry_points, version
from typing import Any, get_type_hints

from omegaconf import DictConfig, OmegaConf

from bench.config import ConfigError, dataclass_from_cfg, expand_selection
from bench.errors import UnknownNameError
from bench.eval.contract import (
    MethodContext,
    MethodEntry,
    OpenLoopRetargeting,
    training_keypoints,
)
from bench.eval.method_names import KINEMATIC_METHODS, RL_METHODS
from bench.eval.rollout import Controller
from bench.paths import CONF_DIR
from bench.policies import POLICIES
from bench.retargeters import RETARGETERS, Retargeter, RobotKinematics, make_retargeter

METHOD_SETS: Mapping[str, tuple[str, ...]] = {
    "kinematic": KINEMATIC_METHODS,
    "rl": RL_METHODS,
    "all": KINEMATIC_METHODS + RL_METHODS,
}
"""Names that stand for several methods on the command line."""


METHOD_CONFIG_GROUPS = ("retargeter", "policy")
"""Config groups of ``conf/`` that hold a method's options, ``<group>/<name>.yaml``."""


@functools.cache
def listed_method_configs() -> frozenset[str]:
    """Methods whose config ``conf/config.yaml``'s defaults list puts at ``methods.<name>``."""
    defaults = OmegaConf.load(CONF_DIR / "config.yaml").defaults
    return frozenset(
        key.split("@methods.", 1)[1]
        for entry in defaults
        if isinstance(entry, DictConfig)
        for key in entry
        if key.split("@", 1)[0] in METHOD_CONFIG_GROUPS and "@methods." in key
    )


def method_configs(composed: Mapping[str, Any]) -> dict[str, Any]:
    """The job's ``methods.<name>`` entries, completed from ``conf/`` for unlisted methods.

    A registered method that the defaults list does not name (a new built-in, say) gets its
    ``conf/retargeter/<name>.yaml`` or ``conf/policy/<name>.yaml`` with the job's
    ``+methods.<name>.<key>=`` values merged over it, so adding a method takes its module and
    its YAML file, not a line in ``conf/config.yaml`` too.
    """
    configs = dict(composed)
    for name in known_methods():
        if name in listed_method_configs():
            continue
        for group in METHOD_CONFIG_GROUPS:
            path = CONF_DIR / group / f"{name}.yaml"
            if path.is_file():
                merged = OmegaConf.merge(OmegaConf.load(path), configs.get(name) or {})
                configs[name] = OmegaConf.to_container(merged, resolve=True)
                break
    return configs


def known_methods() -> list[str]:
    """Every method name a sweep may use: registered retargeters and policies."""
    return sorted(set(RETARGETERS.names()) | set(POLICIES.names()))


def method_entry(name: str) -> MethodEntry:
    """The declared entry of method ``name``: the one lookup of every method.

    A policy's is the entry its module registered (a plugin's plain factory is read as one, with
    its ``config_class``, ``training_class`` and ``select_demonstrations`` attributes). A
    retargeter's is built from its registered class: ``build`` retargets open loop
    (:class:`~bench.eval.contract.OpenLoopRetargeting`), ``config_class`` and
    ``needs_training_data`` are the class's (a plugin's factory function declares neither).

    Raises:
        UnknownNameError: neither a retargeter nor a policy (lists every method).
    """
    if name in POLICIES:
        registered = POLICIES.get(name)
        if isinstance(registered, MethodEntry):
            return registered
        return MethodEntry(
            name=name,
            kind="policy",
            build=registered,
            config_class=getattr(registered, "config_class", None),
            training_class=getattr(registered, "training_class", None),
            select_demonstrations=getattr(registered, "select_demonstrations", None),
        )
    if name not in RETARGETERS:
        raise UnknownNameError("method", name, known_methods())
    factory = RETARGETERS.get(name)
    declared = isinstance(factory, type) and issubclass(factory, Retargeter)
    return MethodEntry(
        name=name,
        kind="retargeter",
        build=functools.partial(_open_loop, name),
        config_class=factory.config_class if declared else None,
        needs_training_data=factory.needs_training_data if declared else False,
        prepare_robot=factory.prepare_robot if declared else None,
    )


def _open_loop(name: str, context: MethodContext, **options: Any) -> OpenLoopRetargeting:
    """Retargeter ``name`` on ``context``'s embodiment, as an open-loop controller."""
    return OpenLoopRetargeting(make_retargeter(name, context.kinematics, **options))


def resolve_methods(selection: str | Sequence[str]) -> tuple[str, ...]:
    """Method names of ``selection``: a method, a method set, or a list of either; in order.

    Raises:
        UnknownNameError: a name that is neither a method nor a set (lists both).
    """
    known = known_methods()
    return expand_selection(
        selection,
        METHOD_SETS,
        known,
        lambda item: UnknownNameError("method", item, [*known, *METHOD_SETS]),
    )


def method_origin(name: str) -> str:
    """The distribution and version that provides method ``name`` (``bench 0.1.0`` for ours).

    Part of a cell's key, so upgrading a plugin package recomputes its cells.
    """
    for group in (RETARGETERS.entry_point_group, POLICIES.entry_point_group):
        for entry in entry_points(group=group, name=name):
            if entry.dist is not None and entry.dist.name != "bench":
                return f"{entry.dist.name} {entry.dist.version}"
    return f"bench {version('bench')}"


def check_method_options(name: str, params: Mapping[str, Any], budget: Mapping[str, Any]) -> None:
    """Builds method ``name``'s option dataclasses from its config, before any cell runs.

    The entry's ``config_class`` (the dataclass of ``methods.<name>``) and ``training_class``
    (that of ``budget.training.<name>``) are built with :func:`~bench.config.dataclass_from_cfg`;
    a method without them is checked when it builds. A retargeter that learns may have its
    ``training`` options sized by ``budget.training.<name>``.

    Raises:
        ConfigError: an unknown key or a bad value, naming ``methods.<name>.<key>``.
    """
    entry = method_entry(name)
    options = dict(params)
    node = (budget.get("training") or {}).get(name)
    if is_dataclass(entry.config_class):
        dataclass_from_cfg(entry.config_class, options, f"methods.{name}")
    if is_dataclass(entry.training_class):
        dataclass_from_cfg(entry.training_class, node, f"budget.training.{name}")
    elif node is not None and entry.kind == "retargeter":
        if not entry.needs_training_data:
            raise ConfigError(
                f"budget.training.{name}: method '{name}' learns nothing, so a budget cannot "
                "size its training. Remove the entry; budgets size the training of: "
                f"{', '.join(trained_retargeters())}, and the policies."
            )
        sizes_class = training_options_class(entry)
        if not is_dataclass(sizes_class):
            raise ConfigError(
                f"budget.training.{name}: method '{name}' has no 'training' options (a "
                "dataclass field of its config_class) for a budget to size. Remove the entry."
            )
        dataclass_from_cfg(
            sizes_class, budget_training_options(options, node), f"budget.training.{name}"
        )


def training_options_class(entry: MethodEntry) -> type | None:
    """The type of a method's ``training`` options (a field of its ``config_class``); None
    when it has none."""
    return get_type_hints(entry.config_class).get("training") if entry.config_class else None


def trained_retargeters() -> list[str]:
    """Registered retargeters that learn from the train split (``needs_training_data``)."""
    return [n for n in RETARGETERS.names() if method_entry(n).needs_training_data]


def budget_training_options(
    options: Mapping[str, Any], sizes: Mapping[str, Any] | None
) -> dict[str, Any]:
    """A learned retargeter's ``training`` options with the budget's sizes laid over them.

    ``budget.training.<name>`` (e.g. the ``smoke`` budget's smaller GeoRT map) replaces those
    fields of ``methods.<name>.training``; None leaves them as they are.
    """
    return {**(options.get("training") or {}), **(sizes or {})}


def method_options(
    entry: MethodEntry, params: Mapping[str, Any], budget: Mapping[str, Any]
) -> dict[str, Any]:
    """The options ``entry`` is built with: ``params`` (its ``methods.<name>`` config), and for a
    retargeter that learns from human data, the budget's ``training.<name>`` sizes laid over."""
    options = dict(params)
    sizes = (budget.get("training") or {}).get(entry.name)
    if entry.needs_training_data and sizes is not None:
        options["training"] = budget_training_options(options, sizes)
    return options


def make_controller(name: str, params: Mapping[str, Any], context: MethodContext) -> Controller:
    """The controller of method ``name`` built with ``params`` (its ``methods.<name>`` config).

    Retargeters that learn from human data (``needs_training_data``) get the train split's
    keypoints, the budget's ``training.<name>`` sizes (:func:`method_options`) and a training
    seed offset by the cell's (:func:`seeded_training`).
    """
    entry = method_entry(name)
    options = method_options(entry, params, context.budget)
    if entry.needs_training_data:
        options["human_keypoints"] = training_keypoints(context.data)
        options = seeded_training(entry, options, context.seed)
    return entry.build(context, **options)


def training_seed(entry: MethodEntry, options: Mapping[str, Any], seed: int) -> int | None:
    """The seed a retargeter that learns trains with in a cell of ``seed``: its
    ``methods.<name>.training.seed`` + ``seed``; None when its ``training`` options have no
    ``seed`` field (or it has no ``training`` options)."""
    training_class = training_options_class(entry)
    if not is_dataclass(training_class):
        return None
    defaults = {f.name: f.default for f in fields(training_class)}
    if "seed" not in defaults:
        return None
    return int((options.get("training") or {}).get("seed", defaults["seed"])) + seed


def seeded_training(entry: MethodEntry, options: Mapping[str, Any], seed: int) -> dict[str, Any]:
    """``options`` of a retargeter that learns, with the training seed of a cell of ``seed``.

    Each seed of a sweep trains its own map, as it trains its own policy, so pooling seeds
    pools the map's training randomness too: map seed = ``methods.<name>.training.seed`` +
    cell seed (:func:`training_seed`; 0 for the main job's seed 0). Options whose
    ``training`` has no ``seed`` field are returned unchanged.
    """
    map_seed = training_seed(entry, options, seed)
    if map_seed is None:
        return dict(options)
    return {**options, "training": {**(options.get("training") or {}), "seed": map_seed}}


def prepare_robot(
    name: str, params: Mapping[str, Any], budget: Mapping[str, Any], kinematics: RobotKinematics
) -> None:
    """Fills method ``name``'s caches that depend on ``kinematics``' robot alone, with the
    options its cells build it with; nothing for a method that declares no ``prepare_robot``."""
    entry = method_entry(name)
    if entry.prepare_robot is not None:
        entry.prepare_robot(kinematics, **method_options(entry, params, budget))
