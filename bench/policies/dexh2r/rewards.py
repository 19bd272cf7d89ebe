"""DexH2R's two-stage reward (paper Eq. 8-10 and its reward table), as plain functions.

Before the switching step t₀ (``switching_step`` control steps before the demonstration's
lift frame) the hand follows the human; after it the object follows its trajectory:

    r_t = r^hand_t + r^smooth_t                    if t ≤ t₀
    r_t = r^reach_t + r^follow_t + r^lift_t + r^smooth_t   if t > t₀

    r^hand   = w_tip·exp(−γ_tip Σ_m ‖(ĥ^m_t − p^m_t)/u_tip‖²) + w_dip·exp(−γ_dip Σ_m ‖(ĥ^m_t − p^m_t)/u_dip‖²)
    r^reach  = w_reach·exp(−γ_reach Σ_m ‖(p^m_t − o_{p,t})/u_reach‖²)     (fingertips m)
    r^follow = w_follow·exp(−γ_follow Σ_i ‖(ô^i_t − o^i_t)/u_follow‖²)    (six object keypoints i)
    r^lift   = w_lift·clip((z_t − z_0 − l_lo)/(l_hi − l_lo), 0, 1)
    r^smooth = w_smooth·exp(−γ_smooth ‖Δa^r_t‖²)                        (residual change, rad)

The paper gives weights and decay coefficients but not the length unit u of its squared
distances; it sets each decay "so the exponential term is between e^−2 and e^−1 in the first
episode" and each reset threshold so "about half of the environments terminate in the first
episode". The default hand and reaching units put the median decay·exponent of zero-residual
(Position-only) LEAP episodes, a fresh policy's first episodes, inside that band
(``python benchmarks/reward_scales.py`` prints it). The paper's reset thresholds (fingertip
0.1, reaching 0.07, following 1.0) are in its unknown units; the reaching and following
thresholds here follow its rule instead: each is the median over zero-residual LEAP episodes,
run without resets, of the episode's largest value, so about half of them cross it (the same
script; with the paper's 0.07 and 1.0, 85 % and 100 % of episodes reset, nearly all at the
lift frame, before a grasp can happen). The fingertip threshold keeps the paper's 0.1 m: it is
measured against the primitive replayed alone, which a zero residual reproduces. ``dense`` false (the no-dense-reward ablation) keeps only the following and lift
terms.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True, kw_only=True)
class ExpTerm:
    """A term w·exp(−γ·Σ‖d/u‖²) of distances d in metres (rad for smoothness), with a reset threshold.

    Attributes:
        weight, decay: w and γ of the paper's table.
        unit: u, the length unit of the exponent (m).
        threshold: Reset threshold (its meaning per term in :class:`RewardConfig`); None: none.
    """

    weight: float
    decay: float
    unit: float = 1.0
    threshold: float | None = None

    def exponent(self, sum_of_squares: float) -> float:
        """x = Σ‖d/u‖² from Σ‖d‖²."""
        return sum_of_squares / self.unit**2

    def __call__(self, sum_of_squares: float) -> float:
        return float(self.weight * np.exp(-self.decay * self.exponent(sum_of_squares)))


@dataclass(frozen=True, kw_only=True)
class RewardConfig:
    """Weights, decays and reset thresholds of the paper's reward table.

    Attributes:
        fingertips: Hand stage, fingertips; resets when the mean fingertip distance to the
            human's scaled fingertips exceeds that of the primitive replayed alone by more than
            the threshold (m): the robot starts at home, far from the human's first frame, and
            its servos lag the primitive on the approach.
        fingerdips: Hand stage, finger middles (no reset: "not a hard constraint").
        smoothness: Change of the residual action; resets above the threshold (rad).
        reaching: Object stage, fingertips to the object's centre of mass; from the lift frame
            on, resets when the mean fingertip distance to the object's surface (centre
            distance minus the object's mean radius) exceeds the threshold (m).
        following: Object stage, object keypoints to the demonstrated ones; from the lift
            frame on, resets when Σ_i ‖(ô^i − o^i)/u_follow‖² exceeds the threshold.
        lift_weight, lift_low, lift_high: The linear lift-up term and its two thresholds (m).
        dense: False keeps only following and lift (the no-dense-reward ablation).
    """

    fingertips: ExpTerm = field(
        default_factory=lambda: ExpTerm(weight=1.0, decay=0.4, unit=0.09, threshold=0.1)
    )
    fingerdips: ExpTerm = field(default_factory=lambda: ExpTerm(weight=0.5, decay=0.4, unit=0.09))
    smoothness: ExpTerm = field(
        default_factory=lambda: ExpTerm(weight=0.2, decay=5.0, unit=1.0, threshold=0.5)
    )
    reaching: ExpTerm = field(
        default_factory=lambda: ExpTerm(weight=1.0, decay=0.5, unit=0.23, threshold=0.17)
    )
    following: ExpTerm = field(
        default_factory=lambda: ExpTerm(weight=10.0, decay=0.5, unit=0.08, threshold=34.0)
    )
    lift_weight: float = 10.0
    lift_low: float = 0.01
    lift_high: float = 0.08
    dense: bool = True


@dataclass(frozen=True)
class RewardState:
    """What the reward of one step reads (table frame, metres).

    Attributes:
        step: Control step t; switch: t₀; lift_step: the demonstration's lift frame.
        tips, tip_targets: (F, 3) robot fingertips and the human's scaled fingertips.
        reference_tips: (F, 3) fingertips of the primitive replayed alone at this step, or None
            (no fingertip reset).
        dips, dip_targets: (F, 3) robot finger middles and the human's.
        com, rest_z: Object centre of mass (3,) and its height at rest.
        object_keypoints, target_keypoints: (6, 3) object keypoints and the demonstrated ones.
        residual_change: (n,) Δa^r_t in joint units.
        object_radius: Mean distance of the object's surface from its centre of mass.
    """

    step: int
    switch: int
    lift_step: int
    tips: np.ndarray
    tip_targets: np.ndarray
    reference_tips: np.ndarray | None
    dips: np.ndarray
    dip_targets: np.ndarray
    com: np.ndarray
    rest_z: float
    object_keypoints: np.ndarray
    target_keypoints: np.ndarray
    residual_change: np.ndarray
    object_radius: float


def sum_of_squares(a: np.ndarray, b: np.ndarray) -> float:
    """Σ_k ‖a_k − b_k‖²."""
    return float(np.sum(np.square(np.asarray(a) - np.asarray(b))))


def hand_terms(s: RewardState, c: RewardConfig) -> dict[str, float]:
    """r^hand split into its fingertip and fingerdip terms."""
    return {
        "fingertips": c.fingertips(sum_of_squares(s.tips, s.tip_targets)),
        "fingerdips": c.fingerdips(sum_of_squares(s.dips, s.dip_targets)),
    }


def reaching_term(s: RewardState, c: RewardConfig) -> float:
    """r^reach: fingertips to the object's centre of mass."""
    return c.reaching(sum_of_squares(s.tips, s.com[None, :]))


def following_term(s: RewardState, c: RewardConfig) -> float:
    """r^follow: object keypoints to the demonstrated ones."""
    return c.following(sum_of_squares(s.object_keypoints, s.target_keypoints))


def lift_term(s: RewardState, c: RewardConfig) -> float:
    """r^lift, linear in the lift between ``lift_low`` and ``lift_high``."""
    lift = (s.com[2] - s.rest_z - c.lift_low) / (c.lift_high - c.lift_low)
    return float(c.lift_weight * np.clip(lift, 0.0, 1.0))


def smoothness_term(s: RewardState, c: RewardConfig) -> float:
    """r^smooth on the change of the residual action."""
    return c.smoothness(float(np.sum(np.square(s.residual_change))))


def reward_terms(s: RewardState, c: RewardConfig) -> dict[str, float]:
    """Every term of step ``s.step`` (the other stage's terms are 0); their sum is r_t."""
    terms = dict.fromkeys(
        ("fingertips", "fingerdips", "reaching", "following", "lift", "smoothness"), 0.0
    )
    if s.step <= s.switch:
        if c.dense:
            terms.update(hand_terms(s, c))
    else:
        terms["following"] = following_term(s, c)
        terms["lift"] = lift_term(s, c)
        if c.dense:
            terms["reaching"] = reaching_term(s, c)
    if c.dense:
        terms["smoothness"] = smoothness_term(s, c)
    return terms


def reset_reason(s: RewardState, c: RewardConfig) -> str | None:
    """The reset threshold step ``s`` crosses (a term's name), or None.

    Hand stage: mean fingertip distance to the human's exceeds the replayed primitive's by more than
    ``fingertips.threshold``. Always: ‖Δa^r‖ >
    ``smoothness.threshold``. From the lift frame on: fingertips too far from the object's
    surface (``reaching``) or the object too far from its trajectory (``following``).
    """
    tips_limit = c.fingertips.threshold
    if s.step <= s.switch and s.reference_tips is not None and tips_limit is not None:
        tip_error = float(np.linalg.norm(s.tips - s.tip_targets, axis=1).mean())
        reference_error = float(np.linalg.norm(s.reference_tips - s.tip_targets, axis=1).mean())
        if tip_error - reference_error > tips_limit:
            return "fingertips"
    smooth_limit = c.smoothness.threshold
    if smooth_limit is not None and np.linalg.norm(s.residual_change) > smooth_limit:
        return "smoothness"
    if s.step >= s.lift_step:
        gap = float(np.linalg.norm(s.tips - s.com, axis=1).mean()) - s.object_radius
        if c.reaching.threshold is not None and gap > c.reaching.threshold:
            return "reaching"
        following = c.following.exponent(sum_of_squares(s.object_keypoints, s.target_keypoints))
        if c.following.threshold is not None and following > c.following.threshold:
            return "following"
    return None
