"""YCB objects: resting on the table, CoACD parts and their cache, object sets, names, masses."""

from __future__ import annotations

import functools
import logging
from dataclasses import dataclass

import numpy as np
import pytest
import trimesh

import bench.objects.mesh as mesh_module
from bench.errors import UnknownNameError
from bench.objects import (
    OBJECT_SETS,
    OBJECTS,
    SEEN_OBJECTS,
    UNSEEN_OBJECTS,
    YCB_NAMES,
    collision_parts,
    load_mesh,
    object_spec,
)
from bench.scenes import SceneConfig, make_scene

REST_EMBODIMENT = "leap_ur5e"
REST_STEPS = 20  # 2 s at 10 Hz, robot holding home
MAX_COM_MOTION = 0.005  # m
MAX_ROTATION = 0.05  # rad
MAX_FINAL_SPEED = 0.01  # m/s
MAX_FINAL_SPIN = 0.5  # rad/s
COACD_OBJECT = "009_gelatin_box"  # decomposes in about a second


def _angle(q0: np.ndarray, q1: np.ndarray) -> float:
    return float(2 * np.arccos(min(1.0, abs(float(np.dot(q0, q1))))))


@dataclass(frozen=True)
class Rest:
    com_motion: float  # max |COM - initial COM| over the hold (m)
    rotation: float  # max rotation from the initial orientation (rad)
    final_speed: float  # COM speed at the end (m/s)
    final_spin: float  # angular speed at the end (rad/s)
    robot_contact: bool  # the robot touched the object at some step


@functools.cache
def _rest(name: str) -> Rest:
    """Places ``name`` at the LEAP scene's default spot and holds the robot at home for 2 s."""
    scene = make_scene(REST_EMBODIMENT, name, config=SceneConfig(collision="hull"))
    com0, quat0 = scene.object_pose()
    dof = scene.model.joint("object_free").dofadr[0]
    motion = rotation = 0.0
    touched = False
    for _ in range(REST_STEPS):
        scene.step(scene.home)
        com, quat = scene.object_pose()
        motion = max(motion, float(np.linalg.norm(com - com0)))
        rotation = max(rotation, _angle(quat0, quat))
        touched |= scene.robot_object_contact()
    qvel = scene.data.qvel[dof : dof + 6]
    return Rest(
        com_motion=motion,
        rotation=rotation,
        final_speed=float(np.linalg.norm(qvel[:3])),
        final_spin=float(np.linalg.norm(qvel[3:])),
        robot_contact=touched,
    )


@pytest.mark.parametrize("name", OBJECTS.names())
def test_object_rests_stably_on_the_table(name: str):
    rest = _rest(name)
    problems = []
    if not rest.com_motion < MAX_COM_MOTION:
        problems.append(
            f"COM moved {1000 * rest.com_motion:.1f} mm (< {1000 * MAX_COM_MOTION:.0f})"
        )
    if not rest.rotation < MAX_ROTATION:
        problems.append(f"turned {rest.rotation:.3f} rad (< {MAX_ROTATION})")
    if not rest.final_speed < MAX_FINAL_SPEED:
        problems.append(f"still moving at {rest.final_speed:.3f} m/s after 2 s")
    if not rest.final_spin < MAX_FINAL_SPIN:
        problems.append(f"still spinning at {rest.final_spin:.3f} rad/s after 2 s")
    assert not problems, (
        f"{name} in the {REST_EMBODIMENT} scene (hull, default spot): "
        + "; ".join(problems)
        + (" -- the robot at home touches it" if rest.robot_contact else "")
    )


@pytest.mark.parametrize("name", OBJECTS.names())
def test_robot_at_home_clears_the_object(name: str):
    """At its default spot, the (scaled) object must not touch the hand or arm held at home."""
    assert not _rest(name).robot_contact, (
        f"{REST_EMBODIMENT} at home touches {name} at its default spot during the 2 s hold"
    )


def test_coacd_parts_cached_and_corrupt_cache_recomputed(tmp_path, monkeypatch, caplog):
    monkeypatch.setenv("BENCH_CACHE_DIR", str(tmp_path))
    mesh = load_mesh(COACD_OBJECT)

    parts = collision_parts(COACD_OBJECT, "coacd")
    assert len(parts) >= 1
    for part in parts:
        assert part.is_convex and part.volume > 0
    lo = np.min([p.bounds[0] for p in parts], axis=0)
    hi = np.max([p.bounds[1] for p in parts], axis=0)
    np.testing.assert_allclose(lo, mesh.bounds[0], atol=0.005)  # parts cover the mesh
    np.testing.assert_allclose(hi, mesh.bounds[1], atol=0.005)
    cached = list((tmp_path / "objects").glob(f"{COACD_OBJECT}-coacd-*.npz"))
    assert len(cached) == 1, list(tmp_path.rglob("*"))

    def no_coacd(*args, **kwargs):
        raise AssertionError("CoACD was called although the cache holds the parts")

    monkeypatch.setattr(mesh_module, "_decompose", no_coacd)
    again = collision_parts(COACD_OBJECT, "coacd")
    assert len(again) == len(parts)
    for a, b in zip(again, parts, strict=True):
        np.testing.assert_array_equal(a.vertices, b.vertices)
        np.testing.assert_array_equal(a.faces, b.faces)

    cached[0].write_bytes(b"this is not an npz file")
    calls = []

    def fake_decompose(m, config):
        calls.append(config)
        return [m.convex_hull]

    monkeypatch.setattr(mesh_module, "_decompose", fake_decompose)
    with caplog.at_level(logging.WARNING, logger="bench.objects.mesh"):
        recomputed = collision_parts(COACD_OBJECT, "coacd")
    assert len(calls) == 1, "a corrupt cache file must be recomputed"
    assert "unreadable" in caplog.text
    assert len(recomputed) == 1
    np.testing.assert_allclose(recomputed[0].vertices, mesh.convex_hull.vertices)
    with np.load(cached[0]) as data:  # the corrupt file was replaced by a valid one
        assert int(data["count"]) == 1
    monkeypatch.setattr(mesh_module, "_decompose", no_coacd)
    assert len(collision_parts(COACD_OBJECT, "coacd")) == 1


def test_hull_collision_is_one_convex_part():
    parts = collision_parts(COACD_OBJECT, "hull")
    assert len(parts) == 1 and parts[0].is_convex
    with pytest.raises(ValueError, match="Valid: coacd, hull"):
        collision_parts(COACD_OBJECT, "voxels")  # type: ignore[arg-type]


def test_object_sets():
    names = set(YCB_NAMES)  # (a job may register more: mesh objects, mirror images)
    assert names <= set(OBJECTS.names())
    seen, unseen = OBJECT_SETS.get("seen"), OBJECT_SETS.get("unseen")
    assert len(names) == 20
    assert len(seen) == len(set(seen)) == 16
    assert set(unseen) == {"006_mustard_bottle", "010_potted_meat_can", "025_mug", "011_banana"}
    assert len(unseen) == 4
    assert not set(seen) & set(unseen)
    assert set(seen) | set(unseen) == names
    assert set(OBJECT_SETS.get("all")) == names and len(OBJECT_SETS.get("all")) == 20
    assert tuple(seen) == SEEN_OBJECTS and tuple(unseen) == UNSEEN_OBJECTS


def test_unknown_object_lists_valid_names():
    expected = (
        "Unknown object '005_tomato_can'. Valid object names: " + ", ".join(OBJECTS.names()) + "."
    )
    with pytest.raises(UnknownNameError) as info:
        object_spec("005_tomato_can")
    assert str(info.value) == expected
    assert set(YCB_NAMES) <= set(info.value.valid)
    with pytest.raises(UnknownNameError) as info:
        load_mesh("005_tomato_can")
    assert str(info.value) == expected
    with pytest.raises(UnknownNameError) as info:
        make_scene("leap_ur5e", "005_tomato_can", config=SceneConfig(collision="hull"))
    assert str(info.value) == expected


def test_masses_positive_and_ids_unique():
    specs = [object_spec(n) for n in OBJECTS.names()]
    for spec in specs:
        assert 0 < spec.mass < 2.0, f"{spec.name}: mass {spec.mass} kg"
        assert spec.shape in ("cylinder", "box", "small")
    assert [s.name for s in specs] == OBJECTS.names()
    ids = [s.ycb_id for s in specs if s.ycb_id is not None]
    assert len(set(ids)) == len(ids) == 20  # the 20 YCB objects; mesh objects have none


def test_surface_points_lie_on_the_scaled_surface():
    from bench.objects import surface_points

    points = surface_points("005_tomato_soup_can", count=256, scale=1.6, seed=3)
    assert points.shape == (256, 3)
    mesh = load_mesh("005_tomato_soup_can")
    _, distance, _ = trimesh.proximity.closest_point_naive(mesh, points[:32] / 1.6)
    assert np.max(distance) < 1e-6
    assert np.array_equal(
        points, surface_points("005_tomato_soup_can", count=256, scale=1.6, seed=3)
    )
