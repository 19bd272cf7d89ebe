"""The DexH2R training environment: a Gymnasium env over the table-top scenes, one demonstration per episode.

Each reset samples a task (a train demonstration of any seen object, with its precomputed
primitive), puts the object at the demonstration's start pose with the evaluation's seeded
start noise, and starts a :class:`~bench.policies.dexh2r.residual.ResidualEpisode`; the step
loop, its endings and the episode metrics are :class:`~bench.policies.task_env.TaskEnv`'s.
"""

from __future__ import annotations

import logging
import multiprocessing
from collections.abc import Sequence
from typing import Any

import numpy as np
from tqdm import tqdm

from bench.errors import SimulationUnstableError
from bench.eval.rollout import EvalConfig, start_pose
from bench.eval.task import Task
from bench.policies.dexh2r.residual import ResidualConfig, ResidualEpisode, reference_fingertips
from bench.policies.task_env import TaskEnv
from bench.scenes.table_top import Scene, SceneConfig

log = logging.getLogger(__name__)


class ResidualEnv(TaskEnv):
    """DexH2R's residual-policy environment for one embodiment (:class:`TaskEnv`'s step loop
    over :class:`~bench.policies.dexh2r.residual.ResidualEpisode`).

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
        super().__init__(
            embodiment, tasks, scene_config, eval_config, hold_steps=config.hold_steps, seed=seed
        )
        self.catalog = list(catalog)
        self.config = config
        self._reference_tips: dict[int, np.ndarray | None] = (
            {} if reference_tips is None else dict(enumerate(reference_tips))
        )
        first = self.tasks[0]
        scene = self._scene(first.demo.object_name)
        self._start(ResidualEpisode(first, scene, config, self.catalog.index(scene.object_name)))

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
        self._reseed(seed)
        index = int(self._rng.integers(len(self.tasks)))
        task = self.tasks[index]
        scene = self._scene(task.demo.object_name)
        reference = self._reference(index, task)
        scene.reset(start_pose(task, scene, self.eval_config, self._rng))
        episode = ResidualEpisode(
            task, scene, self.config, self.catalog.index(scene.object_name), reference
        )
        self._begin(episode, {"com": [], "quat": [], "contacts": []})
        return episode.observation(), {}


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
