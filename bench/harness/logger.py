"""Experiment loggers: local files always; Weights & Biases when ``logger=wandb``.

With wandb each job is one run (offline unless ``logger.mode=online``): its resolved config,
one summary entry per finished cell (SR_grasp, SR_follow, E_p, E_r, episodes) and a table of
its episode records.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from omegaconf import DictConfig

from bench.config import dataclass_from_cfg
from bench.results.stats import metric_means

if TYPE_CHECKING:
    from bench.harness.job import JobReport


@dataclass(frozen=True, kw_only=True)
class LoggerConfig:
    """``conf/logger/<name>.yaml``: where a job's results go besides the local files.

    Attributes:
        name: ``none`` or ``wandb``.
        project: The wandb project.
        entity: The wandb entity (team or user); None = wandb's default.
        mode: wandb's mode: ``offline`` (the default; ``wandb sync`` uploads later),
            ``online`` or ``disabled``.
    """

    name: Literal["none", "wandb"] = "none"
    project: str = "bench"
    entity: str | None = None
    mode: Literal["offline", "online", "disabled"] = "offline"


def logger_config(node: DictConfig | dict[str, Any] | None) -> LoggerConfig:
    """The typed logger config; ConfigError on an unknown logger, key or mode."""
    return dataclass_from_cfg(LoggerConfig, node, "logger")


def cell_metrics(report: JobReport) -> dict[str, float]:
    """``<method>/<split>/<metric>`` → value for every finished cell of the job."""
    metrics: dict[str, float] = {}
    if report.rows is None:
        return metrics
    for (method, split), group in report.rows.groupby(["method", "split"]):
        prefix = f"{method}/{split}"
        for metric, value in metric_means(group).items():
            metrics[f"{prefix}/{metric}"] = float(value)
        metrics[f"{prefix}/episodes"] = float(len(group))
    return metrics


def log_job(logger: DictConfig, report: JobReport, config: dict[str, Any], out_dir: Path) -> None:
    """Sends the job's results to the configured logger (nothing for ``none``).

    Raises:
        ConfigError: an unknown ``logger.name`` or key (:func:`logger_config`).
    """
    settings = logger_config(logger)
    if settings.name == "none":
        return
    import wandb

    run = wandb.init(
        project=settings.project,
        entity=settings.entity,
        mode=settings.mode,
        dir=str(out_dir),
        config=config,
        job_type="evaluate",
    )
    try:
        run.summary.update(cell_metrics(report))
        if report.rows is not None:
            run.log({"episodes": wandb.Table(dataframe=report.rows)})
        for video in sorted((out_dir / "videos").glob("*.mp4")):  # the job's videos=N films
            run.log({f"videos/{video.stem}": wandb.Video(str(video), format="mp4")})
    finally:
        run.finish()
