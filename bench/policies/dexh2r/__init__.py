"""DexH2R (paper Sec. III): Position-retargeting primitives plus one residual PPO policy per embodiment.

One policy is trained per (embodiment, method config, training budget, data, scene, seed) on
the train split of every seen object (with its augmented copies unless ``augmented_data`` is
false) and cached by the hash of that config under ``cache_dir()/policies/dexh2r/``, so a
sweep trains it once: the first cell that needs it trains it while parallel cells wait on a
file lock, then every cell loads it. Its training record and learning curves go to the
results store (``training/<run>.json``, ``.csv``, ``.png``) for table_time and the notes.
"""

from __future__ import annotations

import json
import logging
from collections import Counter
from dataclasses import asdict, dataclass, field, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

from bench.config import dataclass_from_cfg, require
from bench.errors import DataFormatError
from bench.eval.contract import MethodContext, MethodEntry
from bench.eval.rollout import EvalConfig
from bench.eval.task import Task, build_task, primitive_settings
from bench.fingerprint import code_fingerprint
from bench.human.demonstration import Demonstration
from bench.human.pipeline import data_settings, prepare_data
from bench.objects import (
    MIRRORED_SUFFIX,
    OBJECTS,
    YCB_NAMES,
    center_of_mass_offset,
    object_key,
    surface_points,
)
from bench.paths import cache_dir, content_key, file_lock
from bench.policies import POLICIES
from bench.policies.dexh2r.env import ResidualEnv, reference_table
from bench.policies.dexh2r.networks import DexH2RExtractor
from bench.policies.dexh2r.observations import FUTURE_FRAMES
from bench.policies.dexh2r.residual import ResidualConfig, ResidualEpisode
from bench.policies.dexh2r.rewards import RewardConfig
from bench.policies.ppo.training import (
    PPOConfig,
    TrainedPolicy,
    TrainingSummary,
    is_finished,
    load_policy,
    load_summary,
    result_settings,
    train_ppo,
    training_scene,
)
from bench.retargeters.kinematics import RobotKinematics
from bench.scenes.table_top import Scene, SceneConfig, make_scene, scene_settings

log = logging.getLogger(__name__)

TRAINING_VERSION = 1
"""Part of every run key: bump it when training changes what it produces."""


def shape_catalog() -> tuple[str, ...]:
    """Objects the shape encoder knows, in index order: the 20 YCB objects, then the objects
    registered from mesh files (:mod:`bench.objects.config`) by name (not the mirror images
    that only a left hand's synthetic data is generated on)."""
    others = {n for n in OBJECTS.names() if not n.endswith(MIRRORED_SUFFIX)} - set(YCB_NAMES)
    return YCB_NAMES + tuple(sorted(others))


@dataclass(frozen=True, kw_only=True)
class DexH2RConfig:
    """DexH2R's method config (``conf/policy/dexh2r.yaml``; ablations switch its flags).

    Attributes:
        switching_step: t₀ = lift frame − switching_step (the paper's 15).
        augmented_data: Train on the augmented train split (false: no_aug).
        primitives: Add primitive actions (false: no_prim).
        contacts: Finger contacts in the state (false: no_contact).
        dense_reward: The dense hand and reaching terms (false: no_dense_reward).
        residual_scale: |a^r| ≤ residual_scale · v_max · dt.
        hold_steps: Training episodes go on this many steps past the demonstration's end.
        reward: The reward table.
    """

    switching_step: int = 15
    augmented_data: bool = True
    primitives: bool = True
    contacts: bool = True
    dense_reward: bool = True
    residual_scale: float = 0.5
    hold_steps: int = 5
    reward: RewardConfig = field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        for key in ("switching_step", "hold_steps"):
            require(getattr(self, key) >= 0, key, getattr(self, key), "an integer >= 0")
        require(self.residual_scale >= 0, "residual_scale", self.residual_scale, "a scale >= 0")

    def residual(self) -> ResidualConfig:
        return ResidualConfig(
            residual_scale=self.residual_scale,
            primitives=self.primitives,
            contacts=self.contacts,
            switching_step=self.switching_step,
            hold_steps=self.hold_steps,
            reward=replace(self.reward, dense=self.dense_reward),
        )


@dataclass(frozen=True, kw_only=True)
class DexH2RTraining(PPOConfig):
    """A budget's ``training.dexh2r``: PPO settings plus the train-set size.

    Attributes:
        max_train_demos: Train on a seeded subset of this many train demonstrations
            (originals and augmented copies alike); None: all of them.
    """

    max_train_demos: int | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        require(
            self.max_train_demos is None or self.max_train_demos >= 1,
            "max_train_demos",
            self.max_train_demos,
            "an integer >= 1, or null for all",
        )


def shape_clouds(scale: float, count: int = 1024) -> np.ndarray:
    """(M, count, 3) surface clouds of the catalog objects scaled by ``scale``, centred on their COM."""
    return np.stack(
        [
            surface_points(name, count, scale) - center_of_mass_offset(name, scale)
            for name in shape_catalog()
        ]
    ).astype(np.float32)


def training_tasks(
    demos: list[Demonstration], scenes: dict[str, Scene]
) -> tuple[list[Task], Counter[str]]:
    """Tasks of ``demos`` in their objects' scenes, and the count of each reason one was left out.

    Left out: a demonstration shorter than φ + 1 steps at the control rate, one whose lift
    frame is its last frame (no lift to follow), or one with unrecoverable keypoint gaps.
    """
    tasks: list[Task] = []
    excluded: Counter[str] = Counter()
    for demo in demos:
        scene = scenes[demo.object_name]
        kinematics = RobotKinematics(scene.model, scene.index, scene.spec)
        try:
            task = build_task(demo, kinematics, scene.home, scale=scene.object_scale, dt=scene.dt)
        except DataFormatError:
            excluded["keypoint gaps"] += 1
            continue
        if task.end_step < FUTURE_FRAMES:
            excluded[f"shorter than phi + 1 = {FUTURE_FRAMES + 1} steps"] += 1
        elif task.demo.lift_frame >= task.end_step:
            excluded["no lift frame before the end"] += 1
        else:
            tasks.append(task)
    return tasks, excluded


def run_key(payload: dict[str, Any]) -> str:
    """16 hex digits of sha256 over the run's JSON config."""
    return content_key(payload)


def _make_env(
    seed: int,
    *,
    embodiment: str,
    tasks: list[Task],
    config: ResidualConfig,
    scene_config: SceneConfig,
    eval_config: EvalConfig,
    reference_tips: list[np.ndarray | None] | None = None,
) -> ResidualEnv:
    return ResidualEnv(
        embodiment, tasks, shape_catalog(), config, scene_config, eval_config, seed, reference_tips
    )


class ResidualPolicyController:
    """A trained residual policy as a closed-loop controller of the evaluation harness."""

    name = "dexh2r"

    def __init__(self, policy: TrainedPolicy, config: ResidualConfig):
        self.policy = policy
        self.config = config
        self._episode: ResidualEpisode | None = None

    def reset(self, task: Task, scene: Scene) -> None:
        self._episode = ResidualEpisode(
            task, scene, self.config, shape_catalog().index(scene.object_name)
        )

    def act(self, step: int, scene: Scene) -> np.ndarray:
        assert self._episode is not None and self._episode.step == step
        return self._episode.targets_for(self.policy.act(self._episode.observation()))

    @property
    def failures(self) -> int:
        return 0


def train_dexh2r(
    embodiment: str,
    config: DexH2RConfig,
    training: DexH2RTraining,
    context: MethodContext,
    *,
    scene_config: SceneConfig,
    eval_config: EvalConfig,
    progress: bool = True,
) -> tuple[Path, TrainingSummary]:
    """The run folder of the policy for this config, training it first if no finished run exists."""
    data_config = replace(context.data_config, augment=config.augmented_data)
    payload = {
        "version": TRAINING_VERSION,
        "embodiment_spec": repr(context.kinematics.spec),
        "method": asdict(config),
        "primitive": primitive_settings(scene_config.control_dt),
        "training": result_settings(asdict(training)),
        "data": data_settings(data_config),
        "scene": scene_settings(scene_config),
        "eval": asdict(eval_config),
        "seed": context.seed,
    }
    if shape_catalog() != YCB_NAMES:  # mesh objects widen the encoder's buffer
        payload["shape_catalog"] = object_key(shape_catalog())
    key = run_key(payload)
    run_dir = cache_dir() / "policies" / "dexh2r" / embodiment / key
    with file_lock(run_dir.with_suffix(".lock")):
        if not is_finished(run_dir):
            run_dir.mkdir(parents=True, exist_ok=True)
            record = {**payload, "fingerprint": code_fingerprint()}  # provenance, not in the key
            (run_dir / "config.json").write_text(json.dumps(record, indent=2, default=str))
            demos = list(prepare_data(embodiment, data_config).train)
            if training.max_train_demos is not None and len(demos) > training.max_train_demos:
                rng = np.random.default_rng(context.seed)
                picks = sorted(rng.choice(len(demos), training.max_train_demos, replace=False))
                demos = [demos[i] for i in picks]
            train_scene = training_scene(training, scene_config, "dexh2r")
            scenes = {
                name: make_scene(embodiment, name, config=train_scene, share_model=True)
                for name in sorted({d.object_name for d in demos})
            }
            tasks, excluded = training_tasks(demos, scenes)
            log.info(
                "%s: %d training tasks; left out: %s",
                embodiment,
                len(tasks),
                dict(excluded) or "none",
            )
            (run_dir / "tasks.json").write_text(
                json.dumps({"tasks": len(tasks), "excluded": dict(excluded)}, indent=2)
            )
            residual = config.residual()
            make_env = partial(
                _make_env,
                embodiment=embodiment,
                tasks=tasks,
                config=residual,
                scene_config=train_scene,
                eval_config=eval_config,
                reference_tips=_cached_references(run_dir, tasks, scenes, residual, progress),
            )
            scale = next(iter(scenes.values())).object_scale
            variant = "" if context.variant == "default" else f" {context.variant}"
            train_ppo(
                run_dir,
                make_env,
                training,
                seed=context.seed,
                policy_kwargs={
                    "features_extractor_class": DexH2RExtractor,
                    "features_extractor_kwargs": {"point_clouds": shape_clouds(scale)},
                },
                title=f"dexh2r {embodiment}{variant} seed {context.seed}",
                progress=progress,
            )
    return run_dir, load_summary(run_dir)


def _cached_references(
    run_dir: Path,
    tasks: list[Task],
    scenes: dict[str, Scene],
    config: ResidualConfig,
    progress: bool,
) -> list[np.ndarray | None]:
    """The tasks' reference fingertips, computed once per run (kept for a resumed training).

    Stored as ``references.npz`` (``ref<i>`` for each task that has one), read without pickle.
    """
    path = run_dir / "references.npz"
    if path.is_file():
        with np.load(path, allow_pickle=False) as data:
            return [data.get(f"ref{i}") for i in range(len(tasks))]
    table = reference_table(tasks, scenes, config.switching_step, progress=progress)
    tmp = run_dir / "references.tmp.npz"
    np.savez(tmp, **{f"ref{i}": ref for i, ref in enumerate(table) if ref is not None})
    tmp.replace(path)
    return table


def dexh2r_policy(context: MethodContext, **options: Any) -> ResidualPolicyController:
    """The DexH2R controller for ``context``'s embodiment (``options``: :class:`DexH2RConfig`).

    Its training settings are the budget's ``training.dexh2r`` (:class:`DexH2RTraining`).
    """
    config = dataclass_from_cfg(DexH2RConfig, options, "methods.dexh2r")
    training = dataclass_from_cfg(
        DexH2RTraining, context.budget.get("training", {}).get("dexh2r"), "budget.training.dexh2r"
    )
    embodiment = context.kinematics.spec.name
    run_dir, summary = train_dexh2r(
        embodiment,
        config,
        training,
        context,
        scene_config=context.scene_config,
        eval_config=context.eval_config,
    )
    if context.record_training is not None:
        context.record_training(summary.record_values(run_dir.name, "dexh2r"), run_dir)
    return ResidualPolicyController(_load_cached(run_dir), config.residual())


_LOADED: dict[Path, TrainedPolicy] = {}


def _load_cached(run_dir: Path) -> TrainedPolicy:
    """The policy of ``run_dir``, loaded once per process (a cell builds a controller per object)."""
    if run_dir not in _LOADED:
        _LOADED[run_dir] = load_policy(run_dir)
    return _LOADED[run_dir]


POLICIES.register(
    "dexh2r",
    MethodEntry(
        name="dexh2r",
        kind="policy",
        build=dexh2r_policy,
        config_class=DexH2RConfig,
        training_class=DexH2RTraining,
    ),
)
