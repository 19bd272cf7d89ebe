"""ViViDex-SP: ObjectMimic terms by hand, the pre-grasp frame and exclusions, actions, the
per-trajectory training and its cache, the evaluation subset."""

from __future__ import annotations

import math
from dataclasses import asdict, replace

import numpy as np
import pytest

from bench.errors import DataFormatError
from bench.eval.contract import MethodContext
from bench.eval.rollout import EvalConfig, run_episode
from bench.eval.task import Task, build_task
from bench.harness.cells import BudgetConfig, Cell, Setup, training_recorder
from bench.harness.methods import make_controller
from bench.human.demonstration import Demonstration
from bench.human.pipeline import prepare_data
from bench.policies import POLICIES
from bench.policies import vividex_sp as module
from bench.policies.dexh2r.rewards import ExpTerm
from bench.policies.vividex_sp import (
    StatePolicyEnv,
    StatePolicyEpisode,
    ViViDexSPConfig,
    ViViDexSPTraining,
    evaluation_subset,
    exclusion_reason,
    pregrasp_step,
    reference_fingertips,
    replay_pregrasp_step,
    select_trajectories,
)
from bench.policies.vividex_sp.rewards import (
    MimicRewardConfig,
    MimicState,
    mimic_terms,
    termination_reason,
)
from bench.results.store import ResultsStore
from bench.retargeters.kinematics import RobotKinematics
from bench.scenes.table_top import make_scene
from tests.eval import FAST_DATA, FAST_SCENE

REWARD = MimicRewardConfig()
TINY = {
    "total_steps": 64,
    "n_envs": 1,
    "n_steps": 32,
    "batch_size": 32,
    "n_epochs": 1,
    "checkpoint_every": 1,
    "torch_threads": 1,
}
"""Two PPO iterations of one environment: end to end, not to learn."""


def quat_z(angle: float) -> np.ndarray:
    return np.array([math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)])


def mimic_state(**changes) -> MimicState:
    """Object 5 mm from its target and turned π/2 from it, both lifted 3 cm; tips 1–4 cm off."""
    values = dict(
        touching=True,
        finger_contacts=np.array([True, True, False, False]),
        com=np.array([0.5, 0.0, 0.10]),
        quat=quat_z(0.0),
        target_com=np.array([0.503, 0.004, 0.10]),
        target_quat=quat_z(math.pi / 2),
        start_z=0.07,
        target_start_z=0.07,
        tips=np.zeros((4, 3)),
        reference_tips=np.array([[0.01, 0, 0], [0, 0.02, 0], [0, 0, 0.03], [0.04, 0, 0]]),
    )
    values.update(changes)
    return MimicState(**values)


# --- reward ------------------------------------------------------------------------------


def test_object_mimic_terms_equal_the_hand_computed_values():
    terms = mimic_terms(mimic_state(), REWARD)
    assert terms["contacts"] == pytest.approx(0.5 * 2)
    assert terms["object_pose"] == pytest.approx(10 * math.exp(-50 * (0.005 + 0.1 * 0.5)))
    assert terms["lift"] == pytest.approx(2.5)
    assert terms["fingertips"] == pytest.approx(4 * math.exp(-10 * 0.025))
    assert termination_reason(mimic_state(), REWARD) is None


def test_object_mimic_is_zero_without_contact_and_gates_its_tip_and_lift_terms():
    assert set(mimic_terms(mimic_state(touching=False), REWARD).values()) == {0.0}
    far = mimic_terms(mimic_state(target_com=np.array([0.52, 0.0, 0.10])), REWARD)  # 2 cm off
    assert far["fingertips"] == 0.0
    assert far["object_pose"] == pytest.approx(10 * math.exp(-50 * (0.02 + 0.05)))
    demo_low = mimic_state(target_com=np.array([0.503, 0.004, 0.085]))  # target 1.5 cm up
    assert mimic_terms(demo_low, REWARD)["lift"] == 0.0
    sim_low = mimic_state(com=np.array([0.5, 0.0, 0.08]), target_com=np.array([0.503, 0.004, 0.08]))
    assert mimic_terms(sim_low, REWARD)["lift"] == 0.0
    custom = replace(REWARD, fingertips=ExpTerm(weight=1.0, decay=0.0))
    assert mimic_terms(mimic_state(), custom)["fingertips"] == pytest.approx(1.0)


def test_an_episode_terminates_when_the_object_is_25_cm_off():
    assert termination_reason(mimic_state(target_com=np.array([0.75, 0.0, 0.10])), REWARD) == (
        "object_pose"
    )
    assert termination_reason(mimic_state(target_com=np.array([0.74, 0.0, 0.10])), REWARD) is None


# --- pre-grasp frame and exclusions ------------------------------------------------------


@pytest.fixture(scope="module")
def leap():
    """The first LEAP test trajectory of the fast data whose primitive touches the object
    (some do not), its scene and kinematics."""
    for demo in prepare_data("leap_ur5e", FAST_DATA).test_unseen:
        scene = make_scene("leap_ur5e", demo.object_name, config=FAST_SCENE)
        kinematics = RobotKinematics(scene.model, scene.index, scene.spec)
        task = build_task(demo, kinematics, scene.home, scale=scene.object_scale, dt=scene.dt)
        if 7 <= replay_pregrasp_step(task, scene) < task.end_step:
            return task, scene, kinematics
    raise AssertionError("no test trajectory whose primitive touches the object")


def still_task(task: Task, contact_frame: int, object_pose: np.ndarray | None = None) -> Task:
    """``task`` with a robot that stays at home and the demonstration's contact at ``contact_frame``."""
    home = make_scene("leap_ur5e", task.demo.object_name, config=FAST_SCENE).home
    return Task(
        demo=task.demo.with_updates(contact_frame=contact_frame),
        primitive=np.tile(home, (len(task.primitive), 1)),
        object_pose=task.object_pose if object_pose is None else object_pose,
        target_com=task.target_com,
        target_quat=task.target_quat,
    )


def test_the_pregrasp_frame_is_the_last_step_before_the_replayed_primitive_touches(leap):
    task, scene, _ = leap
    replay = replay_pregrasp_step(task, scene)
    assert 0 <= replay < task.end_step
    scene.reset(task.object_pose)  # independent replay: no contact up to P, contact at P + 1
    for t in range(replay + 2):
        scene.step(task.primitive[t])
        assert scene.robot_object_contact() == (t == replay + 1)
    demonstrated = task.demo.contact_frame - 1
    assert pregrasp_step(task, scene, "contact_frame") == demonstrated
    assert pregrasp_step(task, scene, "replay") == replay
    assert pregrasp_step(task, scene, "both") == min(replay, demonstrated)
    assert exclusion_reason(task, pregrasp_step(task, scene), 7) is None


def test_a_robot_that_never_touches_is_capped_by_the_demonstration(leap):
    task, scene, _ = leap
    still = still_task(task, contact_frame=12)
    assert pregrasp_step(still, scene, "replay") == still.end_step
    assert "no steps after the pre-grasp frame" in exclusion_reason(still, still.end_step, 7)
    assert pregrasp_step(still, scene, "both") == 11
    assert exclusion_reason(still, 11, 7) is None


def test_trajectories_without_a_pregrasp_frame_or_too_short_are_excluded(leap):
    task, scene, _ = leap
    at_once = still_task(task, contact_frame=0)
    assert pregrasp_step(at_once, scene, "both") == -1
    assert exclusion_reason(at_once, -1, 7).startswith("no pre-grasp frame")
    short = still_task(task, contact_frame=5)
    assert pregrasp_step(short, scene, "both") == 4
    assert exclusion_reason(short, 4, 7) == "too short before the grasp (pre-grasp step 4 < 7)"
    # an object in the palm at the start: contact before the first step
    palm = scene.palm_position()
    inside = still_task(task, 20, np.concatenate([palm, task.object_pose[3:]]))
    assert replay_pregrasp_step(inside, scene) == -1


# --- actions and the training environment ------------------------------------------------


def test_the_primitive_drives_up_to_p_then_the_action_moves_the_targets(leap):
    task, scene, kinematics = leap
    config = ViViDexSPConfig()
    scene.reset(task.object_pose)
    tips = reference_fingertips(task, kinematics)
    assert tips.shape == (len(task.primitive), 4, 3)
    episode = StatePolicyEpisode(task, scene, config, 3, tips)
    for t in range(4):
        assert np.array_equal(episode.targets_for(None), task.primitive[t])
    before = episode.targets.copy()
    ones = np.ones(scene.index.num_joints)
    step = config.action_scale * scene.spec.velocity_limits(len(ones)) * scene.dt
    after = episode.targets_for(2 * ones)  # clipped to 1
    assert np.allclose(after, np.minimum(before + step, scene.index.upper))
    state = episode.observation()["state"]
    n, fingers = scene.index.num_joints, 4
    assert state.shape == (3 * n + 13 + 21 + 3 + 3 * fingers + 3 + 3 + 8,)
    assert np.allclose(state[-8:-4], np.sin(np.array([1, 4, 6, 8]) * 5 / (task.end_step + 1)))


def test_the_environment_starts_after_the_pregrasp_phase_and_scores_the_whole_trace(leap):
    task, _, kinematics = leap
    tips = reference_fingertips(task, kinematics)
    env = StatePolicyEnv(
        "leap_ur5e", task, 9, tips, ViViDexSPConfig(hold_steps=0), FAST_SCENE, EvalConfig(), 0
    )
    observation, _ = env.reset(seed=3)
    assert env._episode.step == 10 and len(env._trace["com"]) == 10
    assert env.observation_space["state"].shape == observation["state"].shape
    done, steps = False, 0
    while not done:
        _, reward, terminated, truncated, info = env.step(np.zeros(env.action_space.shape))
        done, steps = terminated or truncated, steps + 1
        assert reward >= 0.0
    assert info["reset"] in (None, "object_pose")
    metrics = info["episode_metrics"]
    assert metrics["length"] == 10 + steps and metrics["unstable"] == 0.0
    assert set(metrics) >= {"sr_grasp", "sr_follow", "reward/contacts", "reward/lift"}


# --- training, cache, evaluation --------------------------------------------------------


def context_for(task: Task, scene, kinematics, tmp_path, training: dict) -> MethodContext:
    data = prepare_data("leap_ur5e", FAST_DATA)
    return MethodContext(
        kinematics=kinematics,
        data=data,
        data_config=FAST_DATA,
        seed=0,
        budget={**asdict(BudgetConfig(name="smoke")), "training": {"vividex_sp": training}},
        scene_config=FAST_SCENE,
        eval_config=EvalConfig(),
        record_training=training_recorder(
            Cell(embodiment="leap_ur5e", method="vividex_sp", split="test_seen", seed=0),
            Setup(budget=BudgetConfig(name="smoke")),
            tmp_path / "results",
        ),
    )


def test_one_trajectory_trains_end_to_end_and_a_rerun_reuses_its_policy(
    leap, tmp_path, monkeypatch
):
    task, scene, kinematics = leap
    context = context_for(task, scene, kinematics, tmp_path, TINY)
    monkeypatch.setenv("BENCH_CACHE_DIR", str(tmp_path / "cache"))
    controller = make_controller("vividex_sp", {"hold_steps": 2}, context)
    result = run_episode(controller, scene, task, EvalConfig())
    assert result.score.failure != "method_failure", result.message
    run_dir = controller.trained[task.demo.demo_id]
    assert run_dir.parent == tmp_path / "cache" / "policies" / "vividex_sp" / "leap_ur5e"
    assert (run_dir / "policy.pt").exists()
    [record] = ResultsStore(tmp_path / "results").load_training().to_dict("records")
    assert record["method"] == "vividex_sp" and record["run"] == run_dir.name
    assert record["env_steps"] == 64 and record["budget"] == "smoke"
    mtime = (run_dir / "policy.pt").stat().st_mtime_ns

    def no_training(*args, **kwargs):
        raise AssertionError("the cached policy should have been reused")

    monkeypatch.setattr(module, "train_ppo", no_training)
    again = make_controller("vividex_sp", {"hold_steps": 2}, context)
    second = run_episode(again, scene, task, EvalConfig())
    assert again.trained[task.demo.demo_id] == run_dir
    assert (run_dir / "policy.pt").stat().st_mtime_ns == mtime
    assert second.score.failure != "method_failure"
    other_seed = make_controller("vividex_sp", {"hold_steps": 2}, replace(context, seed=1))
    with pytest.raises(AssertionError, match="cached policy"):  # another key: would train
        other_seed.reset(task, scene)


def test_an_excluded_trajectory_is_a_failed_episode_naming_its_reason(leap, tmp_path):
    task, scene, kinematics = leap
    context = context_for(task, scene, kinematics, tmp_path, TINY)
    controller = make_controller("vividex_sp", {"min_pregrasp_step": 40}, context)
    result = run_episode(controller, scene, task, EvalConfig())
    assert result.score.failure == "method_failure"
    assert "excluded: too short before the grasp" in result.message
    assert task.demo.demo_id in result.message
    assert sum(controller.excluded.values()) == 1


def make_demo(demo_id: str) -> Demonstration:
    zeros = np.zeros((2, 21, 3))
    return Demonstration(
        demo_id=demo_id,
        object_name="011_banana",
        keypoints=zeros,
        object_pos=np.zeros((2, 3)),
        object_quat=np.tile([1.0, 0, 0, 0], (2, 1)),
        fps=10.0,
        contact_frame=0,
        lift_frame=1,
    )


def test_the_trajectory_subset_is_fixed_seeded_and_the_hook_applies_it():
    demos = [make_demo(f"d/{i:02d}") for i in range(10)]
    training = ViViDexSPTraining(max_trajectories=3)
    first = select_trajectories(demos, training)
    assert len(first) == 3 and first == select_trajectories(list(reversed(demos)), training)[::-1]
    assert [d.demo_id for d in first] == sorted(d.demo_id for d in first)  # in the cell's order
    assert first != select_trajectories(demos, replace(training, subset_seed=1))
    assert select_trajectories(demos, ViViDexSPTraining()) == demos
    budget = {"training": {"vividex_sp": {"max_trajectories": 3}}}
    assert evaluation_subset(demos, budget) == first
    assert POLICIES.get("vividex_sp").select_demonstrations is evaluation_subset


def test_a_demonstration_outside_the_subset_fails_with_a_message(leap, tmp_path):
    task, scene, kinematics = leap
    context = context_for(task, scene, kinematics, tmp_path, {**TINY, "max_trajectories": 1})
    cell = module._cell_demonstrations(context, task.demo.demo_id)
    [chosen] = select_trajectories(cell, ViViDexSPTraining(max_trajectories=1))
    controller = make_controller("vividex_sp", {}, context)
    if chosen.demo_id == task.demo.demo_id:  # the fixture's is in: any other is out
        other = next(d for d in cell if d.demo_id != chosen.demo_id)
        task = replace(task, demo=task.demo.with_updates(demo_id=other.demo_id))
    with pytest.raises(
        DataFormatError, match="outside the budget's subset of max_trajectories = 1"
    ):
        controller.reset(task, scene)
