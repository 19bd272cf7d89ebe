"""Scene API: object pose and keypoints, object scale, finger contacts, instability, determinism,
shared models."""

from __future__ import annotations

import gc
from dataclasses import asdict, replace

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bench.config import ConfigError
from bench.embodiments import EMBODIMENTS
from bench.embodiments.compose import HAND_PREFIX
from bench.errors import SimulationUnstableError
from bench.objects import center_of_mass_offset, load_mesh, object_spec
from bench.scenes import SceneConfig, make_scene, table_top
from bench.scenes.table_top import Scene

HULL = SceneConfig(collision="hull")
CAN = "005_tomato_soup_can"  # YCB origin at the base and off the can's axis
BRICK = "061_foam_brick"


def _wxyz(rotation: Rotation) -> np.ndarray:
    x, y, z, w = rotation.as_quat()
    return np.array([w, x, y, z])


@pytest.fixture(scope="module")
def can_scene() -> Scene:
    return make_scene("leap_ur5e", CAN, config=HULL)


# -- object pose and keypoints -------------------------------------------------------------------


def test_object_pose_is_the_com_and_a_unit_wxyz_quaternion(can_scene: Scene):
    scene = can_scene
    scene.reset()
    body = scene.model.body("object").id
    com, quat = scene.object_pose()
    assert com.shape == (3,) and quat.shape == (4,)
    assert np.linalg.norm(quat) == pytest.approx(1.0, abs=1e-9)
    origin = scene.data.xpos[body]
    offset = center_of_mass_offset(CAN, scene.object_scale)
    np.testing.assert_allclose(
        com, origin + scene.data.xmat[body].reshape(3, 3) @ offset, atol=1e-9
    )
    # The scaled can's COM is ~(-14, 134, 80) mm from its YCB origin: object_pose must not be the origin.
    assert np.linalg.norm(com - origin) > 0.1
    assert np.linalg.norm(com[:2] - origin[:2]) > 0.1
    # A 3-D pose puts the COM (not the origin) at (x, y) of the table.
    np.testing.assert_allclose(com[:2], scene.spec.object_xy, atol=1e-9)
    np.testing.assert_allclose(quat, [1, 0, 0, 0], atol=1e-12)

    yaw = 0.7
    scene.reset(np.array([0.45, 0.05, yaw]))
    com, quat = scene.object_pose()
    np.testing.assert_allclose(com[:2], [0.45, 0.05], atol=1e-9)
    np.testing.assert_allclose(quat, [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)], atol=1e-9)  # wxyz

    for _ in range(5):  # stays a unit quaternion while simulated
        scene.step(scene.home)
        com, quat = scene.object_pose()
        assert np.linalg.norm(quat) == pytest.approx(1.0, abs=1e-9)
        np.testing.assert_array_equal(com, scene.data.xipos[body])
    scene.reset(np.array([*scene.spec.object_xy, 0.0]))


def test_object_keypoints_are_six_points_along_the_body_axes(can_scene: Scene):
    scene = can_scene
    rotation = Rotation.from_euler("xyz", [0.4, -0.3, 1.1])
    scene.reset(np.array([0.5, 0.0, 0.4, *_wxyz(rotation)]))
    com, quat = scene.object_pose()
    np.testing.assert_allclose(quat, _wxyz(rotation), atol=1e-9)
    keypoints = scene.object_keypoints()
    length = scene.config.keypoint_distance
    assert keypoints.shape == (6, 3)
    np.testing.assert_allclose(np.linalg.norm(keypoints - com, axis=1), length, atol=1e-9)
    for a, b in ((0, 1), (2, 3), (4, 5)):  # pairwise symmetric about the COM
        np.testing.assert_allclose(keypoints[a] + keypoints[b], 2 * com, atol=1e-9)
    axes = rotation.as_matrix()  # columns: the object's x, y, z axes in the table frame
    expected = com + length * np.stack(
        [axes[:, 0], -axes[:, 0], axes[:, 1], -axes[:, 1], axes[:, 2], -axes[:, 2]]
    )
    np.testing.assert_allclose(keypoints, expected, atol=1e-9)
    scene.reset(np.array([*scene.spec.object_xy, 0.0]))


# -- object scale --------------------------------------------------------------------------------


def _geom_world_vertices(scene: Scene, geom_name: str) -> np.ndarray:
    model, data = scene.model, scene.data
    geom = model.geom(geom_name).id
    mesh = model.geom_dataid[geom]
    start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
    local = model.mesh_vert[start : start + count].astype(float)
    return data.geom_xpos[geom] + local @ data.geom_xmat[geom].reshape(3, 3).T


@pytest.mark.parametrize("scale", [None, 1.0])
def test_object_scale(can_scene: Scene, scale: float | None):
    scene = (
        can_scene
        if scale is None
        else make_scene("leap_ur5e", CAN, config=SceneConfig(collision="hull", object_scale=scale))
    )
    expected_scale = scene.spec.alpha if scale is None else scale
    assert scene.spec.alpha == pytest.approx(1.6)
    assert scene.object_scale == pytest.approx(expected_scale)
    scene.reset()
    mesh = load_mesh(CAN)
    for geom, reference in (("object_collision0", mesh.convex_hull),):
        vertices = _geom_world_vertices(scene, geom)
        extent = vertices.max(axis=0) - vertices.min(axis=0)
        np.testing.assert_allclose(extent, expected_scale * reference.extents, rtol=1e-4)
    # Resting: lowest point 0.5 mm above the table top (z = 0); the mass stays the real one.
    assert _geom_world_vertices(scene, "object_collision0")[:, 2].min() == pytest.approx(
        5e-4, abs=1e-5
    )
    assert scene.model.body("object").mass[0] == pytest.approx(object_spec(CAN).mass)


# -- finger contacts -----------------------------------------------------------------------------

CONTACT_CONFIG = SceneConfig(collision="hull", object_scale=0.5, control_dt=0.01)
FLEX_CHOICES = (0.3, 0.35, 0.4, 0.45, 0.5)  # rad on each flexion joint of the finger
MIN_GAP = 0.01  # m between the moving finger and the object before it moves
SETTLE_STEPS = 100  # 1 s holding home before the object is placed
FLEX_STEPS = 40  # 0.4 s of flexion
FINGER_CASES = [
    pytest.param(name, i, id=f"{name}-{finger.name}")
    for name in EMBODIMENTS.names()
    for i, finger in enumerate(EMBODIMENTS.get(name).fingers)
]


@pytest.fixture(scope="module")
def contact_scene(request) -> Scene:
    """A half-size foam brick (~2.6 x 3.9 x 2.6 cm), weightless so it can float beside a finger."""
    scene = make_scene(request.param, BRICK, config=CONTACT_CONFIG)
    scene.model.body_gravcomp[scene.model.body("object").id] = 1.0
    return scene


def _flexion_joints(scene: Scene, finger_index: int) -> list[int]:
    """Robot joint indices between the palm and the fingertip that flex the finger.

    Non-thumb fingers: joints whose axis is along the palm site's y (across the palm, the
    spec's convention), i.e. no abduction; the thumb: every joint of its chain.
    """
    model, data = scene.model, scene.data
    finger = scene.spec.fingers[finger_index]
    palm = model.body(HAND_PREFIX + scene.spec.palm_body).id
    body = model.body(HAND_PREFIX + finger.tip_body).id
    joints = []
    while body not in (palm, 0):
        for j in range(model.body_jntadr[body], model.body_jntadr[body] + model.body_jntnum[body]):
            joints.append(j)
        body = model.body_parentid[body]
    across = data.site_xmat[scene.index.palm_site].reshape(3, 3)[:, 1]
    if finger.name != "thumb":
        joints = [j for j in joints if abs(across @ data.xaxis[j]) > 0.9]
    names = [model.joint(j).name.removeprefix(HAND_PREFIX) for j in joints]
    return sorted(scene.index.joint_names.index(n) for n in names)


def _min_gap(scene: Scene, geoms) -> float:
    model, data = scene.model, scene.data
    obj = model.body("object").id
    object_geoms = [
        g for g in range(model.ngeom) if model.geom_bodyid[g] == obj and model.geom_contype[g]
    ]
    return min(
        mujoco.mj_geomDistance(model, data, g, o, 0.5, None) for g in geoms for o in object_geoms
    )


def _flex_into_object(
    scene: Scene, finger_index: int, beyond: float
) -> tuple[np.ndarray, list[bool], list[float]]:
    """Settles at home, floats the object where the flexed fingertip will be (plus ``beyond`` m
    further along the tip's path), then flexes that finger only.

    The flexion (rad on each flexion joint) is the smallest of FLEX_CHOICES that leaves the moving
    finger at least MIN_GAP from the object's surface before it moves (about 1-2 cm), so the
    fingertip has to travel to touch the object and ends inside it.

    Returns the per-step finger contacts (steps x fingers), per-step robot_object_contact, and
    the gaps (m) between each finger and the object just before flexing.
    """
    model, data = scene.model, scene.data
    scene.reset()
    # Hold home first, so that a home pose in collision does not move the hand during the flexion.
    for _ in range(SETTLE_STEPS):
        scene.step(scene.home)
    joints = _flexion_joints(scene, finger_index)
    assert joints, "no flexion joint found"
    settled = data.qpos.copy()
    tip_now = scene.robot_keypoints()[finger_index]
    probe = mujoco.MjData(model)
    obj = model.body("object").id
    qadr = model.jnt_qposadr[model.body_jntadr[obj]]
    dadr = model.jnt_dofadr[model.body_jntadr[obj]]
    com_offset = center_of_mass_offset(BRICK, scene.object_scale)

    for flex in FLEX_CHOICES:
        target = scene.home.copy()
        target[joints] += flex
        target = np.clip(target, scene.index.lower, scene.index.upper)
        probe.qpos[:] = settled
        probe.qpos[scene.index.qpos_adr[joints]] = target[joints]
        mujoco.mj_kinematics(model, probe)
        tip_flexed = probe.site_xpos[scene.index.keypoint_sites[finger_index]].copy()
        path = tip_flexed - tip_now
        center = tip_flexed + beyond * path / np.linalg.norm(path)
        data.qpos[:] = settled
        data.qpos[qadr : qadr + 7] = [*(center - com_offset), 1, 0, 0, 0]
        data.qvel[dadr : dadr + 6] = 0
        mujoco.mj_forward(model, data)
        gaps = [_min_gap(scene, geoms) for geoms in scene.index.finger_geoms]
        if gaps[finger_index] >= MIN_GAP and min(gaps) >= MIN_GAP / 2:
            break
    else:
        pytest.fail(f"no flexion in {FLEX_CHOICES} leaves a gap before the motion: {gaps}")

    fingers, any_robot = [], []
    for _ in range(FLEX_STEPS):
        scene.step(target)
        fingers.append(scene.finger_contacts())
        any_robot.append(scene.robot_object_contact())
    return np.array(fingers), any_robot, gaps


@pytest.mark.parametrize(
    ("contact_scene", "finger_index"), FINGER_CASES, indirect=["contact_scene"]
)
def test_flexing_one_finger_into_the_object_reports_that_finger_only(
    contact_scene: Scene, finger_index: int
):
    scene = contact_scene
    embodiment, finger = scene.spec.name, scene.spec.fingers[finger_index].name
    contacts, any_robot, gaps = _flex_into_object(scene, finger_index, beyond=0.0)
    assert gaps[finger_index] >= MIN_GAP and min(gaps) > 0.0, f"contact before flexing: {gaps}"
    touching = contacts.any(axis=0)
    assert contacts.shape == (FLEX_STEPS, scene.spec.num_fingers)
    assert touching[finger_index], (
        f"{embodiment}: flexing the {finger} never touched the object (gaps before: "
        f"{np.round(gaps, 4).tolist()})"
    )
    first = int(np.argmax(contacts.any(axis=1)))
    expected = np.zeros(scene.spec.num_fingers, bool)
    expected[finger_index] = True
    np.testing.assert_array_equal(contacts[first], expected)
    assert any_robot[first]
    others = [f.name for i, f in enumerate(scene.spec.fingers) if touching[i] and i != finger_index]
    assert not others, f"{embodiment}: flexing the {finger} reported contacts of {others}"


@pytest.mark.parametrize("contact_scene", EMBODIMENTS.names(), indirect=True)
def test_no_contact_reported_when_the_object_is_out_of_reach(contact_scene: Scene):
    """Control for the test above: the same motion with the object 15 cm further on."""
    scene = contact_scene
    index = 1  # the index finger
    contacts, any_robot, gaps = _flex_into_object(scene, index, beyond=0.15)
    assert min(gaps) > 0.05
    assert not contacts.any(), f"{scene.spec.name}: contact reported with nothing in reach"
    assert not any(any_robot)


# -- instability ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def unstable_scene() -> Scene:
    return make_scene("allegro_gen3", BRICK, config=HULL)


def _object_addresses(scene: Scene) -> tuple[int, int]:
    joint = scene.model.joint("object_free")
    return int(joint.qposadr[0]), int(joint.dofadr[0])


def test_fast_object_raises(unstable_scene: Scene):
    scene = unstable_scene
    scene.reset()
    _, dof = _object_addresses(scene)
    scene.data.qvel[dof] = 100.0
    with pytest.raises(SimulationUnstableError, match=r"object speed \d+\.\d+ m/s > 5\.0") as info:
        scene.step(scene.home)
    assert "allegro_gen3" in str(info.value) and BRICK in str(info.value)


def test_object_out_of_workspace_raises(unstable_scene: Scene):
    scene = unstable_scene
    scene.reset()
    qpos, _ = _object_addresses(scene)
    scene.data.qpos[qpos] = 10.0
    with pytest.raises(SimulationUnstableError, match="left the workspace bounds"):
        scene.step(scene.home)


@pytest.mark.parametrize(
    ("where", "warning"),
    [("object qpos", "BADQPOS"), ("robot qpos", "BADQPOS"), ("object qvel", "BADQVEL")],
)
def test_non_finite_state_raises(unstable_scene: Scene, where: str, warning: str):
    """MuJoCo resets a NaN state to qpos0 by itself; Scene.step must still raise."""
    scene = unstable_scene
    scene.reset()
    qpos, dof = _object_addresses(scene)
    if where == "object qpos":
        scene.data.qpos[qpos + 2] = np.nan
    elif where == "robot qpos":
        scene.data.qpos[scene.index.qpos_adr[0]] = np.nan
    else:
        scene.data.qvel[dof] = np.nan
    with pytest.raises(SimulationUnstableError, match=f"bad state \\(mjWARN_{warning}\\)"):
        scene.step(scene.home)


# -- determinism ---------------------------------------------------------------------------------


def _closing_trajectory(scene: Scene, steps: int = 15) -> np.ndarray:
    """qpos after each of ``steps`` control steps closing the hand and turning the arm."""
    hand = slice(scene.index.num_arm, None)
    trajectory = []
    for k in range(steps):
        target = scene.home.copy()
        target[hand] += 0.05 * k  # close the hand progressively
        target[0] += 0.01 * k
        scene.step(target)
        trajectory.append(scene.data.qpos.copy())
    return np.array(trajectory)


def test_two_fresh_scenes_are_bit_identical():
    runs = [_closing_trajectory(make_scene("leap_ur5e", CAN, config=HULL)) for _ in range(2)]
    assert np.isfinite(runs[0]).all()
    assert np.abs(runs[0][-1] - runs[0][0]).max() > 0.1  # something actually moved
    np.testing.assert_array_equal(runs[0], runs[1])


def test_a_sparse_jacobian_compiles_into_the_model_and_moves_the_hand_alike():
    dense = make_scene("leap_ur5e", CAN, config=HULL)
    sparse = make_scene("leap_ur5e", CAN, config=replace(HULL, jacobian="sparse"))
    assert dense.model.opt.jacobian == mujoco.mjtJacobian.mjJAC_AUTO
    assert sparse.model.opt.jacobian == mujoco.mjtJacobian.mjJAC_SPARSE
    # the same constraints: the same motion up to rounding
    np.testing.assert_allclose(
        _closing_trajectory(sparse), _closing_trajectory(dense), rtol=0, atol=1e-6
    )


def test_scene_settings_leave_out_fields_added_since_cells_were_stored():
    assert "jacobian" not in table_top.scene_settings(HULL)
    assert table_top.scene_settings(replace(HULL, jacobian="dense"))["jacobian"] == "dense"
    assert set(table_top.scene_settings(HULL)) == set(asdict(HULL)) - {"jacobian"}


def test_an_unknown_jacobian_names_the_valid_ones():
    with pytest.raises(
        ConfigError, match=r"jacobian='banded' is not valid: expected auto, dense or sparse\."
    ):
        SceneConfig(jacobian="banded")


def test_unshared_scenes_compile_models_of_their_own():
    first, second = (make_scene("leap_ur5e", CAN, config=HULL) for _ in range(2))
    assert first.model is not second.model


@pytest.mark.parametrize("embodiment", ["leap_ur5e", "shadow_ur10e"])  # Shadow scales its gains
def test_shared_model_scenes_step_on_their_own_data_as_fresh_scenes_do(embodiment: str):
    fresh = make_scene(embodiment, CAN, config=HULL)
    first = make_scene(embodiment, CAN, config=HULL, share_model=True)
    second = make_scene(embodiment, CAN, config=HULL, share_model=True)
    assert second.model is first.model and second.data is not first.data
    assert make_scene(embodiment, BRICK, config=HULL, share_model=True).model is not first.model
    other_config = SceneConfig(collision="hull", impratio=5.0)
    assert make_scene(embodiment, CAN, config=other_config, share_model=True).model is not (
        first.model
    )
    # hand gains scaled once, whoever compiled the model
    np.testing.assert_array_equal(second.model.actuator_gainprm, fresh.model.actuator_gainprm)
    np.testing.assert_array_equal(second.model.dof_damping, fresh.model.dof_damping)
    expected = _closing_trajectory(fresh)
    _closing_trajectory(first, steps=7)  # the other scene's state is its own
    np.testing.assert_array_equal(_closing_trajectory(second), expected)


def test_a_shared_model_goes_with_its_last_scene():
    config = SceneConfig(collision="hull", impratio=7.0)  # a key no other test holds
    scene = make_scene("leap_ur5e", CAN, config=config, share_model=True)
    assert ("leap_ur5e", CAN, config) in table_top._SHARED_MODELS
    del scene
    gc.collect()
    assert ("leap_ur5e", CAN, config) not in table_top._SHARED_MODELS


def test_kept_models_outlive_their_scenes_up_to_the_count():
    config = SceneConfig(collision="hull", impratio=9.0)  # keys no other test holds
    table_top.keep_scene_models(1)
    try:
        can = make_scene("leap_ur5e", CAN, config=config, share_model=True)
        model = can.model
        del can
        gc.collect()
        assert table_top._SHARED_MODELS[("leap_ur5e", CAN, config)] is model  # kept
        again = make_scene("leap_ur5e", CAN, config=config, share_model=True)
        assert again.model is model  # not compiled again
        del again, model
        make_scene("leap_ur5e", BRICK, config=config, share_model=True)  # evicts the can's
        gc.collect()
        assert ("leap_ur5e", CAN, config) not in table_top._SHARED_MODELS
    finally:
        table_top.keep_scene_models(0)
    gc.collect()
    assert ("leap_ur5e", BRICK, config) not in table_top._SHARED_MODELS
