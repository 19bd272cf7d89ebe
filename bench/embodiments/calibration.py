"""The calibrated human-palm → robot-palm correspondence of an embodiment.

The wrist-tracking retargeters (Vector, DexPilot, GeoRT) put a robot frame on the α-scaled human
palm centre with the human operator frame's orientation (:mod:`bench.retargeters.wrist`), and
measure finger vectors from it. Which robot frame stands for the human palm is a property of the
embodiment: the calibration gives its pose C = (t, R_c) in the palm site's frame,

    T_corr(q) = T_palm(q) · C,   i.e.  p_corr = p_palm + R_palm t,   R_corr = R_palm R_c,

fitted once per embodiment on train-split demonstrations (:mod:`bench.eval.calibration`,
``python -m bench.calibrate``) and stored as JSON next to the embodiment (by default
``bench/embodiments/calibrations/<name>.json``; ``EmbodimentSpec.calibration`` names another
file). Its pose enters every cell key, the GeoRT cache key and the retargeters' frames.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from bench.embodiments.spec import EmbodimentSpec
from bench.errors import CalibrationError
from bench.paths import cache_dir, content_key

CALIBRATION_DIR = Path(__file__).resolve().parent / "calibrations"
"""Where the built-in embodiments' calibrations live."""

CALIBRATION_VERSION = 1
"""Format version of the calibration files."""


@dataclass(frozen=True, kw_only=True)
class PalmCorrespondence:
    """The robot frame that stands for the human palm frame, in the palm site's frame.

    Attributes:
        embodiment: The embodiment it was fitted for.
        position: t (m), the frame's origin in the palm-site frame.
        quat: R_c as a unit wxyz quaternion, the frame's orientation in the palm-site frame.
        fit: Provenance and residuals of the fit (demonstrations, frames, errors, commit).
    """

    embodiment: str
    position: tuple[float, float, float]
    quat: tuple[float, float, float, float]
    fit: dict[str, Any] = field(default_factory=dict, compare=False)

    @property
    def rotation(self) -> np.ndarray:
        """R_c (3, 3)."""
        matrix = np.zeros(9)
        mujoco.mju_quat2Mat(matrix, np.asarray(self.quat, float))
        return matrix.reshape(3, 3)

    def key(self) -> dict[str, Any]:
        """What a cell or cache key records of it: the embodiment and the pose."""
        return {"embodiment": self.embodiment, "position": self.position, "quat": self.quat}

    def to_json(self) -> str:
        return json.dumps({"version": CALIBRATION_VERSION, **asdict(self)}, indent=2) + "\n"


def calibration_path(spec: EmbodimentSpec) -> Path:
    """The calibration file of ``spec``: ``spec.calibration``, else the built-in folder's, else
    (an embodiment without either, e.g. a user's YAML) its fit cached by the spec's content,
    ``<cache>/calibrations/<name>-<key>.json`` (written by the first job that needs it)."""
    if spec.calibration is not None:
        return Path(spec.calibration).expanduser()
    builtin = CALIBRATION_DIR / f"{spec.name}.json"
    if builtin.is_file():
        return builtin
    return cache_dir() / "calibrations" / f"{spec.name}-{content_key(repr(spec))}.json"


def _fix(name: str) -> str:
    return f"fit it with `python -m bench.calibrate embodiment={name}`"


def _vector(raw: Any, size: int, what: str) -> tuple[float, ...]:
    values = tuple(float(v) for v in raw)
    if len(values) != size or not all(math.isfinite(v) for v in values):
        raise ValueError(f"'{what}' must be {size} finite numbers, got {raw!r}")
    return values


def parse_calibration(text: str, name: str, path: Path) -> PalmCorrespondence:
    """A :class:`PalmCorrespondence` from the JSON ``text`` of ``path``, for embodiment ``name``.

    Raises:
        CalibrationError: malformed JSON, a missing or non-finite field, a non-unit quaternion,
            another version, or a calibration of another embodiment.
    """
    try:
        raw = json.loads(text)
        if not isinstance(raw, dict):
            raise ValueError("the file is not a JSON object")
        if raw.get("version") != CALIBRATION_VERSION:
            raise ValueError(f"version {raw.get('version')!r}, expected {CALIBRATION_VERSION}")
        position = _vector(raw["position"], 3, "position")
        quat = _vector(raw["quat"], 4, "quat")
        if abs(np.linalg.norm(quat) - 1.0) > 1e-6:
            raise ValueError(f"'quat' must be a unit quaternion, got norm {np.linalg.norm(quat)}")
        embodiment = str(raw["embodiment"])
        fit = dict(raw.get("fit", {}))
    except KeyError as exc:
        raise CalibrationError(
            f"{path}: malformed palm calibration (missing field {exc}); {_fix(name)}"
        ) from exc
    except (ValueError, TypeError) as exc:
        raise CalibrationError(f"{path}: malformed palm calibration ({exc}); {_fix(name)}") from exc
    if embodiment != name:
        raise CalibrationError(
            f"{path}: palm calibration is for embodiment '{embodiment}', not '{name}'; {_fix(name)}"
        )
    return PalmCorrespondence(embodiment=embodiment, position=position, quat=quat, fit=fit)  # type: ignore[arg-type]


@functools.cache
def _load(name: str, path: Path, mtime_ns: int) -> PalmCorrespondence:
    return parse_calibration(path.read_text(), name, path)


def load_calibration(spec: EmbodimentSpec) -> PalmCorrespondence:
    """The palm calibration of ``spec`` (read once per file version).

    Raises:
        CalibrationError: the file is missing, malformed or another embodiment's; the message
            names the file and the command that fits it.
    """
    path = calibration_path(spec)
    try:
        mtime = path.stat().st_mtime_ns
    except FileNotFoundError:
        raise CalibrationError(
            f"{path}: no palm calibration for embodiment '{spec.name}'; {_fix(spec.name)}"
        ) from None
    return _load(spec.name, path, mtime)


def save_calibration(calibration: PalmCorrespondence, path: Path) -> Path:
    """Writes ``calibration`` to ``path`` atomically (a temporary file, then a rename)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_suffix(path.suffix + ".tmp")
    temporary.write_text(calibration.to_json())
    temporary.replace(path)
    return path
