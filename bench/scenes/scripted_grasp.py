"""A scripted grasp-and-lift: the proof that a scene's task can be solved at all.

Timeline at the control rate: settle, move in a straight line (palm position linear,
orientation slerped) above a pre-grasp pose and descend to it ``standoff`` behind the
grasp pose along the palm normal, approach, close the hand (a linear ramp of hand
targets from open to ``closed_hand``), lift by ``lift`` metres, hold. Arm targets come
from palm-site IK (mink) solved on the scene model, warm-started waypoint to waypoint.
Success (physics.md §1): the object's centre of mass ends at least ``success_height``
above its rest height, touched by the thumb and at least one other finger.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from bench.embodiments.ik import PalmIK
from bench.scenes.table_top import Scene


@dataclass(frozen=True, kw_only=True)
class GraspPlan:
    """Where and how the palm meets the object.

    Attributes:
        palm_normal: Unit vector (table frame) the palm faces: towards the object.
        finger_direction: Unit vector (table frame) the straight fingers point along.
        closed_hand: Hand joint targets of the closed grasp.
        offset: Shift of the grasp point from the centre of mass, table frame (m).
        clearance: Gap between palm site and object surface at the grasp (m).
        standoff: Pre-grasp distance back along the palm normal (m).
        lift: Lift height (m).
        clear_above: The hand first moves to this height above the pre-grasp, then
            descends in a straight line, so it never sweeps through the object.
    """

    palm_normal: tuple[float, float, float]
    finger_direction: tuple[float, float, float]
    closed_hand: tuple[float, ...]
    offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    clearance: float = 0.01
    standoff: float = 0.10
    lift: float = 0.15
    clear_above: float = 0.12


@dataclass(frozen=True)
class GraspOutcome:
    """Result of :func:`run_scripted_grasp`.

    Attributes:
        success: Lifted and held as defined above.
        lift_height: Final rise of the centre of mass (m).
        fingers_in_contact: Per finger contact at the end.
        ik_error: Largest palm IK position error over the waypoints (m).
    """

    success: bool
    lift_height: float
    fingers_in_contact: tuple[bool, ...]
    ik_error: float


def _palm_quat(normal: np.ndarray, fingers: np.ndarray, side: str = "right") -> np.ndarray:
    """The palm-site orientation facing ``normal`` with the fingers along ``fingers``: x = the
    normal (a right hand; out of the palm) or its opposite (a left hand's x is out of its back)."""
    x = normal / np.linalg.norm(normal) * (1.0 if side == "right" else -1.0)
    z = fingers - fingers @ x * x
    z /= np.linalg.norm(z)
    rot = np.column_stack([x, np.cross(z, x), z])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.ravel())
    return quat


def _surface_distance(scene: Scene, direction: np.ndarray) -> float:
    """Distance from the centre of mass to the object's hull along ``direction``."""
    model = scene.model
    com, _ = scene.object_pose()
    extent = 0.0
    for g in scene._object_geoms:
        mesh = model.geom_dataid[g]
        start, count = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
        local = model.mesh_vert[start : start + count]
        rot = scene.data.geom_xmat[g].reshape(3, 3)
        world = local @ rot.T + scene.data.geom_xpos[g]
        extent = max(extent, float(((world - com) @ direction).max()))
    return extent


def run_scripted_grasp(
    scene: Scene,
    plan: GraspPlan,
    settle: float = 0.5,
    move: float = 1.5,
    descend: float = 1.0,
    approach: float = 1.5,
    close: float = 1.0,
    lift: float = 2.0,
    hold: float = 2.0,
) -> GraspOutcome:
    """Runs the scripted grasp on ``scene`` (reset first) and scores it."""
    scene.reset()
    normal = np.asarray(plan.palm_normal, float)
    normal /= np.linalg.norm(normal)
    fingers = np.asarray(plan.finger_direction, float)
    quat = _palm_quat(normal, fingers, scene.spec.side)
    com0, _ = scene.object_pose()
    grasp = (
        com0
        + np.asarray(plan.offset)
        - normal * (_surface_distance(scene, -normal) + plan.clearance)
    )
    ik = PalmIK(scene.model, scene.index)
    n_arm = scene.index.num_arm
    qpos = scene.data.qpos.copy()
    open_hand = scene.home[n_arm:]
    closed = np.asarray(plan.closed_hand, float)
    worst = 0.0

    def arm_at(position: np.ndarray, orientation: np.ndarray = quat) -> np.ndarray:
        nonlocal worst
        result = ik.solve(qpos, position, orientation)
        qpos[scene.index.qpos_adr[:n_arm]] = result.arm_q
        worst = max(worst, result.position_error)
        return result.arm_q

    steps = lambda seconds: max(1, round(seconds / scene.dt))  # noqa: E731
    for _ in range(steps(settle)):
        scene.step(scene.home)
    pre = grasp - plan.standoff * normal
    above = pre + np.array([0, 0, plan.clear_above])
    home_palm = scene.palm_position()
    home_quat = np.zeros(4)
    mujoco.mju_mat2Quat(home_quat, scene.data.site_xmat[scene.index.palm_site])
    rotations = Slerp([0.0, 1.0], Rotation.from_quat([home_quat[[1, 2, 3, 0]], quat[[1, 2, 3, 0]]]))
    for k in range(1, steps(move) + 1):
        frac = k / steps(move)
        x, y, z, w = rotations(frac).as_quat()
        target = arm_at(home_palm + (above - home_palm) * frac, np.array([w, x, y, z]))
        scene.step(np.concatenate([target, open_hand]))
    for k in range(1, steps(descend) + 1):
        target = arm_at(above + (pre - above) * k / steps(descend))
        scene.step(np.concatenate([target, open_hand]))
    for k in range(1, steps(approach) + 1):
        target = arm_at(grasp - plan.standoff * normal * (1 - k / steps(approach)))
        scene.step(np.concatenate([target, open_hand]))
    for k in range(1, steps(close) + 1):
        scene.step(np.concatenate([target, open_hand + (closed - open_hand) * k / steps(close)]))
    for k in range(1, steps(lift) + 1):
        target = arm_at(grasp + np.array([0, 0, plan.lift * k / steps(lift)]))
        scene.step(np.concatenate([target, closed]))
    for _ in range(steps(hold)):
        scene.step(np.concatenate([target, closed]))
    com, _ = scene.object_pose()
    contacts = scene.finger_contacts()
    rise = float(com[2] - com0[2])
    success = rise >= 0.10 and bool(contacts[0]) and bool(contacts[1:].any())
    return GraspOutcome(
        success=success,
        lift_height=rise,
        fingers_in_contact=tuple(bool(c) for c in contacts),
        ik_error=worst,
    )


def _four_finger_close(
    mcp: float, pip: float, abduction_first: bool, thumb: tuple[float, ...]
) -> tuple[float, ...]:
    finger = (0.0, mcp, pip, pip) if abduction_first else (mcp, 0.0, pip, pip)
    return finger * 3 + thumb


TOP_GRASPS: dict[str, GraspPlan] = {
    # Palm down 5 mm above the object's top, fingers pointing away from the robot, the palm
    # centre behind the centre of mass; found by the sweep reported in docs/embodiments.md.
    "leap_ur5e": GraspPlan(
        palm_normal=(0.0, 0.0, -1.0),
        finger_direction=(1.0, 0.0, 0.0),
        closed_hand=_four_finger_close(1.3, 0.9, False, (1.5, 1.0, 0.6, 0.6)),
        offset=(-0.03, 0.0, 0.0),
        clearance=0.005,
    ),
    "allegro_gen3": GraspPlan(
        palm_normal=(0.0, 0.0, -1.0),
        finger_direction=(1.0, 0.0, 0.0),
        closed_hand=_four_finger_close(1.3, 1.0, True, (1.2, 0.6, 0.8, 0.8)),
        offset=(-0.05, 0.0, 0.0),
        clearance=0.005,
    ),
    "shadow_ur10e": GraspPlan(
        palm_normal=(0.0, 0.0, -1.0),
        finger_direction=(1.0, 0.0, 0.0),
        closed_hand=(0.0, 0.0)
        + (0.0, 1.5, 1.3, 1.04) * 3
        + (0.3, 0.0, 1.5, 1.3, 1.04)
        + (1.0, 1.2, 0.2, 0.7, 0.8),
        offset=(-0.04, 0.0, 0.0),
        clearance=0.0,
    ),
}
# The left embodiments' are the right ones' mirror images: normal, fingers and offset have no
# y component, and the hands close with the same joint angles but the joints their mirror
# negates (python -m bench.embodiments.mirror prints them): LEAP's thumb th_axl. The left
# Allegro's sits 5 mm further back: the mirror image of the right one's lifted the can 1 cm
# and dropped it (a marginal hold; the same plan on the right hand lifts it 13 cm).
TOP_GRASPS |= {
    "leap_ur5e_left": replace(
        TOP_GRASPS["leap_ur5e"],
        closed_hand=_four_finger_close(1.3, 0.9, False, (1.5, -1.0, 0.6, 0.6)),
    ),
    "allegro_gen3_left": replace(TOP_GRASPS["allegro_gen3"], offset=(-0.055, 0.0, 0.0)),
    "shadow_ur10e_left": TOP_GRASPS["shadow_ur10e"],
}
"""Scripted top grasps per embodiment (hand joint order as in each embodiment's model)."""
