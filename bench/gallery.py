"""``python -m bench.gallery``: the docs' pictures, so the docs show what the tables count.

Made at the job config ``python -m bench <overrides>`` would use (default: the benchmark's
physics, budget ``cpu``), into ``--out`` (default ``docs/figures/gallery``):

- ``home_<embodiment>.png``: every registered embodiment at its home pose above the can;
- ``grasp_<n>.png``: the job's methods (default: the four kinematic retargeters) on the same
  ``test_seen`` episodes (the first demonstration of each of the first ``--episodes``
  objects) of ``embodiment``, side by side, each at the step where the demonstration starts
  to lift the object (its COM 1.5 cm above the start);
- ``failure_<kind>.png``: for every outcome met among those episodes (``none`` is a
  followed trajectory), one of them at the moment that shows it (never grasped: the
  demonstration's lift step; grasped late: the grasp; dropped and followed: the end).

Episodes are run as their cells would run them (:func:`bench.harness.cells.evaluate_demonstration`)
and filmed from their recorded states (:mod:`bench.eval.film`). A method that learns from the
train split (GeoRT) is trained in a second process, its robot-only part while the data are
made and the rest while the home pictures and the other methods' episodes are made, so a cold
cache costs its training once, on the other core; the map is the one its cells use (the same
cache entry).

    python -m bench.gallery [--out DIR] [--episodes N] [overrides ...]
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import sys
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import asdict, dataclass, replace
from itertools import groupby
from pathlib import Path

import numpy as np
from hydra.errors import HydraException
from omegaconf.errors import OmegaConfBaseException

from bench.embodiments import EMBODIMENTS
from bench.errors import BenchError
from bench.eval.film import EpisodeRecording, film
from bench.eval.rollout import EpisodeResult
from bench.harness.cells import (
    Cell,
    Setup,
    evaluate_demonstration,
    object_run,
    select_demonstrations,
)
from bench.harness.job import compose_job, plan_cells, setup_from_cfg
from bench.harness.methods import method_entry, prepare_robot
from bench.human.demonstration import Demonstration
from bench.human.pipeline import PreparedData, prepare_data
from bench.retargeters import RobotKinematics
from bench.scenes.render import SceneCamera, preset_azimuth, with_caption, write_picture
from bench.scenes.table_top import make_scene, scene_models_kept

HOME_OBJECT = "005_tomato_soup_can"
HOME_VIEW = (-18.0, 1.5)
"""Elevation (degrees) and distance (m) of the home pictures' camera."""
LIFT_RISE = 0.015
"""The demonstration's lift step: its COM this far (m) above the start."""
TILE = (480, 360)


@dataclass(frozen=True)
class Shot:
    """One method's episode, recorded."""

    method: str
    embodiment: str
    demo_id: str
    recording: EpisodeRecording
    result: EpisodeResult

    @property
    def label(self) -> str:
        return f"{self.method} on {self.embodiment}, {self.demo_id}"


def lift_frame(recording: EpisodeRecording) -> int:
    """The frame of the demonstration's lift step (frame i: after step i − 1)."""
    task = recording.task
    assert task is not None
    rise = task.target_com[:, 2] - task.target_com[0, 2]
    above = np.flatnonzero(rise >= LIFT_RISE)
    return int(above[0] if len(above) else task.end_step) + 1


def telling_frame(shot: Shot) -> int:
    """The frame that shows ``shot``'s outcome (see the module docstring)."""
    last = len(shot.recording.states) - 1
    score = shot.result.score
    if score.failure == "late_grasp" and score.grasp_step >= 0:
        return min(score.grasp_step + 1, last)
    if score.failure in ("never_grasped", "timeout", "method_failure"):
        return min(lift_frame(shot.recording), last)
    return last


def picture(shot: Shot, frame: int) -> np.ndarray:
    """``shot`` at ``frame`` from the preset camera, with the film's overlays and caption."""
    return film(shot.recording, shot.result.score, shot.label, steps=[frame], size=TILE)[0]


def home_pictures(folder: Path, setup: Setup) -> list[Path]:
    """``home_<embodiment>.png`` for every registered embodiment."""
    paths = []
    for name in EMBODIMENTS.names():
        scene = make_scene(name, HOME_OBJECT, config=setup.scene, share_model=True)
        scene.reset()
        elevation, distance = HOME_VIEW
        camera = f"free:{preset_azimuth(scene)},{elevation},{distance}"
        view = SceneCamera(scene, camera, (640, 480), shadows=True)
        still = with_caption(view.render(), f"{name} at home, {HOME_OBJECT}")
        view.close()
        paths.append(write_picture(folder / f"home_{name}.png", still))
    return paths


def gallery_demonstrations(
    prepared: PreparedData, setup: Setup, episodes: int
) -> list[Demonstration]:
    """The first demonstration of each of the first ``episodes`` test_seen objects."""
    chosen = select_demonstrations(prepared.split("test_seen"), setup.budget)
    return [next(group) for _, group in groupby(chosen, key=lambda d: d.object_name)][:episodes]


def record_episodes(
    cells: Sequence[Cell], setup: Setup, prepared: PreparedData, demos: Sequence[Demonstration]
) -> list[list[Shot]]:
    """The cells' methods on ``demos``: one list of shots (one per method) per demonstration."""
    embodiment = cells[0].embodiment
    rows: list[list[Shot]] = [[] for _ in demos]
    for cell in cells:
        for i, demo in enumerate(demos):
            run = object_run(cell, setup, demo.object_name, prepared)
            recording = EpisodeRecording()
            result = evaluate_demonstration(cell, setup, run, demo, recording)
            rows[i].append(Shot(cell.method, embodiment, demo.demo_id, recording, result))
    return rows


@contextmanager
def learned_methods_built_aside(cells: Sequence[Cell], setup: Setup) -> Iterator[None]:
    """Builds the cells' methods that learn from the train split (GeoRT) in a second process
    while the block runs (it starts before the data exist: :func:`build_methods`); the block's
    own build of such a method waits on the cache's lock and loads the map trained aside, the
    same cache entry its cells use."""
    learning = [cell for cell in cells if method_entry(cell.method).needs_training_data]
    if not learning:
        yield
        return
    builder = mp.get_context("spawn").Process(
        target=build_methods, args=(learning, setup), daemon=True
    )
    builder.start()
    try:
        yield
    finally:
        builder.join(timeout=60)  # done by now: the block loaded its map
        if builder.is_alive():
            builder.terminate()


def build_methods(cells: Sequence[Cell], setup: Setup) -> None:
    """Builds each cell's method once, which fills its caches: first what depends on the robot
    alone (:func:`~bench.harness.methods.prepare_robot`: GeoRT's neural FK), while the first
    process is still making the data, then, once the data are there, the rest.

    Its scenes hold the home object and collide by convex hulls: a learned map depends on the
    robot, not on the object or its collision geometry (GeoRT's cache key has no scene), so the
    objects' decompositions are left to the process that films them. A method whose cache did
    depend on them would train a second entry here, not change a number.
    """
    aside = replace(setup, scene=replace(setup.scene, collision="hull"))
    for cell in cells:
        scene = make_scene(cell.embodiment, HOME_OBJECT, config=aside.scene, share_model=True)
        kinematics = RobotKinematics(scene.model, scene.index, scene.spec)
        prepare_robot(
            cell.method, setup.methods.get(cell.method, {}), asdict(setup.budget), kinematics
        )
    prepared = prepare_data(cells[0].embodiment, replace(setup.data, augment=False))
    for cell in cells:
        object_run(cell, aside, HOME_OBJECT, prepared)


def make_gallery(folder: Path, overrides: Sequence[str], episodes: int = 2) -> list[Path]:
    """Writes the gallery into ``folder``; returns the pictures' paths."""
    cfg = compose_job([*overrides, "split=test_seen"])
    cells = plan_cells(cfg)  # a bad name or value fails before any picture
    setup = setup_from_cfg(cfg)
    with (
        scene_models_kept(len(EMBODIMENTS.names()) + episodes),  # each scene compiled once
        learned_methods_built_aside(cells, setup),
    ):
        prepared = prepare_data(cells[0].embodiment, replace(setup.data, augment=False))
        demos = gallery_demonstrations(prepared, setup, episodes)
        paths = home_pictures(folder, setup)
        rows = record_episodes(cells, setup, prepared, demos)
    for n, shots in enumerate(rows):
        frame = lift_frame(shots[0].recording)  # the same task for every method
        tiles = [picture(shot, frame) for shot in shots]
        paths.append(write_picture(folder / f"grasp_{n}.png", np.concatenate(tiles, axis=1)))
    seen: dict[str, Shot] = {}
    for shot in (s for shots in rows for s in shots):
        seen.setdefault(shot.result.score.failure, shot)
    for kind, shot in sorted(seen.items()):
        still = picture(shot, telling_frame(shot))
        paths.append(write_picture(folder / f"failure_{kind}.png", still))
    return paths


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m bench.gallery", description=__doc__)
    parser.add_argument("overrides", nargs="*", help="job overrides (embodiment=, method=, ...)")
    parser.add_argument("--out", default="docs/figures/gallery", help="the pictures' folder")
    parser.add_argument("--episodes", type=int, default=2, help="test_seen episodes (default 2)")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    try:
        if args.episodes < 1:
            raise BenchError(f"--episodes {args.episodes}: expected an integer >= 1")
        paths = make_gallery(Path(args.out), args.overrides, args.episodes)
    except (BenchError, HydraException, OmegaConfBaseException) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for path in paths:
        print(path)
    print(f"gallery: {len(paths)} pictures in {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
