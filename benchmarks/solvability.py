"""Which objects the scripted top grasp lifts, per embodiment: a table of S/F and lift height.

    python benchmarks/solvability.py [--collision hull|coacd] [--embodiments ...] [--objects ...]

A success (S) lifts the centre of mass at least 10 cm and ends touched by the thumb and
another finger (bench.scenes.scripted_grasp). The scripted grasp is one fixed top grasp per
embodiment, not a planner: a failure says this pose does not work, not that the object
cannot be grasped.
"""

from __future__ import annotations

import argparse
import time

from tqdm import tqdm

from bench.embodiments import EMBODIMENTS
from bench.errors import SimulationUnstableError
from bench.objects import OBJECTS
from bench.scenes import SceneConfig, make_scene
from bench.scenes.scripted_grasp import TOP_GRASPS, run_scripted_grasp


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--collision", default="hull", choices=["hull", "coacd"])
    parser.add_argument("--embodiments", nargs="*", default=sorted(TOP_GRASPS))
    parser.add_argument("--objects", nargs="*", default=OBJECTS.names())
    args = parser.parse_args()
    for name in args.embodiments:
        EMBODIMENTS.get(name)
    cells: dict[tuple[str, str], str] = {}
    start = time.perf_counter()
    jobs = [(e, o) for o in args.objects for e in args.embodiments]
    for embodiment, obj in tqdm(jobs, desc="scripted grasps", unit="grasp"):
        scene = make_scene(embodiment, obj, config=SceneConfig(collision=args.collision))
        try:
            outcome = run_scripted_grasp(scene, TOP_GRASPS[embodiment])
            mark = "S" if outcome.success else "F"
            cells[embodiment, obj] = f"{mark} {100 * outcome.lift_height:5.1f}"
        except SimulationUnstableError:
            cells[embodiment, obj] = "unstable"
    print(f"\nScripted top grasp, collision={args.collision} (S/F, final lift in cm)\n")
    print("| object | " + " | ".join(args.embodiments) + " |")
    print("|---|" + "---|" * len(args.embodiments))
    for obj in args.objects:
        print(f"| {obj} | " + " | ".join(cells[e, obj] for e in args.embodiments) + " |")
    totals = [sum(cells[e, o].startswith("S") for o in args.objects) for e in args.embodiments]
    print("| **lifted** | " + " | ".join(f"{t}/{len(args.objects)}" for t in totals) + " |")
    print(f"\n{len(jobs)} grasps in {time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
