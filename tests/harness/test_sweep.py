"""The sweep summary counts the cells of its own sweep's jobs only; the plan, estimate and
progress line."""

from __future__ import annotations

import json
import time

import pytest
from omegaconf import OmegaConf

from bench.harness.cells import Cell
from bench.harness.job import SWEEP_ID_VARIABLE, estimate_seconds, sweep_progress
from bench.harness.sweep import SweepCallback, SweepPlan


def write_job(directory, sweep_id: str, status: str) -> None:
    directory.mkdir(parents=True)
    cell = {"key": "k", "status": status, "message": "boom", "wall_s": 0.0}
    cell |= {"embodiment": "leap_ur5e", "method": "position", "split": "test_seen", "seed": 0}
    (directory / "status.json").write_text(json.dumps({"sweep_id": sweep_id, "cells": [cell]}))


def test_a_sweep_sharing_its_directory_summarises_only_its_own_jobs(
    tmp_path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setenv(SWEEP_ID_VARIABLE, "ours")
    write_job(tmp_path / "method=position", "ours", "computed")
    write_job(tmp_path / "method=vector", "a-concurrent-sweep", "failed")
    config = OmegaConf.create({"hydra": {"sweep": {"dir": str(tmp_path)}}})
    SweepCallback().on_multirun_end(config)  # the other sweep's failed cell sets no exit status
    assert capsys.readouterr().out == "sweep: 1 cells: 1 computed, 0 reused, 0 failed\n"
    write_job(tmp_path / "method=dexpilot", "ours", "failed")
    with pytest.raises(SystemExit) as exit_info:
        SweepCallback().on_multirun_end(config)
    assert exit_info.value.code == 1
    assert "FAILED leap_ur5e position test_seen seed 0 [k]: boom" in capsys.readouterr().out


def test_the_progress_line_counts_rate_and_eta_of_the_cells_to_compute(monkeypatch):
    statuses = [
        {"cells": [{"status": "computed"}, {"status": "reused"}]},
        {"cells": [{"status": "computed"}, {"status": "failed"}]},
    ]
    monkeypatch.setattr(time, "time", lambda: 1000.0 + 6 * 60)  # 6 min after the start
    line = sweep_progress(statuses, planned=12, to_compute=9, started=1000.0)
    assert line == (
        "sweep progress: 4/12 cells (2 computed, 1 reused, 1 failed) in 6.0 min, "
        "0.50 cells/min computed, 6 to go, ETA 12 min"
    )


def test_the_estimate_uses_the_embodiments_time_then_the_methods_over_all():
    recorded = {("leap_ur5e", "position"): 30.0, ("*", "position"): 40.0, ("*", "vector"): 50.0}
    cells = [
        Cell(embodiment="leap_ur5e", method="position", split="test_seen", seed=0),
        Cell(embodiment="shadow_ur10e", method="position", split="test_seen", seed=0),
        Cell(embodiment="shadow_ur10e", method="vector", split="test_seen", seed=0),
        Cell(embodiment="shadow_ur10e", method="geort", split="test_seen", seed=0),
    ]
    assert estimate_seconds(cells, recorded) == (120.0, 1)
    plan = SweepPlan(jobs=2, cells=6, stored=2, estimate_s=120.0, unestimated=1)
    assert plan.text() == (
        "sweep plan: 2 job(s), 6 cells: 2 in the store, 4 to compute; about 2.0 min of "
        "evaluation for 3 of them from the cell times recorded in the store (training not "
        "included) (1 with no recorded time)"
    )
