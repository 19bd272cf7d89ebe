"""The retargeter interface: human keypoints and object pose in, robot joint targets out.

A retargeter keeps its own state (warm start, filters, hysteresis) across frames.
:meth:`Retargeter.step` wraps the method-specific :meth:`Retargeter.solve` with what every
method shares: a solver failure falls back to the previous solution and is counted, an
optional first-order low-pass filter ``q_t ← a q_t + (1 − a) q_{t−1}`` (``low_pass_alpha`` = a;
None, the default, is no filter) smooths the output, the result is clipped to the joint limits and
to the per-frame step bound ``|q_t − q_{t−1}| ≤ d``, ``d = step_factor · v_max / f`` (f the
control rate), and the solve time is recorded. :meth:`Retargeter.retarget` runs a whole demonstration.
"""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from bench.embodiments.spec import EmbodimentSpec
from bench.errors import BenchError, DataFormatError, PluginError
from bench.human.demonstration import Demonstration
from bench.retargeters.kinematics import RobotKinematics


class RetargetingFailure(BenchError, RuntimeError):
    """A retargeter's solver failed on one frame (infeasible QP, diverging fit, NaN)."""


MAX_KEYPOINT_GAP = 5
"""Longest run of frames with missing (NaN) keypoints that is interpolated (0.5 s at 10 Hz)."""


def fill_keypoint_gaps(demo: Demonstration, max_gap: int = MAX_KEYPOINT_GAP) -> Demonstration:
    """``demo`` with frames holding NaN keypoints linearly interpolated from their neighbours.

    Raises:
        DataFormatError: a run of more than ``max_gap`` bad frames, or bad first or last
            frames (nothing to interpolate from); the message names the demonstration.
    """
    bad = ~np.isfinite(demo.keypoints).all(axis=(1, 2))
    if not bad.any():
        return demo
    frames = np.flatnonzero(bad)
    if bad[0] or bad[-1]:
        raise DataFormatError(
            f"{demo.demo_id}: keypoints missing at the first or last frame; rejected"
        )
    runs = np.split(frames, np.flatnonzero(np.diff(frames) > 1) + 1)
    longest = max(len(r) for r in runs)
    if longest > max_gap:
        start = next(r[0] for r in runs if len(r) == longest)
        raise DataFormatError(
            f"{demo.demo_id}: {longest} consecutive frames from frame {start} have missing keypoints (> {max_gap}); rejected"
        )
    good = np.flatnonzero(~bad)
    flat = demo.keypoints.reshape(demo.num_frames, -1).copy()
    for column in range(flat.shape[1]):
        flat[bad, column] = np.interp(frames, good, flat[good, column])
    return demo.with_updates(keypoints=flat.reshape(demo.keypoints.shape))


def step_box(
    q_prev: np.ndarray, lower: np.ndarray, upper: np.ndarray, max_step: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Joint limits intersected with |q − q_prev| ≤ d: ``(lb, ub)``, which contain ``q_prev``.

    Clipping into ``[lb, ub]`` equals clipping into the step box, then into the limits, since
    ``q_prev`` lies within the limits.
    """
    return np.maximum(lower, q_prev - max_step), np.minimum(upper, q_prev + max_step)


@dataclass(frozen=True, kw_only=True)
class RetargeterConfig:
    """Settings shared by every retargeter.

    Attributes:
        control_rate: Frames per second of the output (10 Hz, the paper's control rate).
        step_factor: d = step_factor · v_max / control_rate; "slightly above" 1 as the paper says.
        low_pass_alpha: a of the output filter q_t ← a q_t + (1 − a) q_{t−1}, in (0, 1];
            None = no filter (the default; dex-retargeting's teleop configs use 0.2).
    """

    control_rate: float = 10.0
    step_factor: float = 1.2
    low_pass_alpha: float | None = None

    def __post_init__(self) -> None:
        if self.low_pass_alpha is not None and not 0.0 < self.low_pass_alpha <= 1.0:
            raise ValueError(f"low_pass_alpha must be in (0, 1] or null, got {self.low_pass_alpha}")


@dataclass(frozen=True)
class RetargetResult:
    """A retargeted trajectory.

    Attributes:
        q: (T, n) joint targets, arm then hand, at the control rate.
        failures: Frames whose solver failed and fell back to the previous solution.
        solve_times: (T,) seconds per frame.
    """

    q: np.ndarray
    failures: int
    solve_times: np.ndarray


class Retargeter(ABC):
    """Base class of every retargeter.

    Args:
        kinematics: FK and Jacobians of the embodiment.
        config: Shared settings; subclasses take their own ``kw_only`` config too.
    """

    name: str = "retargeter"
    config_class: ClassVar[type[RetargeterConfig]] = RetargeterConfig
    """The ``kw_only`` dataclass of the retargeter's options: the harness builds it from the
    method's config before any cell runs, so that a bad key or value stops the job up front."""
    needs_training_data: ClassVar[bool] = False
    """The retargeter learns from the train split: its factory gets ``human_keypoints``, every
    frame of the train split's demonstrations (GeoRT)."""

    @classmethod
    def prepare_robot(cls, kinematics: RobotKinematics, **options: Any) -> None:
        """Fills the caches that depend on the robot alone, before the training data exist
        (GeoRT: its neural FK); ``options`` are the factory's, without ``human_keypoints``.
        Nothing by default."""
        return None

    def __init__(self, kinematics: RobotKinematics, config: RetargeterConfig | None = None):
        self.kinematics = kinematics
        self.spec: EmbodimentSpec = kinematics.spec
        self.config = config or RetargeterConfig()
        index = kinematics.index
        self.lower, self.upper = index.lower.copy(), index.upper.copy()
        v_max = self.spec.velocity_limits(index.num_joints)
        self.max_step = self.config.step_factor * v_max / self.config.control_rate
        self.q_prev: np.ndarray | None = None
        self.failures = 0

    def reset(self, q0: np.ndarray) -> None:
        """Starts a new trajectory from joint angles ``q0``."""
        self.q_prev = np.clip(np.asarray(q0, float), self.lower, self.upper)
        self.failures = 0

    @abstractmethod
    def solve(self, keypoints: np.ndarray, object_pos: np.ndarray) -> np.ndarray:
        """Method-specific joint targets for one frame of human ``keypoints`` (21, 3).

        Raises:
            RetargetingFailure: the frame cannot be solved.
        """

    def low_pass(self, q: np.ndarray) -> np.ndarray:
        """The output filter: a q + (1 − a) q_{t−1}, or ``q`` itself without one."""
        a = self.config.low_pass_alpha
        if a is None:
            return q
        assert self.q_prev is not None
        return a * q + (1.0 - a) * self.q_prev

    def step(self, keypoints: np.ndarray, object_pos: np.ndarray) -> tuple[np.ndarray, float]:
        """Joint targets for one frame and the solve time (s); failures fall back and are counted."""
        if self.q_prev is None:
            raise RuntimeError(f"{self.name}: call reset(q0) before step()")
        start = time.perf_counter()
        try:
            q = np.asarray(self.solve(keypoints, object_pos), float)
            if not np.isfinite(q).all():
                raise RetargetingFailure(f"{self.name}: non-finite solution")
        except RetargetingFailure:
            self.failures += 1
            q = self.q_prev
        except Exception as exc:  # a plugin's bug must name the plugin
            raise PluginError(f"retargeter '{self.name}' raised on a frame: {exc!r}") from exc
        q = self.low_pass(q)
        # minimum/maximum, not np.clip: the same values at a fraction of its overhead per call
        lower, upper = step_box(self.q_prev, self.lower, self.upper, self.max_step)
        q = np.minimum(np.maximum(q, lower), upper)
        self.q_prev = q
        return q.copy(), time.perf_counter() - start

    def retarget(self, demo: Demonstration, q0: np.ndarray) -> RetargetResult:
        """Retargets ``demo`` (already at the control rate) frame by frame from ``q0``.

        Frames with missing keypoints are interpolated first (:func:`fill_keypoint_gaps`).
        """
        demo = fill_keypoint_gaps(demo)
        self.reset(q0)
        out = np.zeros((demo.num_frames, len(self.lower)))
        times = np.zeros(demo.num_frames)
        for t in range(demo.num_frames):
            out[t], times[t] = self.step(demo.keypoints[t], demo.object_pos[t])
        return RetargetResult(q=out, failures=self.failures, solve_times=times)
