"""Tests of the synthetic demonstration generator (hand model, grasps, trajectories, cache)."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from bench.human.demonstration import Demonstration
from bench.human.motion import (
    FLEXION_NAMES,
    HandMotion,
    concatenate,
    flexion_angles,
    hand_motion,
    human_range,
)
from bench.human.motion import bone_lengths as keypoint_bone_lengths
from bench.human.synthetic import (
    HandModel,
    SyntheticConfig,
    dataset_dir,
    generate_dataset,
    generate_demonstration,
    load_or_generate,
    min_jerk,
    object_geometry,
)
from bench.human.synthetic import generator as generator_module
from bench.human.synthetic.hand_model import JOINT_LOWER, JOINT_UPPER, segment_points
from bench.objects import OBJECTS, load_mesh, object_spec

FAMILIES = ("005_tomato_soup_can", "004_sugar_box", "037_scissors")
"""One object per shape family: cylinder, box, small."""
CLEAN = SyntheticConfig(
    noise_sigma=0.0, noise_bias_sigma=0.0, noise_rotation_sigma=0.0, noise_joint_sigma=0.0
)
PALM = [0, 1, 5, 9, 13, 17]
"""Wrist, thumb CMC and finger MCPs: fixed points of the wrist frame."""


def _clean(name: str, index: int) -> Demonstration:
    return generate_demonstration(name, index, CLEAN)


def _to_rest_frame(demo: Demonstration, points: np.ndarray) -> np.ndarray:
    """(T, …, 3) table-frame points in the object's rest frame, frame by frame."""
    geom = object_geometry(demo.object_name)
    model = Rotation.from_quat(demo.object_quat, scalar_first=True).as_matrix()  # model -> table
    rest = model @ geom.rest_rotation.T  # rest -> table
    shape = points.shape
    flat = points.reshape(shape[0], -1, 3) - demo.object_pos[:, None]
    return np.einsum("tji,tpj->tpi", rest, flat).reshape(shape)


def _exact_distance(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Unsigned distance to ``mesh`` by brute force over the 64 triangles nearest by centre."""
    _, cand = cKDTree(mesh.triangles_center).query(points, k=64)
    tri = mesh.triangles[cand].reshape(-1, 3, 3)
    closest = trimesh.triangles.closest_point(tri, np.repeat(points, 64, axis=0))
    return np.linalg.norm(closest.reshape(len(points), 64, 3) - points[:, None], axis=-1).min(
        axis=1
    )


def _winding_number(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Generalised winding number of ``mesh`` at ``points`` (1 inside, 0 outside)."""
    a, b, c = (mesh.triangles[None, :, k, :] - points[:, None, :] for k in range(3))
    la, lb, lc = (np.linalg.norm(v, axis=-1) for v in (a, b, c))
    det = np.einsum("pfi,pfi->pf", a, np.cross(b, c))
    dots = (
        la * lb * lc
        + np.einsum("pfi,pfi->pf", a, b) * lc
        + np.einsum("pfi,pfi->pf", b, c) * la
        + np.einsum("pfi,pfi->pf", c, a) * lb
    )
    return np.arctan2(det, dots).sum(axis=1) / (2.0 * np.pi)


# --- hand model -----------------------------------------------------------------------------


def test_hand_frame_and_anthropometry() -> None:
    hand = HandModel(size=1.0)
    flat = hand.local_keypoints(np.zeros(20))
    assert np.linalg.norm(flat[12]) == pytest.approx(0.189, abs=0.005)  # wrist -> middle tip
    np.testing.assert_allclose(flat[9, :2], 0.0, atol=1e-12)  # middle MCP on +z
    assert flat[5, 1] > 0.0 > flat[17, 1]  # index on the thumb side (+y), little on -y
    assert flat[1, 1] > 0.0 and flat[4, 1] > flat[5, 1]  # thumb towards +y
    curled = np.zeros(20)
    curled[[5, 9, 13, 17]] = 1.0  # MCP flexion
    assert np.all(
        hand.local_keypoints(curled)[[8, 12, 16, 20], 0] > 0.03
    )  # towards the palm normal
    big = HandModel(size=1.1)
    np.testing.assert_allclose(big.bone_lengths(), 1.1 * hand.bone_lengths())


def test_bone_lengths_do_not_depend_on_pose_or_wrist() -> None:
    hand = HandModel(size=0.93)
    rng = np.random.default_rng(3)
    joints = rng.uniform(JOINT_LOWER, JOINT_UPPER, size=(50, 20))
    rot = Rotation.random(50, random_state=4).as_matrix()
    keypoints = hand.keypoints(joints, rng.normal(size=(50, 3)), rot)
    np.testing.assert_allclose(
        keypoint_bone_lengths(keypoints), np.tile(hand.bone_lengths(), (50, 1))
    )


def test_min_jerk_profile() -> None:
    tau = np.linspace(0.0, 1.0, 1001)
    s = min_jerk(tau)
    assert s[0] == 0.0 and s[-1] == 1.0
    np.testing.assert_allclose(s + s[::-1], 1.0, atol=1e-12)  # symmetric
    assert np.all(np.diff(s) >= 0.0)
    assert np.diff(s).max() * 1000 == pytest.approx(1.875, abs=1e-3)  # peak speed 15/8


# --- object geometry --------------------------------------------------------------------------


def test_signed_distance_matches_the_mesh() -> None:
    """Non-watertight scan: distances match brute force, signs the winding number."""
    name = "005_tomato_soup_can"
    geom = object_geometry(name)
    mesh = load_mesh(name)
    rng = np.random.default_rng(0)
    base = geom.surface[rng.choice(len(geom.surface), 300)]
    points = base + rng.normal(size=(300, 3)) * 0.004
    sd = geom.signed_distance(points)
    np.testing.assert_allclose(np.abs(sd), _exact_distance(mesh, points), atol=1.2e-3)
    inside = _winding_number(mesh, points) > 0.5
    clear = np.abs(sd) > 1e-3
    assert np.array_equal((sd < 0.0)[clear], inside[clear])


# --- trajectories -------------------------------------------------------------------------------


@pytest.mark.parametrize("name", FAMILIES)
def test_trajectory_kinematics(name: str) -> None:
    for index in range(2):
        demo = _clean(name, index)
        assert 3.0 <= demo.duration <= 6.0 and demo.fps == 30.0
        # One rigid hand: every bone keeps its length, that of the subject's hand.
        hand = HandModel(size=float(demo.metadata["size_factor"]))
        lengths = keypoint_bone_lengths(demo.keypoints)
        np.testing.assert_allclose(
            lengths, np.tile(hand.bone_lengths(), (demo.num_frames, 1)), atol=1e-5
        )
        # Human reach: the wrist starts 20-38 cm from the object; peak speed 0.3-1 m/s.
        com = demo.object_pos[0] + Rotation.from_quat(demo.object_quat[0], scalar_first=True).apply(
            load_mesh(name).convex_hull.center_mass
        )
        assert 0.2 <= np.linalg.norm(demo.keypoints[0, 0] - com) <= 0.4
        speed = np.linalg.norm(np.diff(demo.keypoints[:, 0], axis=0), axis=1) * demo.fps
        assert 0.3 <= speed.max() <= 1.0
        # The wrist is on the robot's side (-x, within about 60 degrees) when it grasps.
        offset = demo.keypoints[demo.contact_frame, 0] - com
        assert (
            abs(np.degrees(np.arctan2(offset[1], -offset[0]))) <= 62.0
            or np.hypot(*offset[:2]) < 0.01
        )


@pytest.mark.parametrize("name", FAMILIES)
def test_grasp_touches_without_penetrating(name: str) -> None:
    geom = object_geometry(name)
    for index in range(2):
        demo = _clean(name, index)
        contacts = demo.metadata["contacts"].split(",")
        assert "thumb" in contacts and len(contacts) >= 2
        bones = _to_rest_frame(demo, segment_points(demo.keypoints, 12))  # (T, 15, 12, 3)
        dist = geom.signed_distance(bones)
        assert dist.min() > -0.003  # no penetration deeper than 3 mm, ever
        # While held (from the end of closing to the lift), each touching finger is on the surface.
        held = dist[demo.lift_frame - 1].reshape(5, -1)
        chains = ["thumb", "index", "middle", "ring", "little"]
        for chain in contacts:
            assert held[chains.index(chain)].min() < 0.002, chain
        # The thumb tip or its distal bone is on the surface too, not just a knuckle.
        assert dist[demo.lift_frame - 1, 2].min() < 0.003
        # And the exact mesh distance agrees at the touching points.
        touching = bones[demo.lift_frame - 1].reshape(-1, 3)[
            dist[demo.lift_frame - 1].ravel() < 0.002
        ]
        model = touching @ geom.rest_rotation
        assert _exact_distance(load_mesh(name), model).max() < 0.003
        # Nothing below the table.
        assert demo.keypoints[..., 2].min() > -0.002


@pytest.mark.parametrize("name", FAMILIES)
def test_object_rests_then_follows_the_hand(name: str) -> None:
    geom = object_geometry(name)
    demo = _clean(name, 0)
    c, lift = demo.contact_frame, demo.lift_frame
    assert 0 < c < lift < demo.num_frames - 1
    # At rest before contact: on the table in its resting orientation, up to a yaw.
    np.testing.assert_allclose(
        demo.object_pos[: c + 1], np.tile(demo.object_pos[0], (c + 1, 1)), atol=1e-12
    )
    np.testing.assert_allclose(
        demo.object_quat[: c + 1], np.tile(demo.object_quat[0], (c + 1, 1)), atol=1e-12
    )
    assert demo.object_pos[0, 2] == pytest.approx(geom.rest_height, abs=1e-9)
    rest = (
        Rotation.from_quat(demo.object_quat[0], scalar_first=True).as_matrix()
        @ geom.rest_rotation.T
    )
    np.testing.assert_allclose(rest[2], [0.0, 0.0, 1.0], atol=1e-9)  # only a yaw
    assert 0.45 <= demo.object_pos[0, 0] <= 0.60 and -0.10 <= demo.object_pos[0, 1] <= 0.10
    # Rigidly held from contact on: the palm points are fixed in the object frame.
    palm = _to_rest_frame(demo, demo.keypoints[:, PALM])
    np.testing.assert_allclose(palm[c:], np.tile(palm[c], (demo.num_frames - c, 1, 1)), atol=1e-9)
    assert np.abs(palm[0] - palm[c]).max() > 0.05  # but the hand came from afar
    # Lift: annotated at the first frame 1 cm up; the centre of mass rises 10-25 cm.
    rise = demo.object_pos[:, 2] - geom.rest_height
    assert rise[lift] > 0.01 >= rise[lift - 1]
    assert 0.10 <= float(demo.metadata["lift_height"]) <= 0.25
    com = demo.object_pos + np.einsum(
        "tij,j->ti",
        Rotation.from_quat(demo.object_quat, scalar_first=True).as_matrix(),
        load_mesh(name).convex_hull.center_mass,
    )
    assert com[-1, 2] - com[0, 2] == pytest.approx(float(demo.metadata["lift_height"]), abs=1e-6)
    # Carried with some rotation, never through the table.
    turn = (
        Rotation.from_quat(demo.object_quat[-1], scalar_first=True)
        * Rotation.from_quat(demo.object_quat[0], scalar_first=True).inv()
    )
    assert np.degrees(turn.magnitude()) <= 33.0
    hull = geom.hull_vertices @ geom.rest_rotation
    lowest = np.einsum(
        "tij,pj->tpi", Rotation.from_quat(demo.object_quat, scalar_first=True).as_matrix(), hull
    )
    assert (lowest[..., 2] + demo.object_pos[:, None, 2]).min() > -0.0015


def test_determinism_and_noise() -> None:
    name = "037_scissors"
    noisy = generate_demonstration(name, 1)
    again = generate_demonstration(name, 1, SyntheticConfig())
    np.testing.assert_array_equal(noisy.keypoints, again.keypoints)
    np.testing.assert_array_equal(noisy.object_pos, again.object_pos)
    assert noisy.metadata == again.metadata
    assert noisy.demo_id == "synthetic/037_scissors/0001"
    other = generate_demonstration(name, 1, SyntheticConfig(seed=1))
    assert other.keypoints.shape != noisy.keypoints.shape or not np.allclose(
        other.keypoints, noisy.keypoints
    )
    assert not np.allclose(generate_demonstration(name, 2).object_pos[0], noisy.object_pos[0])
    # Noise touches the keypoints only, with the configured size.
    clean = _clean(name, 1)
    np.testing.assert_array_equal(clean.object_pos, noisy.object_pos)
    assert clean.contact_frame == noisy.contact_frame and clean.lift_frame == noisy.lift_frame
    error = noisy.keypoints - clean.keypoints
    wrist = error[:, 0]  # the wrist moves with the wrist-position noise only
    assert np.std(wrist) == pytest.approx(np.hypot(0.003, 0.003), rel=0.35)
    lag1 = np.corrcoef(wrist[1:].ravel(), wrist[:-1].ravel())[0, 1]
    assert 0.3 < lag1 < 0.7  # half white (uncorrelated), half slow bias (correlated)
    # The noise is in hand-pose space: every bone keeps its length, fingertips move a little more.
    np.testing.assert_allclose(
        keypoint_bone_lengths(noisy.keypoints), keypoint_bone_lengths(clean.keypoints), atol=1e-9
    )
    tips = np.linalg.norm(error[:, [4, 8, 12, 16, 20]], axis=-1)
    assert np.linalg.norm(wrist, axis=-1).mean() < tips.mean() < 0.015


# --- data set and cache -------------------------------------------------------------------------


def test_dataset_is_independent_of_workers() -> None:
    config = replace(CLEAN, trajectories_per_object=2, seed=5)
    objects = ["061_foam_brick", "040_large_marker"]
    serial = generate_dataset(objects, config, workers=1)
    parallel = generate_dataset(objects, config, workers=2)
    assert [d.demo_id for d in serial] == [
        f"synthetic/{n}/{i:04d}" for n in objects for i in range(2)
    ]
    for a, b in zip(serial, parallel, strict=True):
        np.testing.assert_array_equal(a.keypoints, b.keypoints)
        np.testing.assert_array_equal(a.object_quat, b.object_quat)


def test_cache_is_reused(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("BENCH_CACHE_DIR", str(tmp_path))
    config = SyntheticConfig(trajectories_per_object=2, seed=7)
    objects = ["061_foam_brick", "009_gelatin_box"]
    first = load_or_generate(objects, config, workers=1)
    folder = dataset_dir(objects, config)
    assert folder.parent == tmp_path / "human" / "synthetic" and len(folder.name) == 16
    manifest = json.loads((folder / "manifest.json").read_text())
    assert len(manifest["files"]) == 4 and manifest["objects"] == objects

    def fail(*args: object, **kwargs: object) -> None:
        raise AssertionError("regenerated although the cache is complete")

    monkeypatch.setattr(generator_module, "generate_dataset", fail)
    second = load_or_generate(objects, config)
    for a, b in zip(first, second, strict=True):
        assert a.demo_id == b.demo_id and a.metadata == b.metadata
        np.testing.assert_array_equal(a.keypoints, b.keypoints)
    # Another config is another folder; an unreadable cache is regenerated.
    assert dataset_dir(objects, replace(config, seed=8)) != folder
    monkeypatch.undo()
    monkeypatch.setenv("BENCH_CACHE_DIR", str(tmp_path))
    (folder / manifest["files"][0]).write_bytes(b"truncated")
    third = load_or_generate(objects, config, workers=1)
    np.testing.assert_array_equal(third[0].keypoints, first[0].keypoints)


@pytest.mark.slow
def test_every_object_smoke() -> None:
    config = replace(CLEAN, trajectories_per_object=1, seed=11)
    demos = generate_dataset(OBJECTS.names(), config, workers=2)
    assert [d.object_name for d in demos] == list(OBJECTS.names())
    for demo in demos:
        assert np.isfinite(demo.keypoints).all() and np.isfinite(demo.object_quat).all()
        assert 0 < demo.contact_frame < demo.lift_frame < demo.num_frames
        assert "thumb" in demo.metadata["contacts"].split(",")
        assert demo.object_pos[-1, 2] - demo.object_pos[0, 2] > 0.07
        geom = object_geometry(demo.object_name)
        bones = _to_rest_frame(demo, segment_points(demo.keypoints, 8))
        assert geom.signed_distance(bones).min() > -0.003, demo.object_name


# --- human-like motion over many demonstrations -------------------------------------------

PER_OBJECT = 10
"""Demonstrations per object in the motion tests: 200 over the 20 objects."""


@pytest.fixture(scope="module")
def clean_motion() -> list[HandMotion]:
    return [
        hand_motion(generate_demonstration(name, i, CLEAN).keypoints, 30.0)
        for name in OBJECTS
        for i in range(PER_OBJECT)
    ]


@pytest.fixture(scope="module")
def noisy_demos() -> list[Demonstration]:
    return [generate_demonstration(name, i) for name in OBJECTS for i in range(PER_OBJECT)]


def test_fingers_never_snap(clean_motion: list[HandMotion]) -> None:
    """No joint steps over 0.15 rad in a frame, no fingertip over 1.5 m/s in the wrist frame.

    The closing phase once started one phase early and ended with a one-frame jump from the
    preshape to the grasp (1.7 m/s fingertip peaks in 93 of 100 demonstrations).
    """
    steps = np.array([np.abs(np.diff(m.flexion, axis=0)).max() for m in clean_motion])
    tips = np.array([m.tip_speed.max() for m in clean_motion])
    assert steps.max() <= 0.15, f"{np.sum(steps > 0.15)} demonstrations step more"
    assert tips.max() <= 1.5, f"{np.sum(tips > 1.5)} demonstrations are faster"


def test_noisy_fingertip_speed_is_human(noisy_demos: list[Demonstration]) -> None:
    """Fingertip speed in the wrist frame: p99 in 0.5-1.5 m/s, no frame above 1.5 m/s.

    Before every joint moved at its own pace the p99 was 0.40 m/s (a hand with one clock).
    """
    speeds = np.concatenate([hand_motion(d.keypoints, d.fps).tip_speed for d in noisy_demos])
    assert speeds.max() <= 1.5
    assert 0.5 <= np.percentile(speeds, 99) <= 1.5, np.percentile(speeds, 99)


def test_joint_angles_span_human_ranges(noisy_demos: list[Demonstration]) -> None:
    """Per-joint p1/p99 inside the anatomical ranges and reaching both ends of them."""
    motion = concatenate([hand_motion(d.keypoints, d.fps) for d in noisy_demos])
    degrees = np.degrees(motion.flexion)
    p1, p99 = np.percentile(degrees, 1, axis=0), np.percentile(degrees, 99, axis=0)
    for k, name in enumerate(FLEXION_NAMES):
        low, high = human_range(name)
        assert low <= p1[k] and p99[k] <= high, (name, p1[k], p99[k])
        joint = name.rsplit("_", 1)[1]
        if name.startswith("thumb"):
            continue
        if joint in ("mcp", "pip"):
            assert p1[k] <= 5.0, (name, p1[k])
        if joint == "pip":
            assert p99[k] >= 90.0, (name, p99[k])
        if joint == "dip":
            assert p99[k] >= 70.0, (name, p99[k])
    spread = np.degrees(motion.spread)
    for k in range(spread.shape[1]):
        values = spread[np.isfinite(spread[:, k]), k]
        assert 15.0 <= np.percentile(values, 99) <= human_range("spread")[1]


def test_grasp_types_follow_the_object_shape(noisy_demos: list[Demonstration]) -> None:
    types: dict[str, set[str]] = {}
    for demo in noisy_demos:
        types.setdefault(object_spec(demo.object_name).shape, set()).add(
            demo.metadata["grasp_type"]
        )
    assert {"pinch", "tripod"} <= types["small"]
    assert types["box"] <= {"top", "lateral"} and "power_wrap" in types["cylinder"]
    sizes = [float(d.metadata["size_factor"]) for d in noisy_demos]
    assert min(sizes) < 0.87 and max(sizes) > 1.06  # about the 5th to 95th percentile
    # A pinch curls the fingers that take no part into the palm; the middle finger, next to the
    # index, often meets the object on its way and stops there, so only ring and little count.
    pinches = [d for d in noisy_demos if d.metadata["grasp_type"] == "pinch"]
    pip = [FLEXION_NAMES.index(f"{f}_pip") for f in ("ring", "little")]
    held = np.array(
        [flexion_angles(d.keypoints[d.lift_frame : d.lift_frame + 1])[0] for d in pinches]
    )
    assert np.all(np.median(np.degrees(held[:, pip]), axis=0) > 80.0)
