"""Control-step throughput of ``Scene.step`` against a raw ``mujoco.mj_step`` loop.

For each embodiment the scene is built once with one object (convex-hull collision by
default, the fast option); then, on that same compiled model and from the same reset
state, it times

* ``Scene.step(scene.home)``: clip targets, map them to ctrl, ``scene.substeps`` physics
  steps, the stability check;
* the raw loop: ctrl set once to the same home targets, then per control step one
  ``mujoco.mj_step(model, data, nstep=scene.substeps)`` call, the cheapest way MuJoCo
  offers to advance the same physics.

Both start from ``scene.reset()`` and follow the same trajectory (bit-identical states),
so they do the same physics work. Repeats alternate between the two (and which goes
first) and the best of ``--repeats`` counts. The target is ``Scene.step`` steps/s >=
0.9 x raw steps/s. Wall-clock timings: on a machine shared with other jobs, raise
``--repeats`` (best-of filters out the slowed repeats).

Usage: ``python benchmarks/sim_speed.py [--steps 50] [--repeats 3] [--object NAME]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings

# On a headless machine importing dm_control probes GLFW, which warns that DISPLAY is unset.
warnings.filterwarnings("ignore", message=r".*The DISPLAY environment variable is missing")

import mujoco  # noqa: E402

from bench.embodiments import EMBODIMENTS  # noqa: E402
from bench.scenes.table_top import Scene, SceneConfig, make_scene  # noqa: E402

TARGET_RATIO = 0.9


def time_scene_step(scene: Scene, steps: int) -> float:
    """Control steps per second of ``Scene.step`` holding the home targets, after a reset."""
    scene.reset()
    home = scene.home
    start = time.perf_counter()
    for _ in range(steps):
        scene.step(home)
    return steps / (time.perf_counter() - start)


def time_raw_step(scene: Scene, steps: int) -> float:
    """Control steps per second of bare ``mj_step(nstep=substeps)``, same model and ctrl."""
    scene.reset()  # sets ctrl to the home targets, exactly what Scene.step would write
    model, data, nsub = scene.model, scene.data, scene.substeps
    start = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(model, data, nstep=nsub)
    return steps / (time.perf_counter() - start)


def measure(
    embodiment: str, object_name: str, collision: str, steps: int, repeats: int
) -> dict[str, float | str | int]:
    """Best-of-``repeats`` steps/s of both loops for one embodiment."""
    scene = make_scene(embodiment, object_name, config=SceneConfig(collision=collision))
    time_scene_step(scene, 2)  # warm caches once before timing
    scene_best, raw_best = 0.0, 0.0
    for i in range(repeats):  # alternate which loop goes first, so neither always runs warmer
        if i % 2:
            raw_best = max(raw_best, time_raw_step(scene, steps))
        scene_best = max(scene_best, time_scene_step(scene, steps))
        if not i % 2:
            raw_best = max(raw_best, time_raw_step(scene, steps))
    return {
        "embodiment": embodiment,
        "substeps": scene.substeps,
        "scene": scene_best,
        "raw": raw_best,
        "ratio": scene_best / raw_best,
    }


def format_table(rows: list[dict[str, float | str | int]]) -> str:
    header = ("embodiment", "substeps", "Scene.step steps/s", "raw steps/s", "ratio", "target")
    lines = [
        (
            str(r["embodiment"]),
            str(r["substeps"]),
            f"{r['scene']:.0f}",
            f"{r['raw']:.0f}",
            f"{r['ratio']:.3f}",
            "met" if float(r["ratio"]) >= TARGET_RATIO else "MISSED",
        )
        for r in rows
    ]
    widths = [max(len(row[i]) for row in [header, *lines]) for i in range(len(header))]

    def fmt(row: tuple[str, ...]) -> str:
        return "  ".join(
            [row[0].ljust(widths[0])]
            + [c.rjust(w) for c, w in zip(row[1:], widths[1:], strict=True)]
        )

    return "\n".join([fmt(header), "  ".join("-" * w for w in widths), *map(fmt, lines)])


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--object", default="005_tomato_soup_can")
    parser.add_argument("--collision", choices=("hull", "coacd"), default="hull")
    parser.add_argument("--steps", type=int, default=50, help="control steps per repeat")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--embodiments", nargs="*", default=None, help="default: all")
    args = parser.parse_args(argv)
    embodiments = args.embodiments or EMBODIMENTS.names()
    for name in embodiments:
        EMBODIMENTS.get(name)  # fail fast on a typo, listing the valid names
    rows = [
        measure(name, args.object, args.collision, args.steps, args.repeats) for name in embodiments
    ]
    print(
        f"object {args.object}, collision {args.collision}, best of {args.repeats} x "
        f"{args.steps} control steps; mujoco {mujoco.__version__}, Python "
        f"{platform.python_version()}, {os.cpu_count()} CPUs ({platform.machine()})"
    )
    print(format_table(rows))
    print(f"target: Scene.step steps/s >= {TARGET_RATIO} x raw steps/s")


if __name__ == "__main__":
    main()
