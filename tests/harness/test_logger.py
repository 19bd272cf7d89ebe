"""Loggers: local only by default; wandb offline runs with the job's summary and episode table."""

from __future__ import annotations

import time

import pandas as pd
import pytest
from omegaconf import OmegaConf

from bench.config import ConfigError
from bench.harness.job import JobReport
from bench.harness.logger import cell_metrics, log_job


def report() -> JobReport:
    rows = pd.DataFrame(
        {
            "method": ["position", "position", "vector"],
            "split": ["test_seen"] * 3,
            "sr_grasp": [True, True, False],
            "sr_follow": [True, False, False],
            "e_p": [0.02, float("nan"), float("nan")],
            "e_r": [0.3, float("nan"), float("nan")],
        }
    )
    return JobReport(rows=rows)


def test_cell_metrics_follow_the_paper_conventions():
    metrics = cell_metrics(report())
    assert metrics["position/test_seen/sr_grasp"] == 1.0
    assert metrics["position/test_seen/sr_follow"] == 0.5
    assert metrics["position/test_seen/e_p"] == pytest.approx(0.02)
    assert metrics["position/test_seen/episodes"] == 2.0
    assert pd.isna(metrics["vector/test_seen/e_r"])


def test_none_writes_nothing_and_unknown_loggers_are_rejected(tmp_path):
    log_job(OmegaConf.create({"name": "none"}), report(), {}, tmp_path)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(
        ConfigError, match=r"logger.name='tensorboard' is not valid: expected one of none, wandb\."
    ):
        log_job(OmegaConf.create({"name": "tensorboard"}), report(), {}, tmp_path)


@pytest.mark.slow
def test_wandb_offline_run_is_written_locally(tmp_path, monkeypatch):
    monkeypatch.setenv("WANDB_SILENT", "true")
    logger = OmegaConf.create(
        {"name": "wandb", "project": "bench-test", "entity": None, "mode": "offline"}
    )
    log_job(logger, report(), {"method": "kinematic", "seed": 0}, tmp_path)
    [run_dir] = (tmp_path / "wandb").glob("offline-run-*")
    [record] = run_dir.glob("*.wandb")  # the run's record, to sync later with `wandb sync`
    deadline = time.monotonic() + 30  # wandb's service may still be flushing after finish()
    while (
        b"position/test_seen/sr_follow" not in record.read_bytes() and time.monotonic() < deadline
    ):
        time.sleep(0.2)
    assert b"position/test_seen/sr_follow" in record.read_bytes()  # the summary
    [table] = (run_dir / "files" / "media" / "table").glob("episodes_*.table.json")
    assert '"vector"' in table.read_text()  # the episode table
