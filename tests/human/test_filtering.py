"""The two demonstration filters on hand-built demos with real YCB meshes.

Fingertips are placed in the object's model frame relative to its centre of mass and axis
(the tomato soup can is a cylinder of radius ≈ 34 mm about a vertical axis through its centre
of mass), then mapped to the table frame with the object pose, so each demo is valid or
invalid by construction.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from bench.human.demonstration import Demonstration
from bench.human.filtering import (
    FINGERTIP_PENETRATION,
    NO_FINGER_CONTACT,
    NO_OPPOSING_CONTACT,
    NO_THUMB_CONTACT,
    OK,
    UNSTABLE_START,
    FilterConfig,
    check_rigid_grasp,
    check_stable_start,
    filter_demonstrations,
    settle_motion,
)
from bench.keypoints import FINGERTIPS
from bench.objects import center_of_mass_offset, load_mesh, rest_height

CAN = "005_tomato_soup_can"
BOWL = "024_bowl"
FRAMES = 12
LIFT = 6
GAP = 0.005  # fingertip keypoint 5 mm off the surface, as a finger pad's thickness
FAR = np.array([0.0, 0.0, 0.3])  # object frame offset of the fingertips not in use

CAN_COM = center_of_mass_offset(CAN)
CAN_RADIUS = float(np.ptp(load_mesh(CAN).bounds[:, 0]) / 2)


def _can_side(azimuth_deg: float, depth: float = -GAP) -> np.ndarray:
    """Object-frame point at mid height, ``-depth`` outside the can's side wall."""
    a = np.radians(azimuth_deg)
    return CAN_COM + (CAN_RADIUS - depth) * np.array([np.cos(a), np.sin(a), 0.0])


def _demo(
    tips: dict[int, np.ndarray],
    *,
    name: str = CAN,
    demo_id: str = "demo",
    quat: np.ndarray | None = None,
    pos: np.ndarray | None = None,
    motion: bool = False,
    tips_before_lift: dict[int, np.ndarray] | None = None,
) -> Demonstration:
    """A demo with fingertips ``tips`` (finger index → object-frame point) held from the lift on.

    Unlisted fingertips and all other keypoints sit 30 cm above the object. With ``motion`` the
    object (and the hand with it) rises 1 cm and turns 3° about a tilted axis per frame after the
    lift. ``tips_before_lift`` replaces ``tips`` before the lift frame.
    """
    quat0 = np.array([1.0, 0.0, 0.0, 0.0]) if quat is None else np.asarray(quat, float)
    pos0 = np.array([0.5, 0.1, rest_height(name)]) if pos is None else np.asarray(pos, float)
    rot0 = Rotation.from_quat(quat0[[1, 2, 3, 0]])
    keypoints = np.zeros((FRAMES, 21, 3))
    object_pos = np.zeros((FRAMES, 3))
    object_quat = np.zeros((FRAMES, 4))
    axis = np.array([0.3, -0.2, 0.9]) / np.linalg.norm([0.3, -0.2, 0.9])
    for t in range(FRAMES):
        lifted = max(0, t - LIFT) if motion else 0
        rot = Rotation.from_rotvec(np.radians(3.0) * lifted * axis) * rot0
        pos = pos0 + np.array([0.0, 0.0, 0.01 * lifted])
        local = np.tile(CAN_COM + FAR, (21, 1))
        placed = tips if t >= LIFT or tips_before_lift is None else tips_before_lift
        for finger, point in placed.items():
            local[FINGERTIPS[finger]] = point
        keypoints[t] = rot.apply(local) + pos
        x, y, z, w = rot.as_quat()
        object_pos[t], object_quat[t] = pos, [w, x, y, z]
    return Demonstration(
        demo_id=demo_id,
        object_name=name,
        keypoints=keypoints,
        object_pos=object_pos,
        object_quat=object_quat,
        fps=30.0,
        contact_frame=LIFT - 2,
        lift_frame=LIFT,
    )


GRASP = {0: _can_side(180.0), 1: _can_side(0.0)}
"""Thumb and index on opposite sides of the can."""


def test_opposed_fingertips_pass():
    assert check_rigid_grasp(_demo(GRASP)) == (True, OK)


def test_pass_while_the_object_moves_and_turns_with_the_hand():
    assert check_rigid_grasp(_demo(GRASP, motion=True, quat=[0.9, 0.1, 0.0, 0.4])) == (True, OK)


def test_a_finger_beside_the_thumb_does_not_oppose_it():
    demo = _demo({0: _can_side(0.0), 1: _can_side(30.0)})
    assert check_rigid_grasp(demo) == (False, NO_OPPOSING_CONTACT)


def test_a_friction_cone_wide_enough_accepts_the_same_pair():
    demo = _demo({0: _can_side(0.0), 1: _can_side(30.0)})
    # Normals 30° apart are 150° from anti-parallel; 2 atan 6 = 161° tolerates that.
    assert check_rigid_grasp(demo, FilterConfig(friction_coefficient=6.0)) == (True, OK)


def test_fingertip_two_centimetres_inside_is_penetration():
    demo = _demo({0: _can_side(180.0), 1: _can_side(0.0, depth=0.02)})
    assert check_rigid_grasp(demo) == (False, FINGERTIP_PENETRATION)


def test_fingertip_five_millimetres_inside_is_accepted_contact():
    demo = _demo({0: _can_side(180.0), 1: _can_side(0.0, depth=0.005)})
    assert check_rigid_grasp(demo) == (True, OK)


def test_missing_thumb_and_missing_finger():
    assert check_rigid_grasp(_demo({1: _can_side(0.0)})) == (False, NO_THUMB_CONTACT)
    assert check_rigid_grasp(_demo({0: _can_side(180.0)})) == (False, NO_FINGER_CONTACT)


def test_contact_distance_threshold():
    far = {0: _can_side(180.0, depth=-0.02), 1: _can_side(0.0, depth=-0.02)}  # 2 cm off
    assert check_rigid_grasp(_demo(far)) == (False, NO_THUMB_CONTACT)
    assert check_rigid_grasp(_demo(far), FilterConfig(contact_distance=0.025)) == (True, OK)


def test_only_frames_from_the_lift_on_count():
    approach = _demo(GRASP, tips_before_lift={})  # hand away before the lift
    assert check_rigid_grasp(approach) == (True, OK)
    release = _demo({}, tips_before_lift=GRASP)  # grasped before the lift, released after
    assert check_rigid_grasp(release) == (False, NO_THUMB_CONTACT)


def _thumb_glitch(frames: list[int]) -> Demonstration:
    demo = _demo(GRASP)
    keypoints = demo.keypoints.copy()
    keypoints[frames, FINGERTIPS[0]] += [0.0, 0.0, 0.3]  # thumb tip mistracked 30 cm away
    return demo.with_updates(keypoints=keypoints)


def test_min_hold_fraction_tolerates_a_few_bad_frames():
    glitch = _thumb_glitch([FRAMES - 1])  # the last of 6 frames
    raw = FilterConfig(smoothing_time=0.0)
    assert check_rigid_grasp(glitch, raw) == (False, NO_THUMB_CONTACT)
    tolerant = FilterConfig(smoothing_time=0.0, min_hold_fraction=0.8)
    assert check_rigid_grasp(glitch, tolerant) == (True, OK)


def test_median_smoothing_removes_a_one_frame_glitch_but_not_a_release():
    glitch = _thumb_glitch([LIFT + 2])
    assert check_rigid_grasp(glitch, FilterConfig(smoothing_time=0.0)) == (False, NO_THUMB_CONTACT)
    assert check_rigid_grasp(glitch) == (True, OK)  # 0.3 s at 30 fps: a 9-frame median
    released = _thumb_glitch(list(range(LIFT + 2, FRAMES)))  # thumb gone for the last 4 frames
    assert check_rigid_grasp(released) == (False, NO_THUMB_CONTACT)


BOWL_COM = center_of_mass_offset(BOWL)
UPSIDE_DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # 180° about x


def _bowl_dome_pinch() -> Demonstration:
    """Upside-down bowl pinched on its dome: tips 3 mm above its (outer) bottom, 4.5 cm either side
    of the axis, so the centre of mass lies between them but both surface normals point up."""
    tips = {
        0: np.array([BOWL_COM[0] - 0.045, BOWL_COM[1], -0.003]),
        1: np.array([BOWL_COM[0] + 0.045, BOWL_COM[1], -0.003]),
    }
    pos = np.array([0.5, 0.1, load_mesh(BOWL).bounds[1, 2]])
    return _demo(tips, name=BOWL, quat=UPSIDE_DOWN, pos=pos, demo_id="bowl/dome")


def test_upside_down_bowl_pinched_on_its_dome_is_not_rigid():
    demo = _bowl_dome_pinch()
    rot = Rotation.from_quat(UPSIDE_DOWN[[1, 2, 3, 0]])
    thumb, index = demo.keypoints[LIFT, [FINGERTIPS[0], FINGERTIPS[1]]]
    com = rot.apply(BOWL_COM) + demo.object_pos[LIFT]
    assert np.dot(thumb - com, index - com) < 0  # a centre-of-mass test alone would accept it
    assert check_rigid_grasp(demo) == (False, NO_OPPOSING_CONTACT)


def test_bowl_rim_pinch_across_its_thin_wall_is_rigid():
    # The wall at 45 mm height runs 71.3-72.9 mm from the axis (inner to outer face).
    thumb = BOWL_COM[:2] + np.array([0.0729 + GAP, 0.0])
    index = BOWL_COM[:2] + np.array([0.0713 - GAP, 0.0])
    tips = {0: np.array([*thumb, 0.045]), 1: np.array([*index, 0.045])}
    assert check_rigid_grasp(_demo(tips, name=BOWL)) == (True, OK)


def _quat(rotation: Rotation) -> np.ndarray:
    x, y, z, w = rotation.as_quat()
    return np.array([w, x, y, z])


def test_upright_can_is_stable_even_floating_a_few_millimetres_up():
    demo = _demo(GRASP, pos=[0.5, 0.1, rest_height(CAN) + 0.004])
    assert check_stable_start(demo) == (True, OK)


def test_can_balanced_on_its_rim_edge_is_unstable():
    tilted = _quat(Rotation.from_euler("x", 45.0, degrees=True))
    demo = _demo(GRASP, quat=tilted, pos=[0.5, 0.1, 0.05])
    assert check_stable_start(demo) == (False, UNSTABLE_START)
    moved, turned = settle_motion(CAN, (0.0, 0.707, 0.707), 1.0, 2.0)  # its up axis, tilted 45°
    assert moved > 0.005 and turned > 0.05


def test_stability_verdict_is_cached_per_start_tilt_whatever_the_yaw():
    settle_motion.cache_clear()
    first = _demo(GRASP)
    turned = _quat(Rotation.from_euler("zx", [40.0, 0.02], degrees=True))  # tilt rounds away
    second = _demo(GRASP, quat=turned, pos=[0.2, -0.3, rest_height(CAN)])
    assert check_stable_start(first) == check_stable_start(second) == (True, OK)
    info = settle_motion.cache_info()
    assert (info.misses, info.hits) == (1, 1)
    tilted = _quat(Rotation.from_euler("zx", [40.0, 45.0], degrees=True))
    assert check_stable_start(_demo(GRASP, quat=tilted)) == (False, UNSTABLE_START)
    assert settle_motion.cache_info().misses == 2


def test_stability_thresholds_come_from_the_config():
    demo = _demo(GRASP)
    moved, turned = settle_motion(CAN, (0.0, 0.0, 1.0), 1.0, 2.0)
    assert moved < 0.005 and turned < 0.05
    strict = FilterConfig(max_rotation=turned / 2)
    assert check_stable_start(demo, strict) == (False, UNSTABLE_START)


def test_filter_demonstrations_reports_reasons_in_input_order():
    tilted = _quat(Rotation.from_euler("x", 45.0, degrees=True))
    demos = [
        _demo(GRASP, demo_id="good"),
        _demo({0: _can_side(0.0), 1: _can_side(30.0)}, demo_id="one-sided"),
        _bowl_dome_pinch(),  # stable start, fails the grasp test first
        _demo(GRASP, demo_id="tipping", quat=tilted, pos=[0.5, 0.1, 0.05]),
        _demo(GRASP, demo_id="good-2", motion=True),
        _demo({0: _can_side(180.0), 1: _can_side(0.0, depth=0.02)}, demo_id="deep"),
    ]
    result = filter_demonstrations(demos)
    assert [d.demo_id for d in result.kept] == ["good", "good-2"]
    assert result.rejected == [
        ("one-sided", NO_OPPOSING_CONTACT),
        ("bowl/dome", NO_OPPOSING_CONTACT),
        ("tipping", UNSTABLE_START),
        ("deep", FINGERTIP_PENETRATION),
    ]
    assert result.counts == {NO_OPPOSING_CONTACT: 2, UNSTABLE_START: 1, FINGERTIP_PENETRATION: 1}


@pytest.mark.parametrize(
    "bad",
    [
        {"min_hold_fraction": 0.0},
        {"contact_distance": 0.0},
        {"surface_spacing": -1.0},
        {"smoothing_time": -0.1},
        {"friction_coefficient": -1.0},
    ],
)
def test_invalid_config_is_refused(bad: dict[str, float]):
    with pytest.raises(ValueError, match=next(iter(bad))):
        FilterConfig(**bad)
