"""DexH2R (or ViViDex-SP) trainings side by side: their evaluations and their learning curves.

Each ``--store NAME=DIR`` is a results store whose cells hold the same method, embodiment,
seed and episodes, trained with other settings (training physics, PPO settings) and evaluated
the same way. Printed, per store and split: the episodes, SR_grasp and SR_follow with 95 %
percentile-bootstrap CIs over episodes, the training's wall time and env steps/s; then, for
every store after the first, its paired difference from the first (per episode, the same
demonstrations) with a 95 % CI. ``--figure`` draws the learning curves (rolling mean of each
iteration's training SR_grasp and SR_follow over env steps).

Usage::

    python benchmarks/compare_trainings.py --store benchmark=DIR1 --store training=DIR2
        [--figure curves.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from bench.results.stats import bootstrap_ci, curve_window
from bench.results.store import ResultsStore

RATES = ("sr_grasp", "sr_follow")


def rate_cell(values: np.ndarray) -> str:
    """``mean [low, high]`` in % of 0/1 values with their 95 % bootstrap CI."""
    low, high = bootstrap_ci(values)
    return f"{100 * values.mean():.1f} [{100 * low:.1f}, {100 * high:.1f}]"


def paired_rows(first: pd.DataFrame, other: pd.DataFrame) -> list[str]:
    """Per split and rate: other − first, paired over the same demonstrations."""
    lines = []
    for split in sorted(other["split"].unique()):
        a = first[first["split"] == split].set_index("demo_id").sort_index()
        b = other[other["split"] == split].set_index("demo_id").sort_index()
        if list(a.index) != list(b.index):
            raise SystemExit(f"the stores evaluate other {split} episodes; nothing to pair")
        for rate in RATES:
            delta = b[rate].astype(float).to_numpy() - a[rate].astype(float).to_numpy()
            low, high = bootstrap_ci(delta)
            lines.append(
                f"{split:11} {rate:9} {100 * delta.mean():+6.1f} points "
                f"[{100 * low:+.1f}, {100 * high:+.1f}] over {len(delta)} episodes"
            )
    return lines


def plot(curves: dict[str, pd.DataFrame], path: Path) -> None:
    """Rolling means of the training SR_grasp and SR_follow of each store's run."""
    figure = Figure(figsize=(9, 3.4))
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, 2, sharey=True)
    for name, frame in curves.items():
        window = curve_window(len(frame))
        for axis, rate in zip(axes, RATES, strict=True):
            smooth = frame[rate].rolling(window, min_periods=1).mean()
            axis.plot(frame["env_steps"], 100 * smooth, label=name)
    for axis, rate in zip(axes, RATES, strict=True):
        axis.set_title(f"training {rate} (rolling mean)")
        axis.set_xlabel("env steps")
        axis.grid(alpha=0.3)
    axes[0].set_ylabel("%")
    axes[0].legend()
    figure.tight_layout()
    figure.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--store", action="append", required=True, help="NAME=DIR")
    parser.add_argument("--figure", type=Path, default=None)
    args = parser.parse_args()
    stores = dict(item.split("=", 1) for item in args.store)
    cells, curves = {}, {}
    print(
        "| store | split | episodes | SR_grasp % [95% CI] | SR_follow % [95% CI] "
        "| train min | env steps/s |"
    )
    print("|---|---|---|---|---|---|---|")
    for name, folder in stores.items():
        store = ResultsStore(Path(folder))
        rows, trainings = store.load(), store.load_training()
        if len(trainings) != 1:
            raise SystemExit(f"{folder} holds {len(trainings)} trainings; expected one")
        record = trainings.iloc[0]
        cells[name] = rows
        curves[name] = pd.read_csv(store.curves_path(record["run"]))
        for split, group in rows.groupby("split"):
            rates = [rate_cell(group[r].astype(float).to_numpy()) for r in RATES]
            print(
                f"| {name} | {split} | {len(group)} | {rates[0]} | {rates[1]} "
                f"| {record['train_s'] / 60:.1f} | {record['env_steps'] / record['train_s']:.0f} |"
            )
    first = next(iter(stores))
    for name in list(stores)[1:]:
        print(f"\n{name} - {first}, paired:")
        print("\n".join(paired_rows(cells[first], cells[name])))
    if args.figure:
        plot(curves, args.figure)
        print(f"\nlearning curves: {args.figure}")


if __name__ == "__main__":
    main()
