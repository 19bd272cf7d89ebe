"""Objects: the YCB catalogue and mesh-file objects, object sets, meshes and collision geometry."""

from bench.objects.catalog import (
    DEFAULT_OBJECT_SET,
    OBJECT_SETS,
    OBJECTS,
    SEEN_OBJECTS,
    UNSEEN_OBJECTS,
    YCB_NAMES,
    YCB_OBJECTS,
    ObjectSpec,
    mesh_digest,
    object_key,
    object_spec,
)
from bench.objects.mesh import (
    DecompositionConfig,
    center_of_mass_offset,
    collision_parts,
    load_mesh,
    mesh_path,
    rest_height,
    rest_orientation,
    surface_points,
)

__all__ = [
    "DEFAULT_OBJECT_SET",
    "OBJECTS",
    "OBJECT_SETS",
    "SEEN_OBJECTS",
    "UNSEEN_OBJECTS",
    "YCB_NAMES",
    "YCB_OBJECTS",
    "DecompositionConfig",
    "ObjectSpec",
    "center_of_mass_offset",
    "collision_parts",
    "load_mesh",
    "mesh_digest",
    "mesh_path",
    "object_key",
    "object_spec",
    "rest_height",
    "rest_orientation",
    "surface_points",
]
