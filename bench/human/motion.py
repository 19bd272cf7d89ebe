"""Hand-motion statistics from 21 MANO keypoints: joint angles, speeds, apertures, coverage.

All quantities come from the keypoints alone, so a synthetic set, a DexYCB folder and a
plain keypoint stream are measured the same way. Angles use the operator frame of
:func:`bench.human.hand_frames.wrist_frame` (x palm normal, y towards the thumb, z wrist →
middle MCP). For finger c with MCP ``b``, PIP ``p``, DIP ``d``, tip ``t`` and wrist ``w``:

    MCP flexion  = atan2(u₁·x, u₁·f)          u₁ = p − b, f = unit(b − w) projected ⟂ x
    PIP flexion  = ∠(u₁, u₂)                  u₂ = d − p
    DIP flexion  = ∠(u₂, u₃)                  u₃ = t − d

so MCP flexion is signed (hyperextension < 0) and PIP/DIP are unsigned. The thumb gets
MCP = ∠(k₂ − k₁, k₃ − k₂) and IP = ∠(k₃ − k₂, k₄ − k₃). The spread between adjacent fingers
is the angle between their proximal phalanges projected on the palm plane (⟂ x), counted
only where both phalanges keep at least half their length in that plane (MCP flexion below
60°; deeper, the projected direction is undefined).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from bench.human.hand_frames import wrist_frame
from bench.keypoints import FINGERTIPS, WRIST

FINGER_NAMES = ("index", "middle", "ring", "little")
FLEXION_NAMES = (
    "thumb_mcp",
    "thumb_ip",
    *(f"{finger}_{joint}" for finger in FINGER_NAMES for joint in ("mcp", "pip", "dip")),
)
"""Flexion angles per frame, in the column order of :attr:`HandMotion.flexion`."""
SPREAD_NAMES = ("index_middle", "middle_ring", "ring_little")
TIP_NAMES = ("thumb", "index", "middle", "ring", "little")
APERTURE_NAMES = (
    "thumb_index",
    "thumb_middle",
    "thumb_ring",
    "thumb_little",
    "index_middle",
    "middle_ring",
    "ring_little",
)
_APERTURE_PAIRS = ((4, 8), (4, 12), (4, 16), (4, 20), (8, 12), (12, 16), (16, 20))
COVERAGE_THRESHOLD_DEG = 10.0
"""A frame is covered when some frame of the other source is within this RMS flexion."""

HUMAN_RANGES_DEG: dict[str, tuple[float, float]] = {
    "thumb_mcp": (0.0, 60.0),
    "thumb_ip": (0.0, 80.0),
    "mcp": (-45.0, 100.0),
    "pip": (0.0, 110.0),
    "dip": (-10.0, 90.0),
    "spread": (0.0, 35.0),
}
"""Active range of each measured angle of an adult hand, degrees (``docs/human_data.md``)."""


def human_range(name: str) -> tuple[float, float]:
    """The anatomical range (degrees) of flexion column ``name``, or of ``spread``."""
    return HUMAN_RANGES_DEG.get(name) or HUMAN_RANGES_DEG[name.rsplit("_", 1)[1]]


@dataclass(frozen=True, kw_only=True)
class HandMotion:
    """Per-frame statistics of one keypoint sequence.

    Attributes:
        flexion: (T, 14) flexion angles (rad), columns :data:`FLEXION_NAMES`.
        spread: (T, 3) adjacent-finger spread (rad), NaN where undefined; :data:`SPREAD_NAMES`.
        tip_speed: (T − 1, 5) fingertip speed in the wrist frame, m/s; :data:`TIP_NAMES`.
        wrist_speed: (T − 1,) wrist keypoint speed, m/s.
        apertures: (T, 7) fingertip distances, m; :data:`APERTURE_NAMES`.
        bone_lengths: (T, 20) parent–child keypoint distances, m.
    """

    flexion: np.ndarray
    spread: np.ndarray
    tip_speed: np.ndarray
    wrist_speed: np.ndarray
    apertures: np.ndarray
    bone_lengths: np.ndarray


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Unsigned angle between (…, 3) vectors, ``atan2(‖a × b‖, a·b)``."""
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _in_plane(v: np.ndarray, normal: np.ndarray) -> np.ndarray:
    return v - np.sum(v * normal, axis=-1, keepdims=True) * normal


KEYPOINT_PARENTS = (-1, 0, 1, 2, 3, 0, 5, 6, 7, 0, 9, 10, 11, 0, 13, 14, 15, 0, 17, 18, 19)
"""Parent keypoint of each of the 21 MANO keypoints (the wrist has none)."""


def bone_lengths(keypoints: np.ndarray) -> np.ndarray:
    """(…, 20) parent–child distances of (…, 21, 3) keypoints."""
    parents = np.array(KEYPOINT_PARENTS[1:])
    return np.linalg.norm(keypoints[..., 1:, :] - keypoints[..., parents, :], axis=-1)


def flexion_angles(keypoints: np.ndarray) -> np.ndarray:
    """(T, 14) flexion angles of (T, 21, 3) keypoints (module docstring), radians."""
    kp = np.asarray(keypoints, dtype=float)
    _, rot = wrist_frame(kp)
    x = rot[..., 0]
    columns = [_angle(kp[:, 2] - kp[:, 1], kp[:, 3] - kp[:, 2])]
    columns.append(_angle(kp[:, 3] - kp[:, 2], kp[:, 4] - kp[:, 3]))
    for chain in range(1, 5):
        b, p, d, t = (kp[:, 4 * chain + k] for k in range(1, 5))
        forward = _in_plane(b - kp[:, WRIST], x)
        forward /= np.linalg.norm(forward, axis=-1, keepdims=True)
        u1, u2, u3 = p - b, d - p, t - d
        columns.append(np.arctan2(np.sum(u1 * x, axis=-1), np.sum(u1 * forward, axis=-1)))
        columns.append(_angle(u1, u2))
        columns.append(_angle(u2, u3))
    return np.stack(columns, axis=-1)


def adjacent_spread(keypoints: np.ndarray) -> np.ndarray:
    """(T, 3) angle between adjacent proximal phalanges in the palm plane, NaN where undefined."""
    kp = np.asarray(keypoints, dtype=float)
    _, rot = wrist_frame(kp)
    x = rot[..., 0][:, None]
    proximal = kp[:, [6, 10, 14, 18]] - kp[:, [5, 9, 13, 17]]  # (T, 4, 3)
    planar = _in_plane(proximal, x)
    defined = np.linalg.norm(planar, axis=-1) >= 0.5 * np.linalg.norm(proximal, axis=-1)
    spread = _angle(planar[:, :-1], planar[:, 1:])
    return np.where(defined[:, :-1] & defined[:, 1:], spread, np.nan)


def tip_speed_in_wrist_frame(keypoints: np.ndarray, fps: float) -> np.ndarray:
    """(T − 1, 5) fingertip speeds in the wrist frame, ``fps · ‖Rₜ₊₁ᵀ(kₜ₊₁ − wₜ₊₁) − Rₜᵀ(kₜ − wₜ)‖``."""
    kp = np.asarray(keypoints, dtype=float)
    origin, rot = wrist_frame(kp)
    local = np.einsum("tji,tkj->tki", rot, kp[:, list(FINGERTIPS)] - origin[:, None])
    return np.linalg.norm(np.diff(local, axis=0), axis=-1) * fps


def hand_motion(keypoints: np.ndarray, fps: float) -> HandMotion:
    """All per-frame statistics of (T, 21, 3) keypoints recorded at ``fps``."""
    kp = np.asarray(keypoints, dtype=float)
    pairs = np.array(_APERTURE_PAIRS)
    return HandMotion(
        flexion=flexion_angles(kp),
        spread=adjacent_spread(kp),
        tip_speed=tip_speed_in_wrist_frame(kp, fps),
        wrist_speed=np.linalg.norm(np.diff(kp[:, WRIST], axis=0), axis=-1) * fps,
        apertures=np.linalg.norm(kp[:, pairs[:, 0]] - kp[:, pairs[:, 1]], axis=-1),
        bone_lengths=bone_lengths(kp),
    )


def concatenate(motions: list[HandMotion]) -> HandMotion:
    """The statistics of several sequences pooled frame by frame."""
    return HandMotion(
        **{
            name: np.concatenate([getattr(m, name) for m in motions])
            for name in HandMotion.__dataclass_fields__
        }
    )


def pose_coverage(
    reference: np.ndarray, query: np.ndarray, threshold_deg: float = COVERAGE_THRESHOLD_DEG
) -> float:
    """Share of ``query`` frames within ``threshold_deg`` RMS flexion of some ``reference`` frame.

    RMS over the n = 14 flexion angles: frame q is covered when
    ``min_r √(Σᵢ (qᵢ − rᵢ)² / n) ≤ threshold``, a k-d tree query at radius ``threshold·√n``.
    """
    reference, query = np.asarray(reference), np.asarray(query)
    radius = np.radians(threshold_deg) * np.sqrt(reference.shape[1])
    distance, _ = cKDTree(reference).query(query, distance_upper_bound=radius)
    return float(np.mean(np.isfinite(distance)))
