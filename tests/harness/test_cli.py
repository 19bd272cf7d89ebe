"""``python -m bench`` end to end: the main job, errors, multiruns on joblib and submitit, resume."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import asdict, replace
from pathlib import Path

import pytest
from omegaconf import OmegaConf

from bench.config import dataclass_from_cfg
from bench.eval.rollout import EvalConfig
from bench.harness.cells import BudgetConfig
from bench.harness.methods import METHOD_SETS, check_method_options
from bench.paths import CONF_DIR
from bench.policies.dexh2r import DexH2RTraining
from bench.policies.vividex_sp import training_settings as vividex_training_settings
from tests.eval import FAST_OVERRIDES


def bench_command(tmp_path: Path, *overrides: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "bench",
        *(o for o in overrides if o.startswith("-")),  # Hydra's flags (-m) go first
        *FAST_OVERRIDES,
        *(o for o in overrides if not o.startswith("-")),
        f"results_dir={tmp_path / 'results'}",
        f"hydra.run.dir={tmp_path / 'run'}",
        f"hydra.sweep.dir={tmp_path / 'sweep'}",
    ]


def run_bench(
    tmp_path: Path, *overrides: str, timeout: float = 600, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess:
    """``python -m bench`` in ``tmp_path`` with the session's cache and a temporary store
    (``env``: variables added to the environment)."""
    env = {**os.environ, **(env or {})}
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run(
        bench_command(tmp_path, *overrides),
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


def cell_files(tmp_path: Path) -> list[Path]:
    return sorted((tmp_path / "results" / "cells").glob("*.parquet"))


def table_lines(stdout: str) -> list[str]:
    return [line for line in stdout.splitlines() if line.startswith("leap_ur5e")]


def test_main_job_prints_its_table_and_a_rerun_reuses_every_cell(tmp_path):
    first = run_bench(tmp_path, "method=[position,vector]")
    assert first.returncode == 0, first.stderr
    assert "embodiment  method    split        episodes  SR_grasp  SR_follow" in first.stdout
    assert "cells: 4 computed, 0 reused from the store, 0 failed" in first.stdout
    assert len(table_lines(first.stdout)) == 4  # 2 methods x 2 test splits
    assert "episode/s" in first.stderr  # the progress bar
    assert (tmp_path / "run" / "summary.txt").read_text().strip() in first.stdout
    assert len(cell_files(tmp_path)) == 4
    second = run_bench(tmp_path, "method=[position,vector]")
    assert "cells: 0 computed, 4 reused from the store" in second.stdout
    assert table_lines(second.stdout) == table_lines(first.stdout)  # the same numbers


def test_joblib_multirun_and_its_summary(tmp_path):
    proc = run_bench(
        tmp_path,
        "-m",
        "method=position,vector,dexh2r",
        "split=test_unseen",
        "hydra/launcher=joblib",
        "hydra.launcher.n_jobs=2",
    )
    assert proc.returncode == 0, proc.stderr
    assert "Joblib.Parallel(n_jobs=2" in proc.stdout
    assert "sweep plan: 3 job(s), 3 cells: 0 in the store, 3 to compute;" in proc.stdout
    assert proc.stdout.count("sweep progress: ") == 3
    assert "sweep progress: 3/3 cells (3 computed, 0 reused, 0 failed)" in proc.stdout
    assert len(table_lines(proc.stdout)) == 3  # one combined table, no per-job tables
    assert "sweep: 3 cells: 3 computed, 0 reused, 0 failed" in proc.stdout
    assert len(cell_files(tmp_path)) == 3
    job_dirs = sorted(p.parent.name for p in (tmp_path / "sweep").rglob("status.json"))
    assert len(job_dirs) == 3 and all(len(name) <= 120 for name in job_dirs)  # shortened


def test_submitit_local_multirun(tmp_path):
    proc = run_bench(
        tmp_path,
        "-m",
        "method=position",
        "split=test_seen,test_unseen",
        "hydra/launcher=submitit_local",
    )
    assert proc.returncode == 0, proc.stderr
    assert "sweep: 2 cells: 2 computed" in proc.stdout
    assert len(cell_files(tmp_path)) == 2
    assert list((tmp_path / "sweep" / ".submitit").iterdir())


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("method=position,nope", "error: Unknown method 'nope'"),
        ("split=test_seen,nope", "error: Unknown split 'nope'"),
        ("embodiment=leap_ur5e,foo", "error: Unknown embodiment 'foo'. Valid embodiment"),
    ],
)
def test_a_sweep_with_an_unknown_name_starts_no_job(tmp_path, override, message):
    proc = run_bench(tmp_path, "-m", override)
    assert proc.returncode == 2
    assert message in proc.stdout + proc.stderr
    assert "Launching" not in proc.stdout + proc.stderr
    assert cell_files(tmp_path) == []


CRASH_PLUGIN = """
def factory(kinematics, **options):
    raise RuntimeError("this plugin always fails")
"""


def crashing_plugin(root: Path) -> dict[str, str]:
    """An installed distribution whose retargeter ``crash`` fails to build; its environment."""
    (root / "crash_plugin.py").write_text(CRASH_PLUGIN)
    info = root / "crash_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: crash-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[bench.retargeters]\ncrash = crash_plugin:factory\n")
    return {"PYTHONPATH": os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")])}


def test_a_crashing_cell_fails_the_sweep_at_the_end_not_the_others(tmp_path):
    plugin = crashing_plugin(tmp_path)
    proc = run_bench(tmp_path, "-m", "method=crash,position", "split=test_unseen", env=plugin)
    assert proc.returncode == 1
    assert "sweep: 2 cells: 1 computed, 0 reused, 1 failed" in proc.stdout
    assert "FAILED leap_ur5e crash test_unseen seed 0" in proc.stdout
    assert "this plugin always fails" in proc.stdout
    assert len(cell_files(tmp_path)) == 1
    assert len(list((tmp_path / "results" / "cells").glob("*.failed.json"))) == 1


def test_config_files_match_the_dataclasses_and_the_sweeps_name_every_method():
    assert (
        dataclass_from_cfg(EvalConfig, OmegaConf.load(CONF_DIR / "eval" / "default.yaml"), "eval")
        == EvalConfig()
    )
    budgets = {
        p.stem: dataclass_from_cfg(BudgetConfig, OmegaConf.load(p), "budget")
        for p in (CONF_DIR / "budget").glob("*.yaml")
    }
    assert set(budgets) == {"smoke", "cpu", "paper"}
    assert all(b.name == stem for stem, b in budgets.items())
    assert replace(budgets["cpu"], training={}) == BudgetConfig()  # the default budget
    for budget in budgets.values():  # every RL method has valid training sizes in each
        assert set(METHOD_SETS["rl"]) <= set(budget.training) <= {*METHOD_SETS["rl"], "geort"}
        DexH2RTraining(**budget.training["dexh2r"])
        vividex_training_settings(asdict(budget))
        for method in budget.training:  # and each entry passes the job's own check
            check_method_options(method, {}, asdict(budget))
    assert "geort" in budgets["smoke"].training and "geort" not in budgets["cpu"].training
    sweep = OmegaConf.load(CONF_DIR / "sweep" / "table_simulation.yaml")
    assert sweep.hydra.sweeper.params.method.split(",") == list(
        METHOD_SETS["kinematic"] + METHOD_SETS["rl"]
    )
    assert sweep.hydra.sweeper.params.seed.split(",") == ["0", "1", "2"]
    for name in ("switching_step", "components"):
        ablation = OmegaConf.load(CONF_DIR / "ablation" / f"{name}.yaml")
        assert ablation.method == "dexh2r"
        for variant in ablation.hydra.sweeper.params.variant.split(","):
            assert (CONF_DIR / "variant" / f"{variant}.yaml").is_file()


def test_short_dirname_keeps_short_names_and_hashes_long_ones():
    from bench.cli import MAX_DIRNAME, short_dirname

    assert short_dirname("method=position,seed=0") == "method=position,seed=0"
    long = ",".join(f"methods.geort.training.key{i}={i}" for i in range(10))
    short = short_dirname(long)
    assert len(short) == MAX_DIRNAME and short.startswith(long[:100])
    assert short == short_dirname(long)  # deterministic: a rerun finds the same folder
    assert short != short_dirname(long + "1")
