"""One recognizer per primitive: each searches the event sequence (the pieces) for its pattern.

The patterns, from the paper's definitions:
- Roll To Corner: a ride along a wall (sliding at least `min_slide`) that ends in a corner,
  i.e. it stops when it hits another wall. It ends when the ball arrives in the corner, or
  where a Corner primitive takes over.
- Corner: the ball is moved into a corner (its last `approach` metres before arriving, rolling
  free or along a wall) and the board is then almost levelled. It ends when the next manoeuvre
  begins: the board leaves the level band (or the ball leaves the corner). A Roll To Corner
  that ends in a Corner ends where the Corner's approach begins.
- Roll Off Wall: a ride that ends off a free end of its wall (one a ball can roll round).
  It ends when the ball is clear of the wall (`clear_gap`).
- Roll From Wall: the ball hits, or is on, a wall and is manoeuvred off it: a contact that
  ends off the wall's side (or a brief touch at a wall's end), or a departure from a corner
  into free space. It ends when the ball is clear of the wall.
- Guide: free flight, touching no wall, from one place to another (at least `min_guide_steps`
  long and `min_guide_travel` far).
A ride into the goal that ends the game counts whatever its slide (`_is_ride`). A primitive that
follows a corner starts when the corner lets the ball go (see `handover_step`). Each recognizer returns claims; the segmenter resolves overlaps by priority.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..sim.game import Event
from .events import Contacts, DetectorConfig, Track
from .pieces import Piece
from .primitives import PrimitiveType
from .walls import WallSet


class SegmenterConfig(BaseModel):
    """The primitive definitions' constants (SI units)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    min_slide: float = Field(0.012, gt=0, description="m along a wall that make a ride (about a ball diameter)")
    clear_gap: float = Field(0.003, ge=0, description="m from the wall at which a ball is clear of it")
    approach: float = Field(0.015, ge=0, description="m of free flight before a corner that belong to Corner")
    level_tilt: float = Field(0.02, gt=0, description="rad: the board counts as almost level below this tilt")
    # The teacher lets the ball settle in a corner and holds the board leaning it into the corner's walls
    # for a moment, sometimes by a little more than level_tilt. Under 'level' that hold opened the next
    # primitive at rest, and the action generator learned from it that a ball at rest in a corner gets no
    # push: on brio-medium one trial's Roll To Corner from rest held the board still into the 4 s timeout,
    # again and again, before and after practice. The paper's Corner is "moved into a corner and the board
    # is then almost leveled": the hold is part of it. Measured by `labyrinth experiment practice --demos 5
    # --trials 30 --practice-games 300 --q both --seed 0` (level -> into_walls; observation alone, tables,
    # LWPR, mean +- std over trials in s): brio-medium 23.4 +- 9.0 / 19.8 +- 2.2 / 20.1 +- 3.5 ->
    # 19.3 +- 1.7 / 19.3 +- 1.0 / 19.1 +- 0.8; brio-easy 23.4 +- 5.7 / 21.5 +- 1.0 / 21.4 +- 0.8 ->
    # 21.9 +- 2.0 / 21.7 +- 2.0 / 21.5 +- 1.2; rooms 19.3 / 18.5 / 18.6 -> 20.0 / 18.7 / 18.7;
    # switchback 20.3 / 20.4 / 21.1 -> 20.5 / 20.0 / 20.6.
    corner_hold: Literal["level", "into_walls"] = Field(
        "into_walls",
        description="when a Corner lets the ball go: when it last stops holding the ball in the "
        "corner ('into_walls': level, or leaning it into the corner's walls, tilting it off none of them by "
        "more than level_tilt), or when the board last leaves the level band ('level', the default until the hold "
        "was measured on four boards at full size)",
    )
    # The next primitive often starts with the ball striking a wall, and its first row's velocity is then the
    # rebound: the wall's doing, not the primitive's. The action generator takes the subgoal's velocity as
    # an input, and taught to reach a rebound it braked the ball short of the wall (a Guide on switchback
    # stopped it 2 mm above the wall it was sent to, swung it back up into the hole beside it). Measured by
    # `labyrinth experiment observe --demos 5 --trials 30 --test-games 10 --seed 0` (next_start -> arrival):
    # switchback 26.3 -> 20.3 s and 0.58 -> 0.08 falls a game, rooms 22.9 -> 19.3 s and 0.21 -> 0.06,
    # brio-medium 25.4 -> 23.4 s, brio-easy 27.5 -> 23.4 s; no board worse.
    subgoal_velocity: Literal["arrival", "next_start"] = Field(
        "arrival",
        description="the subgoal's velocity: the ball's as the primitive hands over ('arrival': its "
        "own last row, before a wall the next primitive starts against has changed it) or the next primitive's "
        "first row's ('next_start': after the wall's rebound); the subgoal's position and tilt are the next "
        "primitive's first row's either way",
    )
    min_guide_steps: int = Field(6, ge=1)
    min_guide_travel: float = Field(0.003, ge=0, description="m the ball must travel in a Guide")
    min_steps: int = Field(2, ge=1, description="shorter instances are left as gaps")
    corner_gap: float = Field(0.0035, ge=0, description="m: within this of two walls at an angle is in their corner")
    corner_radius: float = Field(0.008, ge=0, description="m: a ball this close to where it reached a corner is in it")
    settle_speed: float = Field(0.03, ge=0, description="m/s: a ball slower than this in a corner zone has settled")
    bounce_seconds: float = Field(
        0.5, ge=0, description="s: a bounce off a wall and back within this is not a primitive"
    )
    bounce_gap: float = Field(0.006, ge=0, description="m: ... if the ball stays within this of the wall")
    detector: DetectorConfig = Field(default_factory=DetectorConfig)


@dataclass(frozen=True)
class Claim:
    kind: PrimitiveType
    start: int
    end: int
    priority: int  # lower wins where claims overlap
    walls: tuple[int, ...] = ()
    normals: tuple[tuple[float, float], ...] = ()
    info: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Context:
    track: Track
    contacts: Contacts
    walls: WallSet
    pieces: list[Piece]
    config: SegmenterConfig

    @property
    def tilt_magnitude(self) -> np.ndarray:
        return np.hypot(self.track.tilt[:, 0], self.track.tilt[:, 1])


def _prev(ctx: Context, i: int) -> Piece | None:
    """The piece just before piece i, if the ball went straight from it into piece i."""
    if i > 0 and ctx.pieces[i - 1].end == ctx.pieces[i].start and not ctx.pieces[i - 1].ends_run:
        return ctx.pieces[i - 1]
    return None


def _next(ctx: Context, i: int) -> Piece | None:
    if i + 1 < len(ctx.pieces) and not ctx.pieces[i].ends_run:
        return ctx.pieces[i + 1]
    return None


def corner_release(ctx: Context, i: int) -> tuple[bool, int]:
    """(was the board almost levelled in this corner, step at which the next manoeuvre begins)."""
    p = ctx.pieces[i]
    level = ctx.tilt_magnitude[p.start : p.end] < ctx.config.level_tilt
    if not level.any():
        return False, p.end
    holding = level
    if ctx.config.corner_hold == "into_walls" and p.normals:
        # A tilt pulls the ball off a wall along the wall's normal (from the wall to the ball); leaning
        # into the walls still holds it in the corner, as the teacher does for a moment after it settles.
        off = ctx.track.tilt[p.start : p.end] @ np.asarray(p.normals, dtype=float).T
        holding = level | (off.max(axis=1) < ctx.config.level_tilt)
    return True, min(p.end, p.start + int(np.flatnonzero(holding)[-1]) + 1)


def _long_ride(p: Piece | None, ctx: Context) -> bool:
    return p is not None and p.kind == "ride" and p.slide >= ctx.config.min_slide


def handover_step(ctx: Context, i: int) -> int:
    """Where the primitive that leaves corner piece i begins."""
    p = ctx.pieces[i]
    levelled, move = corner_release(ctx, i)
    if levelled:
        return move  # after the Corner primitive
    if _long_ride(_prev(ctx, i), ctx):
        return p.end  # the Roll To Corner keeps the ball until it leaves
    return p.start  # nothing held the ball in the corner: the next primitive includes the stay


def start_of(ctx: Context, i: int) -> int:
    """Start of the primitive that begins with piece i (after a corner: where it lets go)."""
    prev = _prev(ctx, i)
    if prev is not None and prev.kind == "corner":
        return handover_step(ctx, i - 1)
    return ctx.pieces[i].start


def clear_step(ctx: Context, i: int, walls: tuple[int, ...]) -> int:
    """First step after piece i at which the ball is `clear_gap` away from all of `walls`."""
    p, nxt = ctx.pieces[i], _next(ctx, i)
    if nxt is None or nxt.kind != "free":
        return p.end
    gap = ctx.contacts.gap[nxt.start : nxt.end][:, list(walls)].min(axis=1)
    clear = np.flatnonzero(gap >= ctx.config.clear_gap)
    return nxt.start + int(clear[0]) if len(clear) else nxt.end


def _walls_of(*pieces: Piece) -> tuple[tuple[int, ...], tuple[tuple[float, float], ...]]:
    walls: list[int] = []
    normals: list[tuple[float, float]] = []
    for p in pieces:
        for j, n in zip(p.walls, p.normals):
            if j not in walls:
                walls.append(j)
                normals.append(n)
    return tuple(walls), tuple(normals)


def find_corners(ctx: Context) -> list[Claim]:
    out = []
    cfg = ctx.config
    pos = ctx.track.pos
    for i, p in enumerate(ctx.pieces):
        if p.kind != "corner":
            continue
        levelled, move = corner_release(ctx, i)
        if not levelled:
            continue
        # Moving into the corner: the last `approach` metres before arriving, in free flight or
        # along a wall; a ride left shorter than `min_slide` by that goes with it.
        start, parts, j = p.start, [p], i
        target = pos[p.start]
        while cfg.approach > 0:
            prev = _prev(ctx, j)
            if prev is None or prev.kind == "corner":
                break
            d = np.hypot(*(pos[prev.start : prev.end] - target).T)
            far = np.flatnonzero(d >= cfg.approach)
            if len(far) == 0:
                start, j = prev.start, j - 1  # the whole piece is within reach: keep walking back
                if prev.kind == "ride":
                    parts.append(prev)
                continue
            start = prev.start + int(far[-1]) + 1
            if prev.kind == "ride":
                parts.append(prev)
                along = pos[prev.start : start + 1] @ ctx.walls.direction(prev.walls[0])
                if float(along.max() - along.min()) < cfg.min_slide:
                    start = start_of(ctx, j - 1)
            break
        walls, normals = _walls_of(*parts)
        out.append(Claim(PrimitiveType.CORNER, start, move, 0, walls, normals, {"arrival": p.start}))
    return out


def heading_into_corner(ctx: Context, p: Piece) -> bool:
    """Would the ball, rolling on along the wall of ride p, hit another wall before the wall's end?"""
    j = p.walls[-1]
    d = ctx.walls.direction(j)
    x = ctx.track.pos[p.end - 1]
    v = float(ctx.track.vel[max(p.start, p.end - 4) : p.end].mean(axis=0) @ d)
    if abs(v) < 1e-3:
        return False
    u = d if v > 0 else -d
    s, length = ctx.walls.along(j, x)
    ahead = (length - s if v > 0 else s) + ctx.walls.ball_radius
    pts = x + np.linspace(0.0, max(ahead, 0.0), 40)[:, None] * u
    _, gap, _ = ctx.walls.measure(pts)
    gap[:, j] = np.inf
    return bool((gap < ctx.contacts.tolerance).any())


def _is_ride(ctx: Context, p: Piece) -> bool:
    """A ride that makes a primitive: one that slides `min_slide`, or the ride into the goal that ends the game
    (the goal cut it short: from a corner next to the goal the last ride is shorter than a ball's width)."""
    if p.kind != "ride":
        return False
    return p.slide >= ctx.config.min_slide or (p.exit == "game_end" and ends_in_goal(ctx))


def ends_in_goal(ctx: Context) -> bool:
    events = ctx.track.events
    return len(events) > 0 and bool(int(events[-1]) & int(Event.GOAL))


def find_roll_to_corner(ctx: Context) -> list[Claim]:
    out = []
    for i, p in enumerate(ctx.pieces):
        if not _is_ride(ctx, p):
            continue
        if p.exit == "corner":
            corner = ctx.pieces[i + 1]
            walls, normals = _walls_of(p, corner)
            out.append(
                Claim(
                    PrimitiveType.ROLL_TO_CORNER,
                    start_of(ctx, i),
                    corner.end,
                    1,
                    walls,
                    normals,
                    {"slide": p.slide, "arrival": corner.start},
                )
            )
        elif p.exit == "game_end" and heading_into_corner(ctx, p):
            # The game ended (the goal) during the ride: its type is where it was heading.
            walls, normals = _walls_of(p)
            out.append(
                Claim(
                    PrimitiveType.ROLL_TO_CORNER,
                    start_of(ctx, i),
                    p.end,
                    1,
                    walls,
                    normals,
                    {"slide": p.slide, "truncated": True},
                )
            )
    return out


def find_roll_off_wall(ctx: Context) -> list[Claim]:
    out = []
    for i, p in enumerate(ctx.pieces):
        if not _is_ride(ctx, p):
            continue
        walls, normals = _walls_of(p)
        if p.exit == "free_end":
            out.append(
                Claim(
                    PrimitiveType.ROLL_OFF_WALL,
                    start_of(ctx, i),
                    clear_step(ctx, i, walls),
                    1,
                    walls,
                    normals,
                    {"slide": p.slide, "left_wall": p.end},
                )
            )
        elif p.exit == "game_end" and not heading_into_corner(ctx, p):
            out.append(
                Claim(
                    PrimitiveType.ROLL_OFF_WALL,
                    start_of(ctx, i),
                    p.end,
                    1,
                    walls,
                    normals,
                    {"slide": p.slide, "truncated": True},
                )
            )
    return out


def find_roll_from_wall(ctx: Context) -> list[Claim]:
    out = []
    cfg = ctx.config
    for i, p in enumerate(ctx.pieces):
        if p.kind == "ride":
            short = p.slide < cfg.min_slide
            if p.exit in ("side", "wall") or (p.exit == "free_end" and short):
                walls, normals = _walls_of(p)
                out.append(
                    Claim(
                        PrimitiveType.ROLL_FROM_WALL,
                        start_of(ctx, i),
                        clear_step(ctx, i, walls),
                        1,
                        walls,
                        normals,
                        {"slide": p.slide, "left_wall": p.end},
                    )
                )
        elif p.kind == "corner":
            nxt = _next(ctx, i)
            if nxt is not None and nxt.kind == "free":  # straight out of the corner into free space
                walls, normals = _walls_of(p)
                out.append(
                    Claim(
                        PrimitiveType.ROLL_FROM_WALL,
                        handover_step(ctx, i),
                        clear_step(ctx, i, walls),
                        1,
                        walls,
                        normals,
                        {"left_wall": p.end, "from_corner": True},
                    )
                )
    return out


def find_guides(ctx: Context) -> list[Claim]:
    return [Claim(PrimitiveType.GUIDE, p.start, p.end, 2) for p in ctx.pieces if p.kind == "free"]


RECOGNIZERS = (find_corners, find_roll_to_corner, find_roll_off_wall, find_roll_from_wall, find_guides)


def guide_ok(ctx: Context, start: int, end: int) -> bool:
    cfg = ctx.config
    if end - start < cfg.min_guide_steps:
        return False
    p = ctx.track.pos[start:end]
    return float(np.hypot(*np.diff(p, axis=0).T).sum()) >= cfg.min_guide_travel
