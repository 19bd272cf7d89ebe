"""Cells and jobs in process: every registered method runs, tasks, subsets, determinism, crashes."""

from __future__ import annotations

from dataclasses import replace
from importlib.util import find_spec

import numpy as np
import pytest
from omegaconf import OmegaConf

from bench.errors import UnknownNameError
from bench.eval.rollout import EvalConfig, perturbed_pose
from bench.eval.task import build_task, raise_for_scale
from bench.harness import cells as cells_module
from bench.harness import job as job_module
from bench.harness.cells import (
    BudgetConfig,
    Cell,
    Setup,
    cell_config,
    run_cell,
    select_demonstrations,
    training_recorder,
)
from bench.harness.job import run_job
from bench.harness.methods import budget_training_options, known_methods, resolve_methods
from bench.human.augmentation import AugmentationConfig
from bench.human.pipeline import prepare_data
from bench.objects import rest_height
from bench.paths import CONF_DIR
from bench.policies.ppo.training import TrainingSummary
from bench.provenance import code_commit
from bench.results.store import ResultsStore, cell_key
from bench.retargeters import reference
from bench.retargeters.kinematics import RobotKinematics
from bench.scenes.table_top import make_scene
from tests.eval import FAST_DATA, FAST_SCENE, TINY_GEORT

SMOKE_TRAINING = OmegaConf.to_container(OmegaConf.load(CONF_DIR / "budget" / "smoke.yaml").training)
SMOKE = BudgetConfig(name="smoke", max_objects=1, max_per_object=1, training=SMOKE_TRAINING)
SETUP = Setup(data=FAST_DATA, scene=FAST_SCENE, budget=SMOKE, methods={"geort": TINY_GEORT})


REFERENCE_MISSING = pytest.mark.skipif(
    find_spec("dex_retargeting") is None, reason=reference.INSTALL_HINT
)


@pytest.mark.parametrize(
    "method",
    [
        pytest.param(m, marks=REFERENCE_MISSING) if m.startswith("dex_retargeting_") else m
        for m in known_methods()
    ],
)
def test_every_known_method_runs_a_cell(method):
    cell = Cell(embodiment="leap_ur5e", method=method, split="test_unseen", seed=0)
    [row] = run_cell(cell, SETUP, "key", progress=False)
    assert row["method"] == method and row["split"] == "test_unseen"
    assert row["failure"] in (
        "none",
        "never_grasped",
        "late_grasp",
        "dropped",
        "unstable",
        "timeout",
    )
    assert row["end_step"] > 0 and row["wall_s"] > 0
    assert row["sr_follow"] <= row["sr_grasp"]
    # the commanded targets' quality is recorded for every method, RL policies included
    assert 0 <= row["target_penetration_steps"] <= row["end_step"] + 1
    assert 0 <= row["target_limit_violations"] <= row["end_step"] + 1
    assert row["target_max_penetration"] >= 0 and row["target_roughness"] > 0


def test_the_same_cell_gives_the_same_numbers():
    cell = Cell(embodiment="leap_ur5e", method="position", split="test_seen", seed=3)
    first = run_cell(cell, SETUP, "key", progress=False)
    second = run_cell(cell, SETUP, "key", progress=False)
    fields = ("demo_id", "sr_grasp", "sr_follow", "grasp_step", "max_lift", "failure")
    assert [[r[f] for f in fields] for r in first] == [[r[f] for f in fields] for r in second]


def test_method_and_set_names_resolve_and_unknown_names_list_the_valid_ones():
    assert resolve_methods("kinematic") == ("position", "vector", "dexpilot", "geort")
    assert resolve_methods(["position", "all"])[:2] == ("position", "vector")
    with pytest.raises(
        UnknownNameError,
        match=r"Unknown method 'nope'\. Valid method names: .*dexh2r.*kinematic.*position",
    ):
        resolve_methods(["position", "nope"])


def test_budget_subset_is_fixed_and_evenly_spaced():
    demos = prepare_data("leap_ur5e", FAST_DATA).test_seen
    chosen = select_demonstrations(demos, BudgetConfig(max_objects=2, max_per_object=2))
    names = sorted({d.object_name for d in demos})[:2]
    assert sorted({d.object_name for d in chosen}) == names
    for name in names:
        ids = sorted(d.demo_id for d in demos if d.object_name == name)
        picked = [d.demo_id for d in chosen if d.object_name == name]
        assert picked == ([ids[0], ids[-1]] if len(ids) > 1 else ids)
    assert len(select_demonstrations(demos, BudgetConfig(max_per_object=None))) == len(demos)


def test_cell_keys_ignore_other_methods_config_and_training_budget():
    cell = Cell(embodiment="leap_ur5e", method="position", split="test_seen", seed=0)
    base = cell_key(cell_config(cell, SETUP))
    other = Setup(
        data=FAST_DATA,
        scene=FAST_SCENE,
        budget=BudgetConfig(
            name="smoke", max_objects=1, max_per_object=1, training={"dexh2r": {"total_steps": 5}}
        ),
        methods={"geort": {}},
    )
    assert cell_key(cell_config(cell, other)) == base
    changed = Setup(
        data=FAST_DATA, scene=FAST_SCENE, budget=SMOKE, methods={"position": {"iterations": 2}}
    )
    assert cell_key(cell_config(cell, changed)) != base


def test_a_budget_sizes_georts_map_and_enters_only_georts_key():
    def key(method: str, training: dict) -> str:
        budget = BudgetConfig(name="smoke", max_objects=1, max_per_object=1, training=training)
        cell = Cell(embodiment="leap_ur5e", method=method, split="test_seen", seed=0)
        return cell_key(cell_config(cell, replace(SETUP, budget=budget)))

    sizes = {"geort": {"epochs": 3}}
    assert key("geort", sizes) != key("geort", {})
    assert key("position", sizes) == key("position", {})
    laid = budget_training_options({"training": {"epochs": 8, "hidden": 64}}, {"epochs": 3})
    assert laid == {"epochs": 3, "hidden": 64}
    assert budget_training_options({"training": {"epochs": 8}}, None) == {"epochs": 8}


def test_cell_keys_ignore_the_training_worker_count():
    cell = Cell(embodiment="leap_ur5e", method="dexh2r", split="test_seen", seed=0)

    def key(**training) -> str:
        budget = BudgetConfig(name="cpu", training={"dexh2r": {"n_envs": 4, **training}})
        return cell_key(cell_config(cell, Setup(data=FAST_DATA, scene=FAST_SCENE, budget=budget)))

    assert key(workers=2) == key(workers=4) == key()
    assert key(n_envs=2) != key()


def test_task_is_raised_for_the_scaled_object_and_time_aligned():
    demo = prepare_data("leap_ur5e", FAST_DATA).test_unseen[0]
    scene = make_scene("leap_ur5e", demo.object_name, config=FAST_SCENE)
    kinematics = RobotKinematics(scene.model, scene.index, scene.spec)
    task = build_task(demo, kinematics, scene.home, scale=scene.object_scale, dt=scene.dt)
    h0 = rest_height(demo.object_name, 1.0, demo.object_quat[0])
    lift = (scene.object_scale - 1.0) * h0
    assert task.object_pose[2] == pytest.approx(demo.object_pos[0, 2] + lift)
    assert raise_for_scale(demo, 1.0).object_pos == pytest.approx(demo.object_pos)
    assert task.primitive.shape == (task.demo.num_frames, kinematics.num_joints)
    assert task.target_com.shape == (task.demo.num_frames, 3)
    steps = np.abs(np.diff(task.primitive, axis=0))
    v_max = scene.spec.velocity_limits(kinematics.num_joints)
    assert (steps <= v_max * scene.dt + 1e-9).all()  # stretched to the velocity limits
    # the scaled object rests on the table at the task's start pose
    scene.reset(task.object_pose)
    before = scene.object_pose()[0]
    for _ in range(5):
        scene.step(scene.home)
    assert np.linalg.norm(scene.object_pose()[0] - before) < 0.003


def test_perturbed_pose_is_identity_without_noise_and_bounded_with():
    pose = np.array([0.5, 0.1, 0.02, 1.0, 0.0, 0.0, 0.0])
    com = np.array([0.51, 0.1, 0.06])
    rng = np.random.default_rng(0)
    assert perturbed_pose(
        pose, com, EvalConfig(object_xy_noise=0, object_yaw_noise=0), rng
    ) == pytest.approx(pose)
    moved = perturbed_pose(pose, com, EvalConfig(object_xy_noise=0.005, object_yaw_noise=0.0), rng)
    assert np.abs(moved[:2] - pose[:2]).max() <= 0.005 and moved[3:] == pytest.approx(pose[3:])
    turned = perturbed_pose(pose, com, EvalConfig(object_xy_noise=0.0, object_yaw_noise=0.1), rng)
    # turning about the COM keeps the COM where it was
    yaw = 2 * np.arctan2(turned[6], turned[3])
    offset = pose[:2] - com[:2]
    rotated = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]]) @ offset
    assert turned[:2] == pytest.approx(com[:2] + rotated)
    assert abs(yaw) <= 0.1


def test_a_left_hands_start_noise_is_the_mirror_image_of_the_right_ones():
    pose = np.array([0.5, 0.0, 0.02, 1.0, 0.0, 0.0, 0.0])  # COM on the mirror plane
    config = EvalConfig(object_xy_noise=0.01, object_yaw_noise=0.2)
    right = perturbed_pose(pose, pose[:3], config, np.random.default_rng(3))
    left = perturbed_pose(pose, pose[:3], config, np.random.default_rng(3), mirrored=True)
    np.testing.assert_allclose(left[:3], right[:3] * [1.0, -1.0, 1.0], atol=1e-15)
    np.testing.assert_allclose(left[3:], right[3:] * [1.0, -1.0, 1.0, -1.0], atol=1e-15)


def test_a_crashing_cell_is_recorded_and_the_job_goes_on(tmp_path, monkeypatch):
    real = cells_module.run_cell

    def flaky(cell, setup, key, **options):
        if cell.method == "vector":
            raise RuntimeError("boom in vector")
        return real(cell, setup, key, **options)

    monkeypatch.setattr(job_module, "run_cell", flaky)
    store = ResultsStore(tmp_path)
    cells = [
        Cell(embodiment="leap_ur5e", method=m, split="test_unseen", seed=0)
        for m in ("vector", "position")
    ]
    report = run_job(cells, SETUP, store, progress=False)
    assert [o.status for o in report.outcomes] == ["failed", "computed"]
    assert report.outcomes[0].message == "RuntimeError: boom in vector"
    [failure] = store.failures()
    assert "RuntimeError: boom in vector" in failure["error"] and "Traceback" in failure["error"]
    assert report.rows.method.unique().tolist() == ["position"]
    # a rerun retries the failed cell and reuses the finished one
    monkeypatch.setattr(job_module, "run_cell", real)
    again = run_job(cells, SETUP, store, progress=False)
    assert [o.status for o in again.outcomes] == ["computed", "reused"]
    assert store.failures() == []


def test_the_job_reads_its_commit_before_the_first_cell(tmp_path, monkeypatch):
    cached_when_the_cell_starts = []

    def stop(cell, setup, key, **options):
        cached_when_the_cell_starts.append(code_commit.cache_info().currsize)
        raise RuntimeError("stop")

    monkeypatch.setattr(job_module, "run_cell", stop)
    code_commit.cache_clear()
    cell = Cell(embodiment="leap_ur5e", method="position", split="test_unseen", seed=0)
    run_job([cell], SETUP, ResultsStore(tmp_path), progress=False)
    assert cached_when_the_cell_starts == [1]


def test_test_splits_and_train_originals_do_not_depend_on_augmentation():
    augmented = replace(
        FAST_DATA,
        augment=True,
        augmentation=AugmentationConfig(samples_per_demo=1, max_tries_per_demo=2),
    )
    with_copies = prepare_data("leap_ur5e", augmented)
    without = prepare_data("leap_ur5e", FAST_DATA)
    for split in ("test_seen", "test_unseen"):
        assert [d.demo_id for d in with_copies.split(split)] == [
            d.demo_id for d in without.split(split)
        ]
    originals = [d.demo_id for d in with_copies.train if "parent_id" not in d.metadata]
    assert originals == [d.demo_id for d in without.train]
    assert len(with_copies.train) > len(originals)


def test_a_demonstration_longer_than_the_window_is_a_timeout():
    short_window = replace(SETUP, eval=EvalConfig(window_s=1.0))
    cell = Cell(embodiment="leap_ur5e", method="position", split="test_unseen", seed=0)
    [row] = run_cell(cell, short_window, "key", progress=False)
    assert (row["failure"], row["sr_grasp"], row["sr_follow"]) == ("timeout", False, False)
    assert (
        row["message"].startswith("demonstration lasts ")
        and "beyond the 1 s window" in row["message"]
    )
    assert 0 <= row["wall_s"] < 5.0


def test_a_policy_with_its_own_subset_evaluates_only_that_subset():
    vividex = {**SMOKE_TRAINING["vividex_sp"], "max_trajectories": 1}
    budget = BudgetConfig(
        name="smoke",
        max_objects=1,
        max_per_object=2,
        training={**SMOKE_TRAINING, "vividex_sp": vividex},
    )
    setup = replace(SETUP, budget=budget)
    position = Cell(embodiment="leap_ur5e", method="position", split="test_unseen", seed=0)
    assert len(run_cell(position, setup, "key", progress=False)) == 2
    [row] = run_cell(replace(position, method="vividex_sp"), setup, "key", progress=False)
    assert "outside the budget's subset" not in str(row.get("message", ""))


def test_the_training_recorder_stores_a_run_once_with_the_cells_fields(tmp_path):
    run_dir = tmp_path / "run1"
    run_dir.mkdir()
    for name in ("curves.csv", "curves.png"):
        (run_dir / name).write_text(name)

    def values(commit: str) -> dict:
        summary = TrainingSummary(
            train_s=10.0,
            iterations=2,
            env_steps=256,
            converged_iteration=1,
            unstable_episodes=0,
            final_sr_grasp=0.5,
            final_sr_follow=0.0,
            commit=commit,
            fingerprint="0123456789abcdef",
            machine="test",
            created="2026-12-17T00:00:00+00:00",
        )
        return summary.record_values(run_dir.name, "dexh2r")

    cell = Cell(embodiment="allegro_gen3", method="dexh2r", split="test_seen", seed=2)
    record = training_recorder(cell, replace(SETUP, variant="no_aug"), tmp_path / "results")
    record(values("trained-here"), run_dir)
    record(values("reused-later"), run_dir)
    [stored] = ResultsStore(tmp_path / "results").load_training().to_dict("records")
    assert stored["commit"] == "trained-here" and stored["run"] == "run1"
    assert (stored["embodiment"], stored["variant"], stored["budget"], stored["seed"]) == (
        "allegro_gen3",
        "no_aug",
        "smoke",
        2,
    )
    assert (tmp_path / "results" / "training" / "run1.csv").read_text() == "curves.csv"
