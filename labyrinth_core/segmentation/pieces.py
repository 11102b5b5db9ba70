"""The event sequence of a game, compressed: free flight, rides along a wall, stays in corners.

Consecutive steps with the same contact situation form one piece. A ride is contact with one
wall (or a chain of parallel walls facing the same way, which a ball rolls across as if they
were one); a corner stay is contact with two walls that form a corner. Breaks (hole falls and
resets) end every piece. The recognizers search this sequence.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from .events import Contacts, Track, true_runs
from .walls import WallSet

PieceKind = Literal["free", "ride", "corner"]
# How a ride ends: into a corner, off a free end of its wall, off its side, into another wall
# (no corner), at a hole fall or reset, or with the game.
RideExit = Literal["corner", "free_end", "side", "wall", "break", "game_end"]


@dataclass(frozen=True)
class Piece:
    kind: PieceKind
    start: int
    end: int  # exclusive
    walls: tuple[int, ...] = ()  # ride: the wall(s) ridden, in order; corner: the walls forming it
    normals: tuple[tuple[float, float], ...] = ()  # per wall, mean unit normal from wall to ball
    exit: RideExit | Literal[""] = ""
    slide: float = 0.0  # m travelled along the wall (rides)
    ends_run: bool = False  # the piece ends where the ball was moved (break) or the game ends

    @property
    def steps(self) -> int:
        return self.end - self.start


def _cross(u: np.ndarray, v: np.ndarray) -> float:
    return float(u[0] * v[1] - u[1] * v[0])


def _mean_normal(normals: np.ndarray) -> tuple[float, float]:
    n = normals.mean(axis=0)
    n = n / max(float(np.linalg.norm(n)), 1e-12)
    return (round(float(n[0]), 6), round(float(n[1]), 6))


def build_pieces(
    track: Track,
    contacts: Contacts,
    walls: WallSet,
    corner_bridge: int = 3,
    end_reach: float = 0.006,
    corner_radius: float = 0.008,
    corner_gap: float = 0.0035,
    settle_speed: float = 0.03,
    bounce_seconds: float = 0.5,
    bounce_gap: float = 0.006,
) -> list[Piece]:
    """The pieces of a game, in time order.

    `end_reach`: a ride that loses its wall within this distance (m, along the wall) of a free end
    has rolled off that end. `corner_radius`: after reaching a corner, the ball is still in it
    while it stays this close to where it arrived, touching one of the corner's walls.
    `corner_gap`, `settle_speed`: see `corner_stays`. `bounce_seconds`, `bounce_gap`: see
    `_merge_bounces`.
    """
    mask, normal = contacts.mask, contacts.normals
    any_c = mask.any(axis=1)
    corner, pair = corner_stays(track, contacts, corner_gap, settle_speed, corner_bridge)
    pieces: list[Piece] = []
    n = track.steps
    for a, b in track.runs:
        label = np.where(corner[a:b], 2, np.where(any_c[a:b], 1, 0))
        cuts = np.flatnonzero(np.diff(label)) + 1
        edges = [0, *cuts.tolist(), b - a]
        run_pieces: list[Piece] = []
        for s, e in zip(edges[:-1], edges[1:]):
            s, e = s + a, e + a
            kind = int(label[s - a])
            if kind == 0:
                run_pieces.append(Piece("free", s, e))
            elif kind == 2:
                pairs, counts = np.unique(pair[s:e], axis=0, return_counts=True)
                js = [int(j) for j in pairs[int(np.argmax(counts))]]
                nrm = tuple(
                    _mean_normal(normal[s:e, j][mask[s:e, j]] if mask[s:e, j].any() else normal[s:e, j]) for j in js
                )
                run_pieces.append(Piece("corner", s, e, tuple(js), nrm))
            else:
                run_pieces.extend(_rides(s, e, track, contacts, walls))
        # Exits: what follows each ride.
        for i, p in enumerate(run_pieces):
            last = i == len(run_pieces) - 1
            if last:
                p = _replace(p, ends_run=True)
            if p.kind == "ride":
                if last:
                    exit_ = "game_end" if b >= n else "break"
                else:
                    nxt = run_pieces[i + 1]
                    if nxt.kind == "corner":
                        exit_ = "corner"
                    elif nxt.kind == "ride":
                        exit_ = "wall"
                    else:
                        # Lost near an end: off that end (a blocked end would leave the ball touching
                        # the wall that blocks it, and the ride would end in a corner or on that wall).
                        exit_ = "free_end" if walls.at_end(p.walls[-1], track.pos[p.end - 1], end_reach) else "side"
                p = _replace(p, exit=exit_)
            pieces.append(p)
    pieces = _merge_bounces(pieces, track, contacts, walls, int(round(bounce_seconds / track.dt)), bounce_gap)
    return _extend_corners(pieces, track, contacts, walls, corner_radius)


def corner_stays(
    track: Track, contacts: Contacts, corner_gap: float, settle_speed: float, bridge: int
) -> tuple[np.ndarray, np.ndarray]:
    """Steps the ball spends in a corner, and the corner's two walls at each step.

    A corner zone is where the ball is within `corner_gap` (plus the contact tolerance) of two
    walls that form a corner. A stay in it counts when the ball touches one of the two walls
    and either touches both at once or settles (slower than `settle_speed`): a ball that bounces
    about in a corner is in it, one that rolls past the end of a wall near another is not.
    """
    n = track.steps
    gap, normal = contacts.gap, contacts.normals
    k = min(3, gap.shape[1])
    order = np.argsort(gap, axis=1)[:, :k]
    rows = np.arange(n)[:, None]
    g = gap[rows, order]
    nrm = normal[rows, order]
    close = g < corner_gap + contacts.tolerance
    zone = np.zeros(n, dtype=bool)
    pair = np.full((n, 2), -1, dtype=np.int64)
    cos_max = np.cos(np.radians(45.0))
    for i, j in ((0, 1), (0, 2), (1, 2)):
        if j >= k:
            continue
        ok = close[:, i] & close[:, j] & ((nrm[:, i] * nrm[:, j]).sum(axis=1) < cos_max) & ~zone
        pair[ok] = np.sort(np.stack([order[ok, i], order[ok, j]], axis=1), axis=1)
        zone |= ok
    runs = []
    for a, b in track.runs:
        for s, e in true_runs(zone[a:b]):
            if runs and runs[-1][1] + bridge >= a + s and runs[-1][1] > a:
                runs[-1] = (runs[-1][0], a + e)
            else:
                runs.append((a + s, a + e))
    stay = np.zeros(n, dtype=bool)
    speed = np.hypot(track.vel[:, 0], track.vel[:, 1])
    for s, e in runs:
        zp = pair[s:e][pair[s:e, 0] >= 0]
        ps, counts = np.unique(zp, axis=0, return_counts=True)
        js = list(ps[int(np.argmax(counts))])
        touches = contacts.mask[s:e][:, js].any()
        if touches and (contacts.corner[s:e].any() or speed[s:e].min() < settle_speed):
            stay[s:e] = True
            fill = pair[s:e, 0] < 0
            pair[s:e][fill] = js
    return stay, pair


def _merge_bounces(
    pieces: list[Piece], track: Track, contacts: Contacts, walls: WallSet, max_steps: int, max_gap: float
) -> list[Piece]:
    """A ball that bounces off a wall while the tilt keeps pushing it back, and returns to the same
    wall within `max_steps` and `max_gap`, was never manoeuvred off it: one ride, not three pieces."""
    out: list[Piece] = []
    i = 0
    while i < len(pieces):
        p = pieces[i]
        while (
            p.kind == "ride"
            and not p.ends_run
            and i + 2 < len(pieces)
            and pieces[i + 1].kind == "free"
            and not pieces[i + 1].ends_run
            and pieces[i + 2].kind == "ride"
        ):
            f, q = pieces[i + 1], pieces[i + 2]
            j = p.walls[-1]
            same = q.walls[0] in p.walls or (
                abs(_cross(walls.direction(j), walls.direction(q.walls[0]))) < 0.2
                and float(np.dot(p.normals[-1], q.normals[0])) > 0.9
            )
            if not same or f.steps > max_steps:
                break
            g_n = track.tilt_accel[f.start : f.end] @ np.asarray(p.normals[-1])
            if float(g_n.mean()) >= 0.0 or float(contacts.gap[f.start : f.end, j].max()) > max_gap:
                break
            ws = list(p.walls) + [w for w in q.walls if w not in p.walls]
            ns = list(p.normals) + [n for w, n in zip(q.walls, q.normals) if w not in p.walls]
            along = track.pos[p.start : q.end] @ walls.direction(p.walls[0])
            p = Piece(
                "ride", p.start, q.end, tuple(ws), tuple(ns), q.exit, float(along.max() - along.min()), q.ends_run
            )
            i += 2
        out.append(p)
        i += 1
    return out


def _extend_corners(
    pieces: list[Piece], track: Track, contacts: Contacts, walls: WallSet, radius: float
) -> list[Piece]:
    """A ball that bounces a little way out of a corner along one of its walls is still in it."""
    out: list[Piece] = []
    i = 0
    while i < len(pieces):
        p = pieces[i]
        nxt = pieces[i + 1] if i + 1 < len(pieces) else None
        if p.kind == "corner" and nxt is not None and not p.ends_run and nxt.kind == "ride" and nxt.walls[0] in p.walls:
            target = track.pos[p.start]
            d = np.hypot(*(track.pos[nxt.start : nxt.end] - target).T)
            away = np.flatnonzero(d > radius)
            k = nxt.start + (int(away[0]) if len(away) else nxt.steps)
            if k > nxt.start:
                if k >= nxt.end:  # the whole ride stays in the corner
                    out.append(_replace(p, end=nxt.end, ends_run=nxt.ends_run))
                    i += 2
                    continue
                out.append(_replace(p, end=k))
                along = track.pos[k : nxt.end] @ walls.direction(nxt.walls[0])
                pieces[i + 1] = _replace(nxt, start=k, slide=float(along.max() - along.min()))
                i += 1
                continue
        out.append(p)
        i += 1
    return out


def _replace(p: Piece, **kw) -> Piece:
    return replace(p, **kw)


def _rides(s: int, e: int, track: Track, contacts: Contacts, walls: WallSet) -> list[Piece]:
    """Split a stretch of single-wall contact into rides: one per wall, except that a hand-over
    to a parallel wall facing the same way continues the same ride."""
    mask, gap, normal = contacts.mask[s:e], contacts.gap[s:e], contacts.normals[s:e]
    primary = np.where(mask, gap, np.inf).argmin(axis=1)
    cuts = np.flatnonzero(np.diff(primary)) + 1
    edges = [0, *cuts.tolist(), e - s]
    groups: list[list[tuple[int, int, int]]] = []  # (wall, start, end) chains
    for x, y in zip(edges[:-1], edges[1:]):
        j = int(primary[x])
        if groups:
            pj, _, _ = groups[-1][-1]
            n0 = normal[x - 1, pj]
            n1 = normal[x, j]
            parallel = abs(_cross(walls.direction(pj), walls.direction(j))) < 0.2
            if pj == j or (parallel and float(n0 @ n1) > 0.9):
                groups[-1].append((j, x, y))
                continue
        groups.append([(j, x, y)])
    out = []
    for chain in groups:
        x0, x1 = chain[0][1], chain[-1][2]
        ws: list[int] = []
        for j, _, _ in chain:
            if j not in ws:
                ws.append(j)
        d = walls.direction(ws[0])
        along = track.pos[s + x0 : s + x1] @ d
        slide = float(along.max() - along.min())
        nrm = []
        for j in ws:
            sel = mask[x0:x1, j]
            nrm.append(_mean_normal(normal[x0:x1, j][sel] if sel.any() else normal[x0:x1, j]))
        out.append(Piece("ride", s + x0, s + x1, tuple(ws), tuple(nrm), slide=slide))
    return out
