"""DexH2R's state s_t = (s^d_t, s^g_t) (paper Eq. 5-7 and its encoder table), as plain functions.

    s^d_t = (ρ_obj, o^all_t, q_t, p_t − o_{p,t}, c_t),   s^g_t = (ĥ_{t:t+φ}, ô^all_{t+1:t+φ} − o^all_t)

with φ = 11, so that the input sizes are the paper's: human trajectory 12·N·3 (288 for the
four-finger hands' N = 8, 360 for Shadow's N = 10), follow distances 11·6·3 = 198, object poses
30, object–hand distances 3·(hand links) (48 for LEAP and Allegro, 72 for Shadow), contacts one
per finger, joints n (22 LEAP + UR5e, 23 Allegro + Gen3 where the paper's arm gives 22, 30 Shadow
+ UR10e). Our choices where the paper is silent:

- object poses (30) = the six keypoints o^all_t (18), the centre of mass (3) and the rotation
  matrix (9);
- ĥ are the human keypoints as the Position retargeter targets them (scaled by α about the
  object, :func:`bench.retargeters.position.scaled_targets`), relative to the object's current
  centre of mass, so the policy sees where the human would put each finger on the object;
- p_t are the origins of the hand's jointed links (one per hand joint);
- past the demonstration's end the goal frames repeat its last frame;
- ρ_obj is the object's scale α and its index in the object catalog; the shape encoder looks
  the index's 1024-point surface cloud up (:mod:`bench.policies.dexh2r.networks`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from bench.scenes.table_top import Scene

FUTURE_FRAMES = 11
"""φ: goal frames beyond t (human: t..t+φ, 12 frames; object: t+1..t+φ, 11 frames)."""


def future_window(series: np.ndarray, step: int, start: int, count: int) -> np.ndarray:
    """Frames ``step+start … step+start+count−1`` of ``series`` (T, ...), clamped to its last frame."""
    index = np.minimum(np.arange(step + start, step + start + count), len(series) - 1)
    return series[index]


def object_keypoint_track(com: np.ndarray, quat: np.ndarray, distance: float) -> np.ndarray:
    """(T, 6, 3) keypoints at ±``distance`` along the object's x, y, z axes for poses (T,3), (T,4) wxyz.

    The order is that of :meth:`Scene.object_keypoints`: +x, −x, +y, −y, +z, −z.
    """
    w, x, y, z = np.asarray(quat, float).T
    rotation = np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=1,
    )  # (T, 3, 3): columns are the object's axes in the table frame
    axes = np.swapaxes(rotation, 1, 2)  # rows: x, y, z axis
    offsets = distance * np.stack(
        [axes[:, 0], -axes[:, 0], axes[:, 1], -axes[:, 1], axes[:, 2], -axes[:, 2]], axis=1
    )
    return np.asarray(com, float)[:, None, :] + offsets


def object_pose_features(scene: Scene) -> np.ndarray:
    """o^all_t (18), centre of mass (3) and rotation matrix (9): (30,)."""
    com, _ = scene.object_pose()
    return np.concatenate([scene.object_keypoints().ravel(), com, scene.object_rotation()])


def hand_link_positions(scene: Scene, link_bodies: np.ndarray) -> np.ndarray:
    """Origins (L, 3) of the hand's jointed links."""
    return scene.data.xpos[link_bodies]


def hand_link_bodies(scene: Scene) -> np.ndarray:
    """Body ids of the hand's links that carry a joint, in model order (16 LEAP and Allegro, 24 Shadow)."""
    model = scene.model
    bodies = {
        int(model.jnt_bodyid[j])
        for j in range(model.njnt)
        if model.joint(j).name.startswith("arm/hand/")
    }
    return np.array(sorted(bodies))


def dexh2r_observation(
    scene: Scene,
    *,
    step: int,
    human_targets: np.ndarray,
    object_track: np.ndarray,
    link_bodies: np.ndarray,
    object_index: int,
    contacts: bool,
) -> dict[str, np.ndarray]:
    """The state s_t as a dict of flat float32 arrays (one entry per encoder of the paper).

    Args:
        scene: The scene at step ``step``.
        human_targets: (T, N, 3) scaled human keypoints per step.
        object_track: (T, 6, 3) demonstrated object keypoints per step.
        link_bodies: Hand link body ids (:func:`hand_link_bodies`).
        object_index: The object's index in the shape encoder's catalog.
        contacts: Include c_t (false: the no-contact ablation).
    """
    com, _ = scene.object_pose()
    keypoints = scene.object_keypoints()
    human = future_window(human_targets, step, 0, FUTURE_FRAMES + 1) - com
    follow = future_window(object_track, step, 1, FUTURE_FRAMES) - keypoints
    observation: dict[str, np.ndarray] = {
        "object_index": np.array([object_index]),
        "object_scale": np.array([scene.object_scale]),
        "human_trajectory": human.ravel(),
        "joints": scene.joint_positions(),
        "object_poses": object_pose_features(scene),
        "follow_distances": follow.ravel(),
        "hand_object": (hand_link_positions(scene, link_bodies) - com).ravel(),
    }
    if contacts:
        observation["contacts"] = scene.finger_contacts().astype(float)
    return {k: v.astype(np.float32) for k, v in observation.items()}


def observation_sizes(observation: Mapping[str, np.ndarray]) -> dict[str, int]:
    """Input size of each encoder."""
    return {k: int(np.asarray(v).size) for k, v in observation.items()}
