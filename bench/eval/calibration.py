"""Fitting an embodiment's palm calibration (a protocol step, on train-split data only).

The wrist-tracking retargeters need to know which robot frame stands for the human palm frame
(:mod:`bench.embodiments.calibration`). Objective: the frame where the full arm+hand fit of the
α-scaled human keypoints, DexH2R's Position primitive (Eq. 3), puts the palm while the hand
holds the object. For each train demonstration, on the evaluation's time base
(:func:`bench.eval.task.build_task`), and each frame t from the human's contact to the end,
with (p_t, R_t) the palm-site pose of Position's joints and (h_t, H_t) the human target
(α-scaled palm centre about the object, operator frame; :func:`bench.retargeters.wrist.palm_target`),
the palm site in the human target frame is

    d_t = H_tᵀ (p_t − h_t),   D_t = H_tᵀ R_t.

Their mean pose, d̄ = mean_t d_t and D̄ = the rotation nearest to mean_t D_t (SVD: D̄ = U Vᵀ
of mean_t D_t = U S Vᵀ, with the sign fixed so det = +1), is where the robot's palm sits in
the human frame. The correspondence frame C is its inverse in the palm-site frame:

    C = (t, R_c) = (−D̄ᵀ d̄, D̄ᵀ),

so that placing C on the human target puts the palm site where Position has it, on average.
Why this objective: it gives the wrist-tracking methods the palm pose from which the α-scaled
human fingertips are reachable as the benchmark's own primitive reaches them, while they keep
their own finger objectives; measured before this step, the uncalibrated palm sat 26–53 mm
and 23–25° from it, and the thumb missed the object in over half of the episodes.

Only ``PreparedData.train`` (original demonstrations, no augmented copies) is read; the ids of
the demonstrations used are recorded, and a demonstration id of a test split is refused.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from itertools import groupby
from typing import Any

import mujoco
import numpy as np

from bench.embodiments.calibration import PalmCorrespondence
from bench.embodiments.spec import EmbodimentSpec
from bench.errors import CalibrationError
from bench.eval.task import build_task
from bench.human.demonstration import Demonstration
from bench.human.pipeline import PreparedData
from bench.retargeters.kinematics import RobotKinematics
from bench.retargeters.wrist import palm_target
from bench.scenes.table_top import SceneConfig, make_scene

DEFAULT_DEMOS = 60
"""Train demonstrations a fit uses by default (evenly spaced over the sorted train split)."""


@dataclass(frozen=True)
class PalmResiduals:
    """Per-frame palm offsets of one fit, in the human target frame.

    Attributes:
        offsets: (M, 3) d_t (m).
        rotations: (M, 3, 3) D_t.
        demo_ids: The demonstrations the frames came from.
    """

    offsets: np.ndarray
    rotations: np.ndarray
    demo_ids: tuple[str, ...]


def rotation_mean(rotations: np.ndarray) -> np.ndarray:
    """The rotation nearest (Frobenius) to the mean of ``rotations`` (M, 3, 3): U diag(1, 1, ±1) Vᵀ."""
    u, _, vt = np.linalg.svd(rotations.mean(axis=0))
    fix = np.diag([1.0, 1.0, np.sign(np.linalg.det(u @ vt))])
    return u @ fix @ vt


def angles(rotations: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Geodesic angles (M,) between ``rotations`` (M, 3, 3) and ``reference`` (3, 3), rad."""
    relative = np.einsum("ji,mjk->mik", reference, rotations)
    cosine = (np.trace(relative, axis1=1, axis2=2) - 1.0) / 2.0
    return np.arccos(np.clip(cosine, -1.0, 1.0))


def training_demonstrations(prepared: PreparedData, count: int) -> list[Demonstration]:
    """``count`` original train demonstrations, evenly spaced over them sorted by object and id.

    Raises:
        CalibrationError: no train demonstrations, or one whose id is also a test split's.
    """
    originals = sorted(
        (d for d in prepared.train if "parent_id" not in d.metadata),
        key=lambda d: (d.object_name, d.demo_id),
    )
    if not originals:
        raise CalibrationError(
            f"no train demonstrations for {prepared.embodiment}: the palm calibration is fitted "
            "on the train split only"
        )
    picks = np.unique(np.linspace(0, len(originals) - 1, min(count, len(originals))).round())
    chosen = [originals[int(i)] for i in picks]
    test_ids = {d.demo_id for d in prepared.test_seen + prepared.test_unseen}
    leaked = sorted(d.demo_id for d in chosen if d.demo_id in test_ids)
    if leaked:
        raise CalibrationError(
            f"calibration demonstrations {leaked[:3]} are in a test split; it is fitted on "
            "train demonstrations only"
        )
    return chosen


def palm_residuals(
    embodiment: str,
    demos: Sequence[Demonstration],
    scene_config: SceneConfig,
    *,
    progress: Any = None,
) -> PalmResiduals:
    """d_t and D_t (module docstring) over every frame from contact to end of ``demos``.

    ``progress`` (optional) is called with each demonstration when it is done.
    """
    offsets, rotations, ids = [], [], []
    ordered = sorted(demos, key=lambda d: (d.object_name, d.demo_id))
    for object_name, group in groupby(ordered, key=lambda d: d.object_name):
        scene = make_scene(embodiment, object_name, config=scene_config, share_model=True)
        kinematics = RobotKinematics(scene.model, scene.index, scene.spec)
        for demo in group:
            task = build_task(demo, kinematics, scene.home, scale=scene.object_scale, dt=scene.dt)
            placed = task.demo
            for t in range(placed.contact_frame, placed.num_frames):
                site, site_rotation = kinematics.palm_pose(task.primitive[t])
                human, human_rotation = palm_target(
                    placed.keypoints[t], placed.object_pos[t], scene.spec.alpha
                )
                offsets.append(human_rotation.T @ (site - human))
                rotations.append(human_rotation.T @ site_rotation)
            ids.append(demo.demo_id)
            if progress is not None:
                progress(demo)
    if not offsets:
        raise CalibrationError(f"{embodiment}: the calibration demonstrations have no frames")
    return PalmResiduals(np.array(offsets), np.array(rotations), tuple(ids))


def correspondence_from(
    residuals: PalmResiduals, embodiment: str, **fit: Any
) -> PalmCorrespondence:
    """C = (−D̄ᵀ d̄, D̄ᵀ) from the residuals, with their statistics before and after in ``fit``."""
    mean_offset = residuals.offsets.mean(axis=0)
    mean_rotation = rotation_mean(residuals.rotations)
    rotation = mean_rotation.T
    position = -rotation @ mean_offset
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rotation.ravel())
    before = np.linalg.norm(residuals.offsets, axis=1)
    after = np.linalg.norm(residuals.offsets - mean_offset, axis=1)
    angle_before = angles(residuals.rotations, np.eye(3))
    angle_after = angles(residuals.rotations, mean_rotation)
    stats = {
        "frames": len(residuals.offsets),
        "demos": len(residuals.demo_ids),
        "demo_ids": list(residuals.demo_ids),
        "mean_offset_human_frame_m": mean_offset.round(6).tolist(),
        "offset_std_m": residuals.offsets.std(axis=0).round(6).tolist(),
        "position_error_m": {
            "uncalibrated_median": round(float(np.median(before)), 6),
            "calibrated_median": round(float(np.median(after)), 6),
            "calibrated_p95": round(float(np.percentile(after, 95)), 6),
        },
        "rotation_error_deg": {
            "uncalibrated_median": round(float(np.degrees(np.median(angle_before))), 3),
            "calibrated_median": round(float(np.degrees(np.median(angle_after))), 3),
            "calibrated_p95": round(float(np.degrees(np.percentile(angle_after, 95))), 3),
        },
        **fit,
    }
    return PalmCorrespondence(
        embodiment=embodiment,
        position=tuple(float(v) for v in position.round(9)),  # type: ignore[arg-type]
        quat=tuple(float(v) for v in quat.round(12)),  # type: ignore[arg-type]
        fit=stats,
    )


def fit_calibration(
    spec: EmbodimentSpec,
    prepared: PreparedData,
    scene: SceneConfig,
    count: int = DEFAULT_DEMOS,
    progress: Callable[[Demonstration], None] | None = None,
    **fit: Any,
) -> tuple[PalmCorrespondence, PalmResiduals]:
    """The calibration of ``spec`` fitted on ``count`` train demonstrations of ``prepared``
    (:func:`training_demonstrations`), and its residuals; ``fit`` goes to its provenance."""
    demos = training_demonstrations(prepared, count)
    residuals = palm_residuals(spec.name, demos, scene, progress=progress)
    return correspondence_from(residuals, spec.name, **fit), residuals
