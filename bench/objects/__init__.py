"""YCB objects: catalogue, object sets, meshes and collision geometry."""

from bench.objects.catalog import (
    OBJECT_SETS,
    OBJECTS,
    SEEN_OBJECTS,
    UNSEEN_OBJECTS,
    ObjectSpec,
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
    "OBJECTS",
    "OBJECT_SETS",
    "SEEN_OBJECTS",
    "UNSEEN_OBJECTS",
    "DecompositionConfig",
    "ObjectSpec",
    "center_of_mass_offset",
    "collision_parts",
    "load_mesh",
    "mesh_path",
    "object_spec",
    "rest_height",
    "rest_orientation",
    "surface_points",
]
