"""Adding a method: one module in its package plus its YAML file, nothing else touched."""

from __future__ import annotations

import os
import shutil
import subprocess
from dataclasses import is_dataclass

import pytest

from bench.errors import UnknownNameError
from bench.harness.cells import Cell, Setup, cell_config
from bench.harness.methods import (
    known_methods,
    listed_method_configs,
    method_configs,
    method_entry,
    seeded_training,
    training_seed,
)
from bench.paths import REPO_ROOT
from bench.policies import POLICIES
from bench.results.store import ResultsStore
from bench.retargeters import RETARGETERS
from bench.retargeters.position import PositionConfig
from tests.harness.test_cli import bench_command

NEW_RETARGETER = '''"""Position retargeting with a fixed iteration count (a test's new built-in method)."""

from bench.retargeters import RETARGETERS
from bench.retargeters.position import PositionRetargeter


class FewIterationPosition(PositionRetargeter):
    name = "few_iteration_position"


RETARGETERS.register("few_iteration_position", FewIterationPosition)
'''


def test_a_new_built_in_retargeter_is_one_module_and_its_yaml(tmp_path):
    copy = tmp_path / "checkout"
    for folder in ("bench", "conf"):
        shutil.copytree(REPO_ROOT / folder, copy / folder, ignore=shutil.ignore_patterns("__py*"))
    (copy / "bench" / "retargeters" / "few_iteration_position.py").write_text(NEW_RETARGETER)
    position_yaml = (copy / "conf" / "retargeter" / "position.yaml").read_text()
    (copy / "conf" / "retargeter" / "few_iteration_position.yaml").write_text(
        position_yaml.replace(
            "PositionRetargeter", "few_iteration_position.FewIterationPosition"
        ).replace("iterations: 3 ", "iterations: 2 ")
    )
    env = dict(os.environ, PYTHONPATH=str(copy))

    def bench(*overrides: str) -> subprocess.CompletedProcess:
        command = bench_command(tmp_path, "method=few_iteration_position", *overrides)
        return subprocess.run(command, cwd=copy, env=env, capture_output=True, text=True)

    ran = bench("split=test_unseen")
    assert ran.returncode == 0, ran.stderr
    assert "leap_ur5e   few_iteration_position  test_unseen" in ran.stdout
    assert "cells: 1 computed, 0 reused from the store, 0 failed" in ran.stdout
    store = ResultsStore(tmp_path / "results")
    [key] = [path.stem for path in store.cells_dir.glob("*.parquet")]
    assert store.cell_config(key)["method_config"]["iterations"] == 2  # from its YAML
    # its YAML is its config: a bad value there or on the command line is named
    bad = bench("+methods.few_iteration_position.iterations=0")
    assert bad.returncode == 2
    assert "methods.few_iteration_position" in bad.stderr.strip().splitlines()[-1]


def test_listed_methods_keep_the_job_config_and_unlisted_ones_get_their_yaml():
    assert listed_method_configs() == {
        "position",
        "vector",
        "dexpilot",
        "geort",
        "dexh2r",
        "vividex_sp",
    }
    composed = {"position": {"iterations": 3}}
    assert method_configs(composed) == composed  # no YAML merged under a listed method


@pytest.mark.parametrize("name", known_methods())
def test_every_registered_method_has_a_declared_entry(name):
    entry = method_entry(name)
    assert entry.name == name and callable(entry.build)
    assert entry.kind == ("policy" if name in POLICIES else "retargeter")
    if entry.kind == "policy":
        assert POLICIES.get(name) is entry  # our policies register their entries
        assert is_dataclass(entry.config_class) and is_dataclass(entry.training_class)
    else:
        factory = RETARGETERS.get(name)
        if isinstance(factory, type):  # a Retargeter class declares its options
            assert entry.config_class is factory.config_class
            assert entry.needs_training_data is factory.needs_training_data
            assert entry.prepare_robot == factory.prepare_robot
        else:  # a plugin's factory function (the reference plugins) declares nothing
            assert entry.config_class is None and not entry.needs_training_data
            assert entry.prepare_robot is None
        assert entry.training_class is None
    assert (entry.select_demonstrations is not None) == (name == "vividex_sp")
    assert entry.needs_training_data == (name == "geort")


def test_a_plugins_plain_policy_factory_is_read_as_an_entry(monkeypatch):
    def factory(context, **options):
        raise AssertionError("not built here")

    def subset(demos, budget):
        return list(demos)[:1]

    factory.config_class = PositionConfig
    factory.select_demonstrations = subset
    monkeypatch.setitem(POLICIES._entries, "plain_policy", factory)
    entry = method_entry("plain_policy")
    assert (entry.kind, entry.build, entry.config_class) == ("policy", factory, PositionConfig)
    assert entry.training_class is None and entry.select_demonstrations is subset


def test_each_seed_trains_its_own_map():
    """GeoRT's map seed is its configured training seed plus the cell's seed."""
    geort = method_entry("geort")
    options = {"training": {"epochs": 2}, "wrist_iterations": 3}
    assert seeded_training(geort, options, 2) == {
        "training": {"epochs": 2, "seed": 2},
        "wrist_iterations": 3,
    }
    assert seeded_training(geort, {"training": {"seed": 5}}, 1)["training"] == {"seed": 6}
    assert seeded_training(geort, {}, 0) == {"training": {"seed": 0}}
    assert options == {"training": {"epochs": 2}, "wrist_iterations": 3}  # not changed
    # Options whose training has no seed (or that have no training) are left as they are.
    position = method_entry("position")
    assert seeded_training(position, {"norm_delta": 0.0}, 3) == {"norm_delta": 0.0}
    assert (training_seed(geort, {"training": {"seed": 5}}, 1), training_seed(position, {}, 1)) == (
        6,
        None,
    )


def test_the_cell_key_holds_the_maps_seed_and_rebuilds_to_itself():
    """Seeds of a GeoRT cell differ in ``training_seed``; the stored ``method_config`` is the
    configured one, so a cell rebuilt from its stored config (``bench.verify``) keys the same."""
    setup = Setup(methods={"geort": {"training": {"seed": 0}}, "position": {}})
    configs = [
        cell_config(Cell(embodiment="leap_ur5e", method="geort", split="test_seen", seed=s), setup)
        for s in (0, 2)
    ]
    assert [c["training_seed"] for c in configs] == [0, 2]
    assert configs[1]["method_config"] == {"training": {"seed": 0}}
    assert "training_seed" not in cell_config(
        Cell(embodiment="leap_ur5e", method="position", split="test_seen", seed=2), setup
    )


def test_an_unknown_method_lists_every_method():
    with pytest.raises(UnknownNameError) as error:
        method_entry("nope")
    assert str(error.value) == (
        f"Unknown method 'nope'. Valid method names: {', '.join(known_methods())}."
    )
