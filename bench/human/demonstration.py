"""The human demonstration: hand keypoints and object pose over time.

Conventions: 21 keypoints in MANO/DexYCB order (wrist; thumb CMC, MCP, IP, tip;
index, middle, ring, little: MCP, PIP, DIP, tip), metres, table frame with z up
(origin on the table top). Object pose = position of the object's YCB model
frame origin plus a wxyz quaternion, per frame.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Literal, TypeVar

import numpy as np

from bench.errors import DataFormatError
from bench.keypoints import (  # FINGER_MIDDLES, FINGERTIPS, WRIST: re-exported, their old home
    FINGER_MIDDLES,  # noqa: F401
    FINGERTIPS,  # noqa: F401
    NUM_KEYPOINTS,
    WRIST,  # noqa: F401
)

SCHEMA_VERSION = 1

T = TypeVar("T")

HandSide = Literal["right", "left"]


@dataclass(frozen=True, kw_only=True)
class Demonstration:
    """One grasp-and-lift demonstration.

    Attributes:
        demo_id: Unique id, e.g. ``synthetic/005_tomato_soup_can/0003`` or a DexYCB sequence.
        object_name: YCB name of the grasped object.
        keypoints: (T, 21, 3) human hand keypoints, metres, table frame.
        object_pos: (T, 3) object model-frame origin, metres, table frame.
        object_quat: (T, 4) object orientation, wxyz, table frame.
        fps: Frame rate in Hz.
        contact_frame: First frame at which the hand touches the object.
        lift_frame: First frame at which the object is lifted (DexH2R counts its switching step from it).
        hand_side: Which hand.
        source: Data source ("synthetic", "dexycb", ...).
        metadata: Free-form string metadata (subject, grasp type, augmentation, ...).
    """

    demo_id: str
    object_name: str
    keypoints: np.ndarray
    object_pos: np.ndarray
    object_quat: np.ndarray
    fps: float
    contact_frame: int
    lift_frame: int
    hand_side: HandSide = "right"
    source: str = "synthetic"
    metadata: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = self.keypoints.shape[0]
        if self.keypoints.shape != (t, NUM_KEYPOINTS, 3):
            raise DataFormatError(
                f"{self.demo_id}: keypoints must have shape (T, 21, 3), got {self.keypoints.shape}"
            )
        if self.object_pos.shape != (t, 3) or self.object_quat.shape != (t, 4):
            raise DataFormatError(
                f"{self.demo_id}: object_pos must be ({t}, 3) and object_quat ({t}, 4), got "
                f"{self.object_pos.shape} and {self.object_quat.shape}"
            )
        if not (0 <= self.contact_frame <= self.lift_frame < t):
            raise DataFormatError(
                f"{self.demo_id}: need 0 <= contact_frame ({self.contact_frame}) <= "
                f"lift_frame ({self.lift_frame}) < T ({t})"
            )

    @property
    def num_frames(self) -> int:
        return int(self.keypoints.shape[0])

    @property
    def duration(self) -> float:
        """Length in seconds."""
        return (self.num_frames - 1) / self.fps

    def with_updates(self, **changes: object) -> Demonstration:
        """A copy with the given fields replaced."""
        return replace(self, **changes)


def save_demonstration(demo: Demonstration, path: str | os.PathLike[str]) -> None:
    """Writes ``demo`` to a compressed ``.npz`` atomically (temp file, then rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta_keys = np.array(list(demo.metadata.keys()), dtype=str)
    meta_values = np.array(list(demo.metadata.values()), dtype=str)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.npz")
    np.savez_compressed(
        tmp,
        schema_version=SCHEMA_VERSION,
        demo_id=demo.demo_id,
        object_name=demo.object_name,
        keypoints=demo.keypoints.astype(np.float64),
        object_pos=demo.object_pos.astype(np.float64),
        object_quat=demo.object_quat.astype(np.float64),
        fps=demo.fps,
        contact_frame=demo.contact_frame,
        lift_frame=demo.lift_frame,
        hand_side=demo.hand_side,
        source=demo.source,
        meta_keys=meta_keys,
        meta_values=meta_values,
    )
    os.replace(tmp, path)


def _read_npz(path: str | os.PathLike[str], what: str, parse: Callable[[Any], T]) -> T:
    """Opens ``path``, checks its schema version and returns ``parse(data)``.

    Raises:
        DataFormatError: the file is missing, corrupt, truncated or of another schema version.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            version = int(data["schema_version"])
            if version != SCHEMA_VERSION:
                raise DataFormatError(
                    f"{path}: demonstration schema version {version}, this bench reads "
                    f"version {SCHEMA_VERSION}; regenerate the data set"
                )
            return parse(data)
    except DataFormatError:
        raise
    except FileNotFoundError as exc:
        raise DataFormatError(f"{path}: {what} not found") from exc
    except Exception as exc:
        raise DataFormatError(f"{path}: corrupt or truncated {what} ({exc})") from exc


def load_demonstration(path: str | os.PathLike[str]) -> Demonstration:
    """Reads a demonstration written by :func:`save_demonstration`.

    Raises:
        DataFormatError: the file is missing, corrupt, truncated or of another schema version.
    """

    def parse(data: Any) -> Demonstration:
        return Demonstration(
            demo_id=str(data["demo_id"]),
            object_name=str(data["object_name"]),
            keypoints=np.array(data["keypoints"]),
            object_pos=np.array(data["object_pos"]),
            object_quat=np.array(data["object_quat"]),
            fps=float(data["fps"]),
            contact_frame=int(data["contact_frame"]),
            lift_frame=int(data["lift_frame"]),
            hand_side=str(data["hand_side"]),  # type: ignore[arg-type]
            source=str(data["source"]),
            metadata=dict(
                zip(data["meta_keys"].tolist(), data["meta_values"].tolist(), strict=True)
            ),
        )

    return _read_npz(path, "demonstration file", parse)


def save_demonstrations(demos: list[Demonstration], path: str | os.PathLike[str]) -> None:
    """Writes many demonstrations to ONE compressed ``.npz`` bundle, atomically.

    Arrays are concatenated along time with per-demo offsets; the scalar fields and metadata
    go to a JSON header. Loading one bundle is much faster than one file per demonstration.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    lengths = np.array([d.num_frames for d in demos], dtype=np.int64)
    header = [
        {
            "demo_id": d.demo_id,
            "object_name": d.object_name,
            "fps": d.fps,
            "contact_frame": d.contact_frame,
            "lift_frame": d.lift_frame,
            "hand_side": d.hand_side,
            "source": d.source,
            "metadata": d.metadata,
        }
        for d in demos
    ]
    empty = np.zeros((0, NUM_KEYPOINTS, 3))
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp.npz")
    np.savez_compressed(
        tmp,
        schema_version=SCHEMA_VERSION,
        header=json.dumps(header),
        lengths=lengths,
        keypoints=np.concatenate([d.keypoints for d in demos]) if demos else empty,
        object_pos=np.concatenate([d.object_pos for d in demos]) if demos else np.zeros((0, 3)),
        object_quat=np.concatenate([d.object_quat for d in demos]) if demos else np.zeros((0, 4)),
    )
    os.replace(tmp, path)


def load_demonstrations(path: str | os.PathLike[str]) -> list[Demonstration]:
    """Reads a bundle written by :func:`save_demonstrations`.

    Raises:
        DataFormatError: the file is missing, corrupt, truncated or of another schema version.
    """

    def parse(data: Any) -> list[Demonstration]:
        header = json.loads(str(data["header"]))
        offsets = np.concatenate([[0], np.cumsum(data["lengths"])])
        keypoints, positions, quats = data["keypoints"], data["object_pos"], data["object_quat"]
        return [
            Demonstration(
                keypoints=keypoints[a:b].copy(),
                object_pos=positions[a:b].copy(),
                object_quat=quats[a:b].copy(),
                **fields,
            )
            for fields, a, b in zip(header, offsets[:-1], offsets[1:], strict=True)
        ]

    return _read_npz(path, "demonstration bundle", parse)
