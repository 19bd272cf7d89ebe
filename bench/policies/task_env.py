"""What both RL methods' training envs share: one embodiment's tasks in its table-top scenes,
an episode object that a method defines, and the step loop that rolls it out and scores it.

A method's episode (:class:`TaskEpisode`) turns an action into joint targets and gives the
state and reward; :class:`TaskEnv` steps the scene to those targets and ends the episode at a
reset threshold of the reward (``terminated``, the reason in ``info["reset"]``), at an
unstable simulation step or a non-finite observation or reward (``terminated`` with reward 0,
``info["reset"] = "unstable"``), or ``hold_steps`` after the demonstration's end
(``truncated``). The last step's ``info["episode_metrics"]`` carries the episode's SR_grasp
and SR_follow (scored with :func:`bench.eval.metrics.score_episode` on what was simulated)
and the sum of each reward term, for the learning curves. A method's env builds its first
episode (which fixes the spaces) and its resets.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar, Protocol

import gymnasium as gym
import numpy as np

from bench.errors import SimulationUnstableError
from bench.eval.metrics import EpisodeTrace, SuccessCriteria, score_episode
from bench.eval.rollout import EvalConfig
from bench.eval.task import Task
from bench.scenes.table_top import Scene, SceneConfig, make_scene


class TaskEpisode(Protocol):
    """One episode of a method on one task (its scene already reset)."""

    task: Task
    scene: Scene
    step: int
    rest_z: float

    def targets_for(self, action: np.ndarray | None) -> np.ndarray: ...

    def observation(self) -> dict[str, np.ndarray]: ...

    def reward(self) -> tuple[dict[str, float], str | None]: ...


def observation_space(example: dict[str, np.ndarray]) -> gym.spaces.Dict:
    """An unbounded float32 Box per state entry of ``example``."""
    return gym.spaces.Dict(
        {
            k: gym.spaces.Box(-np.inf, np.inf, shape=v.shape, dtype=np.float32)
            for k, v in example.items()
        }
    )


class TaskEnv(gym.Env):
    """The shared part of a training env (module docstring).

    Args:
        embodiment: Embodiment name.
        tasks: Training tasks (built with :func:`bench.eval.task.build_task`).
        scene_config: Scene settings (as the evaluation's).
        eval_config: Start-pose noise and success criteria (as the evaluation's).
        hold_steps: Steps after the demonstration's end before an episode is truncated.
        seed: Seeds the env's generator (task sampling, start noise).
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self,
        embodiment: str,
        tasks: Sequence[Task],
        scene_config: SceneConfig,
        eval_config: EvalConfig,
        *,
        hold_steps: int,
        seed: int = 0,
    ):
        if not tasks:
            raise ValueError(f"{embodiment}: no training tasks")
        self.embodiment = embodiment
        self.tasks = list(tasks)
        self.scene_config = scene_config
        self.eval_config = eval_config
        self.hold_steps = hold_steps
        self.criteria: SuccessCriteria = eval_config.criteria
        self._rng = np.random.default_rng(seed)
        self._scenes: dict[str, Scene] = {}
        self._trace: dict[str, list[np.ndarray]] = {"com": [], "quat": [], "contacts": []}
        self._returns: dict[str, float] = {}

    def _scene(self, name: str) -> Scene:
        if name not in self._scenes:
            self._scenes[name] = make_scene(
                self.embodiment, name, config=self.scene_config, share_model=True
            )
        return self._scenes[name]

    def _reseed(self, seed: int | None) -> None:
        """The start of every reset: Gymnasium's seeding, and the env's generator anew from
        ``seed`` when one is given."""
        gym.Env.reset(self, seed=seed)
        if seed is not None:
            self._rng = np.random.default_rng(seed)

    def _start(self, episode: TaskEpisode) -> None:
        """Makes ``episode`` the env's first one: its state and action spaces."""
        self.observation_space = observation_space(episode.observation())
        n = episode.scene.index.num_joints
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        self._episode = episode

    def _begin(self, episode: TaskEpisode, trace: dict[str, list[np.ndarray]]) -> None:
        """Makes ``episode`` the current one, its trace so far ``trace``."""
        self._episode = episode
        self._trace = trace
        self._returns = {}

    def step(
        self, action: np.ndarray
    ) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        episode = self._episode
        scene = episode.scene
        targets = episode.targets_for(action)
        try:
            scene.step(targets)
            observation = episode.observation()
            terms, reason = episode.reward()
            unstable = not (
                all(np.isfinite(v).all() for v in observation.values())
                and np.isfinite(list(terms.values())).all()
            )
        except SimulationUnstableError:
            unstable = True
        if unstable:
            observation = {
                k: np.zeros(s.shape, np.float32) for k, s in self.observation_space.items()
            }
            terms, reason = {}, "unstable"
        else:
            com, quat = scene.object_pose()
            self._trace["com"].append(com)
            self._trace["quat"].append(quat)
            self._trace["contacts"].append(scene.finger_contacts())
        for name, value in terms.items():
            self._returns[name] = self._returns.get(name, 0.0) + value
        terminated = reason is not None
        truncated = episode.step > episode.task.end_step + self.hold_steps
        info: dict[str, Any] = {"reset": reason}
        if terminated or truncated:
            info["episode_metrics"] = self._episode_metrics(reason)
        return observation, float(sum(terms.values())), terminated, truncated, info

    def _episode_metrics(self, reason: str | None) -> dict[str, float]:
        task = self._episode.task
        fingers = self._episode.scene.spec.num_fingers
        trace = EpisodeTrace(
            com=np.array(self._trace["com"]).reshape(-1, 3),
            quat=np.array(self._trace["quat"]).reshape(-1, 4),
            contacts=np.array(self._trace["contacts"], bool).reshape(-1, fingers),
            target_com=task.target_com,
            target_quat=task.target_quat,
            rest_com_z=self._episode.rest_z,
        )
        score = score_episode(trace, self.criteria)
        metrics = {
            "sr_grasp": float(score.sr_grasp),
            "sr_follow": float(score.sr_follow and reason != "unstable"),
            "length": float(self._episode.step),
            "unstable": float(reason == "unstable"),
        }
        metrics.update({f"reward/{k}": v for k, v in self._returns.items()})
        return metrics
