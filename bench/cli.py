"""Command line of bench: ``python -m bench [group=option ...] [key=value ...]`` (Hydra).

The job evaluates ``method`` (a method, a method set or a list) on ``split`` for the
chosen embodiment and seed, stores one record per episode under ``results_dir`` (finished
cells are reused), prints the summary table and saves it as ``summary.txt`` in the Hydra
run folder. Exit status: 0 when every cell finished, 1 when a cell failed, 2 for a bad
configuration: an unknown method, split or config key of ours (the message lists the valid
names), or a config Hydra could not compose (an unknown group option or key; Hydra's message,
then ours).
Sweeps (``+sweep=...``, ``+ablation=...``, ``-m``) run one job per cell; see
:mod:`bench.harness.sweep`.
"""

from __future__ import annotations

import hashlib
import io
import logging
import sys
from dataclasses import replace
from pathlib import Path
from typing import TextIO

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig, OmegaConf
from tqdm.contrib.logging import logging_redirect_tqdm

from bench.config import ConfigError, check_yaml_files
from bench.embodiments.menagerie import export_menagerie_root
from bench.errors import BenchError
from bench.harness.job import (
    INTERRUPTED_EXIT,
    job_line,
    plan_cells,
    report_text,
    results_root,
    run_job,
    setup_from_cfg,
    write_status,
)
from bench.harness.logger import log_job
from bench.harness.sweep import SweepCallback, progress_line, sweep_summary
from bench.human.pipeline import prepare_data
from bench.paths import CONF_DIR
from bench.results.store import ResultsStore
from bench.scenes.render import use_headless_gl

log = logging.getLogger(__name__)

MAX_DIRNAME = 120
"""Longest sweep job folder name; longer override sets are shortened (file names stop at 255)."""


def short_dirname(name: str) -> str:
    """``name`` if at most MAX_DIRNAME characters, else its head plus 12 hex of its sha256.

    Used as ``hydra.sweep.subdir: ${short_dirname:${hydra.job.override_dirname}}``: job folders
    stay deterministic (the same overrides, the same folder) and within file-name limits.
    """
    if len(name) <= MAX_DIRNAME:
        return name
    digest = hashlib.sha256(name.encode()).hexdigest()[:12]
    return f"{name[: MAX_DIRNAME - 13]}-{digest}"


if not OmegaConf.has_resolver("short_dirname"):
    OmegaConf.register_new_resolver("short_dirname", short_dirname)


class JobFailed(BenchError, RuntimeError):
    """A multirun job could not run (a single run exits with its status instead)."""


def run(cfg: DictConfig) -> int:
    """Runs the job described by ``cfg``; returns the exit status (0, 1 or 2)."""
    try:
        cells = plan_cells(cfg)
        setup = setup_from_cfg(cfg)
        export_menagerie_root(cfg.embodiment.get("menagerie_root"))
        # the cells' data: a folder that does not load is a bad config, found before any cell
        data = prepare_data(cells[0].embodiment, replace(setup.data, augment=False))
        store = ResultsStore(results_root(cfg.results_dir))
        videos = int(cfg.get("videos", 0))
        if videos:
            use_headless_gl()  # no backend: exit 2 now, not a warning per episode
    except BenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    multirun = HydraConfig.get().mode == RunMode.MULTIRUN
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    video_dir = out_dir / "videos" if videos else None
    (out_dir / "data_summary.txt").write_text(
        f"Human demonstrations for {cells[0].embodiment} (source: {setup.data.source}, "
        f"objects: {setup.data.objects})\n\n{data.summary()}\n"
    )
    print(
        f"bench: {len(cells)} cell(s) on {cells[0].embodiment}, budget "
        f"{setup.budget.name}, results in {store.root}\n"
        f"data ({setup.data.source}, objects {setup.data.objects}): {data.report_line()} "
        f"(per object: {out_dir / 'data_summary.txt'})",
        flush=True,
    )
    with logging_redirect_tqdm():
        report = run_job(
            cells,
            setup,
            store,
            recompute=cfg.recompute,
            strict=cfg.get("strict", False),
            videos=videos,
            video_dir=video_dir,
        )
    text = report_text(report, setup)
    (out_dir / "summary.txt").write_text(text + "\n")
    write_status(out_dir / "status.json", report, store.root)
    if multirun:  # the job's table stays in its summary.txt; the sweep prints a combined one
        label = HydraConfig.get().job.override_dirname or "(no overrides)"
        print(
            f"{job_line(report, label)}\n{progress_line(HydraConfig.get().sweep.dir)}", flush=True
        )
    else:
        print(text, flush=True)
    if report.interrupted:
        return INTERRUPTED_EXIT
    log_job(cfg.logger, report, OmegaConf.to_container(cfg, resolve=True), out_dir)
    if multirun:  # the sweep summary reports failures and sets the exit status
        return 0
    return 1 if report.failed else 0


def config_groups() -> list[str]:
    """The config groups of ``python -m bench`` (the folders of ``conf/``)."""
    return sorted(p.name for p in CONF_DIR.iterdir() if p.is_dir())


def user_config_dirs(argv: list[str]) -> list[Path]:
    """The folders of ``--config-dir X`` / ``-cd X`` / ``--config-dir=X`` on the command line."""
    dirs = []
    for i, arg in enumerate(argv):
        if arg in ("--config-dir", "-cd") and i + 1 < len(argv):
            dirs.append(Path(argv[i + 1]))
        elif arg.startswith("--config-dir="):
            dirs.append(Path(arg.split("=", 1)[1]))
    return [d for d in dirs if d.is_dir()]


HYDRA_NOISE = ("Set the environment variable HYDRA_FULL_ERROR", "Config search path", "provider=")
"""Lines of Hydra's composition errors left out of our one-line message."""


class HeldStderr(io.TextIOBase):
    """``sys.stderr`` that holds what is written until Hydra has composed the config.

    Hydra reports a config it cannot compose in several lines and exits with 1; held, they
    become one line of ours (:func:`main`). Once composed (``SweepCallback.composed``),
    everything passes straight through.
    """

    def __init__(self, stream: TextIO):
        self.stream = stream
        self.held: list[str] = []

    def write(self, text: str) -> int:
        if SweepCallback.composed:
            self.release()
            return self.stream.write(text)
        self.held.append(text)
        return len(text)

    def flush(self) -> None:
        if SweepCallback.composed:
            self.release()
        self.stream.flush()

    def release(self) -> None:
        """Writes out what was held."""
        if self.held:
            self.stream.write("".join(self.held))
            self.held.clear()

    def one_line(self) -> str:
        """What was held, as one line, then forgotten."""
        lines = [line.strip() for line in "".join(self.held).splitlines()]
        text = " ".join(line for line in lines if line and not line.startswith(HYDRA_NOISE))
        self.held.clear()
        return text


def main() -> None:
    """Entry point of ``python -m bench``: :func:`hydra_main`, with exit status 2 and one line
    where the config is malformed or Hydra cannot compose it (Hydra exits with 1, as a failed
    job does, after several lines)."""
    try:
        check_yaml_files(CONF_DIR, *user_config_dirs(sys.argv[1:]))
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    stderr = HeldStderr(sys.stderr)
    sys.stderr = stderr
    try:
        hydra_main()
    except KeyboardInterrupt:  # outside a job's cells (a job ends with its own summary)
        stderr.release()
        print("interrupted", file=sys.stderr)
        sys.exit(INTERRUPTED_EXIT)
    except SystemExit as exit_:
        if exit_.code == 1 and not SweepCallback.composed:
            message = stderr.one_line() or "Hydra could not compose the config"
            print(
                f"error: {message} Config groups: {', '.join(config_groups())}; "
                "`python -m bench --cfg job` prints every key.",
                file=stderr.stream,
            )
            sys.exit(2)
        stderr.release()
        raise
    finally:
        stderr.release()
        sys.stderr = stderr.stream


@hydra.main(version_base="1.3", config_path=str(CONF_DIR), config_name="config")
def hydra_main(cfg: DictConfig) -> None:
    """Runs one job (a multirun's launcher calls it once per job)."""
    status = run(cfg)
    if status == INTERRUPTED_EXIT:
        if HydraConfig.get().mode == RunMode.MULTIRUN:  # the rest of the sweep is not run
            print(sweep_summary(HydraConfig.get().sweep.dir), flush=True)
        sys.exit(INTERRUPTED_EXIT)
    if status and HydraConfig.get().mode == RunMode.MULTIRUN:
        # sys.exit would end the whole sweep; an exception fails only this job
        raise JobFailed(f"job failed with exit status {status}; see above")
    if status:
        sys.exit(status)
