"""``python -m bench.replay``: a stored episode re-simulated exactly, filmed, every bad input
named; ``videos=N`` films a job's episodes."""

from __future__ import annotations

import imageio.v3 as iio
import numpy as np
import pyarrow.parquet as pq
import pytest

from bench.replay import main, replay_episode
from bench.results.store import ResultsStore
from bench.verify import main as verify_main

from .eval import FAST_OVERRIDES
from .harness.test_cli import cell_files, run_bench


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("replay")
    proc = run_bench(tmp, "method=position", "split=test_unseen", "videos=1")
    assert proc.returncode == 0, proc.stderr
    (path,) = cell_files(tmp)
    return tmp, path.stem


def test_the_job_filmed_its_first_episode_and_filming_changed_no_number(job, capsys):
    tmp, _ = job
    (video,) = (tmp / "run" / "videos").glob("*.mp4")
    assert video.name.startswith("leap_ur5e_position_test_unseen_seed0__synthetic_")
    frames = iio.imread(video, plugin="FFMPEG")
    assert frames.shape[1:] == (480, 640, 3) and len(frames) > 10
    assert verify_main(["--results-dir", str(tmp / "results")]) == 0  # recomputed unfilmed
    assert "1 verified" in capsys.readouterr().out


def test_a_replay_gives_the_stored_record_exactly(job):
    tmp, key = job
    store = ResultsStore(tmp / "results")
    stored = store.load_cell(key)
    for demo_id in stored["demo_id"]:
        replay = replay_episode(store, key, demo_id)
        assert replay.differences == []
        row = stored[stored["demo_id"] == demo_id].iloc[0]
        assert replay.result.score.max_lift == row["max_lift"]  # bit for bit
        assert replay.result.score.failure == row["failure"]
        assert len(replay.recording.states) >= replay.result.end_step + 2


def test_the_replay_found_by_the_jobs_overrides_films_a_clip(job, tmp_path, capsys):
    tmp, key = job
    clip = tmp_path / "clip.mp4"
    overrides = [*FAST_OVERRIDES, "method=position", "split=test_unseen"]
    argv = [*overrides, f"results_dir={tmp / 'results'}", "--video", str(clip), "--size", "160x120"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert f"[{key}]" in out and "matches the stored record exactly" in out
    frames = iio.imread(clip, plugin="FFMPEG")
    replay = replay_episode(ResultsStore(tmp / "results"), key)
    assert frames.shape == (len(replay.recording.states), 120, 160, 3)
    assert np.abs(frames[-1].astype(int) - frames[0]).mean() > 1.0  # the episode moves
    assert f"video: {clip} ({len(frames)} frames at 10 fps)" in out


def test_a_changed_store_record_is_reported_not_hidden(job, tmp_path, capsys):
    tmp, key = job
    root = tmp_path / "results"
    (root / "cells").mkdir(parents=True)
    table = pq.read_table(tmp / "results" / "cells" / f"{key}.parquet")
    frame = table.to_pandas()
    frame.loc[0, "max_lift"] += 1e-9
    changed = table.from_pandas(frame, preserve_index=False)
    pq.write_table(
        changed.replace_schema_metadata(table.schema.metadata), root / "cells" / f"{key}.parquet"
    )
    assert main(["--results-dir", str(root), "--cell", key, "--demo", frame.loc[0, "demo_id"]]) == 1
    out = capsys.readouterr().out
    assert "DIFFERS from the store:" in out and f"{frame.loc[0, 'demo_id']}: max_lift" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--cell", "0123456789abcdef"], "error: no cell '0123456789abcdef' in "),
        (["--cell", "{key}", "--demo", "synthetic/nope/0000"], "error: cell {key} has no episode 'synthetic/nope/0000'; its episodes: synthetic/"),
        (["--cell", "{key}", "--camera", "top"], "error: unknown camera 'top'. Valid cameras: overview, front, side, preset"),
        (["--cell", "{key}", "--video", "{tmp}/clip.avi"], "error: output {tmp}/clip.avi: the name must end in .mp4 or .gif"),
        (["--cell", "{key}", "--size", "33x10"], "error: size '33x10': width and height must be even, 16-4096 pixels"),
        ([], "error: name a cell: --cell KEY, or the job's overrides (method=... ...)"),
        (["--cell", "{key}", "method=position"], "error: give --cell KEY or the job's overrides, not both"),
        ([*FAST_OVERRIDES, "method=position", "split=test"], "error: the overrides name 2 cells (position test_seen, position test_unseen): pick one method= and one split="),
        (["method=nope"], "error: Unknown method 'nope'. Valid method names:"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_and_exit_2(job, tmp_path, capsys, args, message):
    tmp, key = job
    filled = [a.format(key=key, tmp=tmp_path) for a in args]
    if "--camera" in filled:
        filled += ["--video", str(tmp_path / "c.mp4")]
    argv = ["--results-dir", str(tmp / "results"), *filled] if "--cell" in filled else filled
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(message.format(key=key, tmp=tmp_path)), err
    assert len(err.strip().splitlines()) == 1


def test_an_rl_episode_replays_exactly_from_its_cached_policy(tmp_path):
    proc = run_bench(tmp_path, "method=dexh2r", "split=test_unseen")
    assert proc.returncode == 0, proc.stderr
    (path,) = cell_files(tmp_path)
    store = ResultsStore(tmp_path / "results")
    for demo_id in store.load_cell(path.stem)["demo_id"]:
        assert replay_episode(store, path.stem, demo_id).differences == []
