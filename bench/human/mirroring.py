"""Mirroring a demonstration: a left hand's grasp as a right hand's, and back.

The mirror is the reflection ``y → −y`` of the table frame, M = diag(1, −1, 1):

    keypoints                        p ↦ M p
    object orientations              R ↦ R' = M R M   (wxyz: (w, x, y, z) ↦ (w, −x, y, −z))
    object centre of mass            p + R c ↦ M (p + R c),  i.e.  p ↦ M (p + R c) − R' c

with c the object's centre of mass in its model frame (:func:`bench.objects.center_of_mass_offset`;
the origin for an object the catalogue does not know). (R', mirrored centre of mass) is the pose
of the object's mirror image, which is the object itself when the object is symmetric about the
plane through its centre of mass normal to its model y axis (cans, boxes, the mug with its
handle along x); for a chiral one (scissors, a clamp) the hand meets the mesh's mirror image
and the filter may drop the demonstration. (YCB model frames sit at the object's base, off its
centre: mirroring the origin instead would shift such objects from under the hand.) A left
hand's keypoints become a right hand's (MANO's 21 keypoints have the same order for both
hands). Mirroring is its own inverse: the keypoints and orientations bit for bit (they only
change sign), the object positions to rounding (1e-16 m).
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from scipy.spatial.transform import Rotation

from bench.human.demonstration import Demonstration, HandSide
from bench.objects import OBJECTS, center_of_mass_offset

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


def mirror_demonstration(
    demo: Demonstration, about: Literal["com", "origin"] = "com"
) -> Demonstration:
    """``demo`` reflected through the table's x-z plane, its hand side swapped (module doc).

    ``about="com"`` reflects the object's centre of mass (the same object, grasped by the other
    hand); ``"origin"`` its model-frame origin, exact for a demonstration of an object's mirror
    image (:func:`bench.objects.mirrored_object`), which it turns into one of the object.
    """
    metadata = dict(demo.metadata)
    if metadata.pop(MIRRORED_KEY, None) is None:
        metadata[MIRRORED_KEY] = "true"
    quat = mirror_quaternions(demo.object_quat)
    object_pos = mirror_positions(demo.object_pos)
    if about == "com" and demo.object_name in OBJECTS:
        com = center_of_mass_offset(demo.object_name)
        turn = lambda q: Rotation.from_quat(q, scalar_first=True).apply(com)  # noqa: E731
        object_pos = mirror_positions(demo.object_pos + turn(demo.object_quat)) - turn(quat)
    return demo.with_updates(
        keypoints=mirror_positions(demo.keypoints),
        object_pos=object_pos,
        object_quat=quat,
        hand_side="left" if demo.hand_side == "right" else "right",
        metadata=metadata,
    )


def as_hand(demo: Demonstration, side: HandSide) -> Demonstration:
    """``demo`` as a ``side`` hand's: mirrored if it is the other hand's, else as it is."""
    return demo if demo.hand_side == side else mirror_demonstration(demo)
