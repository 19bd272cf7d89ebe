"""The paper's four metrics, scored from an episode's object trajectory and finger contacts.

Per control step t of an episode (COM = the object's centre of mass):

- lifted_t: COM height − rest COM height ≥ ``lift_height``;
- in_hand_t: the thumb and at least one other finger touch the object, counting a contact
  gap of at most ``contact_gap`` steps as held (MuJoCo contacts flicker);
- tracked_t: ‖COM_t − ĉ_t‖ ≤ ``follow_tolerance``, ĉ_t the demonstrated COM at step t;
- grasped_t = lifted_t ∧ in_hand_t; the grasp step g = min{t : grasped_t}.

SR_grasp = 1 if some step of the window is grasped. SR_follow = 1 if g ≤ t_end (the
demonstration's last step, itself within the window) and every step in [g, t_end] is
grasped and tracked: the object stays lifted, in the hand and on its trajectory until the
demonstration ends, so a drop followed by a re-grasp fails. For those episodes

    E_p = mean_{t∈[g, t_end]} ‖COM_t − ĉ_t‖,    E_r = mean_{t∈[g, t_end]} 2·arccos|⟨q_t, q̂_t⟩|

(metres and radians; geodesic angle between unit quaternions); both are NaN otherwise, as
the paper averages them over successful trajectories only.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True)
class SuccessCriteria:
    """Thresholds of the metrics (config group ``eval``, documented in docs/protocol.md).

    Attributes:
        lift_height: COM rise above rest that counts as lifted (m).
        follow_tolerance: Largest COM distance from the demonstrated COM while following (m).
        contact_gap: Control steps a thumb or finger contact may vanish and still count as held.
    """

    lift_height: float = 0.03
    follow_tolerance: float = 0.15
    contact_gap: int = 2


@dataclass(frozen=True)
class EpisodeTrace:
    """What an episode recorded, one row per control step after the step was applied.

    Attributes:
        com: (T, 3) object centre of mass.
        quat: (T, 4) object orientation, wxyz.
        contacts: (T, F) finger contacts, thumb first.
        target_com: (T', 3) demonstrated COM per step (T' = demonstration length).
        target_quat: (T', 4) demonstrated orientation per step.
        rest_com_z: COM height of the object at rest before the episode.
    """

    com: np.ndarray
    quat: np.ndarray
    contacts: np.ndarray
    target_com: np.ndarray
    target_quat: np.ndarray
    rest_com_z: float

    @property
    def end_step(self) -> int:
        """Last step of the demonstration."""
        return len(self.target_com) - 1


@dataclass(frozen=True)
class EpisodeScore:
    """The metrics of one episode (see the module docstring).

    Attributes:
        sr_grasp, sr_follow: Success flags.
        e_p, e_r: Mean post-grasp errors (m, rad); NaN unless ``sr_follow``.
        grasp_step: First grasped step, -1 if never.
        failure: ``none`` or a reason of :data:`bench.results.schema.FAILURE_REASONS`.
        max_lift: Highest COM rise above rest (m).
    """

    sr_grasp: bool
    sr_follow: bool
    e_p: float
    e_r: float
    grasp_step: int
    failure: str
    max_lift: float


def geodesic_angle(q1: np.ndarray, q2: np.ndarray) -> np.ndarray:
    """Rotation angle between unit quaternions (..., 4): 2·arccos|⟨q1, q2⟩| in [0, π]."""
    dot = np.abs(np.sum(np.asarray(q1) * np.asarray(q2), axis=-1))
    return 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))


def held_contacts(contacts: np.ndarray, gap: int) -> np.ndarray:
    """(T,) in-hand flags: thumb and another finger touching, gaps of ≤ ``gap`` steps bridged.

    Per finger, a run of at most ``gap`` steps without contact that has contact on both
    sides counts as contact; then in_hand_t = thumb_t ∧ (∨_{f ≠ thumb} finger_{f,t}).
    """
    filled = np.array(contacts, bool)
    for column in filled.T:  # views: filled in place
        touches = np.flatnonzero(column)
        for before, after in itertools.pairwise(touches):
            if 1 < after - before <= gap + 1:
                column[before + 1 : after] = True
    return filled[:, 0] & filled[:, 1:].any(axis=1)


def score_episode(trace: EpisodeTrace, criteria: SuccessCriteria) -> EpisodeScore:
    """SR_grasp, SR_follow, E_p, E_r and the failure reason of one episode.

    A trace with non-finite poses scores as a failure with reason ``unstable``. The
    caller checks the window (``timeout``) and method failures before scoring.
    """
    steps = len(trace.com)
    if not (np.isfinite(trace.com).all() and np.isfinite(trace.quat).all()):
        return EpisodeScore(False, False, np.nan, np.nan, -1, "unstable", np.nan)
    lift = trace.com[:, 2] - trace.rest_com_z
    grasped = (lift >= criteria.lift_height) & held_contacts(trace.contacts, criteria.contact_gap)
    max_lift = float(lift.max()) if steps else 0.0
    if not grasped.any():
        return EpisodeScore(False, False, np.nan, np.nan, -1, "never_grasped", max_lift)
    g = int(np.argmax(grasped))
    end = trace.end_step
    if g > end:
        return EpisodeScore(True, False, np.nan, np.nan, g, "late_grasp", max_lift)
    span = slice(g, end + 1)
    if end >= steps:  # the episode ended (dropped early) before the demonstration did
        return EpisodeScore(True, False, np.nan, np.nan, g, "dropped", max_lift)
    position_error = np.linalg.norm(trace.com[span] - trace.target_com[span], axis=1)
    following = grasped[span] & (position_error <= criteria.follow_tolerance)
    if not following.all():
        return EpisodeScore(True, False, np.nan, np.nan, g, "dropped", max_lift)
    rotation_error = geodesic_angle(trace.quat[span], trace.target_quat[span])
    return EpisodeScore(
        True,
        True,
        float(position_error.mean()),
        float(rotation_error.mean()),
        g,
        "none",
        max_lift,
    )


def curve_window(iterations: int, window: int | None = None) -> int:
    """Rolling-mean window over a learning curve of ``iterations`` rows: ``window``, by default
    w = max(5, iterations / 10), at most all of it (a training's ``converged_iteration`` and
    the learning-curve figures smooth with it)."""
    return min(iterations, window or max(5, iterations // 10))
