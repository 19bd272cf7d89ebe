"""Calibration of DexH2R's reward units and reset thresholds on zero-residual episodes.

The paper sets each decay "so the exponential term is between e^−2 and e^−1 in the first
episode" and each reset threshold so "about half of the environments terminate in the first
episode", but not the length units of its distances. This script rolls out ``ResidualEnv``
with a zero residual (the Position primitive alone, as a freshly initialised policy acts) on
train demonstrations and prints, per exponential term, the median of Σ‖d‖² over the steps of
its stage (following: from the lift frame on), the median decay·exponent γ·Σ‖d/u‖² under the configured unit u (the paper's band:
1 to 2), and, from episodes run without resets, the share of episodes that would cross each
reset threshold and the median of the episodes' maxima (the threshold half of them cross). Usage::

    python benchmarks/reward_scales.py [--embodiment leap_ur5e] [--episodes 40]
"""

from __future__ import annotations

import argparse
import warnings
from collections import defaultdict
from dataclasses import replace

import numpy as np

warnings.filterwarnings("ignore", message=".*DISPLAY.*")

from bench.eval.rollout import EvalConfig  # noqa: E402
from bench.human.pipeline import DataConfig, prepare_data  # noqa: E402
from bench.policies.dexh2r import DexH2RConfig, _make_env, training_tasks  # noqa: E402
from bench.policies.dexh2r.rewards import sum_of_squares  # noqa: E402
from bench.scenes.table_top import SceneConfig, make_scene  # noqa: E402

RESETS = ("fingertips", "reaching", "following")
"""The resets a zero residual can cross (the smoothness reset needs a changing residual)."""


def mean_distance(a: np.ndarray, b: np.ndarray) -> float:
    """Mean over rows of ‖a_k − b_k‖."""
    return float(np.linalg.norm(a - b, axis=1).mean())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--embodiment", default="leap_ur5e")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--collision", default="hull", choices=("hull", "coacd"))
    args = parser.parse_args()

    scene_config = SceneConfig(collision=args.collision)
    demos = list(prepare_data(args.embodiment, DataConfig(augment=False)).train)
    scenes = {
        n: make_scene(args.embodiment, n, config=scene_config)
        for n in sorted({d.object_name for d in demos})
    }
    tasks, excluded = training_tasks(demos, scenes)
    residual = DexH2RConfig().residual()
    reward = residual.reward
    unbounded = {n: replace(getattr(reward, n), threshold=None) for n in RESETS}
    env = _make_env(  # no resets: each episode runs to its end, so its maxima are uncensored
        0,
        embodiment=args.embodiment,
        tasks=tasks,
        config=replace(residual, reward=replace(reward, **unbounded)),
        scene_config=scene_config,
        eval_config=EvalConfig(),
    )
    sums: dict[str, list[float]] = defaultdict(list)
    maxima: dict[str, list[float]] = defaultdict(list)
    zero = np.zeros(env.action_space.shape)
    env.reset(seed=0)
    for _ in range(args.episodes):
        worst = dict.fromkeys(RESETS, -np.inf)
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(zero)
            done = terminated or truncated
            if info["reset"] == "unstable":
                break
            s = env._episode.reward_state()
            if s.step <= s.switch:
                sums["fingertips"].append(sum_of_squares(s.tips, s.tip_targets))
                sums["fingerdips"].append(sum_of_squares(s.dips, s.dip_targets))
                if s.reference_tips is not None:
                    excess = mean_distance(s.tips, s.tip_targets) - mean_distance(
                        s.reference_tips, s.tip_targets
                    )
                    worst["fingertips"] = max(worst["fingertips"], excess)
            else:
                sums["reaching"].append(sum_of_squares(s.tips, s.com[None, :]))
            if s.step >= s.lift_step:  # the object is meant to move
                following = sum_of_squares(s.object_keypoints, s.target_keypoints)
                sums["following"].append(following)
                gap = mean_distance(s.tips, s.com[None, :]) - s.object_radius
                worst["reaching"] = max(worst["reaching"], gap)
                worst["following"] = max(worst["following"], reward.following.exponent(following))
        for name, value in worst.items():
            maxima[name].append(value)
        env.reset()

    print(
        f"\n{args.embodiment}: {args.episodes} zero-residual episodes over {len(tasks)} train "
        f"tasks ({sum(excluded.values())} excluded), collision={args.collision}"
    )
    print(f"{'term':<12}{'median Σd² (m²)':>17}{'unit u (m)':>12}{'median γΣ(d/u)²':>18}")
    for name, values in sums.items():
        term = getattr(reward, name)
        median = float(np.median(values))
        print(
            f"{name:<12}{median:>17.4f}{term.unit:>12.3f}{term.decay * term.exponent(median):>18.2f}"
        )
    print("(the paper: each exponential between e^-2 and e^-1 in the first episode)")
    print(f"\n{'reset':<12}{'threshold':>10}{'episodes crossing':>19}{'median episode max':>20}")
    crossed = np.zeros(args.episodes, bool)
    for name in RESETS:
        threshold = getattr(reward, name).threshold
        values = np.array(maxima[name])
        over = values > threshold
        crossed |= over
        print(f"{name:<12}{threshold:>10.3g}{over.mean():>19.0%}{np.median(values):>20.3g}")
    print(f"{'any':<12}{'':>10}{crossed.mean():>19.0%}   (the paper: about half)")


if __name__ == "__main__":
    main()
