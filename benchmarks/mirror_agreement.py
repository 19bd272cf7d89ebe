"""How alike a right embodiment and its left mirror image score on mirrored demonstrations.

For each right embodiment with a left one (``<name>_left``), the right embodiment's test_seen
demonstrations of objects symmetric about their model frame's x-z plane (cans, boxes, the foam
brick; default data, ``augment=false``) are evaluated with a method on the right embodiment, and
their mirror images (:func:`bench.human.mirroring.mirror_demonstration`) on the left one, with
the same cell seed (the left episode's start noise is the mirror image of the right one's).
It prints, per embodiment, the episodes, SR_grasp and SR_follow on each side, and the episodes
whose SR_grasp agree. The arm is not mirrored and contact-rich grasps are chaotic, so episodes
may differ one by one; the rates are what should agree.

Usage: ``python benchmarks/mirror_agreement.py [--method position] [--per-object 25]``
(72 s for the three embodiments on the 2-core machine with the data cached; it prints
shadow_ur10e 6 / 7, allegro_gen3 6 / 5, leap_ur5e 7 / 9 SR_grasp of 20, SR_follow equal, 15, 17 and 14
episodes agreeing).
"""

from __future__ import annotations

import argparse
from itertools import islice

from bench.harness.cells import Cell, Setup, evaluate_demonstration, object_run
from bench.human.mirroring import mirror_demonstration
from bench.human.pipeline import DataConfig, prepare_data

SYMMETRIC = (
    "002_master_chef_can",
    "003_cracker_box",
    "004_sugar_box",
    "005_tomato_soup_can",
    "007_tuna_fish_can",
    "061_foam_brick",
)
RIGHT = ("shadow_ur10e", "allegro_gen3", "leap_ur5e")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--method", default="position")
    parser.add_argument(
        "--per-object", type=int, default=25, help="demonstrations per object (default: all)"
    )
    args = parser.parse_args()
    data = DataConfig(augment=False)
    setup = Setup(data=data)
    print(
        f"{'embodiment':14}  episodes  SR_grasp right  left  SR_follow right  left  same SR_grasp"
    )
    for right in RIGHT:
        left = f"{right}_left"
        prepared = {right: prepare_data(right, data), left: prepare_data(left, data)}
        cells = {
            e: Cell(embodiment=e, method=args.method, split="test_seen", seed=0) for e in prepared
        }
        counts = {"n": 0, "same": 0, right: [0, 0], left: [0, 0]}
        for name in SYMMETRIC:
            demos = [d for d in prepared[right].test_seen if d.object_name == name]
            runs = {e: object_run(cells[e], setup, name, prepared[e]) for e in prepared}
            for demo in islice(demos, args.per_object):
                scores = {}
                for embodiment, episode in ((right, demo), (left, mirror_demonstration(demo))):
                    result = evaluate_demonstration(
                        cells[embodiment], setup, runs[embodiment], episode
                    )
                    scores[embodiment] = result.score
                    counts[embodiment][0] += result.score.sr_grasp
                    counts[embodiment][1] += result.score.sr_follow
                counts["n"] += 1
                counts["same"] += scores[right].sr_grasp == scores[left].sr_grasp
        n = counts["n"]
        print(
            f"{right:14}  {n:8d}  {counts[right][0]:14d}  {counts[left][0]:4d}  "
            f"{counts[right][1]:15d}  {counts[left][1]:4d}  {counts['same']:d}/{n}",
            flush=True,
        )


if __name__ == "__main__":
    main()
