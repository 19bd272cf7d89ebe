"""The optimisation retargeters' options: the pull toward q_{t−1}, the output low-pass filter,
finger self-collision rows, and the target-quality measures stored with every episode."""

from __future__ import annotations

from functools import cache

import numpy as np
import pytest

from bench.retargeters import make_retargeter
from bench.retargeters.base import RetargeterConfig
from bench.retargeters.collision import FingerCollisionAvoidance, finger_penetration
from bench.retargeters.dexpilot import DexPilotConfig
from bench.retargeters.position import PositionConfig, pull_weight
from bench.retargeters.qp import GaussNewtonConfig
from bench.retargeters.quality import target_quality

from . import (
    human_from_robot,
    human_trajectory,
    kinematics,
    object_position,
    scene,
    smooth_joint_trajectory,
)

EMBODIMENT = "leap_ur5e"


def roughness(q: np.ndarray, num_arm: int) -> float:
    return float(np.abs(np.diff(q[:, num_arm:], n=2, axis=0)).mean())


def jittered(embodiment: str, frames: int, sigma: float = 0.004) -> np.ndarray:
    q = smooth_joint_trajectory(embodiment, frames, move_arm=False)
    human = human_trajectory(embodiment, q)
    return human + np.random.default_rng(0).normal(0.0, sigma, human.shape)


def run(name: str, stream: np.ndarray, **options) -> np.ndarray:
    retargeter = make_retargeter(name, kinematics(EMBODIMENT), hand_only=True, **options)
    retargeter.reset(scene(EMBODIMENT).home)
    return np.array([retargeter.step(h, object_position(EMBODIMENT))[0] for h in stream])


def test_the_pull_toward_the_previous_solution_smooths_a_jittery_stream() -> None:
    stream, num_arm = jittered(EMBODIMENT, 40), kinematics(EMBODIMENT).index.num_arm
    plain = roughness(run("position", stream, norm_delta=0.0), num_arm)
    pulled = roughness(run("position", stream, norm_delta=1e-2), num_arm)
    assert pulled < 0.5 * plain, (plain, pulled)


def test_the_low_pass_filter_blends_the_solution_with_the_previous_output() -> None:
    stream = jittered(EMBODIMENT, 6)
    kin, o, home = kinematics(EMBODIMENT), object_position(EMBODIMENT), scene(EMBODIMENT).home
    filtered = make_retargeter("vector", kin, hand_only=True, low_pass_alpha=0.3)
    filtered.reset(home)
    for h in stream:
        previous = filtered.q_prev.copy()
        raw = filtered.solve(h, o)  # the optimiser's answer from the same warm start
        q, _ = filtered.step(h, o)
        np.testing.assert_allclose(
            q, np.clip(0.3 * raw + 0.7 * previous, kin.index.lower, kin.index.upper), atol=1e-12
        )


def test_option_values_are_validated() -> None:
    with pytest.raises(ValueError, match=r"low_pass_alpha must be in \(0, 1\] or null, got 0.0"):
        RetargeterConfig(low_pass_alpha=0.0)
    with pytest.raises(ValueError, match="collision_margin"):
        GaussNewtonConfig(collision_margin=0.03, collision_detection=0.02)
    with pytest.raises(ValueError, match=r"norm_delta must be >= 0, got -1\.0"):
        PositionConfig(norm_delta=-1.0)
    with pytest.raises(ValueError, match=r"energy_tolerance must be >= 0, got -1e-05"):
        GaussNewtonConfig(energy_tolerance=-1e-5)
    with pytest.raises(ValueError, match="DexPilot matches fingertip vectors only"):
        DexPilotConfig(middles=True)


def test_positions_pull_is_dex_retargetings_weight_in_this_objectives_units() -> None:
    """μ = 3Nβ · norm_delta: 4e-3 becomes 1.92e-3 for LEAP's 8 keypoints (0.5 e² here against
    the reference's mean of ½e²/β over 24 coordinates)."""
    assert pull_weight(4e-3, 8) == pytest.approx(1.92e-3)
    assert pull_weight(4e-3, 10) == pytest.approx(2.4e-3)
    retargeter = make_retargeter("position", kinematics(EMBODIMENT))
    assert retargeter.pull == pytest.approx(pull_weight(4e-3, 8))


def test_the_energy_tolerance_stops_a_frame_once_a_step_gains_less() -> None:
    """With a huge energy tolerance every frame takes one Gauss-Newton step; at 0, three."""
    stream = jittered(EMBODIMENT, 5)
    kin, o, home = kinematics(EMBODIMENT), object_position(EMBODIMENT), scene(EMBODIMENT).home
    counts = {}
    for tolerance in (0.0, 1e3):
        retargeter = make_retargeter(
            "vector", kin, hand_only=True, energy_tolerance=tolerance, tolerance=0.0
        )
        calls: list[int] = []
        jacobians = retargeter.vector_jacobians
        retargeter.vector_jacobians = lambda c=calls, j=jacobians: c.append(1) or j()
        retargeter.reset(home)
        for h in stream:
            retargeter.step(h, o)
        counts[tolerance] = len(calls)
    assert counts == {0.0: 3 * len(stream), 1e3: len(stream)}


@cache
def penetrating_pose() -> np.ndarray:
    """A LEAP hand pose whose fingers overlap by more than 5 mm (a seeded search within limits)."""
    kin, home = kinematics(EMBODIMENT), scene(EMBODIMENT).home
    rng = np.random.default_rng(1)
    lower, upper = kin.index.lower, kin.index.upper
    for _ in range(400):
        q = home.copy()
        hand = slice(kin.index.num_arm, None)
        q[hand] = rng.uniform(lower[hand], upper[hand])
        if finger_penetration(kin.model, kin.index, q[None])[0] > 0.005:
            return q
    raise AssertionError("no penetrating pose found")


@pytest.mark.parametrize("name", ["position", "vector"])
def test_self_collision_rows_keep_the_fingers_apart(name: str) -> None:
    """Retargeting a hand made from an overlapping robot pose: off, the fingers overlap as
    asked; on, they stay within 1 mm of touching."""
    kin, o = kinematics(EMBODIMENT), object_position(EMBODIMENT)
    human = human_from_robot(kin, penetrating_pose(), o)
    stream = np.repeat(human[None], 12, axis=0)
    depth = {
        on: finger_penetration(kin.model, kin.index, run(name, stream, self_collision=on)[-1:])[0]
        for on in (False, True)
    }
    assert depth[False] > 0.002 and depth[True] < 0.001, depth


def test_collision_rows_are_only_for_near_pairs() -> None:
    kin = kinematics(EMBODIMENT)
    avoidance = FingerCollisionAvoidance(kin)
    hand = slice(kin.index.num_arm, None)
    G, h = avoidance.rows(penetrating_pose(), hand)
    assert len(G) == len(h) > 0 and G.shape[1] == len(kin.index.lower[hand])
    assert (h < 0).any()  # an overlapping pair must be pushed apart
    G_home, _ = avoidance.rows(scene(EMBODIMENT).home, hand)
    assert len(G_home) < len(G)


def test_target_quality_counts_penetration_limits_and_roughness() -> None:
    kin = kinematics(EMBODIMENT)
    home, bad = scene(EMBODIMENT).home, penetrating_pose()
    outside = home.copy()
    outside[-1] = kin.index.upper[-1] + 0.1
    targets = np.array([home, bad, home, outside])
    quality = target_quality(kin.model, kin.index, targets)
    assert quality.penetration_steps == 1
    assert quality.max_penetration == pytest.approx(
        finger_penetration(kin.model, kin.index, bad[None])[0]
    )
    assert quality.limit_violations == 1
    assert quality.roughness == pytest.approx(roughness(targets, kin.index.num_arm))
    still = target_quality(kin.model, kin.index, np.array([home, home, home]))
    assert (still.penetration_steps, still.limit_violations, still.roughness) == (0, 0, 0.0)


def test_self_collision_stops_dexpilots_pinch_at_the_margin() -> None:
    """DexPilot asks pinching fingertips to meet (η₁ = 0.1 mm); with the rows they stop short."""
    from .test_vector_dexpilot import pinching_human

    kin = kinematics(EMBODIMENT)
    stream = np.repeat(pinching_human(EMBODIMENT)[None], 15, axis=0)
    depth = {
        on: finger_penetration(kin.model, kin.index, run("dexpilot", stream, self_collision=on))
        for on in (False, True)
    }
    assert depth[False].max() > 0.01 and depth[True].max() < 0.001, depth
