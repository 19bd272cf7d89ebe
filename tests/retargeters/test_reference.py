"""The dex-retargeting reference plugin: registration, joint maps, input frames, ours vs reference.

Skipped unless the ``reference`` extra is installed (``pip install -e '.[reference]'``).
"""

from __future__ import annotations

import dataclasses
from functools import cache
from importlib.metadata import entry_points

import mujoco
import numpy as np
import pytest

from bench.embodiments import EMBODIMENTS
from bench.embodiments.compose import HAND_PREFIX
from bench.errors import PluginError
from bench.human.demonstration import Demonstration
from bench.human.hand_frames import wrist_frame
from bench.human.synthetic import SyntheticConfig, load_or_generate
from bench.human.timebase import resample
from bench.retargeters import RETARGETERS, make_retargeter, quality, reference
from bench.retargeters.kinematics import RobotKinematics
from bench.retargeters.reference import ReferenceRetargeter, pin_to_palm

from . import (
    OBJECT,
    human_from_robot,
    human_trajectory,
    kinematics,
    object_position,
    scene,
    smooth_joint_trajectory,
)

pytest.importorskip("dex_retargeting", reason=reference.INSTALL_HINT)
pytest.importorskip("dexi_rs", reason=reference.INSTALL_HINT)

METHODS = ("position", "vector", "dexpilot")
EMBODIMENT_NAMES = [n for n in EMBODIMENTS.names() if reference.has_reference(EMBODIMENTS.get(n))]
"""Every embodiment whose hand dex-retargeting models (all but the left LEAP and Allegro)."""


def test_a_hand_the_reference_does_not_model_is_named():
    assert set(EMBODIMENTS.names()) - set(EMBODIMENT_NAMES) == {
        "leap_ur5e_left",
        "allegro_gen3_left",
    }
    with pytest.raises(
        PluginError, match="dex-retargeting has no config for the left hand 'leap_hand'"
    ):
        make_retargeter("dex_retargeting_position", kinematics("leap_ur5e_left"))


def random_q(kin: RobotKinematics, rng: np.random.Generator) -> np.ndarray:
    """Home arm swung by up to 0.3 rad, hand joints uniform within our MJCF limits."""
    index, home = kin.index, scene(kin.spec.name).home
    q = rng.uniform(index.lower, index.upper)
    q[: index.num_arm] = home[: index.num_arm] + rng.uniform(-0.3, 0.3, index.num_arm)
    return q


def demonstration(keypoints: np.ndarray, object_pos: np.ndarray) -> Demonstration:
    """A 10 Hz demonstration of ``keypoints`` (T, 21, 3) with the object still at ``object_pos``."""
    frames = len(keypoints)
    return Demonstration(
        demo_id="test/reference",
        object_name=OBJECT,
        keypoints=keypoints,
        object_pos=np.tile(object_pos, (frames, 1)),
        object_quat=np.tile([1.0, 0.0, 0.0, 0.0], (frames, 1)),
        fps=10.0,
        contact_frame=0,
        lift_frame=0,
    )


def test_reference_plugins_are_registered_by_entry_point() -> None:
    values = {ep.name: ep.value for ep in entry_points(group="bench.retargeters")}
    for method in METHODS:
        name = f"dex_retargeting_{method}"
        assert values[name] == f"bench.retargeters.reference:{method}_factory"
        assert name in RETARGETERS.names()


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("embodiment", EMBODIMENT_NAMES)
def test_reference_builds_and_runs_a_few_frames(embodiment: str, method: str) -> None:
    kin, home = kinematics(embodiment), scene(embodiment).home
    human = human_trajectory(embodiment, smooth_joint_trajectory(embodiment, 5, move_arm=True))
    retargeter = make_retargeter(f"dex_retargeting_{method}", kin)
    assert isinstance(retargeter, ReferenceRetargeter)
    result = retargeter.retarget(demonstration(human, object_position(embodiment)), home)
    index = kin.index
    assert result.q.shape == (5, index.num_joints) and result.failures == 0
    assert np.all((result.q >= index.lower) & (result.q <= index.upper))
    assert np.abs(result.q[-1, index.num_arm :] - home[index.num_arm :]).max() > 1e-3
    assert np.abs(result.q[-1, : index.num_arm] - home[: index.num_arm]).max() > 1e-3  # wrist


def distal_local(kin: RobotKinematics, points: np.ndarray) -> np.ndarray:
    """``points`` (F, 3), one per finger, in the frames of our fingertip bodies (after FK)."""
    model, data = kin.model, kin.data
    rows = []
    for finger, point in zip(kin.spec.fingers, points, strict=False):
        body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, HAND_PREFIX + finger.tip_body)
        rows.append(data.xmat[body].reshape(3, 3).T @ (point - data.xpos[body]))
    return np.array(rows)


def fk_agreement(
    kin: RobotKinematics, retargeter: ReferenceRetargeter
) -> tuple[float, float, float]:
    """Over random joint samples: the largest middle-keypoint distance (URDF vs MJCF), the largest
    drift of the URDF fingertip links in our fingertip bodies, and the largest tip-to-site distance."""
    rng = np.random.default_rng(0)
    fingers = kin.spec.num_fingers
    middles, tips, local = [], [], []
    for _ in range(20):
        q = random_q(kin, rng)
        theirs = retargeter.link_keypoints(q)
        ours = kin.keypoints(q)  # leaves our FK at q for distal_local
        middles.append(np.linalg.norm(theirs[fingers:] - ours[fingers:], axis=1).max())
        tips.append(np.linalg.norm(theirs[:fingers] - ours[:fingers], axis=1).max())
        local.append(distal_local(kin, theirs[:fingers]))
    drift = np.linalg.norm(np.array(local) - np.mean(local, axis=0), axis=-1).max()
    return float(np.max(middles)), float(drift), float(np.max(tips))


@pytest.mark.parametrize("embodiment", EMBODIMENT_NAMES)
def test_joint_maps_reproduce_our_fingertips_and_middles(embodiment: str) -> None:
    """URDF FK through the name map vs our MuJoCo FK on random joint samples: the middle links
    coincide with our middle keypoints, and each URDF fingertip link is rigidly attached to our
    fingertip body (its pad-centre site lies 8-20 mm from the link)."""
    kin = kinematics(embodiment)
    retargeter = ReferenceRetargeter(kin, method="position", hand_only=True)
    middle, drift, tip = fk_agreement(kin, retargeter)
    assert middle < 1e-3 and drift < 1e-3 and tip < 0.025, (middle, drift, tip)


def test_leap_thumb_map_by_joint_limits_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """Mapping the LEAP thumb by its limits (URDF 13 → th_mcp, 14 → th_axl) instead of by chain
    order breaks the FK agreement: the check above discriminates."""
    leap = reference.HANDS[("leap_hand", "right")]
    swapped = {**leap.joint_map, "13": "th_mcp", "14": "th_axl"}
    monkeypatch.setitem(
        reference.HANDS, ("leap_hand", "right"), dataclasses.replace(leap, joint_map=swapped)
    )
    kin = kinematics("leap_ur5e")
    middle, drift, _ = fk_agreement(
        kin, ReferenceRetargeter(kin, method="position", hand_only=True)
    )
    assert middle > 5e-3 or drift > 5e-3


@pytest.mark.parametrize("embodiment", EMBODIMENT_NAMES)
def test_position_input_of_a_hand_made_from_the_reference_is_its_fk(embodiment: str) -> None:
    """Human keypoints made from the reference's links at q (palm keypoints around our palm site
    with the hand at home, where the input frame T is taken) give ref_value = URDF FK(q)."""
    kin = kinematics(embodiment)
    retargeter = ReferenceRetargeter(kin, method="position", hand_only=True)
    robot = retargeter.retargeting.optimizer.robot
    links = retargeter.retargeting.optimizer.target_link_indices
    rng = np.random.default_rng(1)
    num_arm, home = kin.index.num_arm, scene(embodiment).home
    for _ in range(5):
        q = random_q(kin, rng)
        q_palm = np.concatenate([q[:num_arm], home[num_arm:]])
        human = human_from_robot(kin, q_palm, np.zeros(3))
        human[list(kin.spec.human_keypoint_indices)] = retargeter.link_keypoints(q) / kin.spec.alpha
        robot.compute_forward_kinematics(retargeter.to_reference(q[num_arm:]))
        fk = np.array([robot.get_link_pose(i)[:3, 3] for i in links])
        np.testing.assert_allclose(retargeter.reference_input(human), fk, atol=1e-9)


def mediapipe_operator_frame(keypoints: np.ndarray) -> np.ndarray:
    """dex-retargeting's MediaPipe wrist frame (``estimate_frame_from_hand_points``, MANO
    convention) times OPERATOR2MANO_RIGHT: its operator frame, columns x, y, z."""
    from dex_retargeting.constants import OPERATOR2MANO_RIGHT

    points = keypoints[[0, 5, 9]] - keypoints[0]
    x_vector = points[0] - points[2]
    points = points - points.mean(axis=0)
    normal = np.linalg.svd(points)[2][2]
    x = x_vector - (x_vector @ normal) * normal
    x /= np.linalg.norm(x)
    z = np.cross(x, normal)
    if z @ (points[1] - points[2]) < 0:
        normal, z = -normal, -z
    return np.stack([x, normal, z], axis=1) @ OPERATOR2MANO_RIGHT


@cache
def synthetic_demo() -> Demonstration:
    """One synthetic grasp-and-lift demonstration at 10 Hz."""
    demos = load_or_generate([OBJECT], SyntheticConfig(trajectories_per_object=1))
    return resample(demos[0], 10.0)


def test_our_operator_frame_has_dex_retargetings_convention() -> None:
    """Same axes up to the different keypoints the two frames are fitted to (no sign flips)."""
    keypoints = synthetic_demo().keypoints
    _, ours = wrist_frame(keypoints)
    theirs = np.stack([mediapipe_operator_frame(k) for k in keypoints])
    cosine = (np.einsum("tji,tji->t", ours, theirs) - 1) / 2
    angles = np.degrees(np.arccos(np.clip(cosine, -1, 1)))
    assert angles.max() < 45 and np.median(angles) < 15, (angles.max(), np.median(angles))


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("embodiment", EMBODIMENT_NAMES)
def test_ours_is_as_accurate_as_the_reference_on_identical_inputs(
    embodiment: str, method: str, record_property: pytest.RecordProperty
) -> None:
    """Hand-only, arm at home, on a synthetic stream pinned to the robot palm (pin_to_palm): our
    keypoint error is at most 2x the reference's error on its own keypoints (its URDF links)."""
    kin, home = kinematics(embodiment), scene(embodiment).home
    source = synthetic_demo()
    demo = source.with_updates(
        keypoints=pin_to_palm(source.keypoints, kin, home),
        object_pos=np.zeros_like(source.object_pos),
    )
    ours = make_retargeter(method, kin, hand_only=True)
    theirs = make_retargeter(f"dex_retargeting_{method}", kin, hand_only=True)
    assert isinstance(theirs, ReferenceRetargeter)
    ours_q = ours.retarget(demo, home).q
    theirs_q = theirs.retarget(demo, home).q
    targets = kin.spec.alpha * demo.keypoints[:, list(kin.spec.human_keypoint_indices)]
    ours_error = quality.keypoint_error(ours, ours_q, demo.keypoints, demo.object_pos).mean()
    theirs_own = np.mean(
        [
            np.linalg.norm(theirs.link_keypoints(q) - t, axis=1).mean()
            for q, t in zip(theirs_q, targets, strict=True)
        ]
    )
    theirs_sites = quality.keypoint_error(theirs, theirs_q, demo.keypoints, demo.object_pos).mean()
    errors_mm = {
        "ours": round(1e3 * float(ours_error), 1),
        "reference_own_links": round(1e3 * float(theirs_own), 1),
        "reference_our_sites": round(1e3 * float(theirs_sites), 1),
    }
    record_property("keypoint_error_mm", errors_mm)
    print(embodiment, method, errors_mm)
    assert ours_error <= 2.0 * theirs_own, errors_mm


@pytest.mark.parametrize("embodiment", EMBODIMENT_NAMES)
def test_sites_target_links_are_our_keypoint_sites(embodiment: str) -> None:
    """With ``target_links="sites"`` the reference's Position links are our keypoint sites at
    random joints (Shadow's URDF finger segments differ from the MJCF's by up to 0.2 mm)."""
    kin = kinematics(embodiment)
    retargeter = ReferenceRetargeter(kin, method="position", hand_only=True, target_links="sites")
    assert retargeter.yaml["target_link_names"][0] == "bench_keypoint_0"
    rng = np.random.default_rng(2)
    for _ in range(5):
        q = random_q(kin, rng)
        np.testing.assert_allclose(retargeter.link_keypoints(q), kin.keypoints(q), atol=3e-4)


def test_sites_target_links_are_validated() -> None:
    kin = kinematics("leap_ur5e")
    with pytest.raises(ValueError, match="target_links must be urdf or sites, got 'tips'"):
        ReferenceRetargeter(kin, method="position", target_links="tips")
    with pytest.raises(
        ValueError, match="target_links='sites' applies to position only, not vector"
    ):
        ReferenceRetargeter(kin, method="vector", target_links="sites")


@pytest.mark.parametrize("embodiment", EMBODIMENT_NAMES)
def test_our_position_is_as_accurate_as_the_reference_on_the_same_points(embodiment: str) -> None:
    """Hand-only on the pinned synthetic stream, both optimising our keypoint sites: our mean
    keypoint error is at most the reference's (its SmoothL1 loss and step regulariser against our
    squared error and hard step bound)."""
    kin, home = kinematics(embodiment), scene(embodiment).home
    source = synthetic_demo()
    demo = source.with_updates(
        keypoints=pin_to_palm(source.keypoints, kin, home),
        object_pos=np.zeros_like(source.object_pos),
    )
    ours = make_retargeter("position", kin, hand_only=True)
    theirs = make_retargeter("dex_retargeting_position", kin, hand_only=True, target_links="sites")
    errors = [
        quality.keypoint_error(r, r.retarget(demo, home).q, demo.keypoints, demo.object_pos).mean()
        for r in (ours, theirs)
    ]
    assert errors[0] <= errors[1], errors
