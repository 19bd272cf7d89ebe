"""Plain hand-keypoint streams: bring your own (T, 21, 3) recordings.

A stream is one ``.npy`` array of shape (T, 21, 3), or an ``.npz`` holding such an array
under ``keypoints`` (or as its only array), in MANO/DexYCB keypoint order, which is also
MediaPipe's landmark order. What the numbers mean is declared by the caller or in a sidecar
``<stream>.json`` next to the file (the caller's arguments win)::

    {"units": "mm", "hand": "right", "fps": 30, "frame": "camera"}

* ``units``: ``m``, ``cm`` or ``mm``.
* ``hand``: ``right`` or ``left``; a left hand is mirrored (``y → −y``,
  :mod:`bench.human.mirroring`) into a right one, as every method in the benchmark retargets a
  right hand.
* ``fps``: frame rate, Hz (required).
* ``frame``: ``table`` (z up, used as is) or ``camera`` (OpenCV: x right, y down, z forward;
  turned so that z is up: ``(x, y, z)_table = (z, −x, −y)_camera``).

Checks, each a :class:`~bench.errors.DataFormatError` naming the problem: the shape; runs
of non-finite frames longer than ``max_gap`` (shorter interior runs are filled linearly;
leading and trailing ones are trimmed); a hand size that does not fit the declared units
(the median wrist → middle-MCP length must be 5-15 cm); and a hand whose chirality contradicts
``hand`` (its fingers flex towards the back of the palm in most frames).
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from bench.errors import DataFormatError
from bench.human.demonstration import Demonstration, HandSide
from bench.human.dexycb import fill_gaps
from bench.human.mirroring import mirror_positions
from bench.keypoints import NUM_KEYPOINTS, WRIST

Units = Literal["m", "cm", "mm"]
Frame = Literal["table", "camera"]
UNIT_SCALE: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001}
FRAMES = ("table", "camera")
HANDS = ("right", "left")
PALM_LENGTH_RANGE = (0.05, 0.15)
"""Plausible wrist → middle-MCP length of a human hand, m."""
CHIRALITY_MIN_FLEXION = 0.005
"""Frames whose mean finger flexion height is below this (m) do not vote on the chirality."""
_CAMERA_TO_TABLE = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


@dataclass(frozen=True, kw_only=True)
class KeypointStream:
    """A right hand's keypoints over time, metres, table frame (z up).

    Attributes:
        name: The file's stem.
        keypoints: (T, 21, 3) keypoints.
        fps: Frame rate, Hz.
        first_frame: Index in the file of the first kept frame.
    """

    name: str
    keypoints: np.ndarray
    fps: float
    first_frame: int = 0

    def as_demonstration(self) -> Demonstration:
        """The stream as a :class:`Demonstration` with no object (at the origin, never moved).

        For the hand-only retargeting benchmarks, which pin the hand to the robot's palm and
        ignore the object; contact and lift frames are 0.
        """
        frames = len(self.keypoints)
        return Demonstration(
            demo_id=f"stream/{self.name}",
            object_name="none",
            keypoints=self.keypoints,
            object_pos=np.zeros((frames, 3)),
            object_quat=np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1)),
            fps=self.fps,
            contact_frame=0,
            lift_frame=0,
            hand_side="right",
            source="stream",
            metadata={"first_frame": str(self.first_frame)},
        )


SIDECAR_KEYS = ("units", "hand", "fps", "frame")
"""Keys of a stream's sidecar JSON."""


def read_sidecar(path: Path, valid: tuple[str, ...] = SIDECAR_KEYS) -> dict[str, object]:
    """The JSON object next to ``path`` (``<stem>.json``; {} if none), with keys of ``valid``.

    Raises:
        DataFormatError: it is not a JSON object, or has another key.
    """
    side = path.with_suffix(".json")
    if not side.is_file():
        return {}
    try:
        data = json.loads(side.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise DataFormatError(f"{side}: not a readable JSON sidecar ({exc})") from exc
    if not isinstance(data, dict):
        raise DataFormatError(
            f"{side}: the sidecar must be a JSON object, got {type(data).__name__}"
        )
    unknown = sorted(set(data) - set(valid))
    if unknown:
        raise DataFormatError(
            f"{side}: unknown sidecar keys {unknown}; valid keys: {', '.join(valid)}"
        )
    return data


def _read_array(path: Path) -> np.ndarray:
    try:
        if path.suffix == ".npy":
            return np.load(path, allow_pickle=False)
        with np.load(path, allow_pickle=False) as archive:
            names = list(archive.files)
            if "keypoints" in names:
                return archive["keypoints"]
            if len(names) == 1:
                return archive[names[0]]
            raise DataFormatError(
                f"{path}: an .npz stream needs a 'keypoints' array (or exactly one array); "
                f"found {names}"
            )
    except (OSError, ValueError) as exc:
        raise DataFormatError(f"{path}: not a readable {path.suffix} file ({exc})") from exc


def _choice(value: object, valid: tuple[str, ...], what: str, path: Path) -> str:
    if value not in valid:
        raise DataFormatError(f"{path}: {what} must be one of {', '.join(valid)}; got {value!r}")
    return str(value)


def _finite_span(keypoints: np.ndarray, max_gap: int, path: Path) -> tuple[np.ndarray, int]:
    """Trims non-finite leading/trailing frames and fills interior runs of ≤ max_gap frames."""
    valid = np.isfinite(keypoints).all(axis=(1, 2))
    if not valid.any():
        raise DataFormatError(f"{path}: every frame has a non-finite (NaN or inf) keypoint")
    first, last = int(np.argmax(valid)), len(valid) - int(np.argmax(valid[::-1]))
    keypoints, valid = keypoints[first:last], valid[first:last]
    edges = np.diff(np.concatenate(([1], valid.astype(np.int8), [1])))
    for start, end in zip(np.flatnonzero(edges == -1), np.flatnonzero(edges == 1), strict=True):
        if end - start > max_gap:
            raise DataFormatError(
                f"{path}: frames {first + start}-{first + end - 1} have non-finite keypoints "
                f"({end - start} frames, more than max_gap={max_gap}); fill or cut them"
            )
    return fill_gaps(keypoints, valid), first


def _check_units(keypoints: np.ndarray, units: str, path: Path) -> None:
    palm = float(np.median(np.linalg.norm(keypoints[:, 9] - keypoints[:, WRIST], axis=-1)))
    low, high = PALM_LENGTH_RANGE
    if low <= palm <= high:
        return
    fits = [u for u, scale in UNIT_SCALE.items() if low <= palm / UNIT_SCALE[units] * scale <= high]
    hint = f"; it fits units={fits[0]}" if fits else ""
    raise DataFormatError(
        f"{path}: implausible hand size: the median wrist → middle-MCP length is {palm:.4g} m "
        f"with units={units}, a human hand's is {low}-{high} m{hint}"
    )


def palm_side_flexion(keypoints: np.ndarray) -> np.ndarray:
    """(T,) mean height of the finger PIPs and tips over the palm, along a right hand's normal.

    The normal is ``n = (k₅ − k₀) × (k₁₇ − k₀)`` normalised (index MCP, little MCP), which
    points out of the palm of a right hand and out of the back of a left one. Fingers flex
    towards the palm, so the height is positive on a right hand and negative on a left one.
    """
    normal = np.cross(keypoints[:, 5] - keypoints[:, WRIST], keypoints[:, 17] - keypoints[:, WRIST])
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    bases = keypoints[:, [5, 9, 13, 17, 5, 9, 13, 17]]
    distal = keypoints[:, [6, 10, 14, 18, 8, 12, 16, 20]]
    return np.einsum("tki,ti->t", distal - bases, normal) / 8.0


def _check_chirality(keypoints: np.ndarray, declared: str, path: Path) -> None:
    """Fails when most frames whose fingers clearly flex (over 5 mm) flex the wrong way."""
    flexion = palm_side_flexion(keypoints) * (1.0 if declared == "right" else -1.0)
    decisive = flexion[np.abs(flexion) > CHIRALITY_MIN_FLEXION]
    if len(decisive) == 0:
        return
    backwards = float(np.mean(decisive < 0.0))
    if backwards > 0.5:
        other = "left" if declared == "right" else "right"
        raise DataFormatError(
            f"{path}: declared hand={declared}, but the fingers flex towards the back of the palm "
            f"in {100 * backwards:.0f} % of the frames where they flex, as a {other} hand's "
            f"would; declare hand={other}"
        )


@dataclass(frozen=True, kw_only=True)
class RecordedHand:
    """A stream's keypoints in metres in the table frame, as recorded (a left hand stays left).

    Attributes:
        keypoints: (T, 21, 3) keypoints of the kept frames.
        hand: Which hand was recorded.
        fps: Frame rate, Hz.
        first_frame: Index in the file of the first kept frame.
        scale: The file's units in metres.
        rotation: (3, 3) turn of the file's frame into the table frame.
        sidecar: The sidecar's values.
    """

    keypoints: np.ndarray
    hand: HandSide
    fps: float
    first_frame: int
    scale: float
    rotation: np.ndarray
    sidecar: dict[str, object]


def read_recorded_hand(
    path: str | Path,
    declared: Mapping[str, object] | None = None,
    *,
    max_gap: int = 5,
    sidecar_keys: tuple[str, ...] = SIDECAR_KEYS,
) -> RecordedHand:
    """Reads and checks a stream's keypoints (:func:`load_keypoint_stream`), not mirrored;
    ``declared`` values (not None) win over the sidecar's."""
    path = Path(path)
    if path.suffix not in (".npy", ".npz"):
        raise DataFormatError(f"{path}: a keypoint stream is an .npy or .npz file")
    if not path.is_file():
        raise DataFormatError(f"{path}: no such keypoint stream")
    side = read_sidecar(path, sidecar_keys)
    side |= {k: v for k, v in (declared or {}).items() if v is not None}
    units = _choice(side.get("units", "m"), tuple(UNIT_SCALE), "units", path)
    hand = _choice(side.get("hand", "right"), HANDS, "hand", path)
    frame = _choice(side.get("frame", "table"), FRAMES, "frame", path)
    rate = side.get("fps")
    if not isinstance(rate, int | float) or isinstance(rate, bool) or not rate > 0:
        raise DataFormatError(
            f"{path}: the frame rate must be a positive number, declared as fps=... or in "
            f"{path.with_suffix('.json').name}; got {rate!r}"
        )
    keypoints = np.asarray(_read_array(path), dtype=float)
    if keypoints.ndim != 3 or keypoints.shape[1:] != (NUM_KEYPOINTS, 3) or len(keypoints) < 2:
        raise DataFormatError(
            f"{path}: expected a (T, 21, 3) keypoint array with T >= 2, got shape "
            f"{tuple(keypoints.shape)}"
        )
    keypoints, first = _finite_span(keypoints, max_gap, path)
    _check_units(keypoints * UNIT_SCALE[units], units, path)
    rotation = _CAMERA_TO_TABLE if frame == "camera" else np.eye(3)
    keypoints = keypoints * UNIT_SCALE[units] @ rotation.T
    _check_chirality(keypoints, hand, path)
    return RecordedHand(
        keypoints=keypoints,
        hand=hand,  # type: ignore[arg-type]
        fps=float(rate),
        first_frame=first,
        scale=UNIT_SCALE[units],
        rotation=rotation,
        sidecar=side,
    )


def load_keypoint_stream(
    path: str | Path,
    *,
    units: Units | None = None,
    hand: HandSide | None = None,
    fps: float | None = None,
    frame: Frame | None = None,
    max_gap: int = 5,
) -> KeypointStream:
    """Reads a keypoint stream as a right hand in metres in the table frame (module docstring).

    Args:
        path: ``.npy`` or ``.npz`` file.
        units: Units of the file's numbers (default: the sidecar's, else ``m``).
        hand: Which hand was recorded (default: the sidecar's, else ``right``).
        fps: Frame rate (default: the sidecar's; required from one of the two).
        frame: Frame convention (default: the sidecar's, else ``table``).
        max_gap: Longest interior run of non-finite frames that is filled.

    Raises:
        DataFormatError: the file is missing, unreadable or fails a check.
    """
    declared = {"units": units, "hand": hand, "fps": fps, "frame": frame}
    recorded = read_recorded_hand(path, declared, max_gap=max_gap)
    keypoints = recorded.keypoints
    if recorded.hand == "left":
        keypoints = mirror_positions(keypoints)
    return KeypointStream(
        name=Path(path).stem,
        keypoints=keypoints,
        fps=recorded.fps,
        first_frame=recorded.first_frame,
    )
