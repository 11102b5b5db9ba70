"""What a camera sees: noisy ball positions, velocities estimated from them, and smoothing.

`observe_with_noise` is the measurement model used to test the segmenter's robustness: each
position coordinate gets independent Gaussian noise, and the velocity is re-estimated from the
noisy positions by central differences (as a tracker would), never taken from the simulator.
`estimate_noise` and `smooth_track` are what the segmenter itself uses: it measures the noise
in what it is given and smooths only as much as that noise requires.
"""

from __future__ import annotations

import numpy as np

from ..sim.game import Event

BREAK_EVENTS = int(Event.HOLE | Event.RESET)


def run_bounds(events: np.ndarray) -> list[tuple[int, int]]:
    """Half-open step ranges [a, b) in which the ball moves continuously.

    After a HOLE or RESET at row k the ball was teleported, so row k + 1 starts a new run.
    """
    n = len(events)
    cuts = np.flatnonzero((np.asarray(events).astype(np.int64) & BREAK_EVENTS) != 0) + 1
    edges = [0, *[int(c) for c in cuts if 0 < c < n], n]
    return [(a, b) for a, b in zip(edges[:-1], edges[1:]) if b > a]


def finite_difference_velocity(position: np.ndarray, dt: float, events: np.ndarray) -> np.ndarray:
    """Velocity from positions: central differences inside each run, one-sided at its ends."""
    vel = np.zeros_like(position)
    for a, b in run_bounds(events):
        p = position[a:b]
        if len(p) >= 2:
            vel[a:b] = np.gradient(p, dt, axis=0)
    return vel


def observe_with_noise(
    arrays: dict[str, np.ndarray], noise_m: float, seed: int | None, dt: float | None = None
) -> dict[str, np.ndarray]:
    """A copy of a game's arrays as a camera would report them.

    Positions get N(0, noise_m²) per coordinate and step; velocities are re-estimated from the
    noisy positions. Commands, tilts, times and events are unchanged. `noise_m = 0` still
    replaces the velocities by finite differences, so the two cases differ only by the noise.
    """
    if not noise_m >= 0:
        raise ValueError(f"noise must be >= 0 m, got {noise_m}")
    rng = np.random.default_rng(seed)
    out = {k: np.array(v, copy=True) for k, v in arrays.items()}
    pos = out["position"] + rng.normal(0.0, noise_m, out["position"].shape) if noise_m > 0 else out["position"]
    dt = dt if dt is not None else control_dt(out["time"])
    out["position"] = pos
    out["velocity"] = finite_difference_velocity(pos, dt, out["events"])
    return out


def control_dt(time: np.ndarray) -> float:
    """The control period, from the recorded times (row k is at (k + 1) · dt)."""
    time = np.asarray(time, dtype=float)
    if len(time) >= 2:
        return float(np.median(np.diff(time)))
    return float(time[0]) if len(time) and time[0] > 0 else 1.0 / 60.0


def estimate_noise(position: np.ndarray, events: np.ndarray) -> float:
    """Standard deviation (m) of white position noise, from third differences.

    A third difference cancels any constant acceleration, so what remains is jerk (tiny, except
    at impacts) plus noise with variance 20 σ²; the median absolute value ignores the impacts.
    """
    parts = []
    for a, b in run_bounds(events):
        if b - a >= 8:
            parts.append(np.diff(position[a:b], n=3, axis=0).ravel())
    if not parts:
        return 0.0
    d3 = np.concatenate(parts)
    mad = float(np.median(np.abs(d3 - np.median(d3))))
    return 1.4826 * mad / np.sqrt(20.0)


def smoothing_window(noise_m: float, dt: float) -> int:
    """Savitzky-Golay window (odd, in steps) for a noise level: none for clean data."""
    if noise_m < 5e-5:
        return 1
    # About 0.18 s at 60 Hz for 0.5 mm: long enough to average the noise, short enough to keep
    # the turns of a rolling ball (it changes direction over ~0.2 s at full tilt).
    steps = int(round(0.18 / dt * min(1.0, 0.4 + noise_m / 0.0008)))
    return max(5, steps | 1)


def smooth_track(position: np.ndarray, events: np.ndarray, dt: float, window: int) -> tuple[np.ndarray, np.ndarray]:
    """Smoothed positions and their velocities (local quadratic fits inside each run)."""
    if window <= 1:
        return position.copy(), finite_difference_velocity(position, dt, events)
    from scipy.signal import savgol_filter  # lazy: scipy.signal takes ~1.7 s to import

    pos = position.copy()
    vel = np.zeros_like(position)
    for a, b in run_bounds(events):
        p = position[a:b]
        if len(p) >= window:
            pos[a:b] = savgol_filter(p, window, 2, axis=0, mode="interp")
            vel[a:b] = savgol_filter(p, window, 2, deriv=1, delta=dt, axis=0, mode="interp")
        elif len(p) >= 2:
            vel[a:b] = np.gradient(p, dt, axis=0)
    return pos, vel
