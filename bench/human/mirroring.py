"""Mirroring a demonstration: a left hand's grasp as a right hand's, and back.

The mirror is the reflection ``y → −y`` of the table frame, M = diag(1, −1, 1):

    keypoints and object positions   p ↦ M p
    object orientations              R ↦ M R M   (wxyz: (w, x, y, z) ↦ (w, −x, y, −z))

M R M is a rotation (det = +1): it is the pose of the object's mirror image, so the mirrored
demonstration grasps the mirror image of the object. For an object symmetric about the x-z
plane of its model frame (a can, a box) that is the object itself; for a chiral one (scissors,
a clamp) the hand meets the mesh's mirror image and the filter may drop the demonstration.
A left hand's keypoints become a right hand's (MANO's 21 keypoints have the same order for both
hands). Mirroring is its own inverse, bit for bit: every coordinate only changes sign.
"""

from __future__ import annotations

import numpy as np

from bench.human.demonstration import Demonstration

MIRROR = np.diag([1.0, -1.0, 1.0])
"""The reflection y → −y of the table frame."""
MIRRORED_KEY = "mirrored"
"""Metadata key of a mirrored demonstration (``"true"``); mirroring back removes it."""


def mirror_positions(points: np.ndarray) -> np.ndarray:
    """Points (..., 3) reflected through the x-z plane: y → −y."""
    mirrored = np.array(points, dtype=float, copy=True)
    mirrored[..., 1] = -mirrored[..., 1]
    return mirrored


def mirror_quaternions(quat: np.ndarray) -> np.ndarray:
    """Orientations (..., 4), wxyz, of R ↦ M R M: (w, x, y, z) ↦ (w, −x, y, −z)."""
    mirrored = np.array(quat, dtype=float, copy=True)
    mirrored[..., 1] = -mirrored[..., 1]
    mirrored[..., 3] = -mirrored[..., 3]
    return mirrored


def mirror_demonstration(demo: Demonstration) -> Demonstration:
    """``demo`` reflected through the table's x-z plane, its hand side swapped (module doc)."""
    metadata = dict(demo.metadata)
    if metadata.pop(MIRRORED_KEY, None) is None:
        metadata[MIRRORED_KEY] = "true"
    return demo.with_updates(
        keypoints=mirror_positions(demo.keypoints),
        object_pos=mirror_positions(demo.object_pos),
        object_quat=mirror_quaternions(demo.object_quat),
        hand_side="left" if demo.hand_side == "right" else "right",
        metadata=metadata,
    )


def as_right_hand(demo: Demonstration) -> Demonstration:
    """``demo`` as a right hand's: a left hand's mirrored, a right hand's as it is."""
    return mirror_demonstration(demo) if demo.hand_side == "left" else demo
