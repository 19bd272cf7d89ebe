"""``python -m bench.verify``: a stored cell recomputed exactly is verified; a changed one is
listed with the episodes that differ."""

from __future__ import annotations

import json

import pandas as pd
import pyarrow.parquet as pq
import pytest

from bench.results.store import ResultsStore, cell_key
from bench.verify import compare_records, main

from .harness.test_cli import cell_files, run_bench


@pytest.fixture(scope="module")
def store_dir(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("verify")
    proc = run_bench(tmp, "method=position", "split=test_unseen")
    assert proc.returncode == 0, proc.stderr
    return tmp / "results"


def test_a_cell_recomputed_exactly_is_verified(store_dir, capsys):
    assert main(["--results-dir", str(store_dir)]) == 0
    out = capsys.readouterr().out
    assert "verify: 1 cells: 1 verified, 0 differ, 0 moved" in out
    (verified,) = (store_dir / "verified").glob("*.json")
    assert json.loads(verified.read_text())["fingerprints"]
    assert main(["--results-dir", str(store_dir), "--workers", "2"]) == 0  # in a worker process
    assert "1 verified" in capsys.readouterr().out


def test_a_cell_stored_with_a_legacy_target_is_reported_moved(store_dir, tmp_path, capsys):
    # before the next test, which changes the stored cell's records
    source = ResultsStore(store_dir)
    (key,) = (path.stem for path in source.cells_dir.glob("*.parquet"))
    config = source.cell_config(key)
    config["method_config"] = {
        "_target_": "bench.retargeters.position.PositionRetargeter",
        **config["method_config"],
    }
    legacy = cell_key(config)
    old = ResultsStore(tmp_path / "old")
    old.write_cell(legacy, source.load_cell(key).to_dict("records"), config)
    assert main(["--results-dir", str(tmp_path / "old")]) == 1
    out = capsys.readouterr().out
    assert f"MOVED    leap_ur5e position test_unseen seed 0 [{legacy}]" in out
    assert f"the current code stores this cell as {key}" in out
    # --migrate re-keys it with its records; then it verifies
    assert main(["--results-dir", str(tmp_path / "old"), "--migrate"]) == 0
    out = capsys.readouterr().out
    assert f"MIGRATED {legacy} -> {key}" in out
    assert "migrate: 1 of 1 cells re-keyed (_target_ dropped)" in out
    assert not old.has_cell(legacy) and old.has_cell(key)
    migrated = old.load_cell(key)
    assert migrated.drop(columns="cell").equals(source.load_cell(key).drop(columns="cell"))
    assert set(migrated["cell"]) == {key}
    assert main(["--results-dir", str(tmp_path / "old")]) == 0
    assert "verify: 1 cells: 1 verified" in capsys.readouterr().out


def test_a_changed_record_is_listed_with_its_episode(store_dir, capsys):
    (path,) = cell_files(store_dir.parent)
    table = pq.read_table(path)
    frame = table.to_pandas()
    frame.loc[0, "max_lift"] += 1e-9
    changed = table.from_pandas(frame, preserve_index=False)
    pq.write_table(changed.replace_schema_metadata(table.schema.metadata), path)
    assert main(["--results-dir", str(store_dir)]) == 1
    out = capsys.readouterr().out
    assert "DIFFERS  leap_ur5e position test_unseen seed 0" in out
    assert f"{frame.loc[0, 'demo_id']}: max_lift" in out
    assert "verify: 1 cells: 0 verified, 1 differ" in out
    assert ResultsStore(store_dir).has_cell(path.stem)


def test_bad_arguments_exit_2(tmp_path, capsys):
    assert main(["--results-dir", str(tmp_path)]) == 2
    assert "holds no cells/ folder: not a results store." in capsys.readouterr().err
    assert main(["--method", "nope"]) == 2
    assert main(["--workers", "-1"]) == 2
    assert "--workers=-1 is not valid: expected an integer >= 0." in capsys.readouterr().err


def test_compare_records_treats_nan_as_equal_and_names_the_column():
    a = pd.DataFrame({"demo_id": ["x", "y"], "e_p": [float("nan"), 0.5], "wall_s": [1.0, 2.0]})
    b = a.assign(wall_s=[3.0, 4.0])
    assert compare_records(a, b) == []
    assert compare_records(a, b.assign(e_p=[float("nan"), 0.25])) == ["y: e_p 0.5 -> 0.25"]
