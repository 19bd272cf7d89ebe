"""``python -m bench.replay``: re-simulate a stored episode, check it, and film it.

An episode is named by its cell (``--cell KEY``, or the job's overrides, as given to
``python -m bench``) and its demonstration (``--demo ID``; default: the cell's first). The
cell's stored config is rebuilt (:func:`bench.verify.setup_from_record`) and the episode run
again exactly as the cell ran it (same task, start-state noise, method and, for RL cells, the
cached policy); its record is compared with the stored one on every column but timing and
provenance, and a mismatch is reported (exit 1), never hidden.

``--video`` films it (:mod:`bench.eval.film`: one frame per control step, overlays of the
human and robot keypoints, contacts and a caption), played at ``--fps`` (default: the control
rate, which is real time); ``--compare KEY`` films a second cell on the same demonstration
beside the first.

    python -m bench.replay --results-dir DIR --cell KEY [--demo ID] [--video out.mp4]
    python -m bench.replay results_dir=DIR embodiment=leap_ur5e method=vector split=test_seen
                           [--demo ID] [--video out.gif] [--camera preset] [--size 640x480]

Exit status 0: the replay matches the store; 1: it differs; 2: bad input (an unknown cell,
episode or camera, an unwritable output, no rendering backend).
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import pandas as pd
from hydra.errors import HydraException
from omegaconf.errors import OmegaConfBaseException

from bench.errors import BenchError
from bench.eval.film import EpisodeRecording, film
from bench.eval.rollout import EpisodeResult
from bench.harness.cells import (
    Cell,
    Setup,
    cell_config,
    episode_record,
    evaluate_demonstration,
    object_run,
)
from bench.harness.job import compose_job, plan_cells, results_root, setup_from_cfg
from bench.human.demonstration import Demonstration
from bench.human.pipeline import prepare_data
from bench.results.store import ResultsStore, cell_key
from bench.scenes.render import (
    VIDEO_SUFFIXES,
    checked_output,
    parse_size,
    side_by_side,
    write_video,
)
from bench.verify import compare_records, setup_from_record


class ReplayError(BenchError, LookupError):
    """The episode to replay cannot be found (an unknown cell or demonstration)."""


@dataclass(frozen=True)
class Replay:
    """A replayed episode: what it is, what it gave now and what the store says."""

    cell: Cell
    setup: Setup
    key: str
    demo: Demonstration
    result: EpisodeResult
    recording: EpisodeRecording
    differences: list[str]

    @property
    def label(self) -> str:
        return f"{self.cell.method} on {self.cell.embodiment}, {self.demo.demo_id}"


def cell_from_overrides(overrides: Sequence[str]) -> tuple[str, str]:
    """The store folder and key of the one cell the job overrides name.

    Raises:
        ConfigError, UnknownNameError: as ``python -m bench`` would.
        ReplayError: the overrides name several cells (a method set or both splits).
    """
    cfg = compose_job(list(overrides))
    cells = plan_cells(cfg)
    if len(cells) != 1:
        names = ", ".join(f"{c.method} {c.split}" for c in cells)
        raise ReplayError(
            f"the overrides name {len(cells)} cells ({names}): pick one method= and one split="
        )
    return str(results_root(cfg.results_dir)), cell_key(cell_config(cells[0], setup_from_cfg(cfg)))


def replay_episode(store: ResultsStore, key: str, demo_id: str | None = None) -> Replay:
    """Re-simulates episode ``demo_id`` (default: the first) of stored cell ``key``.

    Raises:
        ReplayError: no such cell or episode (lists what there is).
        ConfigError: the stored config no longer builds.
    """
    if not store.has_cell(key):
        known = sorted(p.stem for p in store.cells_dir.glob("*.parquet"))
        raise ReplayError(
            f"no cell {key!r} in {store.root} ({len(known)} cells"
            + (f", e.g. {', '.join(known[:3])})" if known else ")")
            + "; `python -m bench.replay` with the job's overrides finds a cell's key."
        )
    stored = store.load_cell(key)
    ids = list(stored["demo_id"])
    demo_id = ids[0] if demo_id is None else demo_id
    if demo_id not in ids:
        raise ReplayError(
            f"cell {key} has no episode {demo_id!r}; its episodes: {', '.join(ids[:12])}"
            + (f" ... ({len(ids)} in all)" if len(ids) > 12 else "")
        )
    cell, setup = setup_from_record(store.cell_config(key))
    prepared = prepare_data(cell.embodiment, replace(setup.data, augment=False))
    demo = next(d for d in prepared.split(cell.split) if d.demo_id == demo_id)
    run = object_run(cell, setup, demo.object_name, prepared)
    recording = EpisodeRecording()
    result = evaluate_demonstration(cell, setup, run, demo, recording)
    now = pd.DataFrame([episode_record(cell, setup, key, demo, result)])
    differences = compare_records(stored[stored["demo_id"] == demo_id].reset_index(), now)
    return Replay(cell, setup, key, demo, result, recording, differences)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.replay", description=__doc__)
    parser.add_argument("overrides", nargs="*", help="the job's overrides naming one cell")
    parser.add_argument("--results-dir", help="the store of --cell (default: results)")
    parser.add_argument("--cell", help="a stored cell's key (instead of overrides)")
    parser.add_argument("--demo", help="the demonstration id (default: the cell's first)")
    parser.add_argument("--video", help="write a video here (.mp4 or .gif)")
    parser.add_argument("--camera", default="preset", help="preset, a named camera, free:AZ,EL,D")
    parser.add_argument("--size", default="640x480", help="WIDTHxHEIGHT (default 640x480)")
    parser.add_argument("--fps", type=float, help="frames per second (default: real time)")
    parser.add_argument("--no-overlays", action="store_true", help="the scene only")
    parser.add_argument("--compare", help="a second cell's key, filmed beside the first")
    args = parser.parse_args(argv)
    try:
        if args.cell and args.overrides:
            raise ReplayError("give --cell KEY or the job's overrides, not both")
        if args.cell:
            root, key = args.results_dir or "results", args.cell
        elif args.overrides:
            root, key = cell_from_overrides(args.overrides)
            root = args.results_dir or root
        else:
            raise ReplayError("name a cell: --cell KEY, or the job's overrides (method=... ...)")
        size = parse_size(args.size)
        if args.video:  # before minutes of simulation: a bad path fails now
            checked_output(args.video, VIDEO_SUFFIXES)
        store = ResultsStore(Path(root))
        replays, seconds = [], []
        for cell_key_ in [key, *([args.compare] if args.compare else [])]:
            start = time.perf_counter()
            demo = replays[0].demo.demo_id if replays else args.demo
            replays.append(replay_episode(store, cell_key_, demo))
            seconds.append(time.perf_counter() - start)
        status = 0
        for replay, wall in zip(replays, seconds, strict=True):
            stored = store.load_cell(replay.key)
            row: Any = stored[stored["demo_id"] == replay.demo.demo_id].iloc[0]
            print(
                f"replayed {replay.label} [{replay.key}] in {wall:.1f} s: "
                f"SR_grasp {int(replay.result.score.sr_grasp)}, SR_follow "
                f"{int(replay.result.score.sr_follow)}, {replay.result.score.failure} "
                f"(stored: {int(row['sr_grasp'])}, {int(row['sr_follow'])}, {row['failure']})"
            )
            if replay.differences:
                status = 1
                print("DIFFERS from the store:\n  " + "\n  ".join(replay.differences))
            else:
                print("matches the stored record exactly")
        if args.video:
            columns = [
                film(
                    r.recording,
                    r.result.score,
                    r.label,
                    camera=args.camera,
                    size=size,
                    overlays=not args.no_overlays,
                )
                for r in replays
            ]
            fps = args.fps or 1.0 / replays[0].recording.scene.dt  # type: ignore[union-attr]
            path = write_video(args.video, side_by_side(columns), fps)
            print(f"video: {path} ({len(columns[0])} frames at {fps:g} fps)")
    except (BenchError, HydraException, OmegaConfBaseException) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return status


if __name__ == "__main__":
    sys.exit(main())
