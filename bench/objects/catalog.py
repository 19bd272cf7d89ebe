"""The 20 DexYCB objects: names, real YCB masses and the grasp family each one calls for.

Masses are those published with the YCB object set (Calli et al., 2015), in kg.
``shape`` picks the human grasp family used by the synthetic demonstrations:
``cylinder`` (power wrap), ``box`` (lateral or top grasp), ``small`` (precision or
pinch grasp of thin or small parts).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from bench.registry import Registry

Shape = Literal["cylinder", "box", "small"]


@dataclass(frozen=True, kw_only=True)
class ObjectSpec:
    """One YCB object.

    Attributes:
        name: YCB name, e.g. ``005_tomato_soup_can``.
        ycb_id: DexYCB class id (1-based, as in DexYCB's ``ycb_ids``).
        mass: Real mass in kg.
        shape: Grasp family for the synthetic human demonstrations.
    """

    name: str
    ycb_id: int
    mass: float
    shape: Shape


OBJECTS: Registry[ObjectSpec] = Registry("object")

for _spec in (
    ObjectSpec(name="002_master_chef_can", ycb_id=1, mass=0.414, shape="cylinder"),
    ObjectSpec(name="003_cracker_box", ycb_id=2, mass=0.411, shape="box"),
    ObjectSpec(name="004_sugar_box", ycb_id=3, mass=0.514, shape="box"),
    ObjectSpec(name="005_tomato_soup_can", ycb_id=4, mass=0.349, shape="cylinder"),
    ObjectSpec(name="006_mustard_bottle", ycb_id=5, mass=0.603, shape="cylinder"),
    ObjectSpec(name="007_tuna_fish_can", ycb_id=6, mass=0.171, shape="cylinder"),
    ObjectSpec(name="008_pudding_box", ycb_id=7, mass=0.187, shape="box"),
    ObjectSpec(name="009_gelatin_box", ycb_id=8, mass=0.097, shape="box"),
    ObjectSpec(name="010_potted_meat_can", ycb_id=9, mass=0.370, shape="box"),
    ObjectSpec(name="011_banana", ycb_id=10, mass=0.066, shape="small"),
    ObjectSpec(name="019_pitcher_base", ycb_id=11, mass=0.178, shape="cylinder"),
    ObjectSpec(name="021_bleach_cleanser", ycb_id=12, mass=1.131, shape="cylinder"),
    ObjectSpec(name="024_bowl", ycb_id=13, mass=0.147, shape="cylinder"),
    ObjectSpec(name="025_mug", ycb_id=14, mass=0.118, shape="cylinder"),
    ObjectSpec(name="035_power_drill", ycb_id=15, mass=0.895, shape="small"),
    ObjectSpec(name="036_wood_block", ycb_id=16, mass=0.729, shape="box"),
    ObjectSpec(name="037_scissors", ycb_id=17, mass=0.082, shape="small"),
    ObjectSpec(name="040_large_marker", ycb_id=18, mass=0.0158, shape="small"),
    ObjectSpec(name="052_extra_large_clamp", ycb_id=20, mass=0.202, shape="small"),
    ObjectSpec(name="061_foam_brick", ycb_id=21, mass=0.028, shape="box"),
):
    OBJECTS.register(_spec.name, _spec)

UNSEEN_OBJECTS: tuple[str, ...] = (
    "006_mustard_bottle",
    "010_potted_meat_can",
    "025_mug",
    "011_banana",
)
SEEN_OBJECTS: tuple[str, ...] = tuple(n for n in OBJECTS.names() if n not in UNSEEN_OBJECTS)

OBJECT_SETS: Registry[tuple[str, ...]] = Registry("object set", "bench.object_sets")
OBJECT_SETS.register("seen", SEEN_OBJECTS)
OBJECT_SETS.register("unseen", UNSEEN_OBJECTS)
OBJECT_SETS.register("all", tuple(OBJECTS.names()))


def object_spec(name: str) -> ObjectSpec:
    """The spec of object ``name``; UnknownNameError lists the 20 valid names."""
    return OBJECTS.get(name)
