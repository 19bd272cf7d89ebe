"""Vector and DexPilot: the vector layout, DexPilot's projection state machine, convergence."""

from __future__ import annotations

import numpy as np
import pytest

from bench.embodiments import EMBODIMENTS
from bench.retargeters import make_retargeter
from bench.retargeters.dexpilot import DexPilotRetargeter, PairProjection
from bench.retargeters.vector import VectorRetargeter, smooth_l1, smooth_l1_weights

from . import (
    human_from_robot,
    human_trajectory,
    kinematics,
    object_position,
    scene,
    smooth_joint_trajectory,
)


def test_smooth_l1_and_its_irls_weights() -> None:
    e = np.array([0.0, 0.01, 0.02, 0.05])
    np.testing.assert_allclose(smooth_l1(e, 0.02), [0.0, 0.0025, 0.01, 0.04])
    np.testing.assert_allclose(smooth_l1_weights(e, 0.02), [50.0, 50.0, 50.0, 20.0])
    # ρ'(e) = ω(e)·e, checked against a finite difference of ρ
    h = 1e-7
    np.testing.assert_allclose(
        (smooth_l1(e + h, 0.02) - smooth_l1(e, 0.02)) / h, smooth_l1_weights(e, 0.02) * e, atol=1e-5
    )


def test_dexpilot_vector_layout_matches_the_reference() -> None:
    """dex-retargeting's generate_link_indices: pairs (thumb first), then palm → tips."""
    origins, tasks = DexPilotRetargeter.link_pairs(4)
    assert origins.tolist() == [2, 3, 4, 3, 4, 4, 0, 0, 0, 0]
    assert tasks.tolist() == [1, 1, 1, 2, 2, 3, 1, 2, 3, 4]
    origins, tasks = DexPilotRetargeter.link_pairs(5)
    assert len(tasks) == 15 and origins[:4].tolist() == [2, 3, 4, 5] and set(tasks[:4]) == {1}
    origins, tasks = VectorRetargeter.link_pairs(5)
    assert origins.tolist() == [0] * 5 and tasks.tolist() == [1, 2, 3, 4, 5]


def test_projection_hysteresis_of_thumb_pairs() -> None:
    projection = PairProjection(4, project_dist=0.03, escape_dist=0.05)
    far = 0.1
    d = np.full(6, far)

    def s1_after(first: float) -> bool:
        d[0] = first
        return bool(projection.update(d)[0])

    assert not s1_after(0.04)  # between the thresholds: stays unprojected
    assert s1_after(0.02)  # closer than 0.03: projects
    assert s1_after(0.04)  # between: stays projected
    assert s1_after(0.049)
    assert not s1_after(0.06)  # beyond 0.05: released
    assert not s1_after(0.04)
    projection.update(np.array([0.02, far, far, far, far, far]))
    projection.reset()
    assert not projection.projected.any()


def test_projection_of_finger_pairs_needs_both_thumb_pairs_and_closeness() -> None:
    projection = PairProjection(4, project_dist=0.03, escape_dist=0.05)
    # S1: thumb-index, thumb-middle, thumb-ring; S2: index-middle, index-ring, middle-ring
    state = projection.update(np.array([0.02, 0.02, 0.1, 0.02, 0.02, 0.02]))
    assert state.tolist() == [True, True, False, True, False, False]
    state = projection.update(np.array([0.04, 0.04, 0.1, 0.035, 0.02, 0.02]))
    assert state.tolist() == [True, True, False, False, False, False]  # S2 needs d <= 0.03
    state = projection.update(np.array([0.06, 0.04, 0.1, 0.02, 0.02, 0.02]))
    assert state.tolist() == [False, True, False, False, False, False]


@pytest.mark.parametrize("embodiment", EMBODIMENTS.names())
def test_dexpilot_weights_and_projected_references(embodiment: str) -> None:
    kin = kinematics(embodiment)
    retargeter = DexPilotRetargeter(kin, hand_only=True)
    retargeter.reset(scene(embodiment).home)
    human = pinching_human(embodiment)
    targets, weights = retargeter.reference(human)
    fingers = kin.spec.num_fingers
    pairs = fingers * (fingers - 1) // 2
    assert len(weights) == pairs + fingers
    assert weights[0] == 200.0 and np.all(weights[1:pairs] == 1.0)
    assert np.all(weights[pairs:] == pairs + fingers)  # 10 for four fingers, 15 for five
    thumb_index = human[kin.spec.fingers[0].human_tip] - human[kin.spec.fingers[1].human_tip]
    np.testing.assert_allclose(
        targets[0], 1e-4 * thumb_index / (np.linalg.norm(thumb_index) + 1e-6)
    )
    np.testing.assert_allclose(targets[1:], kin.spec.alpha * retargeter.human_vectors(human)[1:])


def pinching_human(embodiment: str) -> np.ndarray:
    """The home hand with thumb and index fingertips moved to 2 cm apart (human scale)."""
    kin, o = kinematics(embodiment), object_position(embodiment)
    human = human_from_robot(kin, scene(embodiment).home, o)
    thumb, index = kin.spec.fingers[0].human_tip, kin.spec.fingers[1].human_tip
    middle = (human[thumb] + human[index]) / 2
    direction = (human[index] - human[thumb]) / np.linalg.norm(human[index] - human[thumb])
    human[thumb], human[index] = middle - 0.01 * direction, middle + 0.01 * direction
    return human


@pytest.mark.parametrize("embodiment", EMBODIMENTS.names())
def test_dexpilot_pinch_closes_the_robot_fingers(embodiment: str) -> None:
    """A 2 cm human pinch is projected: the robot tips meet, where Vector keeps them α·2 cm apart."""
    kin, o = kinematics(embodiment), object_position(embodiment)
    human = pinching_human(embodiment)
    gaps = {}
    for name in ("vector", "dexpilot"):
        retargeter = make_retargeter(name, kin, hand_only=True)
        retargeter.reset(scene(embodiment).home)
        for _ in range(15):
            q, _ = retargeter.step(human, o)
        tips = kin.keypoints(q)
        gaps[name] = np.linalg.norm(tips[0] - tips[1])
    assert gaps["dexpilot"] < 0.01 < gaps["vector"], gaps


def weighted_vector_error(retargeter: VectorRetargeter, q: np.ndarray, human: np.ndarray) -> float:
    targets, weights = retargeter.reference(human)
    errors = np.linalg.norm(retargeter.robot_vectors(q) - targets, axis=1)
    return float(weights @ errors / weights.sum())


@pytest.mark.parametrize("embodiment", EMBODIMENTS.names())
@pytest.mark.parametrize("name", ["vector", "dexpilot"])
def test_hand_only_subproblem_reduces_the_vector_error(name: str, embodiment: str) -> None:
    kin, o = kinematics(embodiment), object_position(embodiment)
    home = scene(embodiment).home
    q_true = smooth_joint_trajectory(embodiment, 8, move_arm=False)[-1]
    human = human_from_robot(kin, q_true, o)
    retargeter = make_retargeter(name, kin, hand_only=True)
    retargeter.reset(home)
    initial = weighted_vector_error(retargeter, home, human)
    for _ in range(10):
        q, _ = retargeter.step(human, o)
    final = weighted_vector_error(retargeter, q, human)
    np.testing.assert_array_equal(q[: kin.index.num_arm], home[: kin.index.num_arm])
    assert final < 0.2 * initial and final < 5e-3, (initial, final)


@pytest.mark.parametrize("embodiment", EMBODIMENTS.names())
@pytest.mark.parametrize("name", ["vector", "dexpilot"])
def test_wrist_tracking_follows_an_exact_trajectory(name: str, embodiment: str) -> None:
    """With the arm from the wrist tracker, palm and vectors follow a moving robot-made hand."""
    kin, o = kinematics(embodiment), object_position(embodiment)
    q_true = smooth_joint_trajectory(embodiment, 15, move_arm=True)
    retargeter = make_retargeter(name, kin)
    retargeter.reset(scene(embodiment).home)
    palm_errors, vector_errors = [], []
    for q_t, human in zip(q_true, human_trajectory(embodiment, q_true), strict=True):
        q, _ = retargeter.step(human, o)
        palm_errors.append(np.linalg.norm(kin.palm_pose(q)[0] - kin.palm_pose(q_t)[0]))
        vector_errors.append(weighted_vector_error(retargeter, q, human))
    assert max(palm_errors[5:]) < 0.01, np.round(palm_errors, 4)
    assert max(vector_errors[5:]) < 0.01, np.round(vector_errors, 4)
