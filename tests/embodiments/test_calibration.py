"""The palm calibration: the shipped files, their errors, and its fit's train-only data."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from bench.embodiments import EMBODIMENTS
from bench.embodiments.calibration import (
    CALIBRATION_DIR,
    PalmCorrespondence,
    calibration_path,
    load_calibration,
    save_calibration,
)
from bench.errors import CalibrationError
from bench.eval.calibration import (
    PalmResiduals,
    angles,
    correspondence_from,
    rotation_mean,
    training_demonstrations,
)
from bench.human.demonstration import Demonstration
from bench.human.pipeline import PreparedData
from tests.eval import FAST_OVERRIDES

FIX = "fit it with `python -m bench.calibrate embodiment=leap_ur5e`"


@pytest.mark.parametrize("name", EMBODIMENTS.names())
def test_every_embodiment_has_its_own_calibration(name: str) -> None:
    spec = EMBODIMENTS.get(name)
    calibration = load_calibration(spec)
    assert calibration.embodiment == name
    assert np.isclose(np.linalg.norm(calibration.quat), 1.0)
    np.testing.assert_allclose(calibration.rotation @ calibration.rotation.T, np.eye(3), atol=1e-9)
    # fitted on train demonstrations only, and it moved the frame by centimetres
    assert calibration.fit["demos"] == len(calibration.fit["demo_ids"]) > 0
    assert 0.02 < np.linalg.norm(calibration.position) < 0.1


def leap_with(path: Path):
    return replace(EMBODIMENTS.get("leap_ur5e"), calibration=str(path))


def test_a_missing_calibration_names_the_file_and_the_fix(tmp_path: Path) -> None:
    path = tmp_path / "none.json"
    with pytest.raises(CalibrationError) as error:
        load_calibration(leap_with(path))
    assert str(error.value) == f"{path}: no palm calibration for embodiment 'leap_ur5e'; {FIX}"


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        (
            "{not json",
            "Expecting property name enclosed in double quotes: line 1 column 2 (char 1)",
        ),
        (
            '{"version": 1, "embodiment": "leap_ur5e", "quat": [1, 0, 0, 0]}',
            "missing field 'position'",
        ),
        (
            '{"version": 1, "embodiment": "leap_ur5e", "position": [0, 0], "quat": [1, 0, 0, 0]}',
            "'position' must be 3 finite numbers, got [0, 0]",
        ),
        (
            '{"version": 1, "embodiment": "leap_ur5e", "position": [0, 0, 0], "quat": [2, 0, 0, 0]}',
            "'quat' must be a unit quaternion, got norm 2.0",
        ),
        ('{"version": 7}', "version 7, expected 1"),
    ],
)
def test_a_malformed_calibration_names_the_file_and_the_problem(
    tmp_path: Path, text: str, problem: str
) -> None:
    path = tmp_path / "bad.json"
    path.write_text(text)
    with pytest.raises(CalibrationError) as error:
        load_calibration(leap_with(path))
    assert str(error.value) == f"{path}: malformed palm calibration ({problem}); {FIX}"


def test_another_embodiments_calibration_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "allegro.json"
    path.write_text((CALIBRATION_DIR / "allegro_gen3.json").read_text())
    with pytest.raises(CalibrationError) as error:
        load_calibration(leap_with(path))
    assert str(error.value) == (
        f"{path}: palm calibration is for embodiment 'allegro_gen3', not 'leap_ur5e'; {FIX}"
    )


def test_a_saved_calibration_reads_back_and_a_rewrite_is_seen(tmp_path: Path) -> None:
    path = tmp_path / "leap.json"
    first = PalmCorrespondence(
        embodiment="leap_ur5e", position=(0.01, 0.0, 0.0), quat=(1.0, 0.0, 0.0, 0.0)
    )
    save_calibration(first, path)
    assert load_calibration(leap_with(path)) == first
    second = replace(first, position=(0.02, 0.0, 0.0))
    save_calibration(second, path)
    assert load_calibration(leap_with(path)).position == (0.02, 0.0, 0.0)
    assert calibration_path(leap_with(path)) == path


def demo(demo_id: str, object_name: str = "025_mug", **metadata: str) -> Demonstration:
    frames = 4
    return Demonstration(
        demo_id=demo_id,
        object_name=object_name,
        keypoints=np.zeros((frames, 21, 3)),
        object_pos=np.zeros((frames, 3)),
        object_quat=np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1)),
        fps=10.0,
        contact_frame=1,
        lift_frame=2,
        metadata=metadata,
    )


def prepared(train, seen=(), unseen=()) -> PreparedData:
    return PreparedData(
        embodiment="leap_ur5e",
        train=tuple(train),
        test_seen=tuple(seen),
        test_unseen=tuple(unseen),
        loaded=0,
        dropped={},
        augmentation=None,
    )


def test_the_fit_takes_original_train_demonstrations_only() -> None:
    train = [demo(f"t{i}") for i in range(10)] + [demo("t0-aug", parent_id="t0")]
    data = prepared(train, seen=[demo("s0")], unseen=[demo("u0", "011_banana")])
    chosen = training_demonstrations(data, 4)
    ids = [d.demo_id for d in chosen]
    assert ids == ["t0", "t3", "t6", "t9"]
    assert set(ids) <= {d.demo_id for d in train} and "t0-aug" not in ids
    assert len(training_demonstrations(data, 100)) == 10


def test_a_test_demonstration_among_the_train_ones_is_refused() -> None:
    leaked = demo("s0")
    data = prepared([demo("t0"), leaked], seen=[leaked])
    with pytest.raises(CalibrationError) as error:
        training_demonstrations(data, 10)
    assert str(error.value) == (
        "calibration demonstrations ['s0'] are in a test split; it is fitted on train "
        "demonstrations only"
    )
    with pytest.raises(CalibrationError, match="no train demonstrations for leap_ur5e"):
        training_demonstrations(prepared([], seen=[leaked]), 10)


def test_the_correspondence_inverts_the_mean_palm_offset() -> None:
    rng = np.random.default_rng(0)
    turn = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # 90° about z
    offset = np.array([0.05, 0.01, -0.02])
    offsets = offset + rng.normal(0.0, 1e-3, (50, 3))
    residuals = PalmResiduals(offsets, np.tile(turn, (50, 1, 1)), ("a", "b"))
    c = correspondence_from(residuals, "leap_ur5e")
    # C⁻¹ is the mean palm pose in the human frame: R_c = D̄ᵀ, t = −D̄ᵀ d̄
    np.testing.assert_allclose(c.rotation, turn.T, atol=1e-9)
    np.testing.assert_allclose(c.position, -turn.T @ offsets.mean(axis=0), atol=1e-8)
    np.testing.assert_allclose(rotation_mean(np.tile(turn, (3, 1, 1))), turn, atol=1e-12)
    assert angles(turn[None], turn)[0] == pytest.approx(0.0, abs=1e-7)
    assert c.fit["rotation_error_deg"]["uncalibrated_median"] == pytest.approx(90.0)
    assert c.fit["position_error_m"]["calibrated_median"] < 3e-3
    assert json.loads(c.to_json())["fit"]["demos"] == 2


def test_a_job_without_a_calibration_file_fits_it_and_caches_it(
    tmp_path: Path, monkeypatch
) -> None:
    from hydra import compose, initialize_config_dir

    from bench.embodiments import calibration as calibration_module
    from bench.harness import job
    from bench.paths import CONF_DIR

    committed = load_calibration(EMBODIMENTS.get("leap_ur5e"))
    monkeypatch.setattr(calibration_module, "CALIBRATION_DIR", tmp_path)
    monkeypatch.setattr(calibration_module, "cache_dir", lambda: tmp_path / "cache")
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["method=position", *FAST_OVERRIDES])
    spec = EMBODIMENTS.get("leap_ur5e")
    path = calibration_path(spec)
    assert path.parent == tmp_path / "cache" / "calibrations" and not path.exists()
    fits = []

    def fit(fitted_spec, prepared, scene, **provenance):
        # the fit `python -m bench.calibrate` makes (tested above), on the job's train split
        fits.append((fitted_spec.name, prepared.embodiment, len(prepared.train), scene))
        return replace(committed, fit={"demos": 60, **provenance}), None

    monkeypatch.setattr(job, "fit_calibration", fit)
    job.plan_cells(cfg)
    assert fits and fits[0][:2] == ("leap_ur5e", "leap_ur5e") and fits[0][2] > 0
    fitted = load_calibration(spec)
    assert path.is_file() and fitted == committed and fitted.fit["data_source"] == "synthetic"
    job.plan_cells(cfg)
    assert len(fits) == 1  # the second job read the cache
