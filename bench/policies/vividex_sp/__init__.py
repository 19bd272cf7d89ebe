"""ViViDex-SP (Chen et al., ICRA 2025): the state policy of ViViDex, one PPO policy per trajectory.

The paper's baseline, adapted to our arm-mounted hands with joint position servos at 10 Hz
on the :class:`~bench.eval.task.Task`'s time base (``research/methods.md`` §4):

1. **Pre-grasp frame P.** ViViDex replays the retargeted trajectory and takes the last frame
   with no robot–object contact. We replay the task's primitive (Position retargeting, the
   same trajectory DexH2R uses) alone in the scene from the unperturbed start and take the
   last step after which no robot geom touches the object, capped by the demonstration's own
   pre-contact step ``contact_frame − 1`` (``pregrasp: both``, the default; ``replay`` or
   ``contact_frame`` use one of the two). A trajectory without a pre-grasp frame (contact from
   the first step), with P < ``min_pregrasp_step`` (ViViDex drops pregrasp_step < 7) or
   without steps after P is excluded: its episode fails with ``method_failure`` and the reason
   in its message (:class:`~bench.errors.DataFormatError` raised from ``reset``), and the
   controller counts the reasons (``excluded``).
2. **Control.** Steps 0…P follow the primitive, x_t = q^p_t. From P + 1 on the policy's
   output u_t ∈ [−1, 1]^n moves the joint targets,
   x_t = clip(x_{t−1} + s ⊙ u_t, q_min, q_max), s = ``action_scale`` · v_max · dt:
   zero output holds the pre-grasp pose, the counterpart with our arm of ViViDex's absolute
   mapping of [−1, 1] to the control range with its bias at the initial pose, and the
   targets move no faster than the velocity limits. No human-hand input.
3. **State** (ViViDex's ``state`` observation, adapted; one flat vector, entry ``state``):
   joint positions, velocities and current targets (the targets because the action moves
   them, and the servos lag them), the object's centre of mass, orientation (wxyz) and
   free-joint velocity (6), the demonstrated centre of mass and orientation 1, 5 and 10 steps
   after the step just taken (clamped to the last frame), palm − object (3), fingertips −
   object (F·3), palm − final goal (3), object − final goal (3) and sin/cos(k·t/T) for
   k = 1, 4, 6, 8 (T the demonstration's length in steps).
4. **Reward** :mod:`bench.policies.vividex_sp.rewards` (ViViDex ``ObjectMimic``) after P,
   with the primitive's fingertips through forward kinematics as the reference hand; an
   episode terminates when the object is 0.25 m from its trajectory and is truncated
   ``hold_steps`` after the demonstration's end.
5. **Training.** One policy per evaluated test trajectory, trained with
   :func:`bench.policies.ppo.training.train_ppo` on :class:`StatePolicyEnv` (each episode starts
   at the task's start with the evaluation's start-pose noise) and cached under
   ``cache_dir()/policies/vividex_sp/<embodiment>/<key>``, the key hashing the trajectory's id
   and content, the embodiment spec, method and training config, scene and evaluation
   config and the seed. The harness builds one controller per object, so the controller
   trains or loads lazily in ``reset`` by the task's trajectory, under a file lock (parallel
   cells wait for a policy another one trains), and records each policy's training in the
   results store. The policy network is SB3's MLP (CombinedExtractor on the one flat entry,
   then pi/vf [256, 128]).

The budget's ``max_trajectories`` (:class:`ViViDexSPTraining`) limits each cell to a fixed
subset of its demonstrations: those with the smallest sha256(``subset_seed``:demo id), the same
for every seed. :func:`evaluation_subset` (its entry's ``select_demonstrations``)
picks it from a cell's demonstrations; an episode of a demonstration outside it fails with a
message saying so.
"""

from __future__ import annotations

import hashlib
import json
import logging
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path
from typing import Any, Literal

import mujoco
import numpy as np

from bench.config import dataclass_from_cfg, require
from bench.errors import DataFormatError, SimulationUnstableError
from bench.eval.contract import MethodContext, MethodEntry
from bench.eval.rollout import EvalConfig, start_pose
from bench.eval.selection import SPLITS, BudgetConfig, select_demonstrations
from bench.eval.task import Task, primitive_settings
from bench.fingerprint import code_fingerprint
from bench.human.demonstration import Demonstration
from bench.paths import cache_dir, file_lock
from bench.policies import POLICIES
from bench.policies.dexh2r import run_key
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
from bench.policies.task_env import TaskEnv
from bench.policies.vividex_sp.rewards import MimicRewardConfig, MimicState, mimic_terms
from bench.policies.vividex_sp.rewards import termination_reason as mimic_termination
from bench.retargeters.kinematics import RobotKinematics
from bench.scenes.table_top import Scene, SceneConfig, make_scene, scene_settings

log = logging.getLogger(__name__)

METHOD = "vividex_sp"
TRAINING_VERSION = 1
"""Part of every run key: bump it when training changes what it produces."""
GOAL_OFFSETS = (1, 5, 10)
"""Steps after the step just taken whose demonstrated object pose the state carries."""
TIME_FREQUENCIES = (1.0, 4.0, 6.0, 8.0)
"""k of the time features sin/cos(k·t/T)."""
PREGRASP_RETRIES = 5
"""Training resets that may go unstable in the pre-grasp replay before one raises."""


@dataclass(frozen=True, kw_only=True)
class ViViDexSPConfig:
    """ViViDex-SP's method config (``conf/policy/vividex_sp.yaml``).

    Attributes:
        pregrasp: How P is found: ``both`` (the earlier of the two below), ``replay`` (last
            step before the primitive, replayed alone, touches the object) or
            ``contact_frame`` (the demonstration's ``contact_frame − 1``).
        min_pregrasp_step: Trajectories with P below this are excluded (ViViDex: 7).
        action_scale: |x_t − x_{t−1}| ≤ action_scale · v_max · dt per joint after P.
        hold_steps: Training episodes go on this many steps past the demonstration's end.
        reward: The ``ObjectMimic`` weights and thresholds.
    """

    pregrasp: Literal["both", "replay", "contact_frame"] = "both"
    min_pregrasp_step: int = 7
    action_scale: float = 0.25
    hold_steps: int = 5
    reward: MimicRewardConfig = field(default_factory=MimicRewardConfig)

    def __post_init__(self) -> None:
        for key in ("min_pregrasp_step", "hold_steps"):
            require(getattr(self, key) >= 0, key, getattr(self, key), "an integer >= 0")
        require(self.action_scale > 0, "action_scale", self.action_scale, "a scale > 0")


@dataclass(frozen=True, kw_only=True)
class ViViDexSPTraining(PPOConfig):
    """A budget's ``training.vividex_sp``: PPO settings per trajectory, plus the subset size.

    The defaults are ViViDex's PPO (``agent/ppo.yaml``) but for the numbers of steps and of
    environments (PPOConfig's; ViViDex runs 32, as budget paper does).

    Attributes:
        max_trajectories: Train and evaluate at most this many demonstrations per cell (a
            fixed subset, see the module docstring); None: every demonstration of the cell.
        subset_seed: Seeds that subset.
    """

    n_steps: int = 128
    batch_size: int = 256
    n_epochs: int = 5
    learning_rate: float = 1e-5
    gamma: float = 0.95
    gae_lambda: float = 0.95
    ent_coef: float = 0.001
    log_std_init: float = -1.6
    net_arch: tuple[int, ...] = (256, 128)
    max_trajectories: int | None = None
    subset_seed: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        require(
            self.max_trajectories is None or self.max_trajectories >= 1,
            "max_trajectories",
            self.max_trajectories,
            "an integer >= 1, or null for all",
        )
        require(self.subset_seed >= 0, "subset_seed", self.subset_seed, "an integer >= 0")


# --- the trajectory: pre-grasp frame, exclusions, reference hand -------------------------


def replay_pregrasp_step(task: Task, scene: Scene, last: int | None = None) -> int:
    """The last step t after which the primitive replayed alone has not touched the object.

    The scene is reset to the task's unperturbed start and steps 0, 1, … of ``task.primitive``
    are applied; the replay stops at the first robot–object contact (P = its step − 1), at an
    unstable step (the same) or after step ``last`` (default: the demonstration's end). −1: the
    robot touches the object before or at step 0.
    """
    last = task.end_step if last is None else min(last, task.end_step)
    scene.reset(task.object_pose)
    if scene.robot_object_contact():
        return -1
    for t in range(last + 1):
        try:
            scene.step(task.primitive[t])
        except SimulationUnstableError:
            return t - 1
        if scene.robot_object_contact():
            return t - 1
    return last


def pregrasp_step(task: Task, scene: Scene, method: str = "both") -> int:
    """P of ``task`` by ``method`` (:attr:`ViViDexSPConfig.pregrasp`); replays in ``scene``."""
    demonstrated = task.demo.contact_frame - 1
    if method == "contact_frame":
        return demonstrated
    if method == "replay":
        return replay_pregrasp_step(task, scene)
    if method == "both":
        return min(demonstrated, replay_pregrasp_step(task, scene, demonstrated + 1))
    raise ValueError(f"pregrasp must be both, replay or contact_frame; got {method!r}")


def exclusion_reason(task: Task, pregrasp: int, min_pregrasp_step: int) -> str | None:
    """Why ``task`` with pre-grasp step ``pregrasp`` cannot be trained, or None."""
    if pregrasp < 0:
        return "no pre-grasp frame (hand-object contact from the first step)"
    if pregrasp < min_pregrasp_step:
        return f"too short before the grasp (pre-grasp step {pregrasp} < {min_pregrasp_step})"
    if pregrasp >= task.end_step:
        return f"no steps after the pre-grasp frame (pre-grasp step {pregrasp}, last step {task.end_step})"
    return None


def reference_fingertips(task: Task, kinematics: RobotKinematics) -> np.ndarray:
    """(T, F, 3) fingertips of the primitive's joint targets through forward kinematics."""
    fingers = kinematics.spec.num_fingers
    return np.array([kinematics.keypoints(q)[:fingers] for q in task.primitive])


def trajectory_digest(demo: Demonstration) -> str:
    """sha256 of the demonstration's content (arrays rounded to 1 µm / 1e-6)."""
    digest = hashlib.sha256()
    digest.update(f"{demo.demo_id}|{demo.object_name}|{demo.fps}|".encode())
    digest.update(f"{demo.contact_frame}|{demo.lift_frame}|{demo.num_frames}".encode())
    for array in (demo.keypoints, demo.object_pos, demo.object_quat):
        digest.update((np.round(np.asarray(array, float), 6) + 0.0).tobytes())
    return digest.hexdigest()


# --- one episode: targets, state, reward -------------------------------------------------


def object_velocity(scene: Scene) -> np.ndarray:
    """The object's free-joint velocity (6,): linear (table frame), then angular."""
    joint = mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_JOINT, "object_free")
    address = int(scene.model.jnt_dofadr[joint])
    return scene.data.qvel[address : address + 6].copy()


def time_features(step: int, length: int) -> np.ndarray:
    """sin(k·t/T), then cos(k·t/T), for k in :data:`TIME_FREQUENCIES`: (8,)."""
    phase = np.asarray(TIME_FREQUENCIES) * step / max(length, 1)
    return np.concatenate([np.sin(phase), np.cos(phase)])


class StatePolicyEpisode:
    """Targets, state and reward of one ViViDex-SP episode of ``task`` (scene at its start state).

    The interface of :class:`~bench.policies.dexh2r.residual.ResidualEpisode` that
    :class:`~bench.policies.task_env.TaskEnv` steps: ``targets_for``, ``observation``,
    ``reward``, ``step``, ``task``, ``scene``, ``rest_z``.

    Args:
        task: The evaluation task.
        scene: The scene, at the episode's start state.
        config: Method settings.
        pregrasp: P: steps 0…P follow the primitive.
        reference_tips: (T, F, 3) reference fingertips (:func:`reference_fingertips`).
    """

    def __init__(
        self,
        task: Task,
        scene: Scene,
        config: ViViDexSPConfig,
        pregrasp: int,
        reference_tips: np.ndarray,
    ):
        self.task = task
        self.scene = scene
        self.config = config
        self.pregrasp = pregrasp
        self.reference_tips = reference_tips
        self.length = task.end_step + 1
        self.rest_z = float(scene.object_pose()[0][2])
        v_max = scene.spec.velocity_limits(scene.index.num_joints)
        self.scale = config.action_scale * v_max * scene.dt
        self.step = 0
        self.targets = scene.home.copy()

    def _frame(self, step: int) -> int:
        return int(np.clip(step, 0, self.length - 1))

    def targets_for(self, action: np.ndarray | None) -> np.ndarray:
        """x_t of the current step t (the primitive's up to P, else moved by ``action``); advances t."""
        if self.step <= self.pregrasp:
            self.targets = self.task.primitive[self._frame(self.step)].copy()
        else:
            assert action is not None, "the policy acts after the pre-grasp frame"
            delta = np.clip(np.asarray(action, float), -1.0, 1.0) * self.scale
            self.targets = np.clip(
                self.targets + delta, self.scene.index.lower, self.scene.index.upper
            )
        self.step += 1
        return self.targets

    def observation(self) -> dict[str, np.ndarray]:
        """The state at the scene's current state, before step ``self.step``: ``{"state": (d,)}``."""
        scene, task = self.scene, self.task
        com, quat = scene.object_pose()
        last = self.step - 1  # the step just taken
        goals = [self._frame(last + k) for k in GOAL_OFFSETS]
        palm = scene.palm_position()
        tips = scene.robot_keypoints()[: scene.spec.num_fingers]
        final = task.target_com[-1]
        state = np.concatenate(
            [
                scene.joint_positions(),
                scene.data.qvel[scene.index.dof_adr],
                self.targets,
                com,
                quat,
                object_velocity(scene),
                np.concatenate([task.target_com[goals], task.target_quat[goals]], axis=1).ravel(),
                palm - com,
                (tips - com).ravel(),
                palm - final,
                com - final,
                time_features(self.step, self.length),
            ]
        )
        return {"state": state.astype(np.float32)}

    def reward_state(self) -> MimicState:
        """The reward's view of the step just taken (t = ``self.step − 1``)."""
        frame = self._frame(self.step - 1)
        scene = self.scene
        com, quat = scene.object_pose()
        return MimicState(
            touching=scene.robot_object_contact(),
            finger_contacts=scene.finger_contacts(),
            com=com,
            quat=quat,
            target_com=self.task.target_com[frame],
            target_quat=self.task.target_quat[frame],
            start_z=self.rest_z,
            target_start_z=float(self.task.target_com[0, 2]),
            tips=scene.robot_keypoints()[: scene.spec.num_fingers],
            reference_tips=self.reference_tips[frame],
        )

    def reward(self) -> tuple[dict[str, float], str | None]:
        """Reward terms of the step just taken and why the episode terminates (or None)."""
        state = self.reward_state()
        reward = self.config.reward
        return mimic_terms(state, reward), mimic_termination(state, reward)


# --- the training environment ------------------------------------------------------------


class StatePolicyEnv(TaskEnv):
    """ViViDex-SP's training environment: one trajectory, episodes from its start.

    :class:`~bench.policies.task_env.TaskEnv`'s step loop, scene cache and episode metrics
    over a :class:`StatePolicyEpisode`: ``reset`` puts the object at the task's start pose with
    the evaluation's seeded start noise, runs steps 0…P of the primitive (the pre-grasp phase,
    no decisions of the policy; they are part of the scored trace) and returns the state before
    step P + 1.

    Args:
        embodiment: Embodiment name.
        task: The trajectory.
        pregrasp: Its pre-grasp step P.
        reference_tips: (T, F, 3) reference fingertips.
        config: Method settings.
        scene_config, eval_config: As the evaluation's.
        seed: Seeds the start noise.
    """

    def __init__(
        self,
        embodiment: str,
        task: Task,
        pregrasp: int,
        reference_tips: np.ndarray,
        config: ViViDexSPConfig,
        scene_config: SceneConfig,
        eval_config: EvalConfig,
        seed: int = 0,
    ):
        super().__init__(
            embodiment, [task], scene_config, eval_config, hold_steps=config.hold_steps, seed=seed
        )
        self.config = config
        self.pregrasp = pregrasp
        self.reference_tips = reference_tips
        self.unstable_episodes = 0
        scene = self._scene(task.demo.object_name)
        self._start(StatePolicyEpisode(task, scene, config, pregrasp, reference_tips))

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        self._reseed(seed)
        task = self.tasks[0]
        scene = self._scene(task.demo.object_name)
        for attempt in range(PREGRASP_RETRIES):
            scene.reset(start_pose(task, scene, self.eval_config, self._rng))
            episode = StatePolicyEpisode(
                task, scene, self.config, self.pregrasp, self.reference_tips
            )
            trace: dict[str, list[np.ndarray]] = {"com": [], "quat": [], "contacts": []}
            try:
                while episode.step <= self.pregrasp:
                    scene.step(episode.targets_for(None))
                    com, quat = scene.object_pose()
                    trace["com"].append(com)
                    trace["quat"].append(quat)
                    trace["contacts"].append(scene.finger_contacts())
            except SimulationUnstableError:
                self.unstable_episodes += 1
                if attempt == PREGRASP_RETRIES - 1:
                    raise
                continue
            break
        self._begin(episode, trace)
        return episode.observation(), {}


def _make_env(
    seed: int,
    *,
    embodiment: str,
    task: Task,
    pregrasp: int,
    reference_tips: np.ndarray,
    config: ViViDexSPConfig,
    scene_config: SceneConfig,
    eval_config: EvalConfig,
) -> StatePolicyEnv:
    return StatePolicyEnv(
        embodiment, task, pregrasp, reference_tips, config, scene_config, eval_config, seed
    )


# --- training and caching ----------------------------------------------------------------

SUBSET_FIELDS = ("max_trajectories", "subset_seed")
"""Training fields that choose trajectories and do not change a trajectory's policy."""


def run_payload(
    task: Task,
    embodiment_spec: str,
    config: ViViDexSPConfig,
    training: ViViDexSPTraining,
    *,
    scene_config: SceneConfig,
    eval_config: EvalConfig,
    seed: int,
) -> dict[str, Any]:
    """What a trajectory's policy depends on (its run key's input)."""
    settings = {
        k: v for k, v in result_settings(asdict(training)).items() if k not in SUBSET_FIELDS
    }
    return {
        "version": TRAINING_VERSION,
        "trajectory": task.demo.demo_id,
        "trajectory_digest": trajectory_digest(task.demo),
        "embodiment_spec": embodiment_spec,
        "method": asdict(config),
        "primitive": primitive_settings(scene_config.control_dt),
        "training": settings,
        "scene": scene_settings(scene_config),
        "eval": asdict(eval_config),
        "seed": seed,
    }


def run_dir_of(embodiment: str, payload: dict[str, Any]) -> Path:
    """``cache_dir()/policies/vividex_sp/<embodiment>/<key>``."""
    return cache_dir() / "policies" / METHOD / embodiment / run_key(payload)


def train_trajectory(
    task: Task,
    *,
    embodiment: str,
    pregrasp: int,
    reference_tips: np.ndarray,
    config: ViViDexSPConfig,
    training: ViViDexSPTraining,
    payload: dict[str, Any],
    scene_config: SceneConfig,
    eval_config: EvalConfig,
    seed: int,
    progress: bool = True,
) -> tuple[Path, TrainingSummary]:
    """The run folder of ``task``'s policy, training it first if no finished run exists."""
    run_dir = run_dir_of(embodiment, payload)
    with file_lock(run_dir.with_suffix(".lock")):
        if not is_finished(run_dir):
            run_dir.mkdir(parents=True, exist_ok=True)
            record = {**payload, "pregrasp_step": pregrasp, "end_step": task.end_step}
            record["fingerprint"] = code_fingerprint()  # provenance, not in the key
            (run_dir / "config.json").write_text(json.dumps(record, indent=2, default=str))
            make_env = partial(
                _make_env,
                embodiment=embodiment,
                task=task,
                pregrasp=pregrasp,
                reference_tips=reference_tips,
                config=config,
                scene_config=training_scene(training, scene_config, METHOD),
                eval_config=eval_config,
            )
            log.info("%s: training %s (P = %d)", embodiment, task.demo.demo_id, pregrasp)
            train_ppo(
                run_dir,
                make_env,
                training,
                seed=seed,
                policy_kwargs={},
                title=f"{METHOD} {embodiment} {task.demo.demo_id} seed {seed}",
                progress=progress,
            )
    return run_dir, load_summary(run_dir)


# --- the evaluation subset ---------------------------------------------------------------


def select_trajectories(
    demos: Sequence[Demonstration], training: ViViDexSPTraining
) -> list[Demonstration]:
    """The ``max_trajectories`` demonstrations of ``demos`` with the smallest
    sha256(``subset_seed``:demo id), in their order; all of them without a limit."""
    limit = training.max_trajectories
    if limit is None or len(demos) <= limit:
        return list(demos)

    def rank(demo: Demonstration) -> str:
        return hashlib.sha256(f"{training.subset_seed}:{demo.demo_id}".encode()).hexdigest()

    chosen = {d.demo_id for d in sorted(demos, key=rank)[:limit]}
    return [d for d in demos if d.demo_id in chosen]


def training_settings(budget: Mapping[str, Any]) -> ViViDexSPTraining:
    """The budget's ``training.vividex_sp`` (defaults where it has none)."""
    node = (budget.get("training") or {}).get(METHOD)
    return dataclass_from_cfg(ViViDexSPTraining, node, f"budget.training.{METHOD}")


def evaluation_subset(
    demos: Sequence[Demonstration], budget: Mapping[str, Any]
) -> list[Demonstration]:
    """The demonstrations of a cell (``demos``) that ViViDex-SP trains and evaluates.

    The entry's ``select_demonstrations`` (:data:`bench.eval.contract.DemonstrationSubset`):
    ``budget`` is the cell's budget as a mapping (``asdict(BudgetConfig)``).
    """
    return select_trajectories(demos, training_settings(budget))


def _cell_demonstrations(context: MethodContext, demo_id: str) -> list[Demonstration] | None:
    """The demonstrations of the cell that evaluates ``demo_id`` (its test split, the budget's
    per-object subset), or None when no test split of ``context.data`` holds it."""
    budget = BudgetConfig(**dict(context.budget))
    for split in SPLITS:
        demos = context.data.split(split)
        if any(d.demo_id == demo_id for d in demos):
            return select_demonstrations(demos, budget)
    return None


# --- the controller ----------------------------------------------------------------------


class StatePolicyController:
    """ViViDex-SP as a closed-loop controller: trains or loads each trajectory's policy at reset.

    Attributes:
        excluded: Count of the trajectories excluded, by reason.
        trained: Run folders of the policies this controller used, by demo id.
    """

    name = METHOD

    def __init__(
        self, context: MethodContext, config: ViViDexSPConfig, training: ViViDexSPTraining
    ):
        self.context = context
        self.config = config
        self.training = training
        self.embodiment = context.kinematics.spec.name
        self.excluded: Counter[str] = Counter()
        self.trained: dict[str, Path] = {}
        self._scenes: dict[str, Scene] = {}
        self._episode: StatePolicyEpisode | None = None
        self._policy: TrainedPolicy | None = None

    def _replay_scene(self, object_name: str) -> Scene:
        """A scene of its own for the pre-grasp replay (the episode's scene is at its start)."""
        if object_name not in self._scenes:
            self._scenes[object_name] = make_scene(
                self.embodiment, object_name, config=self.context.scene_config, share_model=True
            )
        return self._scenes[object_name]

    def _check_subset(self, demo_id: str) -> None:
        if self.training.max_trajectories is None:
            return
        demos = _cell_demonstrations(self.context, demo_id)
        if demos is None:
            return
        if demo_id not in {d.demo_id for d in select_trajectories(demos, self.training)}:
            raise DataFormatError(
                f"{METHOD}: {demo_id} is outside the budget's subset of max_trajectories = "
                f"{self.training.max_trajectories} trajectories per cell (not trained)"
            )

    def reset(self, task: Task, scene: Scene) -> None:
        self._episode = None
        demo_id = task.demo.demo_id
        self._check_subset(demo_id)
        pregrasp = pregrasp_step(
            task, self._replay_scene(task.demo.object_name), self.config.pregrasp
        )
        reason = exclusion_reason(task, pregrasp, self.config.min_pregrasp_step)
        if reason is not None:
            self.excluded[reason] += 1
            log.info("%s: %s excluded: %s", METHOD, demo_id, reason)
            raise DataFormatError(f"{METHOD}: trajectory {demo_id} excluded: {reason}")
        tips = reference_fingertips(task, self.context.kinematics)
        payload = run_payload(
            task,
            repr(self.context.kinematics.spec),
            self.config,
            self.training,
            scene_config=self.context.scene_config,
            eval_config=self.context.eval_config,
            seed=self.context.seed,
        )
        run_dir, summary = train_trajectory(
            task,
            embodiment=self.embodiment,
            pregrasp=pregrasp,
            reference_tips=tips,
            config=self.config,
            training=self.training,
            payload=payload,
            scene_config=self.context.scene_config,
            eval_config=self.context.eval_config,
            seed=self.context.seed,
        )
        self._publish(run_dir, summary)
        self.trained[demo_id] = run_dir
        self._policy = load_policy(run_dir)
        self._episode = StatePolicyEpisode(task, scene, self.config, pregrasp, tips)

    def _publish(self, run_dir: Path, summary: TrainingSummary) -> None:
        if self.context.record_training is not None:
            self.context.record_training(summary.record_values(run_dir.name, METHOD), run_dir)

    def act(self, step: int, scene: Scene) -> np.ndarray:
        episode = self._episode
        assert episode is not None and self._policy is not None and episode.step == step
        action = None if step <= episode.pregrasp else self._policy.act(episode.observation())
        return episode.targets_for(action)

    @property
    def failures(self) -> int:
        return 0


def vividex_sp_policy(context: MethodContext, **options: Any) -> StatePolicyController:
    """The ViViDex-SP controller for ``context``'s embodiment (``options``: :class:`ViViDexSPConfig`).

    Its training settings are the budget's ``training.vividex_sp`` (:class:`ViViDexSPTraining`).
    """
    config = dataclass_from_cfg(ViViDexSPConfig, options, f"methods.{METHOD}")
    return StatePolicyController(context, config, training_settings(context.budget))


POLICIES.register(
    METHOD,
    MethodEntry(
        name=METHOD,
        kind="policy",
        build=vividex_sp_policy,
        config_class=ViViDexSPConfig,
        training_class=ViViDexSPTraining,
        select_demonstrations=evaluation_subset,  # the budget's max_trajectories subset
    ),
)
