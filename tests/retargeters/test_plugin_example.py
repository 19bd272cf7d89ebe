"""Retargeter plugins: the example package installs, registers and runs like a built-in; broken ones are named."""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import shutil
import subprocess
import sys
import types
from collections.abc import Iterator
from importlib.metadata import EntryPoint
from pathlib import Path

import pytest

import bench.registry
import bench.retargeters
from bench.errors import PluginError
from bench.registry import Registry
from bench.results.store import ResultsStore
from bench.retargeters import make_retargeter
from tests.eval import FAST_OVERRIDES

from . import kinematics

EXAMPLE = Path(__file__).parents[2] / "examples" / "my_retargeter"
GROUP = "bench.retargeters"

RUN_EXAMPLE = """
import json
import numpy as np
from bench.human.augmentation import anchor_to_workspace
from bench.human.synthetic import SyntheticConfig, load_or_generate
from bench.human.timebase import resample
from bench.retargeters import RETARGETERS, RobotKinematics, make_retargeter
from bench.retargeters.quality import summarize
from bench.scenes.table_top import SceneConfig, make_scene

scene = make_scene("leap_ur5e", "005_tomato_soup_can", config=SceneConfig(collision="hull"))
kinematics = RobotKinematics(scene.model, scene.index, scene.spec)
demos = load_or_generate(["005_tomato_soup_can"], SyntheticConfig(trajectories_per_object=1))
demo = resample(anchor_to_workspace(demos, scene.spec)[0], 10.0)
retargeter = make_retargeter("my_scaled_position", kinematics)
result = retargeter.retarget(demo, scene.home)
lower, upper = scene.index.lower, scene.index.upper
print(json.dumps({
    "names": RETARGETERS.names(),
    "type": type(retargeter).__module__ + "." + type(retargeter).__name__,
    "frames": len(result.q),
    "finite": bool(np.isfinite(result.q).all()),
    "within_limits": bool(((result.q >= lower - 1e-9) & (result.q <= upper + 1e-9)).all()),
    "summary": summarize(result, retargeter, demo),
}))
"""


@contextlib.contextmanager
def installed_aside(folder: Path, target: Path) -> Iterator[dict[str, str]]:
    """A copy of the package in ``folder``, pip-installed into ``target`` (not into this
    environment, which tests on other workers share); yields the environment of a subprocess
    that sees it (``target`` on its ``PYTHONPATH``: its modules and its entry points)."""
    pip = subprocess.run([sys.executable, "-m", "pip", "--version"], capture_output=True)
    if pip.returncode != 0:
        pytest.skip(f"pip is not available in {sys.executable}; cannot install {folder.name}")
    command = [sys.executable, "-m", "pip", "install", "--no-deps", "--target", str(target)]
    if importlib.util.find_spec("setuptools") is not None:
        command.append("--no-build-isolation")  # build offline with the installed setuptools
    source = shutil.copytree(  # a build writes beside its sources: not into the checkout
        folder, target / "_source", ignore=shutil.ignore_patterns("build", "*.egg-info")
    )
    install = subprocess.run([*command, str(source)], capture_output=True, text=True)
    assert install.returncode == 0, install.stdout + install.stderr
    path = os.pathsep.join(filter(None, [str(target), os.environ.get("PYTHONPATH")]))
    yield {**os.environ, "PYTHONPATH": path}


@pytest.fixture
def example_installed(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, str]]:
    """The example package, installed aside; the environment that sees it."""
    with installed_aside(EXAMPLE, tmp_path_factory.mktemp("site")) as env:
        yield env


@pytest.mark.slow
def test_example_plugin_is_found_by_entry_point_and_runs_like_a_builtin(
    example_installed: dict[str, str], tmp_path: Path
) -> None:
    # A fresh interpreter (this one's registry may have scanned the entry points already), run
    # away from examples/, where ``my_retargeter`` would name the project folder instead.
    run = subprocess.run(
        [sys.executable, "-c", RUN_EXAMPLE],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=example_installed,
    )
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout.strip().splitlines()[-1])
    assert "my_scaled_position" in report["names"]
    assert {"position", "vector", "dexpilot"} <= set(report["names"])
    assert report["type"] == "my_retargeter.ScaledFingertipRetargeter"
    assert report["frames"] > 10
    assert report["finite"] and report["within_limits"]
    assert report["summary"]["failures"] == 0
    assert report["summary"]["keypoint_error_m"] < 0.06  # fingertips tracked, middles free


def _fake_plugin(monkeypatch: pytest.MonkeyPatch, module: types.ModuleType, value: str) -> None:
    """A fresh retargeter registry whose only plugin is the entry point ``broken = value``."""
    monkeypatch.setitem(sys.modules, module.__name__, module)
    entry = EntryPoint(name="broken", value=value, group=GROUP)
    monkeypatch.setattr(
        bench.registry, "entry_points", lambda group: [entry] if group == GROUP else []
    )
    monkeypatch.setattr(bench.retargeters, "RETARGETERS", Registry("retargeter", GROUP))


def test_plugin_whose_factory_raises_gives_a_plugin_error_naming_it(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    module = types.ModuleType("fake_bench_plugin")

    def factory(kinematics: object, **config: object) -> None:
        raise RuntimeError("no such hand")

    module.factory = factory  # type: ignore[attr-defined]
    _fake_plugin(monkeypatch, module, "fake_bench_plugin:factory")
    with pytest.raises(PluginError, match=r"retargeter 'broken'.*no such hand"):
        make_retargeter("broken", kinematics("leap_ur5e"))


def test_plugin_that_fails_to_load_gives_a_plugin_error_naming_it(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    _fake_plugin(monkeypatch, types.ModuleType("fake_bench_plugin"), "fake_bench_plugin:missing")
    with pytest.raises(
        PluginError, match=r"retargeter plugin 'broken' \(fake_bench_plugin:missing\)"
    ):
        make_retargeter("broken", kinematics("leap_ur5e"))


def test_reference_plugin_without_its_extra_names_the_install_command(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    for module in ("dex_retargeting", "dex_retargeting.retargeting_config"):
        monkeypatch.setitem(sys.modules, module, None)  # import fails as if not installed
    with pytest.raises(
        PluginError, match=r"dex_retargeting_vector.*pip install -e '\.\[reference\]'"
    ):
        make_retargeter("dex_retargeting_vector", kinematics("leap_ur5e"))


@pytest.mark.slow
def test_example_plugin_is_compared_by_the_harness_as_the_readme_says(
    example_installed: dict[str, str], tmp_path: Path
) -> None:
    """``python -m bench method=[position,my_scaled_position]`` scores both the same way."""
    run = subprocess.run(
        [
            sys.executable,
            "-m",
            "bench",
            *FAST_OVERRIDES,
            "method=[position,my_scaled_position]",
            "split=test_unseen",
            f"results_dir={tmp_path / 'results'}",
            f"hydra.run.dir={tmp_path / 'run'}",
        ],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        env=example_installed,
    )
    assert run.returncode == 0, run.stderr
    rows = [line.split() for line in run.stdout.splitlines() if line.startswith("leap_ur5e")]
    assert [r[1] for r in rows] == ["my_scaled_position", "position"]
    assert all(r[3] == "2" for r in rows)  # the same smoke-budget episodes for both
    store = ResultsStore(tmp_path / "results")
    frame = store.load()
    plugin_cell = frame[frame.method == "my_scaled_position"].cell.iloc[0]
    assert store.cell_config(plugin_cell)["method_origin"].startswith("my-retargeter ")
    position = frame[frame.method == "position"]
    assert sorted(frame[frame.method == "my_scaled_position"].demo_id) == sorted(position.demo_id)


OUT_OF_TREE_PYPROJECT = """
[build-system]
requires = ["setuptools>=61"]
build-backend = "setuptools.build_meta"

[project]
name = "bench-lowpass-position"
version = "0.1.0"

[project.entry-points."bench.retargeters"]
lowpass_position = "lowpass_position:factory"
"""

OUT_OF_TREE_MODULE = '''
"""Position retargeting with an output blend toward the previous frame: q ← b q + (1 − b) q_{t−1}."""
from bench.retargeters import RobotKinematics
from bench.retargeters.position import PositionRetargeter


class LowPassPosition(PositionRetargeter):
    name = "lowpass_position"

    def __init__(self, kinematics: RobotKinematics, *, blend: float = 0.3, **options):
        super().__init__(kinematics, **options)
        self.blend = blend

    def solve(self, keypoints, object_pos):
        q = super().solve(keypoints, object_pos)
        return self.blend * q + (1.0 - self.blend) * self.q_prev


def factory(kinematics: RobotKinematics, **config) -> LowPassPosition:
    return LowPassPosition(kinematics, **config)
'''

RUN_OUT_OF_TREE = """
import json
import numpy as np
from bench.human.augmentation import anchor_to_workspace
from bench.human.synthetic import SyntheticConfig, load_or_generate
from bench.human.timebase import resample
from bench.retargeters import make_retargeter, RobotKinematics
from bench.scenes.table_top import SceneConfig, make_scene

scene = make_scene("leap_ur5e", "005_tomato_soup_can", config=SceneConfig(collision="hull"))
kinematics = RobotKinematics(scene.model, scene.index, scene.spec)
demos = load_or_generate(["005_tomato_soup_can"], SyntheticConfig(trajectories_per_object=1))
demo = resample(anchor_to_workspace(demos, scene.spec)[0], 10.0)
rough = {}
for name in ("position", "lowpass_position"):
    retargeter = make_retargeter(name, kinematics)
    q = retargeter.retarget(demo, scene.home).q[:, kinematics.index.num_arm:]
    rough[name] = float(np.abs(np.diff(q, n=2, axis=0)).mean())
    kind = type(retargeter).__module__ + "." + type(retargeter).__name__
print(json.dumps({"type": kind, "finite": bool(np.isfinite(q).all()), "rough": rough}))
"""


@pytest.mark.slow
def test_an_out_of_tree_position_subclass_installs_and_runs_unchanged(tmp_path: Path) -> None:
    """A plugin written against the documented API (a ``PositionRetargeter`` subclass with a
    low-pass blend, its own package and entry point) installs and retargets; the blend smooths."""
    package = tmp_path / "bench-lowpass-position"
    (package / "lowpass_position").mkdir(parents=True)
    (package / "pyproject.toml").write_text(OUT_OF_TREE_PYPROJECT)
    (package / "lowpass_position" / "__init__.py").write_text(OUT_OF_TREE_MODULE)
    with installed_aside(package, tmp_path / "site") as env:
        run = subprocess.run(
            [sys.executable, "-c", RUN_OUT_OF_TREE],
            capture_output=True,
            text=True,
            cwd=tmp_path,
            env=env,
        )
    assert run.returncode == 0, run.stderr
    report = json.loads(run.stdout.strip().splitlines()[-1])
    assert report["type"] == "lowpass_position.LowPassPosition"
    assert report["finite"]
    assert report["rough"]["lowpass_position"] < report["rough"]["position"]
