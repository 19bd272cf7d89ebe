"""ViViDex-SP's object-imitation reward (ViViDex ``ObjectMimic``), as plain functions.

After the pre-grasp frame P the reward of a step is, **only if some robot geom touches the
object** (0 otherwise):

    r = w_c·#fingers in contact
      + w_o·exp(−γ_o·(‖c − ĉ‖ + β·θ/π))
      + w_l·1[ĉ_z ≥ ĉ_{0,z} + l ∧ c_z ≥ c_{0,z} + l]
      + w_t·exp(−γ_t·mean_m ‖x_m − x̂_m‖)·1[‖c − ĉ‖ < g]

with c, ĉ the object's and the demonstration's centre of mass, θ the geodesic angle between
their orientations, c₀ and ĉ₀ the two at the episode's start (the lift bonus compares each with
its own start height), x the robot's fingertips and x̂ the reference fingertips (the
primitive's joint targets of that step through forward kinematics, ViViDex's ``robot_jpos``).
ViViDex's values (methods.md §4): w_c 0.5, w_o 10, γ_o 50, β 0.1, w_l 2.5, l 0.02 m, w_t 4,
γ_t 10, g 1 cm; an episode terminates when ‖c − ĉ‖ ≥ 0.25 m. ViViDex's lift bonus also
requires that the object not touch the table; our scenes report robot contacts only, so the
bonus goes without that condition. The exponents are linear in the errors (not squared), so
the two exponential terms are :class:`~bench.policies.dexh2r.rewards.ExpTerm` with unit 1 called on
the linear error.

There is no pre-grasp-phase reward: up to P the Position-retargeting primitive drives the
robot (ViViDex rewards its own pre-grasp phase, which our primitive replaces).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from bench.eval.metrics import geodesic_angle
from bench.policies.dexh2r.rewards import ExpTerm


@dataclass(frozen=True, kw_only=True)
class MimicRewardConfig:
    """Weights and thresholds of ``ObjectMimic`` (``conf/policy/vividex_sp.yaml``, ``reward``).

    Attributes:
        contact_weight: w_c per finger touching the object.
        object_pose: w_o, γ_o of the object-pose term; its threshold is the termination
            distance ‖c − ĉ‖ (m).
        rotation_weight: β, the weight of θ/π next to the position error (m).
        lift_bonus: w_l; lift_threshold: l (m).
        fingertips: w_t, γ_t of the fingertip term (mean distance, m).
        fingertip_gate: g: the fingertip term counts only while ‖c − ĉ‖ < g (m).
    """

    contact_weight: float = 0.5
    object_pose: ExpTerm = field(
        default_factory=lambda: ExpTerm(weight=10.0, decay=50.0, threshold=0.25)
    )
    rotation_weight: float = 0.1
    lift_bonus: float = 2.5
    lift_threshold: float = 0.02
    fingertips: ExpTerm = field(default_factory=lambda: ExpTerm(weight=4.0, decay=10.0))
    fingertip_gate: float = 0.01


@dataclass(frozen=True)
class MimicState:
    """What the reward of one step reads (table frame, metres, quaternions wxyz).

    Attributes:
        touching: Some robot geom touches the object.
        finger_contacts: (F,) each finger touches the object.
        com, quat: The object's centre of mass and orientation.
        target_com, target_quat: The demonstration's at this step.
        start_z, target_start_z: c_{0,z} and ĉ_{0,z}.
        tips, reference_tips: (F, 3) robot fingertips and the reference fingertips.
    """

    touching: bool
    finger_contacts: np.ndarray
    com: np.ndarray
    quat: np.ndarray
    target_com: np.ndarray
    target_quat: np.ndarray
    start_z: float
    target_start_z: float
    tips: np.ndarray
    reference_tips: np.ndarray


def object_error(s: MimicState) -> float:
    """‖c − ĉ‖ (m)."""
    return float(np.linalg.norm(np.asarray(s.com) - np.asarray(s.target_com)))


def contact_term(s: MimicState, c: MimicRewardConfig) -> float:
    """w_c · #fingers in contact."""
    return float(c.contact_weight * np.count_nonzero(s.finger_contacts))


def object_pose_term(s: MimicState, c: MimicRewardConfig) -> float:
    """w_o·exp(−γ_o·(‖c − ĉ‖ + β·θ/π))."""
    theta = float(geodesic_angle(s.quat, s.target_quat))
    return c.object_pose(object_error(s) + c.rotation_weight * theta / np.pi)


def lift_term(s: MimicState, c: MimicRewardConfig) -> float:
    """w_l when both the demonstrated and the simulated object are ``lift_threshold`` up."""
    lifted = (
        s.target_com[2] >= s.target_start_z + c.lift_threshold
        and s.com[2] >= s.start_z + c.lift_threshold
    )
    return float(c.lift_bonus) if lifted else 0.0


def fingertip_term(s: MimicState, c: MimicRewardConfig) -> float:
    """w_t·exp(−γ_t·mean_m ‖x_m − x̂_m‖) while the object is within ``fingertip_gate`` of ĉ."""
    if object_error(s) >= c.fingertip_gate:
        return 0.0
    distance = float(np.linalg.norm(np.asarray(s.tips) - s.reference_tips, axis=1).mean())
    return c.fingertips(distance)


def mimic_terms(s: MimicState, c: MimicRewardConfig) -> dict[str, float]:
    """Every term of the step (all 0 without robot–object contact); their sum is r_t."""
    terms = dict.fromkeys(("contacts", "object_pose", "lift", "fingertips"), 0.0)
    if s.touching:
        terms.update(
            contacts=contact_term(s, c),
            object_pose=object_pose_term(s, c),
            lift=lift_term(s, c),
            fingertips=fingertip_term(s, c),
        )
    return terms


def termination_reason(s: MimicState, c: MimicRewardConfig) -> str | None:
    """``"object_pose"`` when ‖c − ĉ‖ reaches the object-pose threshold, else None."""
    threshold = c.object_pose.threshold
    if threshold is not None and object_error(s) >= threshold:
        return "object_pose"
    return None
