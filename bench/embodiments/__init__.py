"""Embodiments: a right dexterous hand on an arm. One registry; one module per embodiment."""

from bench.embodiments.allegro_gen3 import ALLEGRO_GEN3
from bench.embodiments.leap_ur5e import LEAP_UR5E
from bench.embodiments.shadow_ur10e import SHADOW_UR10E
from bench.embodiments.spec import EmbodimentSpec, FingerSpec
from bench.registry import Registry

EMBODIMENTS: Registry[EmbodimentSpec] = Registry("embodiment", "bench.embodiments")
for _spec in (LEAP_UR5E, ALLEGRO_GEN3, SHADOW_UR10E):
    EMBODIMENTS.register(_spec.name, _spec)

__all__ = ["EMBODIMENTS", "EmbodimentSpec", "FingerSpec"]
