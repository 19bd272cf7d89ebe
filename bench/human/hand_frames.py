"""The human hand's operator frame and palm centre from the 21 MANO keypoints.

The frame follows the robot palm-site convention of :class:`bench.embodiments.spec.EmbodimentSpec`
(x = palm normal, out of the palm; y = towards the thumb; z = wrist to fingertips), so a
palm-site IK target can take the human wrist orientation as it is. Keypoint indices:
0 wrist, 5 index MCP, 9 middle MCP, 13 ring MCP, 17 little MCP.
"""

from __future__ import annotations

import numpy as np

from bench.errors import DataFormatError
from bench.keypoints import WRIST

INDEX_MCP, MIDDLE_MCP, RING_MCP, LITTLE_MCP = 5, 9, 13, 17
PALM_KEYPOINTS = (WRIST, INDEX_MCP, MIDDLE_MCP, RING_MCP, LITTLE_MCP)
"""The keypoints averaged by :func:`palm_center`."""

_EPS = 1e-9


def _normalize(v: np.ndarray, what: str) -> np.ndarray:
    norm = np.linalg.norm(v, axis=-1, keepdims=True)
    if np.any(norm < _EPS):
        raise DataFormatError(f"degenerate hand keypoints: {what} has zero length")
    return v / norm


def wrist_frame(keypoints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The hand's operator frame at the wrist.

    With ``k_i`` the keypoints::

        z = (k_9 − k_0) / ‖k_9 − k_0‖                 wrist → middle MCP
        y = u / ‖u‖,  u = (k_5 − k_13) − ((k_5 − k_13)·z) z   index MCP − ring MCP, ⟂ z
        x = y × z                                      palm normal

    For a right hand ``y`` points towards the thumb and ``x`` out of the palm (a right hand
    palm down with fingers along +x and thumb along +y has x = −z world). For a left hand
    ``y`` still points towards the thumb, so ``x`` points out of the back of the hand.

    Args:
        keypoints: (..., 21, 3) MANO keypoints.

    Returns:
        origin: (..., 3) the wrist keypoint ``k_0``.
        rotation: (..., 3, 3) rotation whose columns are x, y, z (frame to table).

    Raises:
        DataFormatError: the wrist and middle MCP coincide, or the index−ring axis is
            parallel to the wrist−middle axis.
    """
    kp = np.asarray(keypoints, float)
    z = _normalize(kp[..., MIDDLE_MCP, :] - kp[..., WRIST, :], "wrist → middle MCP")
    across = kp[..., INDEX_MCP, :] - kp[..., RING_MCP, :]
    y = _normalize(
        across - np.sum(across * z, axis=-1, keepdims=True) * z,
        "index MCP − ring MCP orthogonal to the fingers",
    )
    x = np.cross(y, z)
    return kp[..., WRIST, :].copy(), np.stack([x, y, z], axis=-1)


def palm_center(keypoints: np.ndarray) -> np.ndarray:
    """The palm centre: the mean of the wrist and the four finger MCPs.

    ``c = (k_0 + k_5 + k_9 + k_13 + k_17) / 5 = 0.2 k_0 + 0.8 m`` with ``m`` the MCP
    centroid, i.e. about 2 cm behind the knuckles on an adult hand.

    Args:
        keypoints: (..., 21, 3) MANO keypoints.

    Returns:
        (..., 3) palm centre.
    """
    return np.asarray(keypoints, float)[..., PALM_KEYPOINTS, :].mean(axis=-2)
