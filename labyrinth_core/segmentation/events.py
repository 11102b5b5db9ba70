"""Critical events: when the ball starts and stops touching walls, and corners.

Contact is inferred the way the paper describes, from what an observer sees: geometry (the
ball is within its radius, plus a tolerance, of a wall) combined with violations of the
rolling model (the ball does not accelerate in the direction the tilt pushes it, towards the
wall; its velocity changes suddenly, away from the wall). The simulator's contact reports
are never used here. Tolerances grow with the position noise measured in the data, so the
same code works on clean simulator output and on camera-like noisy tracks.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from .noise import control_dt, estimate_noise, run_bounds, smooth_track, smoothing_window
from .walls import WallSet

G57 = 5.0 / 7.0  # a solid ball rolling without slipping accelerates at (5/7) g sin(tilt)


class DetectorConfig(BaseModel):
    """Thresholds of the contact detector (SI units)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    gap_tol: float = Field(3e-4, gt=0, description="m: how close counts as touching, on clean data")
    gap_noise_sigmas: float = Field(4.0, ge=0, description="extra tolerance, in smoothed-noise sigmas")
    normal_speed_tol: float = Field(0.02, gt=0, description="m/s: a touching ball hardly moves across the wall")
    release_accel: float = Field(
        0.05, ge=0, description="m/s²: tilt pulling the ball off harder than this ends contact"
    )
    press_accel: float = Field(0.03, ge=0, description="m/s²: a tilt pushing into a wall harder than this is a push")
    rest_speed: float = Field(0.01, ge=0, description="m/s: a ball slower than this is at rest")
    persist_seconds: float = Field(
        0.1, ge=0, description="s at a wall, not moving across it, that count as touching it"
    )
    impact_dv: float = Field(0.03, gt=0, description="m/s: a velocity jump away from a wall this big is an impact")
    max_hole_steps: int = Field(2, ge=0, description="losses of contact this short (steps) are always bridged")
    hover_seconds: float = Field(0.25, ge=0, description="s: longer losses are bridged if the ball stays close ...")
    hover_gap: float = Field(7e-4, ge=0, description="m: ... within this (plus the contact tolerance) of the wall")
    min_contact_steps: int = Field(2, ge=1, description="shorter contacts without an impact are dropped")
    end_reach: float = Field(
        0.006, ge=0, description="m: contact lost this close to a wall's end (along it) was lost off that end"
    )
    corner_angle_deg: float = Field(
        45.0, gt=0, lt=180, description="two walls whose normals differ this much form a corner"
    )
    gravity: float = Field(9.81, gt=0)


@dataclass(frozen=True)
class Track:
    """An observed game, ready for detection: the raw arrays plus smoothed position/velocity."""

    time: np.ndarray
    command: np.ndarray
    tilt: np.ndarray
    position: np.ndarray  # as observed
    velocity: np.ndarray  # as observed
    events: np.ndarray
    dt: float
    noise: float  # estimated position noise σ (m)
    window: int  # smoothing window used (1 = none)
    pos: np.ndarray  # smoothed position
    vel: np.ndarray  # smoothed velocity (the observed one when no smoothing is needed)
    tilt_accel: np.ndarray  # (N, 2) what the rolling model says a free ball accelerates at
    runs: list[tuple[int, int]]

    @property
    def steps(self) -> int:
        return len(self.time)

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray], gravity: float = 9.81) -> Track:
        time = np.asarray(arrays["time"], dtype=float)
        pos = np.asarray(arrays["position"], dtype=float)
        vel = np.asarray(arrays["velocity"], dtype=float)
        tilt = np.asarray(arrays["tilt"], dtype=float)
        events = np.asarray(arrays["events"]).astype(np.uint8)
        dt = control_dt(time)
        noise = estimate_noise(pos, events)
        window = smoothing_window(noise, dt)
        if window > 1:
            spos, svel = smooth_track(pos, events, dt, window)
        else:
            spos, svel = pos, vel
        accel = G57 * gravity * np.sin(tilt)
        return cls(
            time,
            np.asarray(arrays["command"], dtype=float),
            tilt,
            pos,
            vel,
            events,
            dt,
            noise,
            window,
            spos,
            svel,
            accel,
            run_bounds(events),
        )

    def smoothed_noise(self) -> tuple[float, float]:
        """σ of the smoothed position (m) and velocity (m/s) left by the quadratic fit."""
        if self.window <= 1:
            return self.noise, self.noise * np.sqrt(0.5) / self.dt
        m = self.window // 2
        i = np.arange(-m, m + 1, dtype=float)
        # Savitzky-Golay (quadratic) centre value and slope variances for white noise.
        s2, s4, n = (i**2).sum(), (i**4).sum(), len(i)
        c0 = (s4 - s2 * i**2) / (n * s4 - s2**2)
        return self.noise * float(np.sqrt((c0**2).sum())), self.noise / (self.dt * float(np.sqrt(s2)))


@dataclass(frozen=True)
class ContactInterval:
    """The ball touching one wall during steps [start, end)."""

    wall: int
    start: int
    end: int
    normal: tuple[float, float]  # mean unit normal from the wall towards the ball
    impact: bool  # it began with a sudden velocity change (the ball hit the wall)
    t_start: float  # where along the wall (0 = end a, 1 = end b) it began and ended
    t_end: float
    slide: float  # m travelled along the wall while touching it
    exit: Literal["free_end", "side", "break", "game_end"]  # how the contact ended

    @property
    def steps(self) -> int:
        return self.end - self.start


EventKind = Literal["contact_start", "contact_end", "corner_start", "corner_end", "impact", "break"]


@dataclass(frozen=True)
class CriticalEvent:
    step: int
    kind: EventKind
    walls: tuple[int, ...] = ()


@dataclass(frozen=True)
class Contacts:
    """Everything the detector found in one game."""

    mask: np.ndarray  # (N, M) bool: the ball touches wall j after step k
    intervals: list[ContactInterval]
    corner: np.ndarray  # (N,) bool: touching two walls that form a corner
    impacts: list[tuple[int, int]]  # (step, wall)
    events: list[CriticalEvent]
    normals: np.ndarray  # (N, M, 2) wall-to-ball normals, from the smoothed track
    t: np.ndarray  # (N, M) projection parameter along each wall
    gap: np.ndarray  # (N, M) ball-to-wall gap (m), from the smoothed track
    tolerance: float = 3e-4  # m: the gap under which the ball may be touching

    @property
    def any(self) -> np.ndarray:
        return self.mask.any(axis=1)

    def expand(self, cols: np.ndarray, m: int) -> Contacts:
        """These contacts, found on walls `cols` only, in terms of all `m` walls (the others are far)."""
        n = len(self.mask)
        idx = [int(c) for c in cols]

        def full(a: np.ndarray, fill: float | bool) -> np.ndarray:
            out = np.full((n, m) + a.shape[2:], fill, dtype=a.dtype)
            out[:, idx] = a
            return out

        def walls_of(ws: tuple[int, ...]) -> tuple[int, ...]:
            return tuple(idx[j] for j in ws)

        return Contacts(
            full(self.mask, False),
            [replace(c, wall=idx[c.wall]) for c in self.intervals],
            self.corner,
            [(s, idx[j]) for s, j in self.impacts],
            [replace(e, walls=walls_of(e.walls)) for e in self.events],
            full(self.normals, 0.0),
            full(self.t, 0.0),
            full(self.gap, np.inf),
            self.tolerance,
        )


def true_runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """Half-open runs of True in a 1-D bool array."""
    f = np.concatenate([[False], flags.astype(bool), [False]])
    d = np.diff(f.astype(np.int8))
    return list(zip(np.flatnonzero(d == 1).tolist(), np.flatnonzero(d == -1).tolist()))


def _central_difference(x: np.ndarray, dt: float, h: int, runs: list[tuple[int, int]]) -> np.ndarray:
    """Derivative of x by differences h steps either side, inside each run (one-sided at its ends)."""
    out = np.zeros_like(x)
    for a, b in runs:
        if b - a < 2:
            continue
        k = np.arange(a, b)
        lo, hi = np.maximum(k - h, a), np.minimum(k + h, b - 1)
        out[a:b] = (x[hi] - x[lo]) / ((hi - lo) * dt)[:, None]
    return out


def _long_runs(flags: np.ndarray, min_len: int, runs: list[tuple[int, int]]) -> np.ndarray:
    """(N, M) flags kept only where they are part of a run of at least `min_len` steps."""
    if min_len <= 1:
        return flags.copy()
    out = np.zeros_like(flags)
    for j in np.flatnonzero(flags.any(axis=0)):
        for a, b in runs:
            for s, e in true_runs(flags[a:b, j]):
                if e - s >= min_len:
                    out[a + s : a + e, j] = True
    return out


def _close_holes(
    mask: np.ndarray,
    max_hole: int,
    runs: list[tuple[int, int]],
    gap: np.ndarray | None = None,
    hover_steps: int = 0,
    hover_gap: float = 0.0,
) -> np.ndarray:
    """Bridge losses of contact inside each run: any of at most `max_hole` steps, and those of at
    most `hover_steps` during which the ball stays within `hover_gap` of the wall (it bounces
    on the wall it is pressed against, a fraction of a millimetre high)."""
    out = mask.copy()
    for j in np.flatnonzero(mask.any(axis=0)):
        col = out[:, j]
        for a, b in runs:
            on = true_runs(col[a:b])
            for (s0, e0), (s1, _) in zip(on[:-1], on[1:]):
                x, y = a + e0, a + s1
                if y - x <= max_hole or (
                    gap is not None and y - x <= hover_steps and float(gap[x:y, j].max()) < hover_gap
                ):
                    col[x:y] = True
    return out


# Walls the ball never comes this close to cannot matter to any test here (all are a few mm);
# leaving them out of the per-step work makes detection several times faster.
NEAR_WALL = 0.02


def detect_contacts(track: Track, walls: WallSet, config: DetectorConfig | None = None) -> Contacts:
    """Wall contacts, corners, impacts and critical events of one observed game."""
    cfg = config or DetectorConfig()
    near_any = (
        walls.gaps(track.pos).min(axis=0) < NEAR_WALL + 4.0 * track.noise if track.steps else np.zeros(len(walls), bool)
    )
    cols = np.flatnonzero(near_any)
    return _detect(track, walls.subset(cols), cfg).expand(cols, len(walls))


def _detect(track: Track, walls: WallSet, cfg: DetectorConfig) -> Contacts:
    n, m = track.steps, len(walls)
    sig_p, sig_v = track.smoothed_noise()
    gap_tol = cfg.gap_tol + cfg.gap_noise_sigmas * sig_p
    v_tol = cfg.normal_speed_tol + 4.0 * sig_v
    t, gap, normal = walls.measure(track.pos)
    v_n = _dot(track.vel, normal)
    g_n = _dot(track.tilt_accel, normal)
    near = gap < gap_tol

    h = max(1, track.window // 2)
    # At a wall the ball hardly moves across it, and the tilt does not pull it off.
    steady = near & (np.abs(v_n) < v_tol) & (g_n < cfg.release_accel)
    # Rolling-model violation 1: the tilt pushes the ball into the wall but it does not
    # accelerate that way (the wall pushes back). A ball passing close to a wall's end obeys
    # the model and is not in contact, although for a step or two it is as close.
    sig_a = sig_v * np.sqrt(2.0) / (2 * h * track.dt) if track.window > 1 else 0.0
    a_n = _dot(_central_difference(track.vel, track.dt, h, track.runs), normal)
    pushed = g_n < -(cfg.press_accel + 2.0 * sig_a)
    violated = pushed & (a_n - g_n > np.maximum(cfg.press_accel + 4.0 * sig_a, 0.5 * -g_n))
    # A ball at rest against a wall, or rolling along one for a while, touches it too (with no
    # push there is nothing to violate, and nothing to tell touching from almost touching).
    v_rest = cfg.rest_speed + 4.0 * sig_v
    resting = (np.hypot(track.vel[:, 0], track.vel[:, 1]) < v_rest)[:, None]
    persist = _long_runs(steady, int(round(cfg.persist_seconds / track.dt)), track.runs)
    stuck = steady & (violated | resting | persist)

    # Rolling-model violation 2: a velocity jump away from a wall the ball is at (an impact).
    impact = np.zeros((n, m), dtype=bool)
    impacts: list[tuple[int, int]] = []
    dv_min = cfg.impact_dv + 5.0 * sig_v * np.sqrt(2.0)
    raw_tol = cfg.gap_tol + 3.0 * track.noise
    for a, b in track.runs:
        if b - a < 2 * h + 1:
            continue
        k = np.arange(a + h, b - h)
        v0 = _dot(track.vel[k - h], normal[k])
        v1 = _dot(track.vel[k + h], normal[k])
        # The change of velocity away from each wall, less what a tilt pulling the ball off it
        # explains. (A tilt pressing it in would have made the change negative.)
        jump = v1 - v0 - np.maximum(g_n[k], 0.0) * (2 * h * track.dt)
        cand = (jump > dv_min) & (v0 < -0.5 * dv_min)
        if not cand.any():
            continue
        if track.window > 1:  # the smoothed track rounds an impact off: also look at the raw one
            ci, cj = np.nonzero(cand)
            raw_gap = walls.gaps(track.position[k[ci]])[np.arange(len(ci)), cj]
            cand[ci, cj] = np.minimum(raw_gap, gap[k[ci], cj]) < raw_tol
        else:
            cand &= gap[k] < gap_tol
        if not cand.any():
            continue
        # Keep the strongest jump within ±h steps (the smoothed jump is spread over the window).
        score = np.where(cand, jump, -np.inf)
        pad = np.full((h, m), -np.inf)
        padded = np.vstack([pad, score, pad])
        local = np.max(np.stack([padded[i : i + len(k)] for i in range(2 * h + 1)]), axis=0)
        for i, j in zip(*np.nonzero(cand & (score >= local))):
            step = int(k[i])
            impacts.append((step, int(j)))
            # The jump happened between rows step - h and step + h: mark where the ball was at the wall.
            lo, hi = max(a, step - h + 1), min(b, step + h)
            at = np.arange(lo, hi)
            at = at[gap[at, j] < raw_tol] if track.window > 1 else at[gap[at, j] < gap_tol]
            impact[at if len(at) else [step], j] = True
    mask = stuck | impact
    hover = int(round(cfg.hover_seconds / track.dt))
    mask = _close_holes(mask, max(cfg.max_hole_steps, h), track.runs, gap, hover, cfg.hover_gap + gap_tol)

    # Drop brief proximity without an impact (noise, grazing past a wall's end).
    intervals: list[ContactInterval] = []
    impact_steps: dict[int, list[int]] = {}
    for s, j in impacts:
        impact_steps.setdefault(j, []).append(s)
    break_steps = {b - 1 for a, b in track.runs[:-1]}
    for j in np.flatnonzero(mask.any(axis=0)):
        for a, b in track.runs:
            for s, e in true_runs(mask[a:b, j]):
                s, e = s + a, e + a
                hit = any(s - 1 <= x < e + 1 for x in impact_steps.get(int(j), ()))
                if e - s < cfg.min_contact_steps and not hit:
                    mask[s:e, j] = False
                    continue
                intervals.append(_interval(int(j), s, e, hit, track, walls, normal, t, break_steps, cfg.end_reach))
    intervals.sort(key=lambda c: (c.start, c.wall))
    corner = _corner_mask(mask, normal, cfg.corner_angle_deg)
    return Contacts(
        mask,
        intervals,
        corner,
        sorted(impacts),
        _critical_events(mask, corner, impacts, track),
        normal,
        t,
        gap,
        gap_tol,
    )


def _interval(
    j: int,
    s: int,
    e: int,
    hit: bool,
    track: Track,
    walls: WallSet,
    normal: np.ndarray,
    t: np.ndarray,
    break_steps: set[int],
    end_reach: float,
) -> ContactInterval:
    nrm = normal[s:e, j].mean(axis=0)
    nrm = nrm / max(float(np.linalg.norm(nrm)), 1e-12)
    along = track.pos[s:e] @ walls.direction(j)
    slide = float(along.max() - along.min()) if e > s else 0.0
    t_end = float(t[e - 1, j])
    if e - 1 in break_steps:
        exit_ = "break"
    elif e >= track.steps:
        exit_ = "game_end"
    elif walls.at_end(j, track.pos[e - 1], end_reach):
        exit_ = "free_end"  # had another wall blocked that end, the ball would touch it now
    else:
        exit_ = "side"
    return ContactInterval(j, s, e, (float(nrm[0]), float(nrm[1])), hit, float(t[s, j]), t_end, slide, exit_)


def _dot(vec: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """(N, 2) · (N, M, 2) -> (N, M); plain products beat einsum for a last axis of 2."""
    return vec[:, None, 0] * normal[..., 0] + vec[:, None, 1] * normal[..., 1]


def _corner_mask(mask: np.ndarray, normal: np.ndarray, angle_deg: float) -> np.ndarray:
    """Steps where the ball touches two walls whose normals differ by more than `angle_deg`."""
    corner = np.zeros(len(mask), dtype=bool)
    multi = np.flatnonzero(mask.sum(axis=1) >= 2)
    if len(multi) == 0:
        return corner
    top = np.argsort(~mask[multi], axis=1, kind="stable")[:, :3]  # up to three touched walls per step
    on = np.take_along_axis(mask[multi], top, axis=1)
    nrm = normal[multi[:, None], top]  # (K, 3, 2)
    cos_max = np.cos(np.radians(angle_deg))
    found = np.zeros(len(multi), dtype=bool)
    for i, j in ((0, 1), (0, 2), (1, 2)):
        if j >= top.shape[1]:  # fewer than three walls near the ball in this game
            continue
        cos = (nrm[:, i] * nrm[:, j]).sum(axis=1)
        found |= on[:, i] & on[:, j] & (cos < cos_max)
    corner[multi] = found
    return corner


def _critical_events(
    mask: np.ndarray, corner: np.ndarray, impacts: list[tuple[int, int]], track: Track
) -> list[CriticalEvent]:
    """Contact and corner starts and ends, impacts and breaks, in time order.

    A start at step k means the ball touches from row k on; an end at step k means row k is the
    first without the contact.
    """
    out: list[CriticalEvent] = []
    padded = np.vstack([np.zeros((1, mask.shape[1]), bool), mask])
    change = np.flatnonzero(np.any(padded[1:] != padded[:-1], axis=1))
    for k in change.tolist():
        started = tuple(int(j) for j in np.flatnonzero(padded[k + 1] & ~padded[k]))
        ended = tuple(int(j) for j in np.flatnonzero(~padded[k + 1] & padded[k]))
        if ended:
            out.append(CriticalEvent(k, "contact_end", ended))
        if started:
            out.append(CriticalEvent(k, "contact_start", started))
    for s, e in true_runs(corner):
        out.append(CriticalEvent(s, "corner_start", tuple(int(j) for j in np.flatnonzero(mask[s]))))
        out.append(CriticalEvent(e, "corner_end", tuple(int(j) for j in np.flatnonzero(mask[e - 1]))))
    for s, j in impacts:
        out.append(CriticalEvent(s, "impact", (j,)))
    for a, _ in track.runs[1:]:
        out.append(CriticalEvent(a, "break"))
    order = {"contact_end": 0, "corner_end": 1, "break": 2, "contact_start": 3, "impact": 4, "corner_start": 5}
    out.sort(key=lambda e: (e.step, order[e.kind]))
    return out
