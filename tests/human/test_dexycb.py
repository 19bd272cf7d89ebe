"""DexYCB loader tests on small fixtures written in DexYCB's on-disk layout.

Fixtures are built from known table-frame trajectories: keypoints are mapped to a camera frame by
inverting the chain ``p_table = inv(T_tag) · T_cam · p_cam`` and object poses to the master
camera frame (xyzw), so the loader must reproduce the table-frame values exactly.
"""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import yaml
from scipy.spatial.transform import Rotation

from bench.errors import DataFormatError, MissingAssetError, UnknownNameError
from bench.human import dexycb
from bench.human.demonstration import Demonstration, load_demonstration, save_demonstration
from bench.human.dexycb import load_dexycb
from bench.objects import load_mesh

SUBJECT = "20200709-subject-01"
MASTER = "836212060125"
SIDE_CAM = "932122060857"
CALIB_ID = "20200702_151821"
OBJECT = "005_tomato_soup_can"
OBJECT_ID = 4
DISTRACTOR_ID = 1  # 002_master_chef_can, present but not grasped
THUMB_TIP = 4
TOL = 1e-9


def _rigid(rot: Rotation, t: tuple[float, float, float]) -> np.ndarray:
    matrix = np.eye(4)
    matrix[:3, :3] = rot.as_matrix()
    matrix[:3, 3] = t
    return matrix


TAG_TO_MASTER = _rigid(
    Rotation.from_euler("xyz", [160, -15, 35], degrees=True), (0.12, -0.31, 0.95)
)
SIDE_TO_MASTER = _rigid(Rotation.from_euler("xyz", [20, 45, -30], degrees=True), (0.6, 0.15, -0.25))
CAM_TO_MASTER = {MASTER: np.eye(4), SIDE_CAM: SIDE_TO_MASTER}


@dataclass(frozen=True, kw_only=True)
class Truth:
    """Table-frame trajectory: keypoints (T, 21, 3), object_pos (T, 3), object_quat wxyz (T, 4)."""

    keypoints: np.ndarray
    object_pos: np.ndarray
    object_quat: np.ndarray


def write_calibration(root: Path, calib_id: str = CALIB_ID) -> Path:
    path = root / "calibration" / f"extrinsics_{calib_id}" / "extrinsics.yml"
    path.parent.mkdir(parents=True, exist_ok=True)
    extrinsics = {s: m[:3].ravel().tolist() for s, m in CAM_TO_MASTER.items()}
    extrinsics["apriltag"] = TAG_TO_MASTER[:3].ravel().tolist()
    path.write_text(yaml.safe_dump({"extrinsics": extrinsics, "master": MASTER}))
    return path


def write_sequence(
    root: Path,
    seq: str,
    truth: Truth,
    *,
    subject: str = SUBJECT,
    ycb_ids: tuple[int, ...] = (OBJECT_ID, DISTRACTOR_ID),
    grasp_ind: int = 0,
    sides: tuple[str, ...] = ("right",),
    calib_id: str = CALIB_ID,
    hand_invalid: tuple[int, ...] = (),
    object_invalid: tuple[int, ...] = (),
) -> Path:
    """Writes one sequence of ``truth`` in DexYCB's layout; returns the sequence directory.

    Invalid hand frames get ``joint_3d = -1``; invalid object frames alternate between an
    all-zero ``pose_y`` row and (0, 0, 0, 1, 0, 0, 0).
    """
    if not (root / "calibration" / f"extrinsics_{calib_id}").is_dir():
        write_calibration(root, calib_id)
    seq_dir = root / subject / seq
    seq_dir.mkdir(parents=True)
    num_frames = len(truth.keypoints)
    meta = {
        "serials": list(CAM_TO_MASTER),
        "num_frames": num_frames,
        "extrinsics": calib_id,
        "ycb_ids": list(ycb_ids),
        "ycb_grasp_ind": grasp_ind,
        "mano_sides": list(sides),
        "mano_calib": [f"{subject}_right"],
    }
    (seq_dir / "meta.yml").write_text(yaml.safe_dump(meta))

    tag_rot = Rotation.from_matrix(TAG_TO_MASTER[:3, :3])
    rot_master = tag_rot * Rotation.from_quat(truth.object_quat, scalar_first=True)
    pos_master = truth.object_pos @ TAG_TO_MASTER[:3, :3].T + TAG_TO_MASTER[:3, 3]
    pose_y = np.zeros((num_frames, len(ycb_ids), 7))
    pose_y[:, :, 3] = 1.0
    pose_y[:, grasp_ind, :4] = rot_master.as_quat()  # scalar-last, as DexYCB stores it
    pose_y[:, grasp_ind, 4:] = pos_master
    for other in set(range(len(ycb_ids))) - {grasp_ind}:
        pose_y[:, other] = [0.0, 0.0, 0.6, 0.8, 0.3, 0.2, 0.9]
    for k, frame in enumerate(object_invalid):
        pose_y[frame, grasp_ind] = [0, 0, 0, k % 2, 0, 0, 0]
    np.savez_compressed(seq_dir / "pose.npz", pose_y=pose_y, pose_m=np.zeros((num_frames, 1, 51)))

    kp_master = truth.keypoints @ TAG_TO_MASTER[:3, :3].T + TAG_TO_MASTER[:3, 3]
    for serial, cam_to_master in CAM_TO_MASTER.items():
        master_to_cam = np.linalg.inv(cam_to_master)
        (seq_dir / serial).mkdir()
        for frame in range(num_frames):
            joint_3d = kp_master[frame] @ master_to_cam[:3, :3].T + master_to_cam[:3, 3]
            if frame in hand_invalid:
                joint_3d = np.full_like(joint_3d, -1.0)
            obj_cam = np.zeros((len(ycb_ids), 3, 4))
            obj_cam[grasp_ind] = (master_to_cam @ _rigid(rot_master[frame], pos_master[frame]))[:3]
            np.savez_compressed(
                seq_dir / serial / f"labels_{frame:06d}.npz",
                seg=np.zeros((4, 4), dtype=np.uint8),
                pose_y=obj_cam,
                pose_m=np.zeros((1, 51)),
                joint_3d=joint_3d[None],
                joint_2d=np.zeros((1, 21, 2)),
            )
    return seq_dir


def _surface_contact_point() -> np.ndarray:
    """A point on the can's side, +x of its axis at mid-height (object frame): a face centroid."""
    mesh = load_mesh(OBJECT)
    centre = mesh.bounds.mean(axis=0)
    centroids = mesh.triangles_center
    band = np.all(np.abs(centroids[:, 1:] - centre[1:]) < 0.006, axis=1)
    return centroids[band][np.argmax(centroids[band, 0])]


def _hand_offsets() -> np.ndarray:
    """(21, 3) keypoint offsets from the thumb tip: all >= 3 cm further out along +x."""
    k = np.arange(21)
    offsets = np.stack([0.03 + 0.002 * k, 0.01 * (k % 5 - 2), 0.005 * (k % 7 - 3)], axis=1)
    offsets[THUMB_TIP] = 0.0
    return offsets


def grasp_truth(num_frames: int = 30, contact: int = 10, lift: int = 18) -> Truth:
    """The hand approaches the can along +x (object frame) and lands on it at ``contact``.

    The thumb tip is 2 cm·(contact - t) off the surface before ``contact`` (2 cm > 1 cm one frame
    before) and on it after; every other keypoint stays >= 3 cm away. The can yaws 1.5°/frame and
    rises 6 mm·max(0, t - lift + 2): 6 mm at ``lift - 1``, 12 mm (> 1 cm) at ``lift``.
    """
    t = np.arange(num_frames)
    gap = 0.02 * np.maximum(0, contact - t)
    local = (
        _surface_contact_point() + _hand_offsets()[None] + np.outer(gap, [1.0, 0.0, 0.0])[:, None]
    )
    rot = Rotation.from_euler("z", (30 + 1.5 * t)[:, None], degrees=True)
    pos = np.stack(
        [0.05 + 0.001 * t, np.full(num_frames, -0.1), 0.006 * np.maximum(0, t - lift + 2)], axis=1
    )
    keypoints = np.einsum("tij,tkj->tki", rot.as_matrix(), local) + pos[:, None]
    return Truth(keypoints=keypoints, object_pos=pos, object_quat=rot.as_quat(scalar_first=True))


def linear_truth(num_frames: int = 12) -> Truth:
    """Linear motion: the can translates 4 mm/frame up (lift at frame 3), turns at a constant
    rate about a fixed tilted axis; the hand translates with it, thumb tip on the surface at 0."""
    t = np.arange(num_frames)
    axis = np.array([0.3, -0.2, 0.9]) / np.linalg.norm([0.3, -0.2, 0.9])
    rot = Rotation.from_rotvec(np.outer(np.radians(10 + 1.0 * t), axis))
    velocity = np.array([0.002, -0.001, 0.004])
    pos = np.array([0.05, -0.1, 0.0]) + np.outer(t, velocity)
    start = rot[0].apply(_surface_contact_point() + _hand_offsets()) + pos[0]
    keypoints = start[None] + (t[:, None] * velocity)[:, None]
    return Truth(keypoints=keypoints, object_pos=pos, object_quat=rot.as_quat(scalar_first=True))


def _assert_matches(demo: Demonstration, truth: Truth, frames: slice = slice(None)) -> None:
    np.testing.assert_allclose(demo.keypoints, truth.keypoints[frames], rtol=0, atol=TOL)
    np.testing.assert_allclose(demo.object_pos, truth.object_pos[frames], rtol=0, atol=TOL)
    np.testing.assert_allclose(demo.object_quat, truth.object_quat[frames], rtol=0, atol=TOL)


def _only_skip(result: dexycb.DexYCBLoadResult) -> dexycb.SkippedSequence:
    assert len(result.skipped) == 1, result.skipped
    return result.skipped[0]


def test_recovers_table_frame_keypoints_and_pose_through_a_side_camera(tmp_path: Path) -> None:
    truth = grasp_truth()
    seq_dir = write_sequence(tmp_path, "20200709_141754", truth)

    result = load_dexycb(tmp_path, camera=SIDE_CAM)

    assert result.skipped == []
    (demo,) = result.demos
    _assert_matches(demo, truth)
    assert demo.demo_id == f"dexycb/{SUBJECT}/20200709_141754"
    assert demo.object_name == OBJECT
    assert (demo.source, demo.hand_side, demo.fps) == ("dexycb", "right", 30.0)
    assert demo.metadata == {
        "subject": SUBJECT,
        "sequence": seq_dir.name,
        "camera": SIDE_CAM,
        "first_frame": "0",
    }


def test_quaternions_are_wxyz(tmp_path: Path) -> None:
    write_sequence(tmp_path, "20200709_141754", grasp_truth())

    (demo,) = load_dexycb(tmp_path).demos

    half = np.radians(30.0) / 2  # frame 0: 30° about table z
    np.testing.assert_allclose(demo.object_quat[0], [np.cos(half), 0, 0, np.sin(half)], atol=TOL)


def test_default_camera_is_the_master(tmp_path: Path) -> None:
    truth = grasp_truth()
    write_sequence(tmp_path, "20200709_141754", truth)

    (demo,) = load_dexycb(tmp_path).demos

    assert demo.metadata["camera"] == MASTER
    _assert_matches(demo, truth)


def test_contact_and_lift_frames(tmp_path: Path) -> None:
    write_sequence(tmp_path, "20200709_141754", grasp_truth(contact=10, lift=18))

    (demo,) = load_dexycb(tmp_path).demos

    assert (demo.contact_frame, demo.lift_frame) == (10, 18)


def test_contact_after_lift_is_clipped_to_lift(tmp_path: Path) -> None:
    write_sequence(tmp_path, "20200709_141754", grasp_truth(contact=22, lift=18))

    (demo,) = load_dexycb(tmp_path).demos

    assert (demo.contact_frame, demo.lift_frame) == (18, 18)


def test_no_contact_and_no_lift_are_skipped(tmp_path: Path) -> None:
    write_sequence(tmp_path, "20200709_141754", grasp_truth(contact=1000))
    write_sequence(tmp_path, "20200709_141800", grasp_truth(lift=1000))

    result = load_dexycb(tmp_path)

    assert result.demos == []
    assert [s.reason for s in result.skipped] == [dexycb.NO_CONTACT, dexycb.NO_LIFT]
    assert "20200709_141754" in result.skipped[0].detail
    assert result.summary() == {dexycb.NO_CONTACT: 1, dexycb.NO_LIFT: 1}


def test_short_gaps_are_interpolated_exactly(tmp_path: Path) -> None:
    truth = linear_truth()
    write_sequence(tmp_path, "20200709_141754", truth, hand_invalid=(4, 5), object_invalid=(7, 8))

    (demo,) = load_dexycb(tmp_path, max_gap=2).demos

    _assert_matches(demo, truth)
    assert (demo.contact_frame, demo.lift_frame) == (0, 3)


def test_leading_and_trailing_invalid_frames_are_trimmed(tmp_path: Path) -> None:
    truth = linear_truth(num_frames=12)
    write_sequence(tmp_path, "20200709_141754", truth, hand_invalid=(0, 1), object_invalid=(11,))

    (demo,) = load_dexycb(tmp_path).demos

    assert demo.num_frames == 9
    _assert_matches(demo, truth, slice(2, 11))
    assert demo.metadata["first_frame"] == "2"
    # Height above the first kept frame (original frame 2): 4 mm/frame, > 1 cm at original 5.
    assert (demo.contact_frame, demo.lift_frame) == (0, 3)


@pytest.mark.parametrize("which", ["hand", "object"])
def test_gap_longer_than_max_gap_rejects_the_sequence(tmp_path: Path, which: str) -> None:
    gap = tuple(range(3, 10))  # 7 frames
    invalid = {"hand_invalid": gap} if which == "hand" else {"object_invalid": gap}
    write_sequence(tmp_path, "20200709_141754", linear_truth(num_frames=14), **invalid)

    skip = _only_skip(load_dexycb(tmp_path, max_gap=5))

    assert skip.reason == dexycb.GAP_TOO_LONG
    assert f"{SUBJECT}/20200709_141754" in skip.detail
    assert "7 frames (3-9)" in skip.detail
    assert len(load_dexycb(tmp_path, max_gap=7).demos) == 1


def test_a_left_hand_loads_as_recorded_and_an_unsupported_object_is_skipped(tmp_path: Path) -> None:
    truth = grasp_truth()
    write_sequence(tmp_path, "20200709_141754", truth, sides=("left",))
    write_sequence(tmp_path, "20200709_141800", truth, ycb_ids=(19, OBJECT_ID))
    write_sequence(tmp_path, "20200709_141900", truth)
    write_sequence(tmp_path, "20200709_142000", truth, sides=("left", "right"))

    result = load_dexycb(tmp_path)

    left, right = result.demos
    assert [d.metadata["sequence"] for d in result.demos] == ["20200709_141754", "20200709_141900"]
    assert (left.hand_side, right.hand_side) == ("left", "right")
    np.testing.assert_array_equal(left.keypoints, right.keypoints)  # as recorded, not mirrored
    assert result.summary() == {dexycb.UNSUPPORTED_OBJECT: 1, dexycb.NOT_ONE_HAND: 1}
    assert [s.path.name for s in result.skipped] == ["20200709_141800", "20200709_142000"]
    assert "id 19" in result.skipped[0].detail
    assert "mano_sides is ['left', 'right']; expected one hand" in result.skipped[1].detail


def test_grasp_index_selects_the_object(tmp_path: Path) -> None:
    truth = grasp_truth()
    write_sequence(tmp_path, "20200709_141754", truth, ycb_ids=(DISTRACTOR_ID, 4), grasp_ind=1)

    (demo,) = load_dexycb(tmp_path).demos

    assert demo.object_name == OBJECT
    _assert_matches(demo, truth)


def test_object_and_subject_filters(tmp_path: Path) -> None:
    write_sequence(tmp_path, "20200709_141754", grasp_truth())
    write_sequence(tmp_path, "20200710_100000", grasp_truth(), subject="20200710-subject-02")

    assert load_dexycb(tmp_path, objects=["002_master_chef_can"]).demos == []
    assert len(load_dexycb(tmp_path, objects=[OBJECT]).demos) == 2
    (demo,) = load_dexycb(tmp_path, subjects=["20200710-subject-02"]).demos
    assert demo.metadata["subject"] == "20200710-subject-02"
    with pytest.raises(UnknownNameError, match="no_such_object"):
        load_dexycb(tmp_path, objects=["no_such_object"])
    with pytest.raises(MissingAssetError, match="subject-99"):
        load_dexycb(tmp_path, subjects=["subject-99"])


def test_camera_not_in_sequence_is_skipped(tmp_path: Path) -> None:
    write_sequence(tmp_path, "20200709_141754", grasp_truth())

    skip = _only_skip(load_dexycb(tmp_path, camera="000000000000"))

    assert skip.reason == dexycb.MISSING_CAMERA
    assert "000000000000" in skip.detail


@pytest.mark.parametrize(
    "relative",
    ["meta.yml", "pose.npz", f"{MASTER}/labels_000003.npz", "CALIBRATION"],
)
def test_missing_file_skips_only_that_sequence(tmp_path: Path, relative: str) -> None:
    write_sequence(tmp_path, "20200709_141754", grasp_truth())
    broken = write_sequence(tmp_path, "20200709_141800", grasp_truth(), calib_id="20200703_000000")
    if relative == "CALIBRATION":
        path = tmp_path / "calibration" / "extrinsics_20200703_000000" / "extrinsics.yml"
    else:
        path = broken / relative
    path.unlink()

    result = load_dexycb(tmp_path)

    assert [d.metadata["sequence"] for d in result.demos] == ["20200709_141754"]
    skip = _only_skip(result)
    assert skip.reason == dexycb.MISSING_FILE
    assert skip.path == broken
    assert f"{SUBJECT}/20200709_141800" in skip.detail
    assert path.name in skip.detail


def _garbage(path: Path) -> None:
    path.write_bytes(np.random.default_rng(0).bytes(512))


def _truncate(path: Path) -> None:
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def _drop_key(path: Path) -> None:
    np.savez(path, pose_m=np.zeros((3, 1, 51)))


@pytest.mark.parametrize(
    ("relative", "damage"),
    [
        ("pose.npz", _garbage),
        ("pose.npz", _truncate),
        ("pose.npz", _drop_key),
        (f"{MASTER}/labels_000005.npz", _truncate),
        ("meta.yml", _garbage),
    ],
)
def test_corrupt_file_skips_only_that_sequence(tmp_path: Path, relative: str, damage) -> None:
    write_sequence(tmp_path, "20200709_141754", grasp_truth())
    broken = write_sequence(tmp_path, "20200709_141800", grasp_truth())
    damage(broken / relative)

    result = load_dexycb(tmp_path)

    assert [d.metadata["sequence"] for d in result.demos] == ["20200709_141754"]
    skip = _only_skip(result)
    assert skip.reason == dexycb.CORRUPT_FILE
    assert skip.detail.startswith(f"{SUBJECT}/20200709_141800: corrupt {Path(relative).name}")


def test_corrupt_calibration_is_reported(tmp_path: Path) -> None:
    write_sequence(tmp_path, "20200709_141754", grasp_truth())
    _garbage(tmp_path / "calibration" / f"extrinsics_{CALIB_ID}" / "extrinsics.yml")

    skip = _only_skip(load_dexycb(tmp_path))

    assert skip.reason == dexycb.CORRUPT_FILE
    assert "extrinsics.yml" in skip.detail


def test_one_warning_per_skipped_sequence(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    write_sequence(tmp_path, "20200709_141754", grasp_truth(), ycb_ids=(19, OBJECT_ID))
    write_sequence(tmp_path, "20200709_141800", grasp_truth())
    (tmp_path / SUBJECT / "20200709_141800" / "pose.npz").unlink()

    with caplog.at_level(logging.WARNING, logger="bench.human.dexycb"):
        result = load_dexycb(tmp_path)

    assert result.demos == []
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 2
    assert "20200709_141754" in warnings[0] and "pose.npz" in warnings[1]


def test_nonexistent_root_raises_missing_asset(tmp_path: Path) -> None:
    root = tmp_path / "no" / "dex-ycb"

    with pytest.raises(MissingAssetError, match=re.escape(str(root)) + ".*meta.yml"):
        load_dexycb(root)


def test_root_without_sequences_raises_missing_asset(tmp_path: Path) -> None:
    write_calibration(tmp_path)

    with pytest.raises(MissingAssetError, match="No DexYCB sequences"):
        load_dexycb(tmp_path)


def test_round_trip_through_save_and_load(tmp_path: Path) -> None:
    write_sequence(tmp_path / "data", "20200709_141754", grasp_truth())
    (demo,) = load_dexycb(tmp_path / "data").demos

    save_demonstration(demo, tmp_path / "demo.npz")
    loaded = load_demonstration(tmp_path / "demo.npz")

    np.testing.assert_array_equal(loaded.keypoints, demo.keypoints)
    np.testing.assert_array_equal(loaded.object_pos, demo.object_pos)
    np.testing.assert_array_equal(loaded.object_quat, demo.object_quat)
    assert (loaded.contact_frame, loaded.lift_frame) == (demo.contact_frame, demo.lift_frame)
    assert (loaded.demo_id, loaded.source, loaded.fps) == (demo.demo_id, "dexycb", 30.0)
    assert loaded.metadata == demo.metadata


def test_demonstration_bundle_round_trips_and_rejects_garbage(tmp_path: Path) -> None:
    from bench.human.demonstration import load_demonstrations, save_demonstrations

    demos = [
        Demonstration(
            demo_id=f"bundle/{i}",
            object_name="025_mug",
            keypoints=np.random.default_rng(i).normal(size=(5 + i, 21, 3)),
            object_pos=np.zeros((5 + i, 3)),
            object_quat=np.tile([1.0, 0, 0, 0], (5 + i, 1)),
            fps=30.0,
            contact_frame=1,
            lift_frame=2,
            metadata={"k": str(i)},
        )
        for i in range(3)
    ]
    path = tmp_path / "bundle.npz"
    save_demonstrations(demos, path)
    loaded = load_demonstrations(path)
    assert [d.demo_id for d in loaded] == [d.demo_id for d in demos]
    for a, b in zip(loaded, demos, strict=True):
        np.testing.assert_array_equal(a.keypoints, b.keypoints)
        assert a.metadata == b.metadata and a.num_frames == b.num_frames
    path.write_bytes(b"not a zip file")
    with pytest.raises(DataFormatError, match="corrupt or truncated demonstration bundle"):
        load_demonstrations(path)
