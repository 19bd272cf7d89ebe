"""``python -m bench.human``: prepare and summarize the human demonstrations of one embodiment.

Generates the synthetic set (or reads DexYCB), filters, splits and augments it
(:func:`bench.human.pipeline.prepare_data`), prints per-object counts and what was dropped
and why, and writes ``data_summary.txt`` and ``data_distribution.png`` (original versus
augmented object start positions over the workspace, the paper's data-distribution figure)
into the Hydra run folder. Exit status 2 for an invalid configuration.
"""

from __future__ import annotations

import logging
import sys
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig
from tqdm.contrib.logging import logging_redirect_tqdm

from bench.embodiments.config import embodiment_from_cfg
from bench.errors import BenchError
from bench.human.augmentation import plot_distribution
from bench.human.pipeline import data_from_cfg, prepare_data
from bench.paths import REPO_ROOT

log = logging.getLogger(__name__)


def run(cfg: DictConfig) -> int:
    """Prepares the data described by ``cfg``; returns the exit status."""
    try:
        spec = embodiment_from_cfg(cfg.embodiment)
        config = data_from_cfg(cfg.data, cfg.objects)
        with logging_redirect_tqdm():
            prepared = prepare_data(spec.name, config)
    except BenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    out_dir = Path(HydraConfig.get().runtime.output_dir)
    text = f"Human demonstrations for {spec.name} (source: {config.source})\n\n{prepared.summary()}"
    print(text)
    (out_dir / "data_summary.txt").write_text(text + "\n")
    originals = [d for d in prepared.train + prepared.test_seen if "parent_id" not in d.metadata]
    augmented = [d for d in prepared.train if "parent_id" in d.metadata]
    figure = plot_distribution(originals, augmented, spec, out_dir / "data_distribution.png")
    print(f"\nwritten: {out_dir / 'data_summary.txt'}, {figure}")
    return 0


@hydra.main(version_base="1.3", config_path=str(REPO_ROOT / "conf"), config_name="prepare_data")
def main(cfg: DictConfig) -> None:
    """Entry point of ``python -m bench.human``."""
    status = run(cfg)
    if status:
        sys.exit(status)
