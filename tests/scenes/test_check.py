"""The scene check: ``python -m bench.scenes`` (Hydra config, table, errors, help)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from omegaconf import OmegaConf

import bench.scenes.check
from bench.config import ConfigError
from bench.embodiments import EMBODIMENTS
from bench.embodiments.menagerie import export_menagerie_root
from bench.errors import SimulationUnstableError
from bench.objects import OBJECT_SETS, UNSEEN_OBJECTS
from bench.paths import CONF_DIR
from bench.scenes.check import (
    MAX_DRIFT_MM,
    CheckRow,
    format_table,
    run_scene_check,
    scene_config_from_cfg,
)
from bench.scenes.table_top import SceneConfig


def run_bench(tmp_path: Path, *overrides: str, timeout: float = 300) -> subprocess.CompletedProcess:
    """``python -m bench.scenes`` in ``tmp_path`` with its own cache and run dir (repo untouched)."""
    env = dict(os.environ, BENCH_CACHE_DIR=str(tmp_path / "cache"))
    env.pop("HYDRA_FULL_ERROR", None)
    return subprocess.run(
        [
            sys.executable,
            "-m",
            "bench.scenes",
            *overrides,
            f"hydra.run.dir={tmp_path / 'run'}",
            f"hydra.sweep.dir={tmp_path / 'multirun'}",
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=timeout,
    )


@pytest.mark.slow
def test_scene_check_unseen_objects_all_pass(tmp_path):
    proc = run_bench(tmp_path, "embodiment=allegro_gen3", "objects=unseen", "scene.collision=hull")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("Scene check: allegro_gen3 ")
    assert "collision=hull" in lines[0]
    header = lines[1].split()
    assert header == ["object", "compile", "s", "steps/s", "drift", "mm", "contacts", "status"]
    rows = {line.split()[0]: line.split() for line in lines[3:] if line.split()}
    for name in UNSEEN_OBJECTS:
        assert name in rows, f"{name} missing from the table:\n{proc.stdout}"
        _, compile_s, steps_per_s, drift_mm, contacts, status = rows[name]
        assert status == "OK"
        assert float(compile_s) > 0
        assert float(steps_per_s) > 0
        assert 0 <= float(drift_mm) <= MAX_DRIFT_MM
        touching, fingers = contacts.split("/")
        assert fingers == "4" and 0 <= int(touching) <= 4
    assert f"{len(UNSEEN_OBJECTS)} OK, 0 FAIL" in proc.stdout
    # The progress bar goes to stderr and the table is also saved in the Hydra run dir.
    assert "scene check allegro_gen3" in proc.stderr
    saved = (tmp_path / "run" / "scene_check.txt").read_text()
    assert all(name in saved for name in UNSEEN_OBJECTS)
    assert (tmp_path / "run" / ".hydra" / "config.yaml").is_file()
    assert (tmp_path / "run" / "scene_check.log").is_file()  # the job name, not __main__


def test_unknown_embodiment_option_lists_valid_options(tmp_path):
    proc = run_bench(tmp_path, "embodiment=foo")
    out = proc.stdout + proc.stderr
    assert proc.returncode != 0
    assert "Could not find 'embodiment/foo'" in out
    for name in EMBODIMENTS.names():
        assert name in out
    assert "Scene check" not in out


@pytest.mark.parametrize(
    ("override", "message", "valid"),
    [
        ("embodiment.name=foo", "Unknown embodiment 'foo'", EMBODIMENTS.names()),
        ("objects.name=foo", "Unknown object set 'foo'", OBJECT_SETS.names()),
        ("scene.collision=mesh", "scene.collision='mesh' is not valid", ["coacd", "hull"]),
    ],
)
def test_bad_names_fail_before_any_scene_is_built(tmp_path, override, message, valid):
    proc = run_bench(tmp_path, override)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert message in proc.stderr
    for name in valid:
        assert name in proc.stderr
    assert "Scene check" not in proc.stdout
    assert not (tmp_path / "cache" / "objects").exists()


@pytest.mark.slow
def test_multirun_failure_fails_only_its_job(tmp_path):
    proc = run_bench(
        tmp_path, "-m", "embodiment=allegro_gen3", "objects.name=foo,unseen", "scene.collision=hull"
    )
    assert proc.returncode != 0  # Hydra exits non-zero once every job has run
    assert "Unknown object set 'foo'" in proc.stderr
    assert "SceneCheckFailed" in proc.stderr
    assert f"{len(UNSEEN_OBJECTS)} OK, 0 FAIL" in proc.stdout  # the second job still ran
    assert (tmp_path / "multirun" / "1" / "scene_check.txt").is_file()


def test_help_lists_config_groups(tmp_path):
    proc = run_bench(tmp_path, "--help")
    assert proc.returncode == 0, proc.stderr
    assert "== Configuration groups ==" in proc.stdout
    lines = proc.stdout.splitlines()
    assert f"embodiment: {', '.join(sorted(EMBODIMENTS.names()))}" in lines
    assert f"objects: {', '.join(sorted(OBJECT_SETS.names()))}" in lines
    assert "scene: default" in lines


def test_config_groups_mirror_the_registries():
    embodiments = sorted(p.stem for p in (CONF_DIR / "embodiment").glob("*.yaml"))
    assert embodiments == EMBODIMENTS.names()
    for stem in embodiments:
        node = OmegaConf.load(CONF_DIR / "embodiment" / f"{stem}.yaml")
        assert node.name == stem
        assert node.menagerie_root is None
    sets = sorted(p.stem for p in (CONF_DIR / "objects").glob("*.yaml"))
    assert sets == OBJECT_SETS.names()
    for stem in sets:
        assert OmegaConf.load(CONF_DIR / "objects" / f"{stem}.yaml").name == stem


def test_scene_default_yaml_equals_scene_config_defaults():
    node = OmegaConf.load(CONF_DIR / "scene" / "default.yaml")
    assert scene_config_from_cfg(node) == SceneConfig()


def test_scene_config_from_cfg_rejects_bad_keys_and_values():
    with pytest.raises(ConfigError, match=r"Unknown scene config key.*foo.*Valid scene keys"):
        scene_config_from_cfg({"foo": 1})
    with pytest.raises(
        ConfigError, match=r"scene.object_mass='heavy' is not valid: expected one of real, scaled\."
    ):
        scene_config_from_cfg({"object_mass": "heavy"})
    config = scene_config_from_cfg(
        {"collision": "hull", "workspace_bounds": [[0, 0, 0], [1, 1, 1]]}
    )
    assert config.collision == "hull"
    assert config.workspace_bounds == ((0, 0, 0), (1, 1, 1))


def test_menagerie_root_is_exported(tmp_path, monkeypatch):
    monkeypatch.setenv("MENAGERIE_ROOT", "unset-by-this-test")  # restored (or removed) afterwards
    monkeypatch.delenv("MENAGERIE_ROOT")
    assert export_menagerie_root(None) is None
    assert "MENAGERIE_ROOT" not in os.environ
    monkeypatch.chdir(tmp_path)
    (tmp_path / "menagerie").mkdir()
    assert export_menagerie_root("menagerie") == tmp_path.resolve() / "menagerie"
    assert os.environ["MENAGERIE_ROOT"] == str(tmp_path.resolve() / "menagerie")
    with pytest.raises(ConfigError, match="is not a folder"):
        export_menagerie_root(tmp_path / "missing")


def test_a_failing_object_is_a_fail_row_and_exit_status_1(monkeypatch, capsys):
    def broken_scene(embodiment, object, config=None):
        raise SimulationUnstableError(f"exploded with {object}")

    monkeypatch.setattr(bench.scenes.check, "make_scene", broken_scene)
    cfg = OmegaConf.create(
        {
            "embodiment": {"name": "leap_ur5e", "menagerie_root": None},
            "objects": {"name": "unseen"},
            "scene": OmegaConf.load(CONF_DIR / "scene" / "default.yaml"),
            "seed": 0,
        }
    )
    assert run_scene_check(cfg) == 1
    out = capsys.readouterr().out
    assert "0 OK, 4 FAIL" in out
    for name in UNSEEN_OBJECTS:
        assert f"FAIL {name}: SimulationUnstableError: exploded with {name}" in out


def test_format_table_aligns_ok_and_failed_rows():
    rows = [
        CheckRow(object="a_long_object_name", error="boom"),
        CheckRow(
            object="b", build_s=1.234, steps_per_s=456.7, drift_mm=0.5, contacts=1, n_fingers=5
        ),
    ]
    lines = format_table(rows).splitlines()
    assert len({len(line) for line in lines}) == 1  # fixed width
    assert lines[2].split() == ["a_long_object_name", "-", "-", "-", "-", "FAIL"]
    assert lines[3].split() == ["b", "1.23", "457", "0.50", "1/5", "OK"]
