"""Your own demonstrations: a folder of recordings loads, converts, skips bad files with their
reason, and feeds an evaluation (``data=files``) with the data report."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bench.errors import DataFormatError, MissingAssetError
from bench.human import files
from bench.human.files import load_demonstration_file, load_demonstration_folder
from bench.human.filtering import FilterConfig, filter_demonstrations
from bench.human.mirroring import mirror_demonstration
from bench.human.pipeline import DataConfig, data_settings
from bench.human.synthetic import SyntheticConfig, generate_demonstration
from tests.harness.test_cli import run_bench

CAMERA_TO_TABLE = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def save_recording(path: Path, demo, *, units: str = "m", frame: str = "table") -> Path:
    """``demo`` written as a user's recording, in ``units`` and ``frame``."""
    scale = {"m": 1.0, "cm": 100.0, "mm": 1000.0}[units]
    turn = CAMERA_TO_TABLE.T if frame == "camera" else np.eye(3)  # table → file frame
    rot = Rotation.from_matrix(turn) * Rotation.from_quat(demo.object_quat, scalar_first=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(
        path,
        keypoints=demo.keypoints @ turn.T * scale,
        object_pos=demo.object_pos @ turn.T * scale,
        object_quat=rot.as_quat(scalar_first=True),
    )
    sidecar = {"object": demo.object_name, "units": units, "hand": demo.hand_side, "fps": demo.fps}
    path.with_suffix(".json").write_text(json.dumps({**sidecar, "frame": frame}))
    return path


@pytest.fixture(scope="module")
def demos():
    """3 synthetic demonstrations of the soup can and 3 of the meat can (unseen) that pass the paper's filter."""
    config, kept = SyntheticConfig(), []
    for name in ("005_tomato_soup_can", "010_potted_meat_can"):
        candidates = [generate_demonstration(name, i, config) for i in range(12)]
        kept += list(filter_demonstrations(candidates, FilterConfig()).kept)[:3]
    assert len(kept) == 6
    return kept


def test_recordings_in_any_units_frame_and_hand_load_as_they_were(tmp_path, demos):
    can, meat = demos[0], demos[3]
    save_recording(tmp_path / "a" / "can.npz", can, units="mm", frame="camera")
    save_recording(tmp_path / "meat_left.npz", mirror_demonstration(meat), units="cm")
    loaded = {d.demo_id: d for d in load_demonstration_folder(tmp_path).demos}
    assert sorted(loaded) == ["files/a/can", "files/meat_left"]
    got = loaded["files/a/can"]
    np.testing.assert_allclose(got.keypoints, can.keypoints, atol=1e-12)
    np.testing.assert_allclose(got.object_pos, can.object_pos, atol=1e-12)
    np.testing.assert_allclose(
        np.abs(np.sum(got.object_quat * can.object_quat, axis=1)), 1.0, atol=1e-12
    )
    assert (got.lift_frame, got.fps) == (can.lift_frame, can.fps)
    # a keypoint within 1 cm counts (as for DexYCB): no later than the generator's touch
    assert 0 < got.contact_frame <= can.contact_frame
    left = loaded["files/meat_left"]
    assert (
        left.hand_side == "left"
    )  # as recorded; the pipeline mirrors it for a right hand (as_hand)
    np.testing.assert_allclose(mirror_demonstration(left).keypoints, meat.keypoints, atol=1e-12)


def test_bad_recordings_are_skipped_with_their_reason(tmp_path, demos):
    can = demos[0]
    save_recording(tmp_path / "good.npz", can)
    save_recording(tmp_path / "teapot.npz", can)
    sidecar = tmp_path / "teapot.json"
    sidecar.write_text(json.dumps({**json.loads(sidecar.read_text()), "object": "teapot"}))
    still = can.with_updates(object_pos=np.repeat(can.object_pos[:1], len(can.object_pos), axis=0))
    save_recording(tmp_path / "still.npz", still)
    save_recording(tmp_path / "mm.npz", can.with_updates(keypoints=can.keypoints * 1000))  # mm as m
    (tmp_path / "broken.npz").write_bytes(b"not a zip")
    (tmp_path / "broken.json").write_text(json.dumps({"object": "005_tomato_soup_can", "fps": 30}))
    result = load_demonstration_folder(tmp_path)
    assert [d.demo_id for d in result.demos] == ["files/good"]
    assert result.summary() == {files.INVALID_FILE: 2, files.NO_LIFT: 1, files.UNKNOWN_OBJECT: 1}
    details = {s.path.name: s.detail for s in result.skipped}
    assert "the sidecar's object 'teapot' is not a registered object" in details["teapot.npz"]
    assert "005_tomato_soup_can never rises 0.01 m above its start" in details["still.npz"]
    assert "implausible hand size" in details["mm.npz"] and "it fits units=mm" in details["mm.npz"]
    with pytest.raises(DataFormatError, match=r"not a readable \.npz file"):
        load_demonstration_file(tmp_path / "broken.npz")
    assert (
        load_demonstration_folder(tmp_path, objects=["010_potted_meat_can"]).summary()[
            files.NOT_IN_SET
        ]
        == 1
    )
    (tmp_path / "empty").mkdir()
    with pytest.raises(MissingAssetError, match=r"holds no \.npz recording"):
        load_demonstration_folder(tmp_path / "empty")


def test_the_data_key_covers_the_recordings_bytes(tmp_path, demos):
    save_recording(tmp_path / "can.npz", demos[0])
    config = DataConfig(source="files", files_path=str(tmp_path))
    first = data_settings(config)
    assert "files_path" not in data_settings(DataConfig())  # the default's keys as they were
    save_recording(tmp_path / "can.npz", demos[1])
    assert data_settings(config)["files_sha256"] != first["files_sha256"]


def test_own_recordings_feed_an_evaluation_with_the_data_report(tmp_path, demos):
    folder = tmp_path / "recordings"
    for demo in demos:
        save_recording(folder / f"{demo.object_name}_{demo.demo_id[-4:]}.npz", demo, units="mm")
    run = tmp_path / "run"
    job = run_bench(
        tmp_path, "data=files", f"data.files_path={folder}", "method=position", "split=test_unseen"
    )
    assert job.returncode == 0, job.stderr[-2000:]
    report = next(line for line in job.stdout.splitlines() if line.startswith("data (files"))
    assert report.startswith("data (files, objects all): 6 demonstrations loaded, dropped: none; ")
    assert report.split("; ")[1].startswith("kept: train 2, test_seen 1, test_unseen 3")
    summary = (run / "data_summary.txt").read_text()
    assert "010_potted_meat_can" in summary and "loaded 6 demonstrations" in summary
    rows = [line.split() for line in job.stdout.splitlines() if line.startswith("leap_ur5e ")]
    assert rows and rows[0][:3] == ["leap_ur5e", "position", "test_unseen"]
