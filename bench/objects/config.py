"""Objects and object sets as data: a job's ``objects`` node defines and selects them.

An object set is ``conf/objects/<name>.yaml`` (or a file of a user's config folder on Hydra's
search path)::

    name: ycb_and_cube          # the set's name (a registered set when it is all there is)
    members: [all, toy_cube]    # object names and set names, in order
    unseen: [unseen, toy_cube]  # members held out of training (default: data.split's)
    define:                     # objects from mesh files, registered by the job
      toy_cube: {mesh: examples/custom_object/meshes/toy_cube.obj, mass: 0.09, shape: box}

An object's ``mesh`` is an ``.obj``, ``.stl`` or ``.ply`` file (a relative path is taken from
the checkout's root, as ``results_dir``), ``scale`` takes its units to metres (default 1), and
``shape`` is the grasp family of its synthetic demonstrations (cylinder, box or small).
Everything cached about it is keyed by its mesh file's bytes (:func:`object_key`).
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path
from typing import Any, get_args

from omegaconf import DictConfig, OmegaConf

from bench.config import ConfigError, expand_selection
from bench.objects.catalog import OBJECT_SETS, OBJECTS, ObjectSpec, Shape
from bench.paths import REPO_ROOT

MESH_SUFFIXES = (".obj", ".stl", ".ply")
"""Mesh file formats an object may come from (read by trimesh)."""
OBJECT_SIZE_RANGE = (0.01, 0.5)
"""Bounds (m) on an object's largest extent: table-top objects a hand can grasp."""
OBJECT_KEYS = ("mesh", "mass", "shape", "scale")
"""Keys of an object's definition."""
SET_KEYS = ("name", "members", "unseen", "define")
"""Keys of an object set's node."""
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_.-]*")


def object_from_mapping(name: str, values: Any, group: str = "objects.define") -> ObjectSpec:
    """The :class:`ObjectSpec` that ``values`` (``mesh``, ``mass``, ``shape``, ``scale``)
    define for object ``name``; its mesh is loaded and its size checked.

    Raises:
        ConfigError: naming ``<group>.<name>.<key>``: an unknown or missing key, a bad value,
            a missing or unreadable mesh file, or a size outside :data:`OBJECT_SIZE_RANGE`.
    """
    where = f"{group}.{name}"
    if not _NAME.fullmatch(name):
        raise ConfigError(
            f"{where}: object name {name!r} is not valid: expected letters, digits, '_', '.', "
            "'-' (it names cache files)."
        )
    if not isinstance(values, Mapping):
        raise ConfigError(f"{where}={values!r} is not valid: expected a mapping of {OBJECT_KEYS}.")
    unknown = sorted(set(values) - set(OBJECT_KEYS))
    if unknown:
        raise ConfigError(
            f"Unknown key(s) {where}.{f', {where}.'.join(unknown)}. "
            f"Valid keys: {', '.join(OBJECT_KEYS)}."
        )
    missing = [key for key in ("mesh", "mass", "shape") if key not in values]
    if missing:
        raise ConfigError(f"{where}: missing key(s) {', '.join(missing)}.")
    mass, scale, shape = values["mass"], values.get("scale", 1.0), values["shape"]
    for key, number in (("mass", mass), ("scale", scale)):
        if isinstance(number, bool) or not isinstance(number, int | float) or not number > 0:
            raise ConfigError(f"{where}.{key}={number!r} is not valid: expected a number > 0.")
    if shape not in get_args(Shape):
        raise ConfigError(
            f"{where}.shape={shape!r} is not valid: expected one of {', '.join(get_args(Shape))}."
        )
    spec = ObjectSpec(
        name=name,
        mass=float(mass),
        shape=shape,
        mesh=str(_mesh_file(values["mesh"], f"{where}.mesh")),
        scale=float(scale),
    )
    _check_size(spec, where)
    return spec


def _mesh_file(value: Any, where: str) -> Path:
    if not isinstance(value, str) or not value:
        raise ConfigError(f"{where}={value!r} is not valid: expected a mesh file's path.")
    path = Path(value).expanduser()
    path = path if path.is_absolute() else REPO_ROOT / path
    if path.suffix.lower() not in MESH_SUFFIXES:
        raise ConfigError(
            f"{where}={value!r} is not valid: expected a {', '.join(MESH_SUFFIXES)} file."
        )
    if not path.is_file():
        raise ConfigError(f"{where}={value!r}: no such file ({path}).")
    return path.resolve()


def _check_size(spec: ObjectSpec, where: str) -> None:
    """Loads ``spec``'s mesh (scaled) and refuses a size outside :data:`OBJECT_SIZE_RANGE`."""
    import trimesh

    try:
        mesh = trimesh.load(spec.mesh, force="mesh", process=True)
    except Exception as exc:  # trimesh raises many kinds on a corrupt file
        raise ConfigError(f"{where}.mesh: {spec.mesh} does not load as a mesh: {exc}") from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise ConfigError(f"{where}.mesh: {spec.mesh} holds no triangles.")
    size = float(mesh.extents.max()) * spec.scale
    low, high = OBJECT_SIZE_RANGE
    if not low <= size <= high:
        hint = next(
            (
                f" (scale: {s:g}?)"
                for s in (0.001, 0.01, 0.0254)
                if low <= size / spec.scale * s <= high
            ),
            "",
        )
        raise ConfigError(
            f"{where}: the mesh is {size:.4g} m across at scale {spec.scale:g}; expected "
            f"{low:g}-{high:g} m. Set {where}.scale to take the file's units to metres{hint}."
        )


def register_object(spec: ObjectSpec) -> ObjectSpec:
    """Registers ``spec``, or returns the registered object of its name if it is the same.

    Raises:
        ConfigError: another object is registered under that name.
    """
    if spec.name not in OBJECTS:
        return OBJECTS.register(spec.name, spec)
    registered = OBJECTS.get(spec.name)
    if registered != spec:
        raise ConfigError(
            f"objects.define.{spec.name}: the name is taken by {registered}; "
            "give the object another name."
        )
    return registered


def object_set_from_cfg(node: DictConfig | Mapping[str, Any] | str) -> str:
    """The name of the object set a job's ``objects`` node selects, its objects and the set
    registered if they are new.

    Raises:
        ConfigError: an unknown key, a bad definition (:func:`object_from_mapping`), an unknown
            member, an empty set, or a set that differs from the registered set of its name.
        UnknownNameError: the node only names a set, which is not registered.
    """
    values = _mapping(node)
    unknown = sorted(set(values) - set(SET_KEYS))
    if unknown:
        raise ConfigError(
            f"Unknown key(s) objects.{', objects.'.join(unknown)}. Valid keys: {', '.join(SET_KEYS)}."
        )
    name = values.get("name")
    if not isinstance(name, str) or not _NAME.fullmatch(name):
        raise ConfigError(
            f"objects.name={name!r} is not valid: expected a name (letters, digits, '_', '.', '-')."
        )
    define = values.get("define") or {}
    if not isinstance(define, Mapping):
        raise ConfigError(f"objects.define={define!r} is not valid: expected a mapping of objects.")
    for object_name, fields_ in define.items():
        register_object(object_from_mapping(str(object_name), fields_))
    if "members" not in values:
        if define:
            raise ConfigError(
                f"objects.members is missing: object set {name!r} must list its objects "
                f"(object names and sets: {', '.join(OBJECT_SETS.names())})."
            )
        OBJECT_SETS.get(name)  # a set named alone must be registered
        return name
    members = _members(values["members"], "objects.members")
    if name not in OBJECT_SETS:
        OBJECT_SETS.register(name, members)
    elif OBJECT_SETS.get(name) != members:
        raise ConfigError(
            f"objects.members of set {name!r} differ from the registered set of that name; "
            "give the set another name."
        )
    return name


def held_out_objects(node: DictConfig | Mapping[str, Any] | str) -> tuple[str, ...] | None:
    """The members of a job's object set held out of training (its ``unseen`` key), or None
    where the set does not say (``data.split.unseen_objects`` decides).

    Raises:
        ConfigError: an unknown object, or one that is not a member of the set.
    """
    values = _mapping(node)
    if values.get("unseen") is None:
        return None
    unseen = _members(values["unseen"], "objects.unseen")
    members = OBJECT_SETS.get(object_set_from_cfg(values))
    outside = [name for name in unseen if name not in members]
    if outside:
        raise ConfigError(
            f"objects.unseen: {', '.join(outside)} not in the set's members ({', '.join(members)})."
        )
    return unseen


def _mapping(node: DictConfig | Mapping[str, Any] | str) -> Mapping[str, Any]:
    values = OmegaConf.to_container(node, resolve=True) if isinstance(node, DictConfig) else node
    if isinstance(values, str):
        values = {"name": values}
    if not isinstance(values, Mapping):
        raise ConfigError(f"objects={values!r} is not valid: expected an object set's mapping.")
    return values


def _members(value: Any, where: str) -> tuple[str, ...]:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list | tuple) or not value:
        raise ConfigError(
            f"{where}={value!r} is not valid: expected a non-empty list of objects and sets."
        )
    sets = {name: OBJECT_SETS.get(name) for name in OBJECT_SETS.names()}
    return expand_selection(
        value,
        sets,
        OBJECTS.names(),
        lambda item: ConfigError(
            f"{where}: unknown object or set {item!r}. Valid: sets "
            f"{', '.join(sets)}; objects {', '.join(OBJECTS.names())}."
        ),
    )
