"""Time bases: resampling demonstrations and slowing joint trajectories down to velocity limits.

DexYCB records at 30 fps while the robot is controlled at 10 Hz (the paper's rate), so
demonstrations are resampled (:func:`resample`). Joint trajectories retargeted from them may
move faster than the robot's joints allow; the paper "interpolate[s] the robot joint
trajectories to match its limited velocity constraints", done here by
:func:`stretch_to_velocity_limits`, with :func:`warp_demonstration` to warp the demonstration
the same way so both stay in step.

Interpolation between samples at times ``t_k ≤ s ≤ t_{k+1}`` with ``w = (s − t_k)/(t_{k+1} − t_k)``:
positions ``x(s) = (1 − w) x_k + w x_{k+1}``; orientations by spherical linear interpolation
``q(s) = q_k (q_k⁻¹ q_{k+1})^w`` (:class:`scipy.spatial.transform.Slerp`). Annotated frames
(contact, lift) go to the first new frame at or after their original time.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from bench.human.demonstration import Demonstration

_TIME_EPS = 1e-9


def _lerp(source: np.ndarray, values: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """``values`` (T, ...) sampled at increasing ``source`` times, linearly interpolated at ``grid``.

    Grid times outside ``[source[0], source[-1]]`` take the end values. At a source time the
    result is that sample exactly (``w`` is 0 or 1).
    """
    last = len(source) - 1
    k = np.clip(np.searchsorted(source, grid, side="right") - 1, 0, max(last - 1, 0))
    k1 = np.minimum(k + 1, last)
    span = np.where(k1 > k, source[k1] - source[k], 1.0)
    w = np.clip((grid - source[k]) / span, 0.0, 1.0).reshape(-1, *([1] * (values.ndim - 1)))
    return (1.0 - w) * values[k] + w * values[k1]


def _slerp(source: np.ndarray, quat: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """(T, 4) wxyz quaternions at ``source`` times slerped at ``grid``, (N, 4) wxyz.

    The sign of each output is that of the nearest earlier source quaternion, so a continuous
    input (``q_k·q_{k+1} ≥ 0``) gives a continuous output.
    """
    if len(source) == 1:
        return np.repeat(quat[:1], len(grid), axis=0)
    times = np.clip(grid, source[0], source[-1])
    xyzw = Slerp(source, Rotation.from_quat(quat[:, [1, 2, 3, 0]]))(times).as_quat()
    out = xyzw[:, [3, 0, 1, 2]]
    k = np.clip(np.searchsorted(source, times, side="right") - 1, 0, len(source) - 1)
    return out * np.where(np.einsum("ij,ij->i", out, quat[k]) < 0.0, -1.0, 1.0)[:, None]


def _first_at_or_after(grid: np.ndarray, time: float) -> int:
    """Index of the first grid time ≥ ``time`` (the last one when none is)."""
    return int(min(np.searchsorted(grid, time - _TIME_EPS, side="left"), len(grid) - 1))


def _retime(demo: Demonstration, source: np.ndarray, grid: np.ndarray, fps: float) -> Demonstration:
    """``demo`` with frame ``k`` at time ``source[k]``, resampled at the times ``grid``."""
    return demo.with_updates(
        keypoints=_lerp(source, demo.keypoints, grid),
        object_pos=_lerp(source, demo.object_pos, grid),
        object_quat=_slerp(source, demo.object_quat, grid),
        fps=fps,
        contact_frame=_first_at_or_after(grid, source[demo.contact_frame]),
        lift_frame=_first_at_or_after(grid, source[demo.lift_frame]),
    )


def resample(demo: Demonstration, rate_hz: float) -> Demonstration:
    """``demo`` resampled on the uniform grid ``s_j = j / rate_hz``, ``j = 0 … ⌊D·rate_hz⌋``.

    ``D`` is the duration ``(T − 1)/fps``. The first frame is kept; the last one too when ``D``
    is a multiple of ``1/rate_hz`` (a remainder shorter than one new period is dropped). E.g.
    30 fps → 10 Hz keeps every third frame (``T = 3m + 1`` frames become ``m + 1``).

    Raises:
        ValueError: ``rate_hz`` is not positive.
    """
    if rate_hz <= 0.0:
        raise ValueError(f"rate_hz must be positive, got {rate_hz}")
    source = np.arange(demo.num_frames) / demo.fps
    count = int(np.floor(demo.duration * rate_hz + _TIME_EPS)) + 1
    return _retime(demo, source, np.arange(count) / rate_hz, rate_hz)


def stretch_to_velocity_limits(
    q: np.ndarray, dt: float, v_max: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Slows the steps of a joint trajectory that exceed the velocity limits, then resamples it.

    Step ``k`` (frame ``k`` → ``k+1``, nominally ``dt`` long) gets the duration
    ``τ_k = dt · r_k`` with ``r_k = max(1, max_i |q_{k+1,i} − q_{k,i}| / (v_max_i dt))``, so
    frame ``k`` moves to ``t_k = dt Σ_{m<k} r_m``. The piecewise-linear path through
    ``(t_k, q_k)`` has every joint's speed at most ``v_max_i``, hence sampling it on the grid
    ``s_j = j·dt``, ``j = 0 … ⌈t_{T−1}/dt⌉`` (the end held past ``t_{T−1}``), gives steps
    ``|q_new[j+1] − q_new[j]| ≤ v_max·dt`` exactly (up to rounding). A trajectory within the
    limits is returned unchanged.

    Args:
        q: (T, n) joint trajectory sampled every ``dt``.
        dt: Control period (s).
        v_max: (n,) positive joint speed limits (units of ``q`` per second).

    Returns:
        ``(q_new, times)``: (T', n) trajectory on the grid and (T,) the new time stamps ``t_k``
        of the original frames (for :func:`warp_demonstration`).

    Raises:
        ValueError: shapes do not match, or ``dt`` or a limit is not positive.
    """
    q = np.asarray(q, dtype=float)
    v_max = np.asarray(v_max, dtype=float)
    if q.ndim != 2 or v_max.shape != (q.shape[1],) or len(q) == 0:
        raise ValueError(
            f"need q (T, n) with T ≥ 1 and v_max (n,); got {q.shape} and {v_max.shape}"
        )
    if dt <= 0.0 or np.any(v_max <= 0.0):
        raise ValueError(f"dt and v_max must be positive; got dt={dt}, v_max={v_max}")
    ratios = np.max(np.abs(np.diff(q, axis=0)) / (v_max * dt), axis=1, initial=0.0)
    steps = np.concatenate([[0.0], np.cumsum(np.maximum(ratios, 1.0))])
    grid = np.arange(int(np.ceil(steps[-1] - _TIME_EPS)) + 1, dtype=float)
    return _lerp(steps, q, grid), steps * dt


def warp_demonstration(demo: Demonstration, times: np.ndarray, dt: float) -> Demonstration:
    """``demo`` with frame ``k`` moved to ``times[k]``, resampled on the grid ``s_j = times[0] + j·dt``.

    ``j = 0 … ⌈(times[−1] − times[0])/dt⌉``, the same grid as :func:`stretch_to_velocity_limits`
    when ``times`` come from it (for a demonstration sampled at that trajectory's rate), so the
    warped demonstration stays frame-aligned with ``q_new``. The new frame rate is ``1/dt``.

    Raises:
        ValueError: ``times`` is not (T,) and strictly increasing, or ``dt`` is not positive.
    """
    times = np.asarray(times, dtype=float)
    if times.shape != (demo.num_frames,) or np.any(np.diff(times) <= 0.0):
        raise ValueError(
            f"{demo.demo_id}: times must be ({demo.num_frames},) and strictly increasing, "
            f"got shape {times.shape}"
        )
    if dt <= 0.0:
        raise ValueError(f"dt must be positive, got {dt}")
    count = int(np.ceil((times[-1] - times[0]) / dt - _TIME_EPS)) + 1
    return _retime(demo, times, times[0] + np.arange(count) * dt, 1.0 / dt)
