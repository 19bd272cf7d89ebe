"""The results store: content-addressed cells, atomic writes, schema versions, failures."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from bench.errors import DataFormatError
from bench.results import store as store_module
from bench.results.schema import COLUMNS, SCHEMA_VERSION, TARGET_QUALITY_COLUMNS
from bench.results.store import ResultsStore, StoreSchemaError, cell_key


def record(**changes):
    row = {
        "cell": "k",
        "embodiment": "leap_ur5e",
        "method": "position",
        "split": "test_seen",
        "seed": 0,
        "variant": "default",
        "budget": "smoke",
        "object": "025_mug",
        "demo_id": "synthetic/025_mug/0001",
        "sr_grasp": True,
        "sr_follow": False,
        "e_p": float("nan"),
        "e_r": float("nan"),
        "failure": "dropped",
        "message": "",
        "grasp_step": 12,
        "end_step": 40,
        "max_lift": 0.05,
        "method_failures": 0,
        "wall_s": 0.5,
        "target_penetration_steps": 0,
        "target_max_penetration": 0.0,
        "target_limit_violations": 0,
        "target_roughness": 0.01,
        "commit": "abc",
        "machine": "test",
        "created": "2026-12-12T00:00:00+00:00",
        "schema_version": SCHEMA_VERSION,
    }
    return {**row, **changes}


def test_cell_key_is_deterministic_and_sensitive_to_every_value():
    config = {"cell": {"method": "position", "seed": 0}, "eval": {"window_s": 10.0}}
    assert cell_key(config) == cell_key(json.loads(json.dumps(config)))
    assert len(cell_key(config)) == 16
    assert cell_key(config) != cell_key({**config, "eval": {"window_s": 9.0}})
    assert cell_key(config) != cell_key({**config, "cell": {"method": "position", "seed": 1}})


def test_write_then_read_back_with_types_and_config(tmp_path):
    store = ResultsStore(tmp_path)
    assert not store.has_cell("k")
    store.write_cell(
        "k", [record(), record(object="011_banana", sr_follow=True, e_p=0.01)], {"a": 1}
    )
    assert store.has_cell("k")
    assert store.cell_config("k") == {"a": 1}
    frame = store.load()
    assert list(frame.columns) == list(COLUMNS)
    assert frame.dtypes.astype(str).to_dict() == {
        k: str(pd.Series(dtype=v).dtype) for k, v in COLUMNS.items()
    }
    assert frame.object.tolist() == ["025_mug", "011_banana"]
    assert frame.sr_follow.tolist() == [False, True]
    pd.testing.assert_frame_equal(store.load_cell("k"), frame)


def test_a_leftover_temporary_file_is_never_read_as_done(tmp_path):
    store = ResultsStore(tmp_path)
    store.cells_dir.mkdir(parents=True)
    (store.cells_dir / ".k.parquet.123.tmp").write_bytes(b"half a file")
    assert not store.has_cell("k")
    assert len(store.load()) == 0


def test_a_killed_write_leaves_no_cell(tmp_path, monkeypatch):
    store = ResultsStore(tmp_path)

    def killed(table, path):
        path.write_bytes(b"PAR1 truncated")
        raise KeyboardInterrupt

    monkeypatch.setattr(store_module.pq, "write_table", killed)
    with pytest.raises(KeyboardInterrupt):
        store.write_cell("k", [record()], {})
    assert not store.has_cell("k")
    assert list(store.cells_dir.iterdir()) == []


def test_records_must_match_the_schema(tmp_path):
    bad = record()
    del bad["e_r"]
    with pytest.raises(DataFormatError, match=r"missing \['e_r'\], unknown \[\]"):
        ResultsStore(tmp_path).write_cell("k", [bad], {})


def test_an_unknown_schema_is_a_clear_error_not_a_mix(tmp_path, monkeypatch):
    store = ResultsStore(tmp_path)
    monkeypatch.setattr(store_module, "SCHEMA_VERSION", 0)
    store.write_cell("old", [record()], {})
    monkeypatch.undo()
    path = store.cell_path("old")
    message = (
        f"{path} was written with results schema 0, this code reads schemas 1, 2. Move the old "
        "results folder away (or delete it) and rerun the sweep; old and new records are never "
        "mixed."
    )
    with pytest.raises(StoreSchemaError) as error:
        store.load()
    assert str(error.value) == message
    with pytest.raises(StoreSchemaError):
        store.has_cell("old")


def test_a_schema_1_cell_reads_with_unknown_target_quality(tmp_path, monkeypatch):
    store = ResultsStore(tmp_path)
    monkeypatch.setattr(store_module, "SCHEMA_VERSION", 1)
    old = {k: v for k, v in record(schema_version=1).items() if k not in TARGET_QUALITY_COLUMNS}
    monkeypatch.setattr(store_module, "COLUMNS", {k: v for k, v in COLUMNS.items() if k in old})
    store.write_cell("old", [old], {})
    monkeypatch.undo()
    frame = store.load()
    assert list(frame.columns) == list(COLUMNS)
    assert frame["target_penetration_steps"].tolist() == [-1]
    assert frame["target_limit_violations"].tolist() == [-1]
    assert frame[["target_max_penetration", "target_roughness"]].isna().all(axis=None)
    assert frame["sr_grasp"].tolist() == [True]


def test_a_corrupt_file_names_itself(tmp_path):
    store = ResultsStore(tmp_path)
    store.cells_dir.mkdir(parents=True)
    store.cell_path("bad").write_bytes(b"not parquet")
    with pytest.raises(
        DataFormatError, match=r"bad\.parquet is unreadable .*delete it to recompute"
    ):
        store.load()


def test_failures_are_recorded_and_cleared_by_a_later_success(tmp_path):
    store = ResultsStore(tmp_path)
    store.write_failure("k", {"a": 1}, "Traceback ...\nValueError: boom")
    [failure] = store.failures()
    assert failure["error"].endswith("ValueError: boom") and failure["config"] == {"a": 1}
    assert not store.has_cell("k")
    store.write_cell("k", [record()], {"a": 1})
    assert store.failures() == []
