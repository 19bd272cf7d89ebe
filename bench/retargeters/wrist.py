"""Arm joints from the human wrist pose, for the retargeters that solve the hand alone.

Vector, DexPilot and GeoRT map finger motion only; the arm follows the human wrist (AnyTeleop,
as the paper describes). Human and robot share the table frame (demonstrations are anchored
in front of each robot), so the palm-site target at frame t is

    p_t = o_t + α (c(h_t) − o_t),   R_t = R_wrist(h_t),

with c the human palm centre, o_t the object position and α the embodiment's scale (the
same object-centred scaling as the Position retargeter, Eq. 3), and R_wrist the human
operator frame (x palm normal, y towards the thumb, z towards the fingers), which is the
palm site's convention. The arm joints come from warm-started palm IK (mink).
"""

from __future__ import annotations

import mujoco
import numpy as np

from bench.embodiments.ik import PalmIK
from bench.human.hand_frames import palm_center, wrist_frame
from bench.retargeters.kinematics import RobotKinematics


def palm_target(
    keypoints: np.ndarray, object_pos: np.ndarray, alpha: float
) -> tuple[np.ndarray, np.ndarray]:
    """Palm-site target position (3,) and wxyz quaternion (4,) for one frame of human keypoints."""
    _, rotation = wrist_frame(keypoints)
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rotation.ravel())
    return object_pos + alpha * (palm_center(keypoints) - object_pos), quat


class WristTracker:
    """Palm IK that follows the human wrist.

    Args:
        kinematics: The embodiment's kinematics (its model is used for IK).
        alpha: Robot-to-human scale about the object.
        iterations: IK iterations per frame (warm-started from the previous solution).
    """

    def __init__(self, kinematics: RobotKinematics, *, alpha: float, iterations: int = 30):
        self.kinematics = kinematics
        self.alpha = alpha
        self.iterations = iterations
        self.ik = PalmIK(kinematics.model, kinematics.index)
        self._qpos = kinematics.data.qpos.copy()

    def arm_targets(
        self, keypoints: np.ndarray, object_pos: np.ndarray, q_prev: np.ndarray
    ) -> np.ndarray:
        """Arm joint angles (num_arm,) putting the palm at the target of this frame."""
        index = self.kinematics.index
        self._qpos[index.qpos_adr] = q_prev
        position, quat = palm_target(keypoints, object_pos, self.alpha)
        result = self.ik.solve(
            self._qpos, position, quat, iterations=self.iterations, pos_tol=2e-3, rot_tol=2e-2
        )
        return result.arm_q
