"""Objects from mesh files and object sets by config: definitions, errors, keys, an evaluation."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

import bench.objects.mesh as mesh_module
from bench.config import ConfigError
from bench.errors import UnknownNameError
from bench.harness.cells import Cell, Setup, cell_config
from bench.human.pipeline import DataConfig, data_from_cfg, data_settings
from bench.objects import OBJECT_SETS, OBJECTS, UNSEEN_OBJECTS, YCB_NAMES, load_mesh, object_key
from bench.objects.config import object_from_mapping, object_set_from_cfg
from bench.paths import REPO_ROOT
from bench.results.store import ResultsStore, cell_key
from tests.harness.test_cli import run_bench

EXAMPLE = REPO_ROOT / "examples" / "custom_object"
CELL = Cell(embodiment="leap_ur5e", method="position", split="test_unseen", seed=0)


def write_box(path: Path, size: float = 0.06) -> Path:
    trimesh.creation.box(extents=(size, size, 1.5 * size)).export(path)
    return path


def a_set(mesh: Path, name: str = "with_box", **fields) -> dict:
    return {
        "name": name,
        "members": ["005_tomato_soup_can", "box"],
        "unseen": ["box"],
        "define": {"box": {"mesh": str(mesh), "mass": 0.1, "shape": "box", **fields}},
    }


@pytest.mark.parametrize("suffix", [".obj", ".stl", ".ply"])
def test_an_object_from_each_mesh_format_loads_at_its_scale(tmp_path, suffix):
    mesh = write_box(tmp_path / f"box{suffix}", size=60.0)  # a file in mm
    spec = object_from_mapping(
        "box", {"mesh": str(mesh), "mass": 0.1, "shape": "box", "scale": 0.001}
    )
    OBJECTS.register("box", spec)
    np.testing.assert_allclose(load_mesh("box").extents, [0.06, 0.06, 0.09], atol=1e-9)
    assert spec.ycb_id is None and spec.mesh == str(mesh.resolve())
    load_mesh.cache_clear()


def test_an_object_set_registers_its_objects_and_says_which_are_unseen(tmp_path):
    config = data_from_cfg(None, a_set(write_box(tmp_path / "box.obj")))
    assert config.objects == "with_box"
    assert OBJECT_SETS.get("with_box") == ("005_tomato_soup_can", "box")
    assert config.split.unseen_objects == ("box",)
    assert object_set_from_cfg("all") == "all"  # a name alone selects a registered set
    example = object_set_from_cfg(_example_set())
    assert OBJECT_SETS.get(example) == (*YCB_NAMES, "toy_cube")
    assert data_from_cfg(None, _example_set()).split.unseen_objects == (*UNSEEN_OBJECTS, "toy_cube")


def _example_set() -> dict:
    import yaml

    return yaml.safe_load((EXAMPLE / "conf" / "objects" / "ycb_and_cube.yaml").read_text())


def test_the_default_set_leaves_data_keys_as_they_were():
    assert "objects" not in data_settings(DataConfig())
    assert object_key(["025_mug"]) == ["025_mug"]


def test_cell_keys_follow_the_objects_and_their_mesh_bytes(tmp_path):
    mesh = write_box(tmp_path / "box.obj")
    node = a_set(mesh)
    first = cell_key(cell_config(CELL, Setup(data=data_from_cfg(None, node))))
    assert first == cell_key(cell_config(CELL, Setup(data=data_from_cfg(None, node))))
    assert first != cell_key(cell_config(CELL, Setup()))
    write_box(mesh, size=0.07)  # the same file, edited
    edited = cell_key(cell_config(CELL, Setup(data=data_from_cfg(None, node))))
    assert edited != first
    decomposition = mesh_module._cache_file("box", "coacd", mesh_module.DecompositionConfig())
    write_box(mesh, size=0.06)
    assert decomposition != mesh_module._cache_file(
        "box", "coacd", mesh_module.DecompositionConfig()
    )
    assert cell_key(cell_config(CELL, Setup(data=data_from_cfg(None, node)))) == first
    other = a_set(mesh, name="with_box_2", mass=0.2)
    other["define"] = {"box_2": other["define"]["box"]}
    other["members"], other["unseen"] = ["005_tomato_soup_can", "box_2"], ["box_2"]
    assert cell_key(cell_config(CELL, Setup(data=data_from_cfg(None, other)))) != first


def _error(node) -> str:
    with pytest.raises(ConfigError) as error:
        data_from_cfg(None, node)
    return str(error.value)


def test_bad_object_definitions_are_named(tmp_path):
    mesh = write_box(tmp_path / "box.obj")
    where = "objects.define.box"
    assert _error(a_set(mesh, colour="red")) == (
        f"Unknown key(s) {where}.colour. Valid keys: mesh, mass, shape, scale."
    )
    node = a_set(mesh)
    del node["define"]["box"]["mass"]
    assert _error(node) == f"{where}: missing key(s) mass."
    assert _error(a_set(mesh, mass=0)) == f"{where}.mass=0 is not valid: expected a number > 0."
    assert _error(a_set(mesh, shape="sphere")) == (
        f"{where}.shape='sphere' is not valid: expected one of cylinder, box, small."
    )
    assert _error(a_set(tmp_path / "box.glb")) == (
        f"{where}.mesh={str(tmp_path / 'box.glb')!r} is not valid: expected a .obj, .stl, .ply file."
    )
    assert _error(a_set(tmp_path / "gone.obj")) == (
        f"{where}.mesh={str(tmp_path / 'gone.obj')!r}: no such file ({tmp_path / 'gone.obj'})."
    )
    assert _error(a_set(write_box(tmp_path / "mm.obj", size=60.0))) == (
        f"{where}: the mesh is 90 m across at scale 1; expected 0.01-0.5 m. "
        f"Set {where}.scale to take the file's units to metres (scale: 0.001?)."
    )
    (tmp_path / "empty.obj").write_text("# no faces\n")
    assert _error(a_set(tmp_path / "empty.obj")).startswith(f"{where}.mesh: ")


def test_bad_object_sets_are_named(tmp_path):
    mesh = write_box(tmp_path / "box.obj")
    taken = a_set(mesh)
    taken["define"] = {"025_mug": taken["define"]["box"]}
    assert _error(taken).startswith("objects.define.025_mug: the name is taken by ObjectSpec(")
    unknown = a_set(mesh)
    unknown["members"] = ["box", "tomato"]
    message = _error(unknown)
    assert message.startswith("objects.members: unknown object or set 'tomato'. Valid: sets ")
    outside = a_set(mesh)
    outside["unseen"] = ["025_mug"]
    assert _error(outside) == (
        "objects.unseen: 025_mug not in the set's members (005_tomato_soup_can, box)."
    )
    no_members = a_set(mesh)
    del no_members["members"]
    assert _error(no_members).startswith("objects.members is missing: object set 'with_box' ")
    assert _error({**a_set(mesh), "objekts": 1}) == (
        "Unknown key(s) objects.objekts. Valid keys: name, members, unseen, define."
    )
    assert _error({**a_set(mesh), "name": "a b"}).startswith("objects.name='a b' is not valid")
    with pytest.raises(UnknownNameError):
        data_from_cfg(None, {"name": "nosuchset"})
    data_from_cfg(None, a_set(mesh))
    changed = a_set(mesh)
    changed["members"] = ["box"]
    changed["unseen"] = ["box"]
    assert _error(changed) == (
        "objects.members of set 'with_box' differ from the registered set of that name; "
        "give the set another name."
    )
    both = {"split": {"unseen_objects": ["box"]}}
    with pytest.raises(ConfigError, match=r"^data\.split\.unseen_objects and objects\.unseen both"):
        data_from_cfg(both, a_set(mesh))
    with pytest.raises(ConfigError, match=r"^data\.objects is not a data key"):
        data_from_cfg({"objects": "all"}, None)


def test_a_mesh_object_runs_in_an_evaluation_by_config(tmp_path: Path):
    """The cube of examples/custom_object, held out, evaluated by Position from YAML alone."""
    conf = tmp_path / "conf" / "objects"
    conf.mkdir(parents=True)
    example = _example_set()["define"]["toy_cube"]
    node = {
        "name": "can_and_cube",
        "members": ["005_tomato_soup_can", "toy_cube"],
        "unseen": ["toy_cube"],
        "define": {"toy_cube": example},
    }
    (conf / "can_and_cube.yaml").write_text(json.dumps(node))
    results = tmp_path / "results"
    job = run_bench(
        tmp_path,
        f"hydra.searchpath=[file://{tmp_path / 'conf'}]",
        "objects=can_and_cube",
        "method=position",
        "split=test_unseen",
    )
    assert job.returncode == 0, job.stderr[-2000:]
    store = ResultsStore(results)
    (key,) = [path.stem for path in store.cells_dir.glob("*.parquet")]
    records = store.load_cell(key)
    assert list(records["object"]) == ["toy_cube"]
    assert records["sr_grasp"].notna().all()
    OBJECTS.register("toy_cube", object_from_mapping("toy_cube", example))
    stored = store.cell_config(key)["data"]["objects"]
    assert stored == object_key(["005_tomato_soup_can", "toy_cube"])
    assert (
        stored[1]["mesh_sha256"]
        == hashlib.sha256((REPO_ROOT / example["mesh"]).read_bytes()).hexdigest()
    )


PLUGIN = """
from pathlib import Path

from bench.objects import ObjectSpec

CUBE = ObjectSpec(name="plugin_cube", mass=0.09, shape="box", mesh=str(Path({mesh!r})))
"""


def test_a_package_registers_an_object_by_entry_point(tmp_path):
    mesh = REPO_ROOT / _example_set()["define"]["toy_cube"]["mesh"]
    (tmp_path / "cube_plugin.py").write_text(PLUGIN.format(mesh=str(mesh)))
    info = tmp_path / "cube_plugin-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: cube-plugin\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[bench.objects]\nplugin_cube = cube_plugin:CUBE\n")
    script = (
        "from bench.objects import load_mesh, object_spec\n"
        "from bench.objects.config import object_set_from_cfg\n"
        "print(object_spec('plugin_cube').mass, load_mesh('plugin_cube').extents.max())\n"
        "print(object_set_from_cfg({'name': 'mine', 'members': ['025_mug', 'plugin_cube']}))\n"
    )
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tmp_path), str(REPO_ROOT)])}
    done = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, env=env, timeout=120
    )
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == ["0.09", "0.057", "mine"]
