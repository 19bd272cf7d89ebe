"""Your own demonstrations: a folder of hand-keypoint and object-pose recordings.

One recording per ``.npz`` file (subfolders included), with three arrays::

    keypoints     (T, 21, 3)   the hand, MANO/MediaPipe keypoint order
    object_pos    (T, 3)       the grasped object's model-frame origin
    object_quat   (T, 4)       its orientation, wxyz

and a sidecar ``<file>.json`` saying what the numbers mean, as a keypoint stream's
(:mod:`bench.human.stream`: ``units``, ``hand``, ``fps``, ``frame``) plus ``object``, the grasped
object's name (one of the object set's)::

    {"object": "025_mug", "units": "mm", "hand": "left", "fps": 30, "frame": "camera"}

Units and frame apply to the keypoints and the object's position alike (the frame turns the
orientation too). The contact frame (the first with a keypoint within 1 cm of the object's
surface) and the lift frame (the first with the object 1 cm above its start) are found as for
DexYCB. A left hand is returned as recorded (``hand_side="left"``). A file that fails a check is
skipped with its reason, counted in the data report, and named in a warning; the others load.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from bench.errors import DataFormatError, MissingAssetError
from bench.human.demonstration import Demonstration
from bench.human.dexycb import (
    CONTACT_DISTANCE,
    LIFT_HEIGHT,
    NO_CONTACT,
    NO_LIFT,
    continuous_quaternions,
    first_contact,
)
from bench.human.stream import SIDECAR_KEYS, read_recorded_hand
from bench.objects import OBJECTS

log = logging.getLogger(__name__)

INVALID_FILE = "invalid file"
UNKNOWN_OBJECT = "unknown object"
NOT_IN_SET = "object not in the set"


@dataclass(frozen=True)
class SkippedFile:
    """A recording that did not load: its path, the reason (a category) and the detail."""

    path: Path
    reason: str
    detail: str


@dataclass(frozen=True)
class FolderLoadResult:
    """The demonstrations of a folder, and the files skipped."""

    demos: tuple[Demonstration, ...]
    skipped: tuple[SkippedFile, ...]

    def summary(self) -> dict[str, int]:
        """Skipped files per reason."""
        return dict(Counter(s.reason for s in self.skipped))


class _Skip(Exception):
    def __init__(self, reason: str, detail: str):
        super().__init__(detail)
        self.reason, self.detail = reason, detail


def load_demonstration_file(path: str | Path, root: Path | None = None) -> Demonstration:
    """The recording in ``path`` as a :class:`Demonstration` (module docstring), its id
    ``files/<path relative to root>``.

    Raises:
        DataFormatError: the file or its sidecar fails a check (the message names it).
    """
    try:
        return _load(Path(path), root or Path(path).parent)
    except _Skip as skip:
        raise DataFormatError(skip.detail) from None


def _load(path: Path, root: Path) -> Demonstration:
    try:
        recorded = read_recorded_hand(path, sidecar_keys=(*SIDECAR_KEYS, "object"))
    except DataFormatError as exc:
        raise _Skip(INVALID_FILE, str(exc)) from None
    name = recorded.sidecar.get("object")
    if name not in OBJECTS:
        raise _Skip(
            UNKNOWN_OBJECT,
            f"{path}: the sidecar's object {name!r} is not a registered object; "
            f"known: {', '.join(OBJECTS.names())}",
        )
    frames = slice(recorded.first_frame, recorded.first_frame + len(recorded.keypoints))
    with np.load(path, allow_pickle=False) as archive:
        arrays = {key: archive[key] for key in ("object_pos", "object_quat") if key in archive}
    missing = sorted({"object_pos", "object_quat"} - set(arrays))
    if missing:
        raise _Skip(INVALID_FILE, f"{path}: no {' and no '.join(missing)} array")
    pos, quat = np.asarray(arrays["object_pos"], float), np.asarray(arrays["object_quat"], float)
    total = recorded.first_frame + len(recorded.keypoints)
    if pos.shape[1:] != (3,) or quat.shape[1:] != (4,) or min(len(pos), len(quat)) < total:
        raise _Skip(
            INVALID_FILE,
            f"{path}: object_pos must be (T, 3) and object_quat (T, 4) with the keypoints' T; "
            f"got {pos.shape} and {quat.shape}",
        )
    pos, quat = pos[frames], quat[frames]
    norms = np.linalg.norm(quat, axis=1)
    if not (np.isfinite(pos).all() and np.isfinite(quat).all() and (norms > 1e-6).all()):
        raise _Skip(INVALID_FILE, f"{path}: the object pose is not finite in every kept frame")
    pos = pos * recorded.scale @ recorded.rotation.T
    rot = Rotation.from_matrix(recorded.rotation) * Rotation.from_quat(quat, scalar_first=True)
    lifted = np.flatnonzero(pos[:, 2] - pos[0, 2] > LIFT_HEIGHT)
    if lifted.size == 0:
        raise _Skip(NO_LIFT, f"{path}: {name} never rises {LIFT_HEIGHT} m above its start")
    contact = first_contact(str(name), recorded.keypoints, pos, rot)
    if contact is None:
        raise _Skip(NO_CONTACT, f"{path}: no keypoint comes within {CONTACT_DISTANCE} m of {name}")
    lift = int(lifted[0])
    return Demonstration(
        demo_id=f"files/{path.relative_to(root).with_suffix('').as_posix()}",
        object_name=str(name),
        keypoints=recorded.keypoints,
        object_pos=pos,
        object_quat=continuous_quaternions(rot.as_quat(scalar_first=True)),
        fps=recorded.fps,
        contact_frame=min(contact, lift),
        lift_frame=lift,
        hand_side=recorded.hand,
        source="files",
        metadata={"file": str(path), "first_frame": str(recorded.first_frame)},
    )


def load_demonstration_folder(
    root: str | Path, objects: Sequence[str] | None = None
) -> FolderLoadResult:
    """Every recording under ``root`` (sorted by path) of ``objects`` (None: any object).

    Raises:
        MissingAssetError: ``root`` is not a folder, or holds no ``.npz`` file.
    """
    root = Path(root).expanduser()
    if not root.is_dir():
        raise MissingAssetError(f"data.files_path={str(root)!r} is not a folder")
    paths = sorted(root.rglob("*.npz"))
    if not paths:
        raise MissingAssetError(f"{root} holds no .npz recording (see docs/human_data.md)")
    wanted = None if objects is None else set(objects)
    demos, skipped = [], []
    for path in paths:
        try:
            demo = _load(path, root)
        except _Skip as skip:
            log.warning("skipped %s", skip.detail)
            skipped.append(SkippedFile(path, skip.reason, skip.detail))
            continue
        if wanted is None or demo.object_name in wanted:
            demos.append(demo)
        else:
            skipped.append(SkippedFile(path, NOT_IN_SET, f"{path}: {demo.object_name}"))
    return FolderLoadResult(tuple(demos), tuple(skipped))
