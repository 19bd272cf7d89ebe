"""Every registered embodiment (plugins included): composition, home pose, keypoints, limits, servos.

Scenes use ``SceneConfig(collision="hull")`` and the small foam brick at the embodiment's default
spot, so nothing here depends on CoACD. Measured numbers (home drift, settling times) are printed
even when the test passes, so a run gives the table the physics notes need.
"""

from __future__ import annotations

import functools
from collections.abc import Iterator

import mujoco
import numpy as np
import pytest

from bench.embodiments import EMBODIMENTS, EmbodimentSpec
from bench.embodiments.compose import ARM_PREFIX, HAND_PREFIX
from bench.embodiments.menagerie import model_file
from bench.embodiments.spec import FINGER_ORDER
from bench.errors import DuplicateNameError, UnknownNameError
from bench.registry import Registry
from bench.scenes import SceneConfig, make_scene
from bench.scenes.table_top import Scene

from . import example_embodiments, registered

NAMES = EMBODIMENTS.names()
EXAMPLES = {path.stem: path for path in example_embodiments()}
"""The examples' YAML embodiments (``examples/*/conf/embodiment/``), tested like the built-ins."""
OBJECT = "061_foam_brick"

# What the paper and the issue fix for the three built-in embodiments. Plugins only get the
# generic checks (N = 2 x fingers, alpha > 0, the MANO indices of their finger count).
EXPECTED = {
    "leap_ur5e": {"num_keypoints": 8, "alpha": 1.6},
    "allegro_gen3": {"num_keypoints": 8, "alpha": 1.6},
    "shadow_ur10e": {"num_keypoints": 10, "alpha": 1.2},
    "leap_ur5e_left": {"num_keypoints": 8, "alpha": 1.6},
    "allegro_gen3_left": {"num_keypoints": 8, "alpha": 1.6},
    "shadow_ur10e_left": {"num_keypoints": 10, "alpha": 1.2},
}
HUMAN_INDICES = {
    4: (4, 8, 12, 16, 2, 6, 10, 14),
    5: (4, 8, 12, 16, 20, 2, 6, 10, 14, 18),
}

HOME_HOLD_STEPS = 20  # 2 s at the 10 Hz control rate
MAX_HOME_DRIFT = 0.01  # rad
ARM_STEP = 0.1  # rad
HAND_STEP = 0.2  # rad
SETTLING_BAND = 0.1  # |error| < 10 % of the step
SETTLING_WINDOW = 1.5  # s simulated per step response
# Tried in order; Shadow's straight fingers have < 0.1 rad abduction clearance to a neighbour.
STEP_CHOICES = (
    (1.0, "+"),
    (-1.0, "-"),
    (0.5, "+half"),
    (-0.5, "-half"),
    (0.25, "+qtr"),
    (-0.25, "-qtr"),
)
HINGE, SLIDE = int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)


@pytest.fixture(scope="module", params=[*NAMES, *EXAMPLES])
def scene(request) -> Iterator[Scene]:
    """The embodiment's scene at the 10 Hz control rate."""
    with registered(EXAMPLES.get(request.param)):
        yield make_scene(request.param, OBJECT, config=SceneConfig(collision="hull"))


@pytest.fixture(scope="module", params=[*NAMES, *EXAMPLES])
def fine_scene(request) -> Iterator[Scene]:
    """The same scene with one physics step per control step, to time step responses at 2 ms."""
    timestep = SceneConfig().timestep
    config = SceneConfig(collision="hull", control_dt=timestep)
    with registered(EXAMPLES.get(request.param)):
        yield make_scene(request.param, OBJECT, config=config)


@functools.cache
def _menagerie_model(robot: str, entry: str) -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_path(str(model_file(robot, entry)))


# -- composition ---------------------------------------------------------------------------------


def test_scene_compiles(scene: Scene):
    spec, model, index = scene.spec, scene.model, scene.index
    hand_joints = [j for j in range(model.njnt) if model.joint(j).name.startswith(HAND_PREFIX)]
    arm_joints = [
        j
        for j in range(model.njnt)
        if model.joint(j).name.startswith(ARM_PREFIX) and j not in hand_joints
    ]
    assert index.num_arm == len(arm_joints) == len(spec.home_arm)
    assert index.num_joints == len(arm_joints) + len(hand_joints)
    assert len(hand_joints) > 0
    # Every actuator belongs to the robot and drives at least one robot joint.
    assert len(index.actuator_ids) == model.nu
    assert index.ctrl_map.shape == (model.nu, index.num_joints)
    assert (np.abs(index.ctrl_map).sum(axis=1) > 0).all()
    # One free object plus one DoF per robot joint.
    assert model.nq == index.num_joints + 7
    assert model.body("object").jntnum == 1
    assert model.opt.timestep == pytest.approx(0.002)
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert scene.object_scale == pytest.approx(spec.alpha)
    mujoco.mj_forward(model, scene.data)
    assert np.isfinite(scene.data.qacc).all()


def test_holds_home_for_two_seconds(scene: Scene, capsys):
    scene.reset()
    drift = np.zeros(scene.index.num_joints)
    for _ in range(HOME_HOLD_STEPS):
        scene.step(scene.home)
        drift = np.maximum(drift, np.abs(scene.joint_positions() - scene.home))
    worst = int(np.argmax(drift))
    with capsys.disabled():
        print(
            f"\n[home drift] {scene.spec.name}: max |q - home| over 2 s = {drift[worst]:.4f} rad "
            f"({scene.index.joint_names[worst]})"
        )
    assert drift.max() < MAX_HOME_DRIFT, (
        f"{scene.spec.name} does not hold home: {scene.index.joint_names[worst]} drifts "
        f"{drift[worst]:.4f} rad in 2 s (bound {MAX_HOME_DRIFT}); "
        f"robot contacts at home: {_robot_contact_pairs(scene, scene.home)}"
    )


# -- keypoints -----------------------------------------------------------------------------------


def test_finger_order_and_keypoint_count(scene: Scene):
    spec = scene.spec
    names = tuple(f.name for f in spec.fingers)
    assert names == FINGER_ORDER[: len(names)], "fingers must be thumb first, then index..little"
    assert spec.num_keypoints == 2 * spec.num_fingers
    if spec.name in EXPECTED:
        assert spec.num_keypoints == EXPECTED[spec.name]["num_keypoints"]
    assert scene.robot_keypoints().shape == (spec.num_keypoints, 3)
    assert len(scene.index.keypoint_sites) == spec.num_keypoints
    assert spec.human_keypoint_indices == HUMAN_INDICES[spec.num_fingers]


def test_keypoints_sit_at_their_sites_tips_first(scene: Scene):
    spec, model = scene.spec, scene.model
    scene.reset()
    data = scene.data
    keypoints = scene.robot_keypoints()
    n = spec.num_fingers
    palm = scene.palm_position()
    for i, finger in enumerate(spec.fingers):
        tip_site, middle_site = scene.index.keypoint_sites[i], scene.index.keypoint_sites[n + i]
        assert model.site(tip_site).name == f"{HAND_PREFIX}kp_{finger.name}_tip"
        assert model.site(middle_site).name == f"{HAND_PREFIX}kp_{finger.name}_middle"
        tip_body = model.body(HAND_PREFIX + finger.tip_body).id
        middle_body = model.body(HAND_PREFIX + finger.middle_body).id
        assert model.site_bodyid[tip_site] == tip_body
        assert model.site_bodyid[middle_site] == middle_body
        expected_tip = data.xpos[tip_body] + data.xmat[tip_body].reshape(3, 3) @ finger.tip_offset
        np.testing.assert_allclose(keypoints[i], expected_tip, atol=1e-9)
        np.testing.assert_allclose(keypoints[n + i], data.xpos[middle_body], atol=1e-9)
        tip_to_palm = np.linalg.norm(keypoints[i] - palm)
        middle_to_palm = np.linalg.norm(keypoints[n + i] - palm)
        assert tip_to_palm > middle_to_palm + 0.01, (
            f"{spec.name} {finger.name}: tip keypoint {tip_to_palm:.3f} m from the palm, "
            f"middle {middle_to_palm:.3f} m; the tip must be the farther one (open hand)"
        )


def test_alpha(scene: Scene):
    spec = scene.spec
    assert spec.alpha > 0
    if spec.name in EXPECTED:
        assert spec.alpha == pytest.approx(EXPECTED[spec.name]["alpha"])


# -- limits --------------------------------------------------------------------------------------


def test_joint_limits_ordered_and_within_menagerie(scene: Scene):
    spec, index = scene.spec, scene.index
    assert np.isfinite(index.lower).all() and np.isfinite(index.upper).all()
    assert (index.lower < index.upper).all()
    checked = set()
    for robot, entry in ((spec.arm_robot, spec.arm_file), (spec.hand_robot, spec.hand_file)):
        original = _menagerie_model(robot, entry)
        for j in range(original.njnt):
            if original.jnt_type[j] not in (HINGE, SLIDE):
                continue
            name = original.joint(j).name
            assert name in index.joint_names, f"{spec.name}: Menagerie joint {name} is missing"
            k = index.joint_names.index(name)
            checked.add(name)
            if original.jnt_limited[j]:
                lo, hi = original.jnt_range[j]
                assert index.lower[k] >= lo - 1e-6, f"{name}: {index.lower[k]} < Menagerie {lo}"
                assert index.upper[k] <= hi + 1e-6, f"{name}: {index.upper[k]} > Menagerie {hi}"
    assert checked == set(index.joint_names)
    assert ((scene.home >= index.lower) & (scene.home <= index.upper)).all()


def test_velocity_limits(scene: Scene):
    spec = scene.spec
    limits = np.asarray(spec.arm_velocity_limits, float)
    assert limits.shape == (scene.index.num_arm,)
    assert (limits > 0).all() and np.isfinite(limits).all()
    assert spec.hand_velocity_limit > 0 and np.isfinite(spec.hand_velocity_limit)


# -- servo step responses ------------------------------------------------------------------------


def _robot_contact_pairs(scene: Scene, q: np.ndarray) -> set[tuple[str, str]]:
    """Body pairs in penetration that involve the robot (object excluded), with the robot at ``q``."""
    model = scene.model
    data = mujoco.MjData(model)
    data.qpos[:] = scene.data.qpos
    data.qpos[scene.index.qpos_adr] = q
    mujoco.mj_forward(model, data)
    obj = model.body("object").id
    pairs = set()
    for (g1, g2), dist in zip(
        data.contact.geom[: data.ncon], data.contact.dist[: data.ncon], strict=True
    ):
        b1, b2 = model.geom_bodyid[g1], model.geom_bodyid[g2]
        robot = g1 in scene.index.robot_geoms or g2 in scene.index.robot_geoms
        if robot and obj not in (b1, b2) and dist < 0:
            pairs.add(tuple(sorted((model.body(b1).name, model.body(b2).name))))
    return pairs


def _step_delta(scene: Scene, row: np.ndarray, home_pairs: set) -> tuple[np.ndarray, str]:
    """Joint-space step for one actuator: +0.1 rad (arm) / +0.2 rad (hand) on its joints.

    The step is flipped (or halved, or quartered) only where the full positive step would leave the joint
    limits or bring robot links into a contact that home does not already have (e.g. an
    abduction joint swinging a finger into its neighbour): that is a collision, not a servo
    property. Returns the step and a note on what was chosen.
    """
    index = scene.index
    joints = np.flatnonzero(row)
    size = np.where(joints < index.num_arm, ARM_STEP, HAND_STEP)
    for factor, note in STEP_CHOICES:
        delta = np.zeros(index.num_joints)
        delta[joints] = factor * size
        target = scene.home + delta
        if (target < index.lower).any() or (target > index.upper).any():
            continue
        if _robot_contact_pairs(scene, target) <= home_pairs:
            return delta, note
    delta = np.zeros(index.num_joints)
    delta[joints] = size if (scene.home[joints] + size <= index.upper[joints]).all() else -size
    return delta, "collides"


def _settling_time(scene: Scene, row: np.ndarray, delta: np.ndarray) -> tuple[float, float]:
    """Time until |row @ (q - target)| stays below 10 % of |row @ delta|, and the final error."""
    scene.reset()
    target = scene.home + delta
    magnitude = abs(row @ delta)
    steps = round(SETTLING_WINDOW / scene.dt)
    errors = np.empty(steps)
    for k in range(steps):
        scene.step(target)
        errors[k] = abs(row @ (scene.joint_positions() - target))
    outside = np.flatnonzero(errors >= SETTLING_BAND * magnitude)
    if len(outside) and outside[-1] == steps - 1:
        settle = np.inf
    else:
        settle = 0.0 if len(outside) == 0 else (outside[-1] + 1) * scene.dt
    return settle, errors[-1] / magnitude


def test_joint_step_is_tracked_within_settling_bound(fine_scene: Scene, capsys):
    """Each actuated DoF alone: step from home, time until the error stays within 10 %.

    Errors are measured in actuator space (``ctrl_map`` row), which is the joint error for a joint
    servo and the sum J1 + J2 for Shadow's coupled tendon servos.
    """
    scene = fine_scene
    assert scene.dt == pytest.approx(scene.model.opt.timestep)
    scene.reset()
    home_pairs = _robot_contact_pairs(scene, scene.home)
    rows = []
    for r, actuator in enumerate(scene.index.actuator_ids):
        row = scene.index.ctrl_map[r]
        delta, note = _step_delta(scene, row, home_pairs)
        settle, final = _settling_time(scene, row, delta)
        joints = "+".join(scene.index.joint_names[j] for j in np.flatnonzero(row))
        rows.append((scene.model.actuator(actuator).name, joints, row @ delta, note, settle, final))
    scene.reset()

    lines = [
        f"\n[settling] {scene.spec.name} (bound {scene.spec.settling_time} s, band 10 %, 2 ms)"
    ]
    for name, joints, step, note, settle, final in rows:
        shown = f"{settle:.3f} s" if np.isfinite(settle) else f"> {SETTLING_WINDOW} s"
        lines.append(
            f"  {name:28s} {joints:24s} step {step:+.2f} ({note:8s}) settle {shown:9s} "
            f"final err {100 * final:5.1f} %"
        )
    arm_rows = [
        r for r in rows if r[1].split("+")[0] in scene.index.joint_names[: scene.index.num_arm]
    ]
    hand_rows = [r for r in rows if r not in arm_rows]
    lines.append(
        f"  max settling: arm {max(r[4] for r in arm_rows):.3f} s, "
        f"hand {max(r[4] for r in hand_rows):.3f} s"
    )
    with capsys.disabled():
        print("\n".join(lines))
    slow = [
        (name, settle) for name, _, _, _, settle, _ in rows if not settle < scene.spec.settling_time
    ]
    assert not slow, (
        f"{scene.spec.name}: {len(slow)} actuated DoF(s) do not settle within {scene.spec.settling_time} s: "
        + ", ".join(f"{n} {s:.3f} s" for n, s in slow)
    )


# -- registry ------------------------------------------------------------------------------------


def test_unknown_embodiment_lists_valid_names():
    expected = (
        "Unknown embodiment 'ur5e_leap'. Valid embodiment names: "
        + ", ".join(EMBODIMENTS.names())
        + "."
    )
    with pytest.raises(UnknownNameError) as info:
        EMBODIMENTS.get("ur5e_leap")
    assert str(info.value) == expected
    assert {"leap_ur5e", "allegro_gen3", "shadow_ur10e"} <= set(info.value.valid)
    with pytest.raises(UnknownNameError) as info:
        make_scene("ur5e_leap", OBJECT, config=SceneConfig(collision="hull"))
    assert str(info.value) == expected


def test_builtin_names_are_exact(monkeypatch):
    for name in EXAMPLES:  # registered while a scene fixture of theirs is alive
        monkeypatch.delitem(EMBODIMENTS._entries, name, raising=False)
    if set(NAMES) == set(EXPECTED):  # no plugin installed: the full message is known verbatim
        with pytest.raises(UnknownNameError) as info:
            EMBODIMENTS.get("shadow")
        assert str(info.value) == (
            "Unknown embodiment 'shadow'. Valid embodiment names: allegro_gen3, "
            "allegro_gen3_left, leap_ur5e, leap_ur5e_left, shadow_ur10e, shadow_ur10e_left."
        )
    assert set(EXPECTED) <= set(NAMES)
    for name in NAMES:
        assert isinstance(EMBODIMENTS.get(name), EmbodimentSpec)
        assert EMBODIMENTS.get(name).name == name


def test_duplicate_registration_raises():
    original = EMBODIMENTS.get("leap_ur5e")
    other = EMBODIMENTS.get("allegro_gen3")
    with pytest.raises(
        DuplicateNameError, match=r"^embodiment 'leap_ur5e' is already registered\.$"
    ):
        EMBODIMENTS.register("leap_ur5e", other)
    assert EMBODIMENTS.get("leap_ur5e") is original
    fresh: Registry[EmbodimentSpec] = Registry("embodiment")
    fresh.decorator("x")(original)
    with pytest.raises(DuplicateNameError):
        fresh.decorator("x")(other)
    assert fresh.get("x") is original
