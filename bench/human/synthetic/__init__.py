"""Synthetic human grasp-and-lift demonstrations (the default data source)."""

from bench.human.synthetic.generator import (
    GENERATOR_VERSION,
    SyntheticConfig,
    dataset_dir,
    generate_dataset,
    generate_demonstration,
    load_or_generate,
    min_jerk,
)
from bench.human.synthetic.grasps import Grasp, ObjectGeometry, object_geometry, synthesize_grasp
from bench.human.synthetic.hand_model import HandModel

__all__ = [
    "GENERATOR_VERSION",
    "Grasp",
    "HandModel",
    "ObjectGeometry",
    "SyntheticConfig",
    "dataset_dir",
    "generate_dataset",
    "generate_demonstration",
    "load_or_generate",
    "min_jerk",
    "object_geometry",
    "synthesize_grasp",
]
