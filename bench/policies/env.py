"""The DexH2R training environment: a Gymnasium env over the table-top scenes, one demonstration per episode.

Each reset samples a task (a train demonstration of any seen object, with its precomputed
primitive), puts the object at the demonstration's start pose with the evaluation's seeded
start noise, and starts a :class:`~bench.policies.residual.ResidualEpisode`. An episode ends
at a reset threshold of the reward (``terminated``, the reason in ``info["reset"]``), at an
unstable simulation step or a non-finite observation or reward (``terminated`` with reward 0,
``info["reset"] = "unstable"``), or ``hold_steps`` after the demonstration's end
(``truncated``). The last step's ``info["episode"]`` carries the episode's SR_grasp and
SR_follow (scored with :func:`bench.eval.metrics.score_episode` on what was simulated) and
the sum of each reward term, for the learning curves.
"""

from __future__ import annotations

import logging
import multiprocessing
from collections.abc import Sequence
from typing import Any, ClassVar

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from bench.errors import SimulationUnstableError
from bench.eval.metrics import EpisodeTrace, SuccessCriteria, score_episode
from bench.eval.rollout import EvalConfig, perturbed_pose
from bench.eval.task import Task
from bench.policies.residual import ResidualConfig, ResidualEpisode, reference_fingertips
from bench.scenes.table_top import Scene, SceneConfig, make_scene

log = logging.getLogger(__name__)


def observation_space(example: dict[str, np.ndarray]) -> gym.spaces.Dict:
    """An unbounded float32 Box per state entry of ``example``."""
    return gym.spaces.Dict(
        {
            k: gym.spaces.Box(-np.inf, np.inf, shape=v.shape, dtype=np.float32)
            for k, v in example.items()
        }
    )


class ResidualEnv(gym.Env):
    """DexH2R's residual-policy environment for one embodiment.

    Args:
        embodiment: Embodiment name.
        tasks: Training tasks (built with :func:`bench.eval.task.build_task`).
        catalog: Object names in the shape encoder's order (index = ``object_index``).
        config: Action, state and reward settings.
        scene_config: Scene settings (as the evaluation's).
        eval_config: Start-pose noise and success criteria (as the evaluation's).
        seed: Seeds the task sampling and start noise.
        reference_tips: Each task's reference fingertips (:func:`reference_table`), shared by
            the workers of a vectorised env; None: each env computes them at first use.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": []}

    def __init__(
        self,
        embodiment: str,
        tasks: Sequence[Task],
        catalog: Sequence[str],
        config: ResidualConfig,
        scene_config: SceneConfig,
        eval_config: EvalConfig,
        seed: int = 0,
        reference_tips: Sequence[np.ndarray | None] | None = None,
    ):
        if not tasks:
            raise ValueError(f"{embodiment}: no training tasks")
        self.embodiment = embodiment
        self.tasks = list(tasks)
        self.catalog = list(catalog)
        self.config = config
        self.scene_config = scene_config
        self.eval_config = eval_config
        self.criteria: SuccessCriteria = eval_config.criteria
        self._rng = np.random.default_rng(seed)
        self._scenes: dict[str, Scene] = {}
        self._reference_tips: dict[int, np.ndarray | None] = (
            {} if reference_tips is None else dict(enumerate(reference_tips))
        )
        first = self.tasks[0]
        scene = self._scene(first.demo.object_name)
        episode = ResidualEpisode(first, scene, config, self.catalog.index(scene.object_name))
        self.observation_space = observation_space(episode.observation())
        n = scene.index.num_joints
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        self._episode = episode

    def _scene(self, name: str) -> Scene:
        if name not in self._scenes:
            self._scenes[name] = make_scene(
                self.embodiment, name, config=self.scene_config, share_model=True
            )
        return self._scenes[name]

    def warm_up(self) -> None:
        """Builds every task's scene and reference fingertips now (otherwise each is built at
        the first reset that samples its task): steady-state timing and no stalls later."""
        for index, task in enumerate(self.tasks):
            self._reference(index, task)

    def _reference(self, index: int, task: Task) -> np.ndarray | None:
        if index not in self._reference_tips:
            scene = self._scene(task.demo.object_name)
            self._reference_tips[index] = task_reference(task, scene, self.config.switching_step)
        return self._reference_tips[index]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        index = int(self._rng.integers(len(self.tasks)))
        task = self.tasks[index]
        scene = self._scene(task.demo.object_name)
        reference = self._reference(index, task)
        scene.reset(
            perturbed_pose(task.object_pose, task.target_com[0], self.eval_config, self._rng)
        )
        self._episode = ResidualEpisode(
            task,
            scene,
            self.config,
            self.catalog.index(scene.object_name),
            reference,
        )
        self._trace: dict[str, list[np.ndarray]] = {"com": [], "quat": [], "contacts": []}
        self._returns: dict[str, float] = {}
        return self._episode.observation(), {}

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
        truncated = episode.step > episode.task.end_step + self.config.hold_steps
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


def task_reference(task: Task, scene: Scene, switching_step: int) -> np.ndarray | None:
    """The task's reference fingertips up to t₀ (:func:`reference_fingertips`, from the
    unperturbed start); None when the primitive replayed alone goes unstable (that task then
    has no fingertip reset)."""
    try:
        return reference_fingertips(task, scene, task.demo.lift_frame - switching_step + 1)
    except SimulationUnstableError as exc:
        log.warning("no fingertip reset for %s: %s", task.demo.demo_id, exc)
        return None


_SHARED: tuple[Sequence[Task], dict[str, Scene], int] | None = None
"""What :func:`reference_table` hands its fork workers (inherited, not pickled)."""


def _references_of(indices: Sequence[int]) -> list[np.ndarray | None]:
    assert _SHARED is not None
    tasks, scenes, switching_step = _SHARED
    return [
        task_reference(tasks[i], scenes[tasks[i].demo.object_name], switching_step) for i in indices
    ]


def reference_table(
    tasks: Sequence[Task],
    scenes: dict[str, Scene],
    switching_step: int,
    *,
    processes: int = 2,
    progress: bool = True,
) -> list[np.ndarray | None]:
    """Every task's reference fingertips (:func:`task_reference`), computed once for all the
    workers of a vectorised env, in ``processes`` fork workers, with a progress bar."""
    global _SHARED
    chunks = [range(i, min(i + 16, len(tasks))) for i in range(0, len(tasks), 16)]
    table: list[np.ndarray | None] = []
    _SHARED = (tasks, scenes, switching_step)
    bar = tqdm(total=len(tasks), desc="reference rollouts", unit="task", disable=not progress)
    try:
        with multiprocessing.get_context("fork").Pool(processes) as pool:
            for references in pool.imap(_references_of, chunks):
                table.extend(references)
                bar.update(len(references))
    finally:
        _SHARED = None
        bar.close()
    return table
