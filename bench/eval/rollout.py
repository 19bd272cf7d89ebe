"""Rolling a method out on a task: the same loop, window and recording for every method.

A :class:`Controller` is reset with the task and the scene, then asked for joint targets
once per control step; the scene's PD position servos track them for one control period.
Open-loop methods (the kinematic retargeters) plan in :meth:`Controller.reset` and replay;
closed-loop policies read the scene's state (``joint_positions``, ``object_pose``,
``finger_contacts``, ...) in :meth:`Controller.act`.

The episode runs until the demonstration ends (at most the window T, 10 s by default); if
the object has not been grasped by then it goes on holding the method's targets until the
window ends, since SR_grasp counts a grasp anywhere in the window.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Protocol

import mujoco
import numpy as np

from bench.config import require
from bench.errors import DataFormatError, PluginError, SimulationUnstableError
from bench.eval.metrics import EpisodeScore, EpisodeTrace, SuccessCriteria, score_episode
from bench.eval.task import Task
from bench.retargeters.quality import TargetQuality, target_quality
from bench.scenes.table_top import Scene


class Controller(Protocol):
    """What the rollout needs from a method."""

    name: str

    def reset(self, task: Task, scene: Scene) -> None:
        """Starts an episode: the scene is at its start state, the robot at home."""

    def act(self, step: int, scene: Scene) -> np.ndarray:
        """Joint targets (n,) for control step ``step`` given the scene's current state."""

    @property
    def failures(self) -> int:
        """Frames of this episode the method fell back on (solver failures)."""


class EpisodeObserver(Protocol):
    """Sees an episode as it runs (a video recorder); it must not change the scene."""

    def start(self, task: Task, scene: Scene) -> None:
        """The episode starts: the scene is at its start state, the method reset."""

    def observe(self, step: int, scene: Scene) -> None:
        """Control step ``step`` has been simulated."""


@dataclass(frozen=True, kw_only=True)
class EvalConfig:
    """The evaluation protocol (config group ``eval``).

    Attributes:
        window_s: The fixed time window T (s): a trajectory counts only if it finishes within it.
        criteria: Metric thresholds.
        object_xy_noise: Half-width (m) of the uniform, seeded noise added to the object's start
            x and y; the method still sees the demonstration (open loop), as a perception error.
        object_yaw_noise: Half-width (rad) of the uniform noise on the start yaw about the COM.
    """

    window_s: float = 10.0
    criteria: SuccessCriteria = field(default_factory=SuccessCriteria)
    object_xy_noise: float = 0.005
    object_yaw_noise: float = 0.05

    def __post_init__(self) -> None:
        require(self.window_s > 0.0, "window_s", self.window_s, "a window > 0 s")
        require(
            self.object_xy_noise >= 0.0,
            "object_xy_noise",
            self.object_xy_noise,
            "a half-width >= 0 m",
        )
        require(
            self.object_yaw_noise >= 0.0,
            "object_yaw_noise",
            self.object_yaw_noise,
            "a half-width >= 0 rad",
        )


@dataclass(frozen=True)
class EpisodeResult:
    """Score and diagnostics of one episode.

    Attributes:
        score: The metrics.
        end_step: Last step of the demonstration.
        method_failures: Frames the method fell back on.
        message: Detail of a failure (exception text), "" otherwise.
        wall_s: Wall time of the episode.
        quality: Kinematic quality of the joint targets the method commanded over the
            demonstration's steps (None: it failed before commanding any).
    """

    score: EpisodeScore
    end_step: int
    method_failures: int
    message: str
    wall_s: float
    quality: TargetQuality | None = None


def failed_episode(reason: str, end_step: int, message: str, wall_s: float = 0.0) -> EpisodeResult:
    """An episode that failed before it could be scored (``reason`` of the schema's list)."""
    score = EpisodeScore(False, False, np.nan, np.nan, -1, reason, np.nan)
    return EpisodeResult(score, end_step, 0, message, wall_s)


def perturbed_pose(
    pose: np.ndarray,
    com: np.ndarray,
    config: EvalConfig,
    rng: np.random.Generator,
    mirrored: bool = False,
) -> np.ndarray:
    """``pose`` (7,) shifted by uniform (dx, dy) and turned by a uniform yaw about the COM ``com``;
    ``mirrored`` (a left hand's scene) reflects the draw (dy, yaw → −dy, −yaw), so that the
    mirror image of a right hand's episode starts from the mirror image of its start."""
    dx, dy = rng.uniform(-config.object_xy_noise, config.object_xy_noise, 2)
    yaw = rng.uniform(-config.object_yaw_noise, config.object_yaw_noise)
    if mirrored:
        dy, yaw = -dy, -yaw
    turn = np.array([np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)])
    quat = np.zeros(4)
    mujoco.mju_mulQuat(quat, turn, pose[3:])
    offset = np.zeros(3)
    mujoco.mju_rotVecQuat(offset, pose[:3] - com, turn)
    return np.concatenate([com + offset + [dx, dy, 0.0], quat])


def start_pose(
    task: Task, scene: Scene, config: EvalConfig, rng: np.random.Generator
) -> np.ndarray:
    """The object's perturbed start (:func:`perturbed_pose`) of ``task`` in ``scene``, the draw
    mirrored in a left hand's scene."""
    return perturbed_pose(
        task.object_pose, task.target_com[0], config, rng, mirrored=scene.spec.side == "left"
    )


def run_episode(
    controller: Controller,
    scene: Scene,
    task: Task,
    config: EvalConfig,
    object_pose: np.ndarray | None = None,
    observer: EpisodeObserver | None = None,
) -> EpisodeResult:
    """Resets ``scene`` to the task's start (or ``object_pose``), rolls ``controller`` out, scores it.

    ``observer`` (optional) is shown the start and every simulated control step.

    An unstable simulation, a method that rejects the data or a plugin that raises ends the
    episode as a failure with its reason and message; nothing else is caught.
    """
    start = time.perf_counter()
    window = round(config.window_s / scene.dt)
    scene.reset(task.object_pose if object_pose is None else object_pose)
    rest_com_z = float(scene.object_pose()[0][2])
    if task.end_step >= window:
        return failed_episode(
            "timeout",
            task.end_step,
            f"demonstration lasts {task.end_step * scene.dt:.1f} s, beyond the {config.window_s:g} s window",
            time.perf_counter() - start,
        )
    try:
        controller.reset(task, scene)
    except (DataFormatError, PluginError) as exc:
        return failed_episode(
            "method_failure", task.end_step, str(exc), time.perf_counter() - start
        )
    if observer is not None:
        observer.start(task, scene)
    com, quat, contacts, targets = [], [], [], []
    grasp_height = rest_com_z + config.criteria.lift_height
    grasped = False  # some step lifted with thumb and finger touching (no gap bridging)
    message = ""
    try:
        for step in range(window):
            action = controller.act(step, scene)
            if step <= task.end_step:
                targets.append(np.array(action, float))
            scene.step(action)
            if observer is not None:
                observer.observe(step, scene)
            position, orientation = scene.object_pose()
            touching = scene.finger_contacts()
            com.append(position)
            quat.append(orientation)
            contacts.append(touching)
            grasped = grasped or bool(
                position[2] >= grasp_height and touching[0] and touching[1:].any()
            )
            if step >= task.end_step and grasped:
                break
    except SimulationUnstableError as exc:
        message = str(exc)
    except PluginError as exc:
        return failed_episode(
            "method_failure", task.end_step, str(exc), time.perf_counter() - start
        )
    fingers = scene.spec.num_fingers
    trace = EpisodeTrace(
        com=np.array(com).reshape(-1, 3),
        quat=np.array(quat).reshape(-1, 4),
        contacts=np.array(contacts, bool).reshape(-1, fingers),
        target_com=task.target_com,
        target_quat=task.target_quat,
        rest_com_z=rest_com_z,
    )
    score = score_episode(trace, config.criteria)
    if message:  # an unstable step ends the episode whatever was scored before it
        score = EpisodeScore(
            score.sr_grasp, False, np.nan, np.nan, score.grasp_step, "unstable", score.max_lift
        )
    quality = target_quality(scene.model, scene.index, np.array(targets)) if targets else None
    return EpisodeResult(
        score, task.end_step, controller.failures, message, time.perf_counter() - start, quality
    )
