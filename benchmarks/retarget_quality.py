"""Retargeting quality of our retargeters, their options, dex-retargeting and dexi-rs, in one run.

Streams: synthetic demonstrations (``load_or_generate`` for ``--objects``, ``--demos`` each),
anchored in front of the robot and resampled to ``--rate`` = 30 Hz (a MediaPipe-like stream),
and a *jitter* copy of the same frames with seeded Gaussian perception noise
h̃_t,k = h_t,k + ε_t,k, ε ~ N(0, σ² I), σ = ``--jitter-mm`` (4 mm), on every keypoint of every
frame. Both are then pinned to the robot's palm at home, as in ``retarget_speed.py``
(:func:`~bench.retargeters.reference.pin_to_palm`, object at 0, arm held): ours
(``hand_only=True``), dex-retargeting (the :mod:`bench.retargeters.reference` plugin) and dexi-rs
(``retarget_speed.DexiRsRetargeter``) solve the same hand-only problem. The noise is added
before pinning, so the jittered operator frame is pinned too and both kinds still agree. Every
retargeter, references included, gets ``control_rate`` = the stream rate (its per-frame step
bound d = step_factor · v_max / f).

Methods: ``position``, ``vector``, ``dexpilot``, each with options off (the defaults) and each
option set on its own: ``norm_delta`` (the pull μ‖q − q_{t−1}‖² toward the previous solution;
4e-3 for all three, dex-retargeting's), ``low_pass_alpha`` a (the output filter
q_t ← a q_t + (1 − a) q_{t−1}) and ``self_collision`` (linearised finger–finger distance rows
in every Gauss-Newton QP). The references run with their defaults (no output filter) and are
paired with ours frame by frame (``retarget_speed.paired_run``, process CPU time).

Columns per (method, option set, stream), over all frames t of all demonstrations:

- ``med ms``, ``p95 ms``: median and 95th percentile of the time of one ``Retargeter.step``.
- ``kp mm``: mean_t keypoint_error_t, keypoint_error_t = mean_k ‖f_k(q_t) − α h_t,k‖ on the
  frames the solver was given (``quality.keypoint_error``); ``clean mm``: the same against the
  noise-free frames (jitter stream only).
- ``rough``: mean over t and hand joints j of |q_{t+1,j} − 2 q_t,j + q_{t−1,j}|, in
  mrad/frame² (second differences within each demonstration only).
- ``pen%``: share of frames whose deepest finger–finger penetration
  (:func:`~bench.retargeters.collision.finger_penetration`) exceeds 1 mm; ``pen mm``: the
  deepest penetration over all frames.
- ``lim``: frames with a joint outside ``[index.lower, index.upper]`` by more than 1e-6.
  Roughness, penetration and limits come from ``quality.target_quality`` per demonstration.
- ``/dexi``: median step time over dexi-rs's (same method, same stream); ``/dex-r``: roughness
  over dex-retargeting's; ``Δkp``: keypoint error (mm) of collision-on minus collision-off.

Targets, per hand, method and stream: (1) median step time ≤ dexi-rs's; (2) roughness ≤
dex-retargeting's; (3) with ``self_collision`` on, ≤ 1 % of frames penetrating by more than
1 mm at ≤ 2 mm more keypoint error than with it off.

Usage: ``python benchmarks/retarget_quality.py [--embodiments ...] [--objects ...] [--demos 1]
[--rate 30] [--jitter-mm 4] [--seed 0] [--position-norm-delta 0 1e-2 ...]
[--vector-norm-delta ...] [--low-pass 0.5 ...] [--collision | --no-collision]
[--collision-margin M] [--collision-iterations N]
[--clock cpu|wall] [--pairing frame|demo] [--stream clip.npy ...]``. ``--stream`` replaces the
synthetic demonstrations by your own keypoint streams (``bench.human.stream``).
"""

from __future__ import annotations

import argparse
import logging
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).parent))
# first: it sets the BLAS thread variables before numpy loads, and filters GLFW's warning
import retarget_speed

# isort: split
import numpy as np
import torch

from bench.embodiments import EMBODIMENTS
from bench.human.augmentation import anchor_to_workspace
from bench.human.demonstration import Demonstration
from bench.human.stream import load_keypoint_stream
from bench.human.synthetic import SyntheticConfig, load_or_generate
from bench.human.timebase import resample
from bench.retargeters import Retargeter, RobotKinematics, make_retargeter, quality
from bench.retargeters.reference import pin_to_palm
from bench.scenes.table_top import SceneConfig, make_scene

OBJECTS = ("005_tomato_soup_can", "025_mug")
PENETRATION_MM = 1e3 * quality.PENETRATION_THRESHOLD
"""A frame penetrates when its deepest finger–finger penetration exceeds this (1 mm)."""
PENETRATION_SHARE_TARGET = 0.01
COLLISION_ERROR_TARGET_MM = 2.0
DEXR, DEXI = "dex-r", "dexi"


@dataclass(frozen=True)
class Variant:
    """One solver of a paired run: ours with some options, or a reference."""

    key: str
    label: str
    options: dict[str, Any] = field(default_factory=dict)
    kind: str = "ours"  # ours | collision | dex-r | dexi


@dataclass(frozen=True)
class Row:
    """The columns of one (solver, stream)."""

    median_ms: float
    p95_ms: float
    error_mm: float
    clean_mm: float | None
    roughness: float
    penetration_share: float
    penetration_mm: float
    limit_frames: int


def add_jitter(demos: list[Demonstration], sigma: float, seed: int) -> list[Demonstration]:
    """``demos`` with N(0, σ²) noise (m) on every coordinate of every keypoint, seeded."""
    rng = np.random.default_rng(seed)
    return [
        d.with_updates(keypoints=d.keypoints + rng.normal(0.0, sigma, d.keypoints.shape))
        for d in demos
    ]


def pinned(
    demos: list[Demonstration], kinematics: RobotKinematics, home: np.ndarray
) -> list[Demonstration]:
    """``demos`` moved onto the palm at ``home``, object at 0 (the hand-only problem)."""
    return [
        d.with_updates(
            keypoints=pin_to_palm(d.keypoints, kinematics, home),
            object_pos=np.zeros_like(d.object_pos),
        )
        for d in demos
    ]


def measure(
    solver: Retargeter,
    times: list[float],
    paths: list[np.ndarray],
    demos: list[Demonstration],
    clean: list[Demonstration] | None,
) -> Row:
    """The row of one solver on one stream (``clean``: the noise-free frames, if jittered)."""
    kinematics = solver.kinematics
    scores = [quality.target_quality(kinematics.model, kinematics.index, q) for q in paths]
    # pooled over demonstrations: each one's mean |Δ²q| weighs by its number of second differences
    weights = np.array([max(len(q) - 2, 0) for q in paths], float)
    frames = sum(len(q) for q in paths)
    return Row(
        median_ms=1e3 * float(np.median(times)),
        p95_ms=1e3 * float(np.percentile(times, 95)),
        error_mm=1e3 * retarget_speed.mean_error(solver, paths, demos),
        clean_mm=None if clean is None else 1e3 * retarget_speed.mean_error(solver, paths, clean),
        roughness=float(weights @ [s.roughness for s in scores] / max(weights.sum(), 1.0)),
        penetration_share=sum(s.penetration_steps for s in scores) / frames,
        penetration_mm=1e3 * max(s.max_penetration for s in scores),
        limit_frames=sum(s.limit_violations for s in scores),
    )


def variants(method: str, args: argparse.Namespace, default_norm_delta: float) -> list[Variant]:
    """Ours off, then each option set on its own, then the two references."""
    out = [Variant("off", f"off (norm_delta={default_norm_delta:g})")]
    deltas = args.position_norm_delta if method == "position" else args.vector_norm_delta
    for value in dict.fromkeys(deltas):
        if value != default_norm_delta:
            out.append(Variant(f"nd{value:g}", f"norm_delta={value:g}", {"norm_delta": value}))
    for alpha in dict.fromkeys(args.low_pass):
        out.append(Variant(f"lp{alpha:g}", f"low_pass={alpha:g}", {"low_pass_alpha": alpha}))
    if args.collision:
        options: dict[str, Any] = {"self_collision": True}
        if args.collision_margin is not None:
            options["collision_margin"] = args.collision_margin
        if args.collision_iterations is not None:
            options["iterations"] = args.collision_iterations
        label = "self_collision" + (
            f", iterations={args.collision_iterations}" if args.collision_iterations else ""
        )
        out.append(Variant("coll", label, options, "collision"))
    out.append(Variant(DEXR, "dex-retargeting", kind=DEXR))
    out.append(Variant(DEXI, "dexi-rs", kind=DEXI))
    return out


def build(
    method: str, variant: Variant, kinematics: RobotKinematics, rate: float
) -> Retargeter | None:
    """The solver of ``variant`` (hand only, at ``rate``); None if dexi-rs cannot be built."""
    common: dict[str, Any] = {"hand_only": True, "control_rate": rate}
    if variant.kind == DEXR:
        return make_retargeter(f"dex_retargeting_{method}", kinematics, **common)
    if variant.kind == DEXI:
        try:
            return retarget_speed.DexiRsRetargeter(kinematics, method=method, **common)
        except Exception as exc:  # dexi-rs is optional: report, don't abort the table
            print(f"  dexi-rs unavailable for {method}: {exc!r}")
            return None
    return make_retargeter(method, kinematics, **common, **variant.options)


def ratio(value: float, base: float | None) -> str:
    """``value / base`` as ``1.23x``, or n/a."""
    return "n/a" if base is None or base <= 0 else f"{value / base:.2f}x"


def yes(ok: bool) -> str:
    """A target's verdict."""
    return "met" if ok else "NOT met"


def run_embodiment(
    embodiment: str, source: list[Demonstration], args: argparse.Namespace
) -> list[str]:
    """Prints the table of one embodiment; returns its target lines."""
    scene = make_scene(embodiment, args.objects[0], config=SceneConfig(collision="hull"))
    kinematics = RobotKinematics(scene.model, scene.index, scene.spec)
    kinematics.correspondence  # noqa: B018 (the palm calibration must load)
    placed = source if args.stream else anchor_to_workspace(source, scene.spec)
    anchored = [resample(d, args.rate) for d in placed]
    streams = {
        "clean": pinned(anchored, kinematics, scene.home),
        "jitter": pinned(
            add_jitter(anchored, 1e-3 * args.jitter_mm, args.seed), kinematics, scene.home
        ),
    }
    frames = sum(d.num_frames for d in streams["clean"])
    header = (
        f"{'method':<9} {'options':<26} {'stream':<6} {'med ms':>7} {'p95 ms':>7} | "
        f"{'kp mm':>6} {'clean mm':>8} | {'rough':>7} | {'pen%':>6} {'pen mm':>6} | {'lim':>4} | "
        f"{'/dexi':>6} {'/dex-r':>6} {'Δkp':>6}"
    )
    print(f"\n=== {embodiment}: hand only, {frames} frames per stream at {args.rate:g} Hz ===")
    print(header)
    print("-" * len(header))
    targets: list[str] = []
    for method in retarget_speed.METHODS:
        start = time.perf_counter()
        default = make_retargeter(method, kinematics, hand_only=True)
        default_nd = float(getattr(default.config, "norm_delta", 0.0))
        solvers: dict[str, Retargeter] = {}
        labels: dict[str, Variant] = {}
        for variant in variants(method, args, default_nd):
            solver = build(method, variant, kinematics, args.rate)
            if solver is not None:
                solvers[variant.key], labels[variant.key] = solver, variant
        rows: dict[str, dict[str, Row]] = {}
        for stream, demos in streams.items():
            times, paths = retarget_speed.paired_run(
                solvers, demos, scene.home, args.clock, args.pairing
            )
            clean = streams["clean"] if stream != "clean" else None
            rows[stream] = {
                key: measure(solvers[key], times[key], paths[key], demos, clean) for key in solvers
            }
        for key, variant in labels.items():
            for stream, table in rows.items():
                row = table[key]
                dexi, dexr = table.get(DEXI), table[DEXR]
                ours = variant.kind in ("ours", "collision")
                to_dexi = ratio(row.median_ms, dexi.median_ms if dexi else None) if ours else ""
                to_dexr = ratio(row.roughness, dexr.roughness) if ours else ""
                delta = (
                    f"{row.error_mm - table['off'].error_mm:+6.2f}"
                    if variant.kind == "collision"
                    else ""
                )
                clean_mm = "" if row.clean_mm is None else f"{row.clean_mm:.2f}"
                print(
                    f"{method:<9} {variant.label:<26} {stream:<6} {row.median_ms:>7.3f} "
                    f"{row.p95_ms:>7.3f} | {row.error_mm:>6.2f} {clean_mm:>8} | "
                    f"{1e3 * row.roughness:>7.3f} | {100 * row.penetration_share:>5.1f}% "
                    f"{row.penetration_mm:>6.2f} | {row.limit_frames:>4} | "
                    f"{to_dexi:>6} {to_dexr:>6} "
                    f"{delta:>6}"
                )
        targets += method_targets(embodiment, method, labels, rows)
        print(f"  ({method}: {time.perf_counter() - start:.0f} s wall)")
    return targets


def method_targets(
    embodiment: str, method: str, labels: dict[str, Variant], rows: dict[str, dict[str, Row]]
) -> list[str]:
    """Target lines of one hand and method, per stream."""
    lines = []
    ours = [k for k, v in labels.items() if v.kind in ("ours", "collision")]
    for stream, table in rows.items():
        parts = []
        if DEXI in table:
            fast = [labels[k].label for k in ours if table[k].median_ms <= table[DEXI].median_ms]
            parts.append(f"time<=dexi {yes(table['off'].median_ms <= table[DEXI].median_ms)}")
            parts.append(f"[ok: {', '.join(fast) or 'none'}]")
        smooth = [labels[k].label for k in ours if table[k].roughness <= table[DEXR].roughness]
        parts.append(f"rough<=dex-r {yes(table['off'].roughness <= table[DEXR].roughness)}")
        parts.append(f"[ok: {', '.join(smooth) or 'none'}]")
        if "coll" in table:
            row = table["coll"]
            delta = row.error_mm - table["off"].error_mm
            ok = (
                row.penetration_share <= PENETRATION_SHARE_TARGET
                and delta <= COLLISION_ERROR_TARGET_MM
            )
            parts.append(
                f"collision {yes(ok)} (pen {100 * row.penetration_share:.1f}% vs off "
                f"{100 * table['off'].penetration_share:.1f}%, Δkp {delta:+.2f} mm)"
            )
        lines.append(f"{embodiment:<13} {method:<9} {stream:<6} " + "; ".join(parts))
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--embodiments", nargs="+", default=EMBODIMENTS.names())
    parser.add_argument("--objects", nargs="+", default=list(OBJECTS))
    parser.add_argument("--demos", type=int, default=1, help="demonstrations per object")
    parser.add_argument("--rate", type=float, default=30.0, help="stream and control rate, Hz")
    parser.add_argument("--jitter-mm", type=float, default=4.0, help="keypoint noise σ, mm")
    parser.add_argument("--seed", type=int, default=0, help="seed of the keypoint noise")
    parser.add_argument(
        "--position-norm-delta",
        nargs="*",
        type=float,
        default=[0.0],
        help="norm_delta values for Position rows (its default, 4e-3, is the 'off' row; "
        "0 is Eq. 3 as written)",
    )
    parser.add_argument(
        "--vector-norm-delta",
        nargs="*",
        type=float,
        default=[],
        help="norm_delta values for Vector and DexPilot rows (their default is 4e-3)",
    )
    parser.add_argument(
        "--low-pass", nargs="*", type=float, default=[0.5], help="low_pass_alpha values"
    )
    parser.add_argument(
        "--collision",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="add self_collision=True rows",
    )
    parser.add_argument(
        "--collision-margin",
        type=float,
        default=None,
        help="collision_margin of the self_collision rows, m (default: the config's)",
    )
    parser.add_argument(
        "--collision-iterations",
        type=int,
        default=None,
        help="Gauss-Newton iterations of the self_collision rows (default: the config's 3)",
    )
    parser.add_argument("--clock", choices=sorted(retarget_speed.CLOCKS), default="cpu")
    parser.add_argument("--pairing", choices=("frame", "demo"), default="frame")
    parser.add_argument(
        "--stream",
        nargs="+",
        type=Path,
        default=[],
        help="keypoint streams (.npy/.npz with a sidecar, docs/human_data.md) instead of the "
        "synthetic demonstrations",
    )
    args = parser.parse_args()
    torch.set_num_threads(1)
    # the reference's URDF loader warns about every mesh it does not need
    logging.getLogger("dex_retargeting.yourdfpy").setLevel(logging.ERROR)

    start = time.perf_counter()
    if args.stream:
        source = [load_keypoint_stream(path).as_demonstration() for path in args.stream]
    else:
        source = load_or_generate(args.objects, SyntheticConfig(trajectories_per_object=args.demos))
    print(
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"clock={args.clock}, pairing={args.pairing}; {len(source)} demonstrations of "
        f"{', '.join(args.objects)} at {args.rate:g} Hz; jitter σ = {args.jitter_mm:g} mm "
        f"(seed {args.seed}); rough in mrad/frame², pen% = frames with > {PENETRATION_MM:g} mm"
    )
    targets = []
    for embodiment in args.embodiments:
        targets += run_embodiment(embodiment, source, args)
    print(
        "\nTargets (verdict for the 'off' row; [ok: ...] lists the option sets that meet it): "
        "median step time <= dexi-rs's; roughness <= dex-retargeting's; with self_collision, "
        f"<= {100 * PENETRATION_SHARE_TARGET:g}% frames penetrating > {PENETRATION_MM:g} mm "
        f"at <= {COLLISION_ERROR_TARGET_MM:g} mm more keypoint error than off."
    )
    print("\n".join(targets))
    print(f"\ntotal {time.perf_counter() - start:.0f} s wall")


if __name__ == "__main__":
    main()
