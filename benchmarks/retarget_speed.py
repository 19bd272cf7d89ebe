"""Per-frame speed and keypoint error of our retargeters against dex-retargeting and dexi-rs.

Streams: synthetic demonstrations (``load_or_generate`` for ``--objects``, ``--demos`` each)
resampled to 10 Hz. For the hand-only table every frame is moved rigidly onto the robot's
palm at home (:func:`bench.retargeters.reference.pin_to_palm`), the arm stays at home, and
each method solves its hand subproblem as dex-retargeting does: ours with ``hand_only=True``
(table-frame targets), dex-retargeting through the bench plugin
(:mod:`bench.retargeters.reference`: the package's bundled YAML, wrist-frame inputs), and
dexi-rs (Rust) on exactly the plugin's inputs, warm start and joint map.

Timing: the solvers are *paired*. Per frame each one steps in turn (the order rotates), so a
slow spell of a busy machine hits all of them; ``--pairing demo`` instead runs each over a
whole demonstration in turn (the order rotating per demonstration), so no solver evicts
another's state from the caches between two of its frames, at the price of coarser pairing.
A frame's time is one ``Retargeter.step`` (the whole plugin path: input transform, optimiser,
joint map, clipping), in process CPU time by default (``--clock wall`` for perf_counter), with
torch and BLAS on one thread. The table gives
the median over all frames; ``ref/ours`` is the dex-retargeting median over ours.

Keypoint error: the mean over frames of ``quality.keypoint_error`` (our keypoint sites vs the
α-scaled human keypoints). The reference optimises its own URDF links, whose fingertips lie
8-20 mm from our pad-centre sites, so its error is also given on those links (``own``); the
target compares ours with that. For Position a second reference, ``ref@sites``
(``target_links="sites"``: its target links moved onto our keypoint sites), optimises the very
points ours does, and its rows compare the two on them. Target: ours ≥ 5× faster than
dex-retargeting at equal or lower keypoint error.

Also printed: the full arm+hand Position retargeter per embodiment on the same demonstrations
anchored in front of the robot (median step time, keypoint error), and GeoRT's batched
inference rate (``GeoRTRetargeter.retarget_batch`` on every frame at once, best of 3) with a
map trained in a second or two (inference cost does not depend on training), if
``bench.retargeters.geort`` exists.

``--position KEY=VALUE ...`` adds rows for our Position with those settings of
:class:`~bench.retargeters.position.PositionConfig` (e.g. ``iterations=2 damping=3e-3``; the
defaults are 3 and 1e-4), paired in the same run with the default and the references.

Usage: ``python benchmarks/retarget_speed.py [--objects ...] [--demos 2] [--clock cpu|wall]
[--pairing frame|demo] [--position iterations=2 damping=3e-3]``.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import platform
import time
import warnings

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
# On a headless machine importing dm_control probes GLFW, which warns that DISPLAY is unset.
warnings.filterwarnings("ignore", message=r".*The DISPLAY environment variable is missing")

import numpy as np  # noqa: E402
import torch  # noqa: E402

from bench.embodiments import EMBODIMENTS  # noqa: E402
from bench.human.augmentation import anchor_to_workspace  # noqa: E402
from bench.human.demonstration import Demonstration  # noqa: E402
from bench.human.synthetic import SyntheticConfig, load_or_generate  # noqa: E402
from bench.human.timebase import resample  # noqa: E402
from bench.retargeters import Retargeter, RobotKinematics, make_retargeter, quality  # noqa: E402
from bench.retargeters.position import scaled_targets  # noqa: E402
from bench.retargeters.reference import Method, ReferenceRetargeter, pin_to_palm  # noqa: E402
from bench.scenes.table_top import SceneConfig, make_scene  # noqa: E402

OBJECTS = ("005_tomato_soup_can", "006_mustard_bottle", "025_mug")
METHODS: tuple[Method, ...] = ("position", "vector", "dexpilot")
SPEEDUP_TARGET = 5.0
CLOCKS = {"cpu": time.process_time, "wall": time.perf_counter}


class DexiRsRetargeter(ReferenceRetargeter):
    """The reference plugin with dexi-rs's optimiser in place of dex-retargeting's.

    Same YAML, inputs, warm start and joint map; dexi-rs keeps its URDF joint limits (the base
    class clips to ours).
    """

    def __init__(self, kinematics: RobotKinematics, *, method: Method, **options: object):
        import dexi_rs

        super().__init__(kinematics, method=method, **options)
        self.name = f"dexi_rs_{method}"
        config = dexi_rs.load_config({**self.yaml, "urdf_dir": str(self.urdf_dir)})
        self.engine = config.build()
        if list(self.engine.joint_names) != list(self.retargeting.joint_names):
            raise RuntimeError("dexi-rs joint order differs from dex-retargeting's")

    def reset(self, q0: np.ndarray) -> None:
        super().reset(q0)
        self.engine.reset()

    def optimise(self, ref_value: np.ndarray, warm_start: np.ndarray) -> np.ndarray:
        self.engine.set_qpos(warm_start.tolist())
        return np.asarray(self.engine.retarget(np.ravel(ref_value).tolist()))


def paired_run(
    solvers: dict[str, Retargeter],
    demos: list[Demonstration],
    q0: np.ndarray,
    clock: str,
    pairing: str = "frame",
) -> tuple[dict[str, list[float]], dict[str, list[np.ndarray]]]:
    """Per-frame step times (s) and per-demo joint trajectories of each solver.

    ``pairing="frame"``: per frame each solver steps in turn, the order rotating every frame.
    ``pairing="demo"``: per demonstration each solver runs all its frames in turn, the order
    rotating every demonstration (a solver's frames follow each other, as in use).
    """
    now = CLOCKS[clock]
    names = list(solvers)
    times: dict[str, list[float]] = {name: [] for name in names}
    paths: dict[str, list[np.ndarray]] = {name: [] for name in names}

    def step(name: str, demo: Demonstration, t: int) -> np.ndarray:
        start = now()
        q_t, _ = solvers[name].step(demo.keypoints[t], demo.object_pos[t])
        times[name].append(now() - start)
        return q_t

    def rotated(shift: int) -> list[str]:
        shift %= len(names)
        return names[shift:] + names[:shift]

    frame = 0
    for index, demo in enumerate(demos):
        for solver in solvers.values():
            solver.reset(q0)
        q: dict[str, list[np.ndarray]] = {name: [] for name in names}
        if pairing == "demo":
            for name in rotated(index):
                q[name] = [step(name, demo, t) for t in range(demo.num_frames)]
        else:
            for t in range(demo.num_frames):
                for name in rotated(frame + t):
                    q[name].append(step(name, demo, t))
        frame += demo.num_frames
        for name in names:
            paths[name].append(np.array(q[name]))
    return times, paths


def mean_error(
    retargeter: Retargeter, paths: list[np.ndarray], demos: list[Demonstration]
) -> float:
    """Mean keypoint error (m) over all frames, on our keypoint sites."""
    errors = [
        quality.keypoint_error(retargeter, q, d.keypoints, d.object_pos)
        for q, d in zip(paths, demos, strict=True)
    ]
    return float(np.concatenate(errors).mean())


def own_link_error(
    reference: ReferenceRetargeter, paths: list[np.ndarray], demos: list[Demonstration]
) -> float:
    """Mean keypoint error (m) over all frames, on the reference's own URDF keypoint links."""
    spec = reference.spec
    errors = []
    for q, demo in zip(paths, demos, strict=True):
        targets = scaled_targets(
            demo.keypoints, demo.object_pos, spec.human_keypoint_indices, spec.alpha
        )
        links = np.stack([reference.link_keypoints(q_t) for q_t in q])
        errors.append(np.linalg.norm(links - targets, axis=-1).mean(axis=-1))
    return float(np.concatenate(errors).mean())


def geort_rate(kinematics: RobotKinematics, keypoints: np.ndarray) -> str:
    """GeoRT batched inference, frames/s over ``keypoints`` (T, 21, 3), or why it was skipped."""
    if importlib.util.find_spec("bench.retargeters.geort") is None:
        return "skipped: bench.retargeters.geort is absent"
    from bench.retargeters.geort import GeoRTRetargeter
    from bench.retargeters.geort_training import GeoRTConfig, train_geort

    quick = GeoRTConfig(fk_samples=5000, fk_epochs=1, epochs=1, cloud_size=2000, batch_size=256)
    retargeter = GeoRTRetargeter(
        kinematics, model=train_geort(kinematics, keypoints, quick, progress=False)
    )
    best = np.inf
    for _ in range(3):
        start = time.perf_counter()
        retargeter.retarget_batch(keypoints)
        best = min(best, time.perf_counter() - start)
    return f"{len(keypoints) / best:,.0f} frames/s (batch of {len(keypoints)} frames, wall clock)"


def position_settings(pairs: list[str]) -> dict[str, float | int]:
    """``["iterations=2", "damping=3e-3"]`` → ``{"iterations": 2, "damping": 0.003}``.

    Raises:
        SystemExit: a pair is not KEY=VALUE with a numeric value.
    """
    settings: dict[str, float | int] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        try:
            settings[key] = int(value) if value.isdigit() else float(value)
        except ValueError:
            sep = ""
        if not sep or not key:
            raise SystemExit(f"--position takes KEY=VALUE pairs with numbers, got {pair!r}")
    return settings


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--objects", nargs="+", default=list(OBJECTS))
    parser.add_argument("--demos", type=int, default=2, help="demonstrations per object")
    parser.add_argument("--embodiments", nargs="+", default=EMBODIMENTS.names())
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="cpu")
    parser.add_argument(
        "--pairing",
        choices=("frame", "demo"),
        default="frame",
        help="interleave the solvers frame by frame, or run each over a whole demonstration",
    )
    parser.add_argument(
        "--position",
        nargs="+",
        default=[],
        metavar="KEY=VALUE",
        help="also time our Position with these settings (e.g. iterations=2 damping=3e-3)",
    )
    args = parser.parse_args()
    variant = position_settings(args.position)
    torch.set_num_threads(1)

    source = load_or_generate(args.objects, SyntheticConfig(trajectories_per_object=args.demos))
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, clock={args.clock}, "
        f"pairing={args.pairing}; "
        f"{len(source)} demonstrations of {', '.join(args.objects)} at 10 Hz\n"
    )
    header = (
        f"{'embodiment':<13} {'method':<44} {'ours ms':>8} {'dex-r ms':>9} {'dexi ms':>8} "
        f"{'ref/ours':>8} {'dexi/ours':>9} | {'ours mm':>7} {'dex-r mm':>8} {'own mm':>7} "
        f"{'dexi own':>8} | target"
    )
    print(
        "Hand only (arm at home, human pinned to the palm): median step time, mean keypoint error"
    )
    print(header)
    print("-" * len(header))
    full_rows, geort_rows = [], []
    for embodiment in args.embodiments:
        scene = make_scene(embodiment, args.objects[0], config=SceneConfig(collision="hull"))
        kinematics = RobotKinematics(scene.model, scene.index, scene.spec)
        anchored = [resample(d, 10.0) for d in anchor_to_workspace(source, scene.spec)]
        pinned = [
            d.with_updates(
                keypoints=pin_to_palm(d.keypoints, kinematics, scene.home),
                object_pos=np.zeros_like(d.object_pos),
            )
            for d in anchored
        ]
        frames = sum(d.num_frames for d in pinned)
        for method in METHODS:
            solvers: dict[str, Retargeter] = {
                "ours": make_retargeter(method, kinematics, hand_only=True),
                "dex-r": make_retargeter(f"dex_retargeting_{method}", kinematics, hand_only=True),
            }
            variants = {method: "ours"}
            if method == "position" and variant:
                solvers["ours-variant"] = make_retargeter(
                    method, kinematics, hand_only=True, **variant
                )
                variants[f"position {','.join(args.position)}"] = "ours-variant"
            references = {"": "dex-r"}
            if method == "position":
                solvers["dex-r-sites"] = make_retargeter(
                    "dex_retargeting_position", kinematics, hand_only=True, target_links="sites"
                )
                references[", ref@sites"] = "dex-r-sites"
            try:
                solvers["dexi"] = DexiRsRetargeter(kinematics, method=method, hand_only=True)
            except Exception as exc:  # dexi-rs is optional: report, don't abort the table
                print(f"  dexi-rs unavailable for {embodiment} {method}: {exc!r}")
            times, paths = paired_run(solvers, pinned, scene.home, args.clock, args.pairing)
            median = {name: 1e3 * float(np.median(t)) for name, t in times.items()}
            errors_mm = {
                name: 1e3 * mean_error(solvers[name], paths[name], pinned)
                for name in (*variants.values(), *references.values())
            }
            dexi = solvers.get("dexi")
            for suffix, ref in references.items():
                reference = solvers[ref]
                assert isinstance(reference, ReferenceRetargeter)
                own_mm = 1e3 * own_link_error(reference, paths[ref], pinned)
                dexi_ms, dexi_own = "n/a", "n/a"
                if isinstance(dexi, DexiRsRetargeter) and ref == "dex-r":
                    dexi_ms = f"{median['dexi']:.2f}"
                    dexi_own = f"{1e3 * own_link_error(dexi, paths['dexi'], pinned):.1f}"
                for label, ours in variants.items():
                    ratio = median[ref] / median[ours]
                    dexi_ratio = "n/a"
                    if dexi_ms != "n/a":
                        dexi_ratio = f"{median['dexi'] / median[ours]:.1f}x"
                    met = ratio >= SPEEDUP_TARGET and errors_mm[ours] <= own_mm
                    print(
                        f"{embodiment:<13} {label + suffix:<44} {median[ours]:>8.2f} "
                        f"{median[ref]:>9.2f} {dexi_ms:>8} {ratio:>7.1f}x {dexi_ratio:>9} | "
                        f"{errors_mm[ours]:>7.1f} {errors_mm[ref]:>8.1f} {own_mm:>7.1f} "
                        f"{dexi_own:>8} | {'met' if met else 'not met'}"
                    )
        position = make_retargeter("position", kinematics)
        times, paths = paired_run({"ours": position}, anchored, scene.home, args.clock)
        step = 1e3 * float(np.median(times["ours"]))
        error = 1e3 * mean_error(position, paths["ours"], anchored)
        full_rows.append(
            f"{embodiment:<13} {step:>8.2f} ms/frame  {error:>5.1f} mm  ({frames} frames)"
        )
        geort_rows.append(
            f"{embodiment:<13} {geort_rate(kinematics, np.concatenate([d.keypoints for d in pinned]))}"
        )
    print(
        f"\nTarget: ours >= {SPEEDUP_TARGET:.0f}x faster than dex-retargeting at keypoint error <= its own-link error."
    )
    print(
        "\nFull arm+hand Position (ours, anchored demonstrations): median step time, keypoint error"
    )
    print("\n".join(full_rows))
    print("\nGeoRT batched inference (quickly trained map)")
    print("\n".join(geort_rows))


if __name__ == "__main__":
    main()
