"""RobotKinematics: keypoints and Jacobians at a new q match a from-scratch MuJoCo evaluation.

``set_q`` runs ``mj_kinematics`` only (none for the q the data holds) and the Jacobians run
``mj_comPos`` on demand, so the check moves q several times, reads keypoints at some q without
asking for Jacobians, and compares every Jacobian with one computed on a fresh MjData.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from bench.embodiments import EMBODIMENTS

from . import kinematics, scene


def fresh_evaluation(kin, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Keypoints (N, 3), keypoint Jacobians (N, 3, n) and the palm's (3, n) on a new MjData."""
    data = mujoco.MjData(kin.model)
    data.qpos[kin.index.qpos_adr] = q
    mujoco.mj_kinematics(kin.model, data)
    mujoco.mj_comPos(kin.model, data)
    jac = np.zeros((3, kin.model.nv))
    jacobians = []
    for site in [*kin.index.keypoint_sites, kin.index.palm_site]:
        mujoco.mj_jacSite(kin.model, data, jac, None, int(site))
        jacobians.append(jac[:, kin.index.dof_adr].copy())
    return data.site_xpos[kin.index.keypoint_sites].copy(), np.array(jacobians[:-1]), jacobians[-1]


@pytest.mark.parametrize("embodiment", EMBODIMENTS.names())
def test_jacobians_follow_the_latest_q(embodiment: str) -> None:
    kin = kinematics(embodiment)
    rng = np.random.default_rng(0)
    home = scene(embodiment).home
    poses = [
        np.clip(home + rng.normal(0, 0.2, home.shape), kin.index.lower, kin.index.upper)
        for _ in range(4)
    ]
    for skipped, q in zip(poses[::2], poses[1::2], strict=True):
        kin.keypoints(skipped)  # a line-search trial: no Jacobian asked for at this q
        points = kin.keypoints(q)
        expected_points, expected_jacobians, expected_palm = fresh_evaluation(kin, q)
        np.testing.assert_array_equal(points, expected_points)
        np.testing.assert_array_equal(kin.keypoint_jacobians(), expected_jacobians)
        np.testing.assert_array_equal(kin.site_jacobians([kin.index.palm_site])[0], expected_palm)
        kin.set_q(skipped)
        np.testing.assert_array_equal(
            kin.site_jacobians([kin.index.palm_site])[0], fresh_evaluation(kin, skipped)[2]
        )


def test_setting_the_held_q_reruns_no_kinematics(monkeypatch: pytest.MonkeyPatch) -> None:
    kin = kinematics("leap_ur5e")
    calls = []
    real = mujoco.mj_kinematics
    monkeypatch.setattr(mujoco, "mj_kinematics", lambda m, d: calls.append(1) or real(m, d))
    q = scene("leap_ur5e").home.copy()
    q[-1] += 0.1  # a q the data does not hold yet
    first = kin.keypoints(q)
    kin.keypoint_jacobians()
    np.testing.assert_array_equal(kin.keypoints(q.copy()), first)
    assert len(calls) == 1
    q[-1] += 0.1  # the same array, changed in place: a new q
    moved = kin.keypoints(q)
    assert len(calls) == 2
    np.testing.assert_array_equal(moved, fresh_evaluation(kin, q)[0])


@pytest.mark.parametrize("embodiment", EMBODIMENTS.names())
def test_the_palm_moves_with_the_hand_joints_only_where_they_are_its_ancestors(
    embodiment: str,
) -> None:
    """Vector and DexPilot skip the origin's Jacobian where the hand joints cannot move the palm:
    it must then be exactly zero, and on Shadow, either hand (wrist joints in the hand), it must not be."""
    kin = kinematics(embodiment)
    kin.correspondence  # noqa: B018 (loads the calibration)
    hand = slice(kin.index.num_arm, None)
    kin.set_q(scene(embodiment).home)
    origin = kin.correspondence_jacobian(hand)
    assert kin.palm_moves_with(hand) == embodiment.startswith("shadow_ur10e")
    assert kin.palm_moves_with(hand) == bool(np.any(origin != 0.0))
    assert kin.palm_moves_with(slice(0, kin.index.num_arm))
