"""Time and memory to prepare the default human data set for one embodiment.

    python benchmarks/data_speed.py [--embodiment leap_ur5e] [--trajectories 25]

Runs the whole pipeline (synthetic generation, filtering, splitting, augmentation of the
train split) stage by stage in a fresh temporary cache, then ``prepare_data`` twice: the
second call loads the prepared bundles only. Prints a table with wall time per stage, the cached/cold ratio
and the process's peak resident memory. Targets: cold < 120 s, cached < 1 s.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--embodiment", default="leap_ur5e")
    parser.add_argument("--trajectories", type=int, default=25, help="per object")
    args = parser.parse_args()
    os.environ["BENCH_CACHE_DIR"] = tempfile.mkdtemp(prefix="bench-data-speed-")
    import dataclasses

    from bench.embodiments import EMBODIMENTS
    from bench.human.augmentation import anchor_to_workspace, augment
    from bench.human.filtering import filter_demonstrations
    from bench.human.pipeline import DataConfig, load_source, prepare_data
    from bench.human.splits import split_demonstrations
    from bench.objects import OBJECT_SETS

    config = DataConfig(
        synthetic=dataclasses.replace(
            DataConfig().synthetic, trajectories_per_object=args.trajectories
        )
    )
    names = OBJECT_SETS.get("all")
    rows = []
    for run in ("cold (stage by stage)",):
        t0 = time.perf_counter()
        demos, _ = load_source(config, names)
        t1 = time.perf_counter()
        kept = filter_demonstrations(demos, config.filter).kept
        t2 = time.perf_counter()
        splits = split_demonstrations(
            anchor_to_workspace(kept, EMBODIMENTS.get(args.embodiment)), config.split
        )
        result = augment(splits.train, args.embodiment, config.augmentation)
        t3 = time.perf_counter()
        rows.append(
            (
                run,
                t1 - t0,
                t2 - t1,
                t3 - t2,
                t3 - t0,
                len(demos),
                len(kept),
                len(splits.train),
                result.accepted,
                result.tried,
            )
        )
    prepare_data(args.embodiment, config)  # stage caches warm: filters again, writes the bundles
    t0 = time.perf_counter()
    prepared = prepare_data(args.embodiment, config)  # the public entry point, fully cached
    cached_s = time.perf_counter() - t0
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(
        f"\nHuman data for {args.embodiment}: {args.trajectories} trajectories x {len(names)} objects\n"
    )
    print(
        "| run | generate s | filter s | split+augment s | total s | demos | kept | train | augmented (accepted/tried) |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for run, gen, filt, aug, total, n, k, train, acc, tried in rows:
        print(
            f"| {run} | {gen:.1f} | {filt:.1f} | {aug:.1f} | {total:.1f} | {n} | {k} | {train} | {acc}/{tried} |"
        )
    print(f"| cached (prepare_data) | | | | {cached_s:.2f} | | | {len(prepared.train)} | |")
    print(
        f"\ncached / cold total: {cached_s / rows[0][4]:.4f}; peak resident memory {peak_mb:.0f} MB"
    )
    print(
        f"splits: train {len(prepared.train)} (with augmented), test_seen {len(prepared.test_seen)}, test_unseen {len(prepared.test_unseen)}"
    )
    print("targets: cold < 120 s, cached < 1 s")


if __name__ == "__main__":
    main()
