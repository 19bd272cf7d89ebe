"""The method contract: a method's declared entry, what it gets to build itself, and a
retargeter as a controller.

Every method is a :class:`MethodEntry`: its name, kind, ``build(context, **options)`` and the
optional declarations the harness reads (its option classes, whether it learns from the train
split, the subset of a cell's demonstrations it is evaluated on). Policies register entries
(:data:`bench.policies.POLICIES`); retargeters register their classes
(:data:`bench.retargeters.RETARGETERS`, a layer below this one), which the harness turns into
entries that roll them out open loop through :class:`OpenLoopRetargeting`
(:func:`bench.harness.methods.method_entry`). Every method is rolled out by
:func:`bench.eval.rollout.run_episode` on the same tasks. A learned method records a finished
training through ``context.record_training``, a callback the harness supplies; it never opens
the results store itself.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

from bench.eval.rollout import Controller, EvalConfig
from bench.eval.task import Task
from bench.human.demonstration import Demonstration
from bench.human.pipeline import DataConfig, PreparedData
from bench.retargeters import Retargeter
from bench.retargeters.kinematics import RobotKinematics
from bench.scenes.table_top import Scene, SceneConfig

TrainingRecorder = Callable[[Mapping[str, Any], Path], None]
"""``record(values, run_dir)``: stores a finished training. ``values`` are the run's entries
of its record (``TrainingSummary.record_values``: run, method, time, iterations, steps,
provenance); the harness adds the cell's (embodiment, variant, budget, seed) and copies the
run's learning curves from ``run_dir``."""


@dataclass(frozen=True, kw_only=True)
class MethodContext:
    """What a method may use to build itself for one embodiment.

    Attributes:
        kinematics: FK and Jacobians of the embodiment (on a scene's model).
        data: The prepared human data without augmented copies (test splits, train originals).
        data_config: The data config; a method that trains on the augmented train split
            prepares it with ``prepare_data(embodiment, data_config)``.
        seed: The cell's seed.
        budget: The budget settings (``training.<method>``: training sizes).
        scene_config, eval_config: The cell's scene and evaluation settings (a learned method
            trains in the same scenes, with the same start noise and success criteria).
        variant: The cell's variant (``default`` or an ablation).
        record_training: Where a learned method records each training it used
            (:data:`TrainingRecorder`); None: not recorded.
    """

    kinematics: RobotKinematics
    data: PreparedData
    data_config: DataConfig
    seed: int
    budget: Mapping[str, Any]
    scene_config: SceneConfig = field(default_factory=SceneConfig)
    eval_config: EvalConfig = field(default_factory=EvalConfig)
    variant: str = "default"
    record_training: TrainingRecorder | None = None


MethodKind = Literal["retargeter", "policy"]
"""``retargeter``: kinematic, the whole demonstration retargeted at reset and replayed open
loop; ``policy``: learned, closed loop."""

DemonstrationSubset = Callable[[Sequence[Demonstration], Mapping[str, Any]], list[Demonstration]]
"""``subset(demos, budget)``: the demonstrations of a cell (``demos``, the budget's selection)
that a method is evaluated on; ``budget`` is the cell's budget as a mapping."""


@dataclass(frozen=True, kw_only=True)
class MethodEntry:
    """A method as the harness runs it, declared once.

    Attributes:
        name: Registry name (``method=<name>``, options at ``methods.<name>``).
        kind: :data:`MethodKind`.
        build: ``build(context, **options) -> Controller``, the method for one cell; for a
            retargeter that learns, ``options`` carry the train split's keypoints.
        config_class: The ``kw_only`` dataclass of ``methods.<name>``, built from the job's
            config before any cell runs (None: checked when the method builds).
        training_class: The dataclass of ``budget.training.<name>``, for a policy's training
            sizes (None: a budget entry is checked against ``config_class``'s ``training``
            field, for a retargeter that learns).
        needs_training_data: The method learns from the train split's keypoints (GeoRT).
        prepare_robot: ``prepare_robot(kinematics, **options)`` fills the method's caches that
            depend on the robot alone, before the train split exists (GeoRT's neural FK);
            None: it has none.
        select_demonstrations: The subset of a cell's demonstrations it is evaluated on
            (:data:`DemonstrationSubset`; ViViDex-SP, one policy per trajectory); None: all
            that the budget selects.
    """

    name: str
    kind: MethodKind
    build: Callable[..., Controller]
    config_class: type | None = None
    training_class: type | None = None
    needs_training_data: bool = False
    prepare_robot: Callable[..., None] | None = None
    select_demonstrations: DemonstrationSubset | None = None


class OpenLoopRetargeting:
    """A retargeter as a controller: retargets the whole demonstration at reset, then replays it.

    No human correction and no feedback: step t gets the targets of frame t; after the
    demonstration's last frame its targets are held.
    """

    def __init__(self, retargeter: Retargeter):
        self.retargeter = retargeter
        self.name = retargeter.name
        self._targets = np.zeros((0, 0))

    def reset(self, task: Task, scene: Scene) -> None:
        self._targets = self.retargeter.retarget(task.demo, scene.home).q

    def act(self, step: int, scene: Scene) -> np.ndarray:
        return self._targets[min(step, len(self._targets) - 1)]

    @property
    def failures(self) -> int:
        return self.retargeter.failures


def training_keypoints(data: PreparedData) -> np.ndarray:
    """(M, 21, 3) every frame of the train split's original (not augmented) demonstrations."""
    originals = [d.keypoints for d in data.train if "parent_id" not in d.metadata]
    return np.concatenate(originals) if originals else np.zeros((0, 21, 3))
