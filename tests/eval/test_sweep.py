"""The sweep summary counts the cells of its own sweep's jobs only."""

from __future__ import annotations

import json

import pytest
from omegaconf import OmegaConf

from bench.eval.job import SWEEP_ID_VARIABLE
from bench.eval.sweep import SweepCallback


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
