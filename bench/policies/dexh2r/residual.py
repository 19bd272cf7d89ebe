"""One DexH2R episode's bookkeeping, shared by the training environment and the evaluation controller.

Actions (paper Sec. III-C): the primitive a^p_t = q^p_t − q^p_{t−1} (Position retargeting,
precomputed per trajectory in :class:`bench.eval.task.Task`) plus the residual a^r_t = s ⊙ u_t
with the policy's output u_t ∈ [−1, 1]^n and s = ``residual_scale`` · v_max · dt (a fraction of
each joint's per-step velocity limit). The joint targets accumulate both and the **sum** is
clipped to the joint limits:

    x_t = clip(x_{t−1} + a^p_t + a^r_t, q_min, q_max),   x_{−1} = q^p_0 − a^p_0 = q_home,

kept as x_t = q^p_t + δ_t with the accumulated correction δ_t, so that a zero residual gives
x_t = q^p_t exactly (the Position retargeter's trajectory). Without primitives (the no-prim
ablation) x_t = clip(x_{t−1} + a^r_t) from the home pose. Past the demonstration's end the
primitive holds its last frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache

import numpy as np

from bench.eval.task import Task
from bench.objects import center_of_mass_offset
from bench.objects.mesh import surface_points
from bench.policies.dexh2r.observations import (
    dexh2r_observation,
    hand_link_bodies,
    object_keypoint_track,
)
from bench.policies.dexh2r.rewards import RewardConfig, RewardState, reset_reason, reward_terms
from bench.retargeters.position import scaled_targets
from bench.scenes.table_top import Scene


@dataclass(frozen=True, kw_only=True)
class ResidualConfig:
    """The residual policy's action, state and reward settings.

    Attributes:
        residual_scale: |a^r| ≤ residual_scale · v_max · dt per joint.
        primitives: Add the primitive actions (false: the no-prim ablation).
        contacts: Finger contacts in the state (false: the no-contact ablation).
        switching_step: t₀ = lift frame − switching_step.
        hold_steps: Training episodes go on this many steps past the demonstration's end.
        reward: The two-stage reward.
    """

    residual_scale: float = 0.5
    primitives: bool = True
    contacts: bool = True
    switching_step: int = 15
    hold_steps: int = 5
    reward: RewardConfig = field(default_factory=RewardConfig)


@cache
def object_radius(name: str, scale: float) -> float:
    """Mean distance of 1024 surface points of ``name`` (scaled) from its centre of mass."""
    points = surface_points(name, 1024, scale)
    return float(np.linalg.norm(points - center_of_mass_offset(name, scale), axis=1).mean())


class ResidualEpisode:
    """Targets, state and reward of one episode of ``task`` in ``scene`` (reset before creating).

    Args:
        task: The evaluation task (demonstration, primitive, object targets).
        scene: The scene, at the episode's start state.
        config: Action, state and reward settings.
        object_index: The object's index in the shape encoder's catalog.
        reference_tips: (T₀, F, 3) fingertips of the primitive replayed alone
            (:func:`reference_fingertips`) for the fingertip reset; None: no fingertip reset
            (evaluation).
    """

    def __init__(
        self,
        task: Task,
        scene: Scene,
        config: ResidualConfig,
        object_index: int,
        reference_tips: np.ndarray | None = None,
    ):
        self.task = task
        self.scene = scene
        self.config = config
        self.object_index = object_index
        spec = scene.spec
        self.human_targets = scaled_targets(
            task.demo.keypoints,
            task.demo.object_pos,
            spec.human_keypoint_indices,
            scene.object_scale,
        )
        self.object_track = object_keypoint_track(
            task.target_com, task.target_quat, scene.config.keypoint_distance
        )
        self.link_bodies = hand_link_bodies(scene)
        self.reference_tips = reference_tips
        self.switch = task.demo.lift_frame - config.switching_step
        self.rest_z = float(scene.object_pose()[0][2])
        self.radius = object_radius(scene.object_name, scene.object_scale)
        v_max = spec.velocity_limits(scene.index.num_joints)
        self.scale = config.residual_scale * v_max * scene.dt
        self.step = 0
        self.targets = scene.home.copy()
        self._correction = np.zeros_like(self.targets)
        self._previous_residual = np.zeros_like(self.targets)
        self.residual_change = np.zeros_like(self.targets)

    def observation(self) -> dict[str, np.ndarray]:
        """s_t at the scene's current state."""
        return dexh2r_observation(
            self.scene,
            step=self.step,
            human_targets=self.human_targets,
            object_track=self.object_track,
            link_bodies=self.link_bodies,
            object_index=self.object_index,
            contacts=self.config.contacts,
        )

    def targets_for(self, action: np.ndarray) -> np.ndarray:
        """x_t for policy output ``action`` (n,) at the current step; advances the step."""
        residual = np.clip(np.asarray(action, float), -1.0, 1.0) * self.scale
        lower, upper = self.scene.index.lower, self.scene.index.upper
        if self.config.primitives:
            primitive = self.task.primitive[min(self.step, len(self.task.primitive) - 1)]
            self.targets = np.clip(primitive + self._correction + residual, lower, upper)
            self._correction = self.targets - primitive
        else:
            self.targets = np.clip(self.targets + residual, lower, upper)
        self.residual_change = residual - self._previous_residual
        self._previous_residual = residual
        self.step += 1
        return self.targets

    def reward_state(self) -> RewardState:
        """The reward's view of the step just taken (step t = ``self.step − 1``)."""
        t = self.step - 1
        frame = min(t, len(self.human_targets) - 1)
        keypoints = self.scene.robot_keypoints()
        fingers = self.scene.spec.num_fingers
        com, _ = self.scene.object_pose()
        return RewardState(
            step=t,
            switch=self.switch,
            lift_step=self.task.demo.lift_frame,
            tips=keypoints[:fingers],
            tip_targets=self.human_targets[frame, :fingers],
            reference_tips=(
                None
                if self.reference_tips is None
                else self.reference_tips[min(t, len(self.reference_tips) - 1)]
            ),
            dips=keypoints[fingers:],
            dip_targets=self.human_targets[frame, fingers:],
            com=com,
            rest_z=self.rest_z,
            object_keypoints=self.scene.object_keypoints(),
            target_keypoints=self.object_track[frame],
            residual_change=self.residual_change,
            object_radius=self.radius,
        )

    def reward(self) -> tuple[dict[str, float], str | None]:
        """Reward terms of the step just taken and the reset threshold it crossed (or None)."""
        state = self.reward_state()
        return reward_terms(state, self.config.reward), reset_reason(state, self.config.reward)


def reference_fingertips(task: Task, scene: Scene, steps: int) -> np.ndarray:
    """(steps, F, 3) fingertips after each of the first ``steps`` steps of the primitive replayed
    alone from the task's start (the servos lag the primitive, most on the approach from home)."""
    scene.reset(task.object_pose)
    tips = []
    fingers = scene.spec.num_fingers
    for t in range(max(steps, 1)):
        scene.step(task.primitive[min(t, len(task.primitive) - 1)])
        tips.append(scene.robot_keypoints()[:fingers])
    return np.array(tips)
