"""Reliability: bad command lines stop before anything runs, with one line and exit 2; killed,
truncated and stale results are handled (resumed, quarantined, reported).

The battery composes each command line with Hydra's compose API and runs the checks that
``python -m bench`` runs before any cell (:func:`bench.harness.job.plan_cells`,
:func:`bench.harness.job.setup_from_cfg`); a few go through the real command line for the exit
status and the one-line message.
"""

from __future__ import annotations

import os
import random
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pandas as pd
import pytest
from hydra import compose, initialize_config_dir

from bench.errors import BenchError
from bench.harness.job import plan_cells, setup_from_cfg
from bench.paths import CONF_DIR, REPO_ROOT

from .eval import FAST_OVERRIDES
from .harness.test_cli import bench_command, cell_files, run_bench

TOP_LEVEL = "Valid top-level keys: embodiment, data, objects, scene, eval, budget, logger,"
DIVIDES = "expected a step that divides control_dt=0.1 s into a whole number of substeps."
BATTERY = [
    ("+foo=bar", "Unknown config key(s) foo (a typo, or a +key= override?). " + TOP_LEVEL),
    ("+sede=1", "Unknown config key(s) sede"),
    ("seed=1.5", "seed=1.5 is not valid: expected an integer >= 0."),
    ("seed=abc", "seed='abc' is not valid: expected an integer >= 0."),
    ("seed=-1", "seed=-1 is not valid: expected an integer >= 0."),
    ("seed=true", "seed=True is not valid: expected an integer >= 0."),
    ("recompute=maybe", "recompute='maybe' is not valid: expected true or false."),
    ("strict=1", "strict=1 is not valid: expected true or false."),
    ("videos=-1", "videos=-1 is not valid: expected an integer >= 0 (episodes filmed per cell)."),
    (
        "videos=true",
        "videos=True is not valid: expected an integer >= 0 (episodes filmed per cell).",
    ),
    ("method=[]", "method=[] selects no method. Valid methods: "),
    ("split=[]", "split=[] selects no split. Valid splits: test_seen, test_unseen, test."),
    ("method=nope", "Unknown method 'nope'. Valid method names: "),
    ("split=train", "Unknown split 'train'. Valid splits: test_seen, test_unseen, test."),
    ("budget.max_per_object=0", "budget.max_per_object=0 is not valid: expected an integer >= 1"),
    ("budget.max_objects=-1", "budget.max_objects=-1 is not valid: expected an integer >= 1"),
    ("budget.max_objects=abc", "budget.max_objects='abc' is not valid: expected an integer or"),
    ("eval.window_s=-5", "eval.window_s=-5 is not valid: expected a window > 0 s."),
    ("eval.window_s=abc", "eval.window_s='abc' is not valid: expected a number."),
    ("eval.window_s=0", "eval.window_s=0 is not valid: expected a window > 0 s."),
    ("eval.object_xy_noise=-0.1", "eval.object_xy_noise=-0.1 is not valid: expected a half"),
    ("scene.timestep=1.0", "scene.timestep=1.0 is not valid: " + DIVIDES),
    ("scene.timestep=0.003", "scene.timestep=0.003 is not valid: " + DIVIDES),
    ("scene.timestep=0", "scene.timestep=0 is not valid: expected a physics step > 0 s."),
    ("scene.timestep=-0.002", "scene.timestep=-0.002 is not valid: expected a physics step"),
    ("scene.control_dt=0", "scene.control_dt=0 is not valid: expected a period > 0 s."),
    ("scene.impratio=0.5", "scene.impratio=0.5 is not valid: expected a ratio >= 1."),
    ("scene.object_condim=2", "scene.object_condim=2 is not valid: expected 1, 3, 4 or 6."),
    ("scene.collision=mesh", "scene.collision='mesh' is not valid: expected one of coacd, hull."),
    ("scene.setpoint_stages=0", "scene.setpoint_stages=0 is not valid: expected an integer >= 1"),
    ("scene.object_scale=-1", "scene.object_scale=-1 is not valid: expected null"),
    ("+scene.foo=1", "Unknown scene config key(s) foo. Valid scene keys: collision, "),
    (
        "data.source=mocap",
        "data.source='mocap' is not valid: expected one of synthetic, dexycb, files.",
    ),
    (
        "data.synthetic.trajectories_per_object=0",
        "data.synthetic.trajectories_per_object=0 is not valid: expected an integer >= 1.",
    ),
    ("data.split.test_fraction=2", "data.split.test_fraction=2 is not valid: expected a fraction"),
    ("data.split.seed=-3", "data.split.seed=-3 is not valid: expected an integer >= 0."),
    ("data.augment=maybe", "data.augment='maybe' is not valid: expected true or false."),
    ("+data.foo=1", "Unknown data config key(s) foo. Valid data keys: augment, "),
    ("+eval.bar=1", "Unknown eval config key(s) bar. Valid eval keys: criteria, "),
    ("+budget.baz=1", "Unknown budget config key(s) baz. Valid budget keys: max_objects, "),
    ("methods.vector.iterations=0", "methods.vector: iterations must be >= 1, got 0"),
    ("+methods.vector.nope=1", "Unknown methods.vector config key(s) nope. Valid methods.vector"),
    ("methods.vector.solver=cvxpy", "methods.vector: solver='cvxpy' is not an installed QP"),
    ("methods.position.step_factor=abc", "methods.position.step_factor='abc' is not valid: "),
    ("methods.dexpilot.low_pass_alpha=2", "methods.dexpilot: low_pass_alpha must be in (0, 1]"),
    ("methods.geort.training.epochs=-1", "methods.geort.training: GeoRTConfig.epochs must be"),
    ("+methods.geort.training.zzz=1", "Unknown methods.geort.training config key(s) zzz."),
    ("methods.dexh2r.switching_step=-1", "methods.dexh2r.switching_step=-1 is not valid: expec"),
    ("+methods.dexh2r.zzz=1", "Unknown methods.dexh2r config key(s) zzz. Valid methods.dexh2r"),
    ("budget.training.dexh2r.total_steps=-5", "budget.training.dexh2r.total_steps=-5 is not valid"),
    ("+budget.training.dexh2r.zzz=1", "Unknown budget.training.dexh2r config key(s) zzz."),
    (
        "budget.training.dexh2r.action_init=ones",
        "budget.training.dexh2r.action_init='ones' is not valid: expected one of orthogonal, zero.",
    ),
    ("+budget.training.vividex_sp.gamma=2", "budget.training.vividex_sp.gamma=2 is not valid: e"),
    (
        "+budget.training.vector.epochs=3",
        "budget.training.vector: method 'vector' learns nothing, so a budget cannot size its "
        "training. Remove the entry; budgets size the training of: geort, and the policies.",
    ),
    ("budget=smoke budget.training.geort.epochs=0", "budget.training.geort: GeoRTConfig.epochs"),
    ("budget=smoke +budget.training.geort.zzz=1", "Unknown budget.training.geort config key(s)"),
    (
        "budget=smoke budget.training.geort.cloud_size=100",
        "budget.training.geort: GeoRTConfig.cloud_size (100) must be >= batch_size (2048)",
    ),
    ("+methods.nope.x=1", "methods.nope configures no registered method. Valid methods: "),
    ("+embodiment.foo=1", "Unknown key(s) embodiment.foo. Valid embodiment keys: alpha, arm_f"),
    ("embodiment.alpha=abc", "embodiment.alpha='abc' is not valid: expected a number."),
    (
        "embodiment.alpha=1.5",
        "embodiment 'leap_ur5e': embodiment.alpha differ(s) from the registered 'leap_ur5e'. A ",
    ),
    ("embodiment.fingers=[]", "embodiment.fingers=[] is not valid: expected a list of fingers"),
    ("embodiment.menagerie_root=5", "embodiment.menagerie_root=5 is not valid: expected a fold"),
    ("+data.objects=seen", "data.objects is not a data key: the object set is chosen with objec"),
    ("+objects.members=[nope]", "objects.members: unknown object or set 'nope'. Valid: sets all, "),
    ("+objects.unseen=[025_mug] objects=seen", "objects.unseen: 025_mug not in the set's members"),
    ("+logger.foo=1", "Unknown logger config key(s) foo. Valid logger keys: entity, mode, "),
    ("logger=wandb logger.mode=nope", "logger.mode='nope' is not valid: expected one of offline"),
    ("sweep_name=", "sweep_name='' is not valid: expected a non-empty string."),
    ("results_dir=", "results_dir='' is not valid: expected a non-empty string."),
]


@pytest.fixture(scope="module")
def composer():
    """``overrides -> job config``, composed as ``python -m bench`` would."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        yield lambda overrides: compose("config", overrides=overrides.split())


def test_the_battery_has_at_least_forty_cases():
    assert len({override for override, _ in BATTERY}) == len(BATTERY) >= 40


@pytest.mark.parametrize(("overrides", "message"), BATTERY, ids=[o for o, _ in BATTERY])
def test_a_bad_command_line_is_one_line_naming_key_and_valid_range(composer, overrides, message):
    cfg = composer(overrides)
    with pytest.raises(BenchError) as caught:
        plan_cells(cfg)
        setup_from_cfg(cfg)
    assert message in str(caught.value)
    assert "\n" not in str(caught.value)


def test_the_default_job_passes_every_check(composer):
    cells = plan_cells(composer(""))
    setup = setup_from_cfg(composer(""))
    assert [c.method for c in cells][::2] == ["position", "vector", "dexpilot", "geort"]
    assert setup.scene.timestep == 0.002


def one_error_line(proc: subprocess.CompletedProcess) -> str:
    lines = [
        line
        for line in proc.stderr.splitlines()
        if line.strip() and "GLFW" not in line and "warnings.warn" not in line
    ]
    assert len(lines) == 1, proc.stderr
    return lines[0]


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("seed=abc", "error: seed='abc' is not valid: expected an integer >= 0."),
        ("method=nope", "error: Unknown method 'nope'. Valid method names: "),
        ("+sede=1", "error: Unknown config key(s) sede (a typo, or a +key= override?)."),
        ("nosuchkey=1", "error: Could not override 'nosuchkey'. To append to your config use"),
        ("embodiment=nope", "error: In 'config': Could not find 'embodiment/nope' Available"),
    ],
)
def test_the_command_line_exits_2_with_one_line(tmp_path, override, message):
    proc = run_bench(tmp_path, override, timeout=120)
    assert proc.returncode == 2
    assert one_error_line(proc).startswith(message)
    assert not (tmp_path / "results").exists()


def test_a_malformed_yaml_file_is_named_with_its_line(tmp_path):
    user = tmp_path / "conf" / "budget"
    user.mkdir(parents=True)
    (user / "mine.yaml").write_text("name: mine\nmax_objects: [1, 2\n")
    proc = run_bench(tmp_path, f"--config-dir={tmp_path / 'conf'}", "budget=mine", timeout=120)
    assert proc.returncode == 2
    line = one_error_line(proc)
    assert line.startswith(f"error: {user / 'mine.yaml'}:3:1: malformed YAML: ")


def test_an_empty_evaluation_is_an_error_never_a_stored_cell(tmp_path):
    # no fingertip within 10 µm of the surface: the contact filter rejects every demonstration
    proc = run_bench(
        tmp_path, "data.filter.contact_distance=0.00001", "method=position", "split=test_unseen"
    )
    assert proc.returncode == 1
    assert (
        "FAILED leap_ur5e position test_unseen seed 0 [" in proc.stdout
        and "EmptyCellError: leap_ur5e test_unseen: no demonstration to evaluate (0 in the split"
        in proc.stdout
    )
    assert not cell_files(tmp_path)
    assert len(list((tmp_path / "results" / "cells").glob("*.failed.json"))) == 1


def test_sigkill_at_random_points_then_resume_loses_and_recomputes_nothing(tmp_path):
    overrides = ("-m", "method=position,vector,dexpilot", "split=test_unseen")
    rng = random.Random(0)
    for cells_before_kill in (0, 1):  # at start-up, then while the second cell runs
        proc = subprocess.Popen(
            bench_command(tmp_path, *overrides),
            cwd=tmp_path,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        deadline = time.monotonic() + 300
        while (
            len(cell_files(tmp_path)) < cells_before_kill
            and time.monotonic() < deadline
            and proc.poll() is None
        ):
            time.sleep(0.05)
        time.sleep(rng.uniform(0.5, 3.0))
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    done = {p.name: p.stat().st_mtime_ns for p in cell_files(tmp_path)}
    assert 1 <= len(done) <= 3
    rerun = run_bench(tmp_path, *overrides)
    assert rerun.returncode == 0, rerun.stderr
    assert f"{3 - len(done)} computed, {len(done)} reused" in rerun.stdout
    assert {p.name: p.stat().st_mtime_ns for p in cell_files(tmp_path) if p.name in done} == done
    assert not [p for p in (tmp_path / "results").rglob("*") if ".tmp" in p.name]
    assert not list(Path(os.environ["BENCH_CACHE_DIR"]).rglob("*.tmp*"))


def test_a_truncated_cell_is_quarantined_and_recomputed(tmp_path):
    first = run_bench(tmp_path, "method=position", "split=test_unseen")
    assert first.returncode == 0, first.stderr
    (cell,) = cell_files(tmp_path)
    expected = pd.read_parquet(cell)
    cell.write_bytes(cell.read_bytes()[:100])
    second = run_bench(tmp_path, "method=position", "split=test_unseen")
    assert second.returncode == 0, second.stderr
    assert "cells: 1 computed, 0 reused from the store, 0 failed" in second.stdout
    assert f"1 unreadable cell file(s) moved to quarantine/ and recomputed: {cell.stem}" in (
        second.stdout
    )
    (moved,) = (tmp_path / "results" / "quarantine").glob(f"{cell.stem}.*.parquet")
    assert moved.stat().st_size == 100
    assert cell.name in moved.with_suffix(".txt").read_text()
    timing = ["wall_s", "created"]  # the rest of the record is deterministic
    pd.testing.assert_frame_equal(
        pd.read_parquet(cell).drop(columns=timing), expected.drop(columns=timing)
    )


def test_a_change_to_a_method_module_makes_its_cells_stale(tmp_path):
    copy = tmp_path / "checkout"
    for folder in ("bench", "conf"):
        shutil.copytree(REPO_ROOT / folder, copy / folder, ignore=shutil.ignore_patterns("__py*"))
    env = dict(os.environ, PYTHONPATH=str(copy))
    overrides = ("method=position", "split=test_unseen")

    def bench(*extra: str) -> subprocess.CompletedProcess:
        command = [*bench_command(tmp_path, *overrides, *extra)]
        return subprocess.run(command, cwd=copy, env=env, capture_output=True, text=True)

    first = bench()
    assert first.returncode == 0, first.stderr
    assert "STALE" not in first.stdout
    module = copy / "bench" / "retargeters" / "position.py"
    module.write_text(module.read_text() + "\n# an edit\n")
    reused = bench()
    assert "cells: 0 computed, 1 reused from the store, 0 failed" in reused.stdout
    assert "1 reused cell(s) were computed by other code" in reused.stdout
    assert "STALE leap_ur5e position test_unseen seed 0" in reused.stdout
    strict = bench("strict=true")
    assert "cells: 1 computed, 0 reused from the store, 0 failed" in strict.stdout
    assert "STALE" not in strict.stdout


def test_the_tests_fast_overrides_pass_every_check(composer):
    cfg = composer(" ".join(FAST_OVERRIDES))
    assert len(plan_cells(cfg)) == 8
    assert setup_from_cfg(cfg).scene.collision == "hull"


def test_ctrl_c_ends_a_job_with_its_summary_and_exit_130(tmp_path):
    proc = subprocess.Popen(
        bench_command(tmp_path, "method=kinematic", "split=test"),  # 8 cells
        cwd=tmp_path,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        text=True,
        start_new_session=True,
    )
    deadline = time.monotonic() + 300
    while not cell_files(tmp_path) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    stdout, _ = proc.communicate(timeout=120)
    assert proc.returncode == 130
    done = len(cell_files(tmp_path))
    assert 1 <= done < 8
    assert f"cells: {done} computed, 0 reused from the store, 0 failed, {8 - done} not run" in (
        stdout
    )
    assert "Traceback" not in stdout
