"""Shared helpers of the retargeter tests: cached scenes and human hands made from robot FK.

A human hand "made from the robot" at joint angles q maps each robot keypoint back through
the retargeting scale, h_k = o + (f_k(q) − o)/α, at the MANO indices of
``spec.human_keypoint_indices``, and builds the palm keypoints (wrist, MCPs) around the
origin of the calibrated palm-correspondence frame mapped the same way, so that the human palm
centre is that point and the human operator frame is the correspondence frame. Retargeting such a hand has an exact answer: q.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from bench.human.hand_frames import INDEX_MCP, LITTLE_MCP, MIDDLE_MCP, RING_MCP
from bench.keypoints import WRIST
from bench.retargeters.kinematics import RobotKinematics
from bench.scenes.table_top import Scene, SceneConfig, make_scene

OBJECT = "005_tomato_soup_can"
OWNED = ("dexpilot", "position", "vector")
"""The retargeters these tests cover."""
PALM_SPACING = 0.02
"""Spacing (m, human scale) of the synthetic wrist and MCP keypoints."""


@cache
def scene(embodiment: str) -> Scene:
    return make_scene(embodiment, OBJECT, config=SceneConfig(collision="hull"))


@cache
def kinematics(embodiment: str) -> RobotKinematics:
    s = scene(embodiment)
    return RobotKinematics(s.model, s.index, s.spec)


def object_position(embodiment: str) -> np.ndarray:
    return scene(embodiment).initial_object_pose[:3].copy()


def human_from_robot(kin: RobotKinematics, q: np.ndarray, object_pos: np.ndarray) -> np.ndarray:
    """(21, 3) human keypoints whose exact retargeting is ``q`` (module docstring)."""
    alpha = kin.spec.alpha
    palm, rotation = kin.correspondence_pose(q)
    center = object_pos + (palm - object_pos) / alpha
    _, y, z = rotation.T * PALM_SPACING
    human = np.tile(center, (21, 1))
    human[WRIST] = center - 4 * z
    human[[INDEX_MCP, MIDDLE_MCP, RING_MCP, LITTLE_MCP]] = center + z
    human[INDEX_MCP] += y
    human[RING_MCP] -= y
    human[list(kin.spec.human_keypoint_indices)] = (
        object_pos + (kin.keypoints(q) - object_pos) / alpha
    )
    return human


def smooth_joint_trajectory(embodiment: str, frames: int, *, move_arm: bool) -> np.ndarray:
    """(T, n) smooth joint angles near home within the limits (0.3 Hz sines at 10 Hz).

    Arm joints swing by 0.15 rad (or stay at home), hand joints by a quarter of their range.
    """
    s = scene(embodiment)
    lower, upper, home = s.index.lower, s.index.upper, s.home
    is_arm = np.arange(len(home)) < s.index.num_arm
    amplitude = np.where(is_arm, 0.15 if move_arm else 0.0, 0.25 * (upper - lower))
    center = np.clip(home, lower + amplitude, upper - amplitude)
    phase = np.random.default_rng(0).uniform(0, 2 * np.pi, len(home))
    t = np.arange(frames)[:, None] / 10.0
    return np.clip(center + amplitude * np.sin(2 * np.pi * 0.3 * t + phase), lower, upper)


def human_trajectory(embodiment: str, q: np.ndarray) -> np.ndarray:
    """(T, 21, 3) human keypoints made from the robot at each row of ``q``."""
    kin, o = kinematics(embodiment), object_position(embodiment)
    return np.stack([human_from_robot(kin, q_t, o) for q_t in q])
