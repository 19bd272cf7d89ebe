"""DexH2R's two-stage reward and its reset thresholds on hand-built states."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from bench.policies.dexh2r.rewards import (
    ExpTerm,
    RewardConfig,
    RewardState,
    reset_reason,
    reward_terms,
)

CONFIG = RewardConfig()
TERMS = ("fingertips", "fingerdips", "reaching", "following", "lift", "smoothness")
COM = np.array([0.5, 0.0, 0.045])
KEYPOINTS = COM + 0.05 * np.array(
    [[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float
)


def state(**changes) -> RewardState:
    """Two fingers; every distance below is exact in binary floating point where it matters.

    tips − tip_targets: (0.045, 0, 0) and 0           → Σ‖d‖² = 0.002025
    dips − dip_targets: (0, 0.09, 0) and 0            → Σ‖d‖² = 0.0081
    tips − com: (−0.115, 0, 0) and (0.115, 0, 0)      → Σ‖d‖² = 0.02645
    object keypoint 0 − its target: (0, 0, 0.04)      → Σ‖d‖² = 0.0016
    com z − rest z = 0.045                            → lift (0.045 − 0.01)/0.07 = 0.5
    Δa^r = (0.3, 0.4)                                 → ‖Δa^r‖² = 0.25
    """
    tips = COM + np.array([[-0.115, 0.0, 0.0], [0.115, 0.0, 0.0]])
    targets = KEYPOINTS.copy()
    targets[0, 2] += 0.04
    values = {
        "step": 10,
        "switch": 10,
        "lift_step": 25,
        "tips": tips,
        "tip_targets": tips - [[0.045, 0.0, 0.0], [0.0, 0.0, 0.0]],
        "reference_tips": None,
        "dips": np.array([[0.0, 0.09, 0.0], [0.2, 0.0, 0.0]]),
        "dip_targets": np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0]]),
        "com": COM,
        "rest_z": 0.0,
        "object_keypoints": KEYPOINTS,
        "target_keypoints": targets,
        "residual_change": np.array([0.3, 0.4]),
        "object_radius": 0.1,
    }
    values.update(changes)
    return RewardState(**values)


# w·exp(−γ·Σ‖d‖²/u²) with the default table:
FINGERTIPS = 1.0 * math.exp(-0.4 * 0.002025 / 0.09**2)  # 1·e^(−0.4·0.25)
FINGERDIPS = 0.5 * math.exp(-0.4 * 0.0081 / 0.09**2)  # 0.5·e^(−0.4·1)
REACHING = 1.0 * math.exp(-0.5 * 0.02645 / 0.23**2)  # 1·e^(−0.5·0.5)
FOLLOWING = 10.0 * math.exp(-0.5 * 0.0016 / 0.08**2)  # 10·e^(−0.5·0.25)
LIFT = 10.0 * 0.5  # 10·clip((0.045 − 0 − 0.01)/(0.08 − 0.01), 0, 1)
SMOOTHNESS = 0.2 * math.exp(-5.0 * 0.25 / 1.0**2)  # 0.2·e^(−5·0.25)


def approx(value: float):
    return pytest.approx(value, rel=1e-12, abs=0.0)


def test_the_hand_numbers_are_the_closed_forms():
    assert math.isclose(FINGERTIPS, math.exp(-0.1), rel_tol=1e-12)
    assert math.isclose(FINGERDIPS, 0.5 * math.exp(-0.4), rel_tol=1e-12)
    assert math.isclose(REACHING, math.exp(-0.25), rel_tol=1e-12)
    assert math.isclose(FOLLOWING, 10.0 * math.exp(-0.125), rel_tol=1e-12)
    assert math.isclose(SMOOTHNESS, 0.2 * math.exp(-1.25), rel_tol=1e-12)


def test_exp_term_is_weight_times_exp_of_minus_decay_times_scaled_sum():
    term = ExpTerm(weight=2.0, decay=0.5, unit=0.1)
    assert term.exponent(0.02) == approx(2.0)  # 0.02 / 0.1²
    assert term(0.02) == approx(2.0 * math.exp(-1.0))
    assert term(0.0) == 2.0


def test_hand_stage_up_to_and_including_the_switch_step():
    terms = reward_terms(state(step=10, switch=10), CONFIG)
    assert list(terms) == list(TERMS)
    assert terms["fingertips"] == approx(FINGERTIPS)
    assert terms["fingerdips"] == approx(FINGERDIPS)
    assert terms["smoothness"] == approx(SMOOTHNESS)
    assert terms["reaching"] == terms["following"] == terms["lift"] == 0.0


def test_object_stage_from_the_step_after_the_switch():
    terms = reward_terms(state(step=11, switch=10), CONFIG)
    assert terms["reaching"] == approx(REACHING)
    assert terms["following"] == approx(FOLLOWING)
    assert terms["lift"] == approx(LIFT)
    assert terms["smoothness"] == approx(SMOOTHNESS)
    assert terms["fingertips"] == terms["fingerdips"] == 0.0


@pytest.mark.parametrize(("step", "switch"), [(0, 10), (9, 10), (10, 10), (-5, -5)])
def test_steps_at_or_before_the_switch_are_hand_stage(step, switch):
    terms = reward_terms(state(step=step, switch=switch), CONFIG)
    assert terms["fingertips"] > 0.0 and terms["following"] == 0.0


@pytest.mark.parametrize(("step", "switch"), [(11, 10), (40, 10), (0, -1)])
def test_steps_after_the_switch_are_object_stage(step, switch):
    terms = reward_terms(state(step=step, switch=switch), CONFIG)
    assert terms["fingertips"] == 0.0 and terms["following"] > 0.0


def test_the_sum_of_the_terms_is_the_stage_reward():
    hand = reward_terms(state(step=10), CONFIG)
    obj = reward_terms(state(step=11), CONFIG)
    assert sum(hand.values()) == approx(FINGERTIPS + FINGERDIPS + SMOOTHNESS)
    assert sum(obj.values()) == approx(REACHING + FOLLOWING + LIFT + SMOOTHNESS)


def test_without_dense_rewards_only_following_and_lift_remain():
    sparse = replace(CONFIG, dense=False)
    hand = reward_terms(state(step=10), sparse)
    assert hand == dict.fromkeys(TERMS, 0.0)
    obj = reward_terms(state(step=11), sparse)
    assert obj["following"] == approx(FOLLOWING)
    assert obj["lift"] == approx(LIFT)
    for name in ("fingertips", "fingerdips", "reaching", "smoothness"):
        assert obj[name] == 0.0


@pytest.mark.parametrize(
    ("height", "lift"),
    [
        (-0.02, 0.0),  # below the rest height: clipped at 0
        (0.0, 0.0),
        (0.01, 0.0),  # lift_low
        (0.0275, 2.5),  # 10·(0.0175/0.07)
        (0.045, 5.0),  # 10·(0.035/0.07)
        (0.0625, 7.5),  # 10·(0.0525/0.07)
        (0.08, 10.0),  # lift_high
        (0.3, 10.0),  # above: clipped at 1
    ],
)
def test_lift_is_linear_between_low_and_high_and_clipped(height, lift):
    s = state(step=11, com=np.array([0.5, 0.0, 0.2 + height]), rest_z=0.2)
    assert reward_terms(s, CONFIG)["lift"] == pytest.approx(lift, abs=1e-12)


def test_lift_uses_the_configured_thresholds_and_weight():
    config = replace(CONFIG, lift_weight=4.0, lift_low=0.02, lift_high=0.04)
    s = state(step=11, com=np.array([0.5, 0.0, 0.03]), rest_z=0.0)
    assert reward_terms(s, config)["lift"] == pytest.approx(2.0, abs=1e-12)  # 4·(0.01/0.02)


EPS = 1e-9
"""How far past (or short of) a threshold the reset states below are."""


def calm(**changes) -> RewardState:
    """A state that crosses no threshold: tips on the human's, on the object's surface, object on track."""
    tips = COM + np.array([[-0.07, 0.0, 0.0], [0.07, 0.0, 0.0]])  # 0.1 from the COM = the radius
    values = {
        "tips": tips,
        "tip_targets": tips.copy(),
        "reference_tips": tips.copy(),
        "object_keypoints": KEYPOINTS,
        "target_keypoints": KEYPOINTS.copy(),
        "residual_change": np.zeros(2),
        "object_radius": 0.1,
    }
    values.update(changes)
    return state(**values)


@pytest.mark.parametrize("step", [0, 10, 11, 25, 40])
def test_a_calm_state_resets_nowhere(step):
    assert reset_reason(calm(step=step), CONFIG) is None


def fingertip_state(offset: float, **changes) -> RewardState:
    """Hand stage; the human's tips 0.05 from the primitive's and ``0.05 + offset`` from ours."""
    targets = COM + np.array([[-0.1, 0.0, 0.0], [0.1, 0.0, 0.0]])
    reference = targets + np.array([[0.0, 0.05, 0.0], [0.0, 0.05, 0.0]])
    tips = targets + np.array([[0.0, 0.05 + offset, 0.0], [0.0, 0.05 + offset, 0.0]])
    values = {"step": 5, "tips": tips, "tip_targets": targets, "reference_tips": reference}
    return calm(**{**values, **changes})


def test_fingertips_reset_past_the_primitive_error_plus_the_threshold():
    # mean tip error − mean primitive error = (0.05 + 0.1 ± ε) − 0.05 vs the threshold 0.1
    assert reset_reason(fingertip_state(0.1 + EPS), CONFIG) == "fingertips"
    assert reset_reason(fingertip_state(0.1 - EPS), CONFIG) is None


def test_no_fingertip_reset_without_reference_tips():
    assert reset_reason(fingertip_state(0.5, reference_tips=None), CONFIG) is None


def test_no_fingertip_reset_in_the_object_stage():
    s = fingertip_state(0.5)
    assert reset_reason(replace(s, step=s.switch + 1), CONFIG) is None


def test_fingertip_reset_at_the_switch_step():
    s = fingertip_state(0.5)
    assert reset_reason(replace(s, step=s.switch), CONFIG) == "fingertips"


@pytest.mark.parametrize("step", [5, 11, 30])
def test_smoothness_resets_above_the_threshold_at_any_step(step):
    # ‖Δa^r‖ = ‖(0.3, 0.4)‖·(1 ± 2ε) = 0.5(1 ± 2ε) vs the threshold 0.5
    above = calm(step=step, residual_change=np.array([0.3, 0.4]) * (1 + 2 * EPS))
    below = calm(step=step, residual_change=np.array([0.3, 0.4]) * (1 - 2 * EPS))
    assert reset_reason(above, CONFIG) == "smoothness"
    assert reset_reason(below, CONFIG) is None


def reaching_state(gap: float, step: int = 25) -> RewardState:
    """Tips ``radius + gap`` from the COM along ∓x."""
    distance = 0.1 + gap
    tips = COM + np.array([[-distance, 0.0, 0.0], [distance, 0.0, 0.0]])
    return calm(step=step, tips=tips, tip_targets=tips.copy(), reference_tips=tips.copy())


def test_reaching_resets_from_the_lift_frame_when_the_tips_leave_the_surface():
    # mean ‖p − com‖ − radius = 0.17 ± ε vs the threshold 0.17
    assert reset_reason(reaching_state(0.17 + EPS), CONFIG) == "reaching"
    assert reset_reason(reaching_state(0.17 - EPS), CONFIG) is None


def test_no_reaching_reset_before_the_lift_frame():
    assert reset_reason(reaching_state(0.5, step=24), CONFIG) is None
    assert reset_reason(reaching_state(0.5, step=25), CONFIG) == "reaching"


def following_state(scale: float, step: int = 25) -> RewardState:
    """Keypoint 0 ``0.08·scale`` off its target: Σ‖(ô − o)/u_follow‖² = scale²."""
    targets = KEYPOINTS.copy()
    targets[0, 2] += 0.08 * scale
    return calm(step=step, target_keypoints=targets)


def test_following_resets_from_the_lift_frame_when_the_object_leaves_its_track():
    # Σ‖(ô − o)/0.08‖² = 34·(1 ± ε)² vs the threshold 34
    assert reset_reason(following_state(math.sqrt(34) * (1 + 1e-6)), CONFIG) == "following"
    assert reset_reason(following_state(math.sqrt(34) * (1 - 1e-6)), CONFIG) is None


def test_no_following_reset_before_the_lift_frame():
    assert reset_reason(following_state(10.0, step=24), CONFIG) is None
    assert reset_reason(following_state(10.0, step=25), CONFIG) == "following"


def test_thresholds_come_from_the_config():
    config = replace(CONFIG, reaching=replace(CONFIG.reaching, threshold=0.25))
    assert reset_reason(reaching_state(0.2), CONFIG) == "reaching"
    assert reset_reason(reaching_state(0.2), config) is None
    unbounded = replace(CONFIG, reaching=replace(CONFIG.reaching, threshold=None))
    assert reset_reason(reaching_state(5.0), unbounded) is None
