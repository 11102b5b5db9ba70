"""Segment an observed game into primitive instances with subgoals (learning from observation).

`segment_game(game, maze)` runs the whole chain: contact detection (events.py), the event
sequence (pieces.py), the five recognizers (recognizers.py), and the resolution of their
claims into non-overlapping instances. What no primitive explains is left as gaps.

Conventions: steps are rows of the game's arrays; an instance covers [start, end). Its `state`
is row `start`, its `subgoal` row `end` (the state at the start of the next primitive), with the
velocity of row end - 1 (the ball's as it arrives, before a wall struck at row `end` rebounds it;
`SegmenterConfig.subgoal_velocity`). When the instance ends where the ball was moved (a hole fall
or a reset) the subgoal is the last row before the move, and `extra["failed"]` says why; at the
end of the game it is the last row.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..demos.gamefile import GameFile
from ..sim.game import Event
from ..sim.maze import Maze, load_maze
from .events import ContactInterval, CriticalEvent, Track, detect_contacts, true_runs
from .pieces import Piece, build_pieces
from .primitives import PrimitiveInstance, PrimitiveType, game_states
from .recognizers import RECOGNIZERS, Claim, Context, SegmenterConfig, guide_ok
from .walls import WallSet

KINDS: tuple[PrimitiveType, ...] = tuple(PrimitiveType)  # index order of `Segmentation.step_kinds`


@dataclass(frozen=True)
class Segmentation:
    """A segmented game: the instances, what was detected on the way, and the gaps."""

    instances: list[PrimitiveInstance]
    contacts: list[ContactInterval]
    events: list[CriticalEvent]
    gaps: list[tuple[int, int]]
    steps: int
    dt: float
    noise: float  # estimated position noise (m) of the observed track
    position: np.ndarray  # (N, 2) the observed positions (for drawing)
    pieces: list[Piece] = field(default_factory=list)
    elapsed_ms: float = 0.0
    game_id: str = ""

    def step_kinds(self) -> np.ndarray:
        """(N,) per step: index into `KINDS` of the primitive covering it, or -1 in a gap."""
        out = np.full(self.steps, -1, dtype=np.int8)
        for inst in self.instances:
            out[inst.start : inst.end] = KINDS.index(PrimitiveType(inst.kind))
        return out

    @property
    def coverage(self) -> float:
        """Fraction of the game's steps covered by primitive instances."""
        return float(sum(i.duration_steps for i in self.instances)) / max(self.steps, 1)

    def counts(self) -> dict[str, int]:
        out = {k.value: 0 for k in KINDS}
        for inst in self.instances:
            out[PrimitiveType(inst.kind).value] += 1
        return out

    def to_dict(self, full: bool = False) -> dict[str, Any]:
        """A JSON-able summary; `full` adds each instance's states and commands."""

        def inst_dict(i: PrimitiveInstance) -> dict[str, Any]:
            d = {
                "kind": PrimitiveType(i.kind).value,
                "start": i.start,
                "end": i.end,
                "start_time": round(i.start * self.dt, 4),
                "duration": round(i.duration_steps * self.dt, 4),
                "state": [round(float(v), 6) for v in i.state],
                "subgoal": [round(float(v), 6) for v in i.subgoal],
                "walls": list(i.walls),
                "normals": [list(n) for n in i.normals],
            }
            if i.extra:
                d["extra"] = {k: (round(v, 6) if isinstance(v, float) else v) for k, v in i.extra.items()}
            if full:
                d["states"] = np.round(i.states, 6).tolist()
                d["commands"] = np.round(i.commands, 6).tolist()
            return d

        return {
            "game_id": self.game_id,
            "steps": self.steps,
            "duration": round(self.steps * self.dt, 4),
            "coverage": round(self.coverage, 4),
            "noise_mm": round(self.noise * 1000, 4),
            "ms": round(self.elapsed_ms, 3),
            "instances_per_type": self.counts(),
            "instances": [inst_dict(i) for i in self.instances],
            "contacts": [
                {
                    "wall": c.wall,
                    "start": c.start,
                    "end": c.end,
                    "impact": c.impact,
                    "exit": c.exit,
                    "normal": list(c.normal),
                    "slide": round(c.slide, 5),
                }
                for c in self.contacts
            ],
            "gaps": [list(g) for g in self.gaps],
        }


def _arrays_of(game: GameFile | dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    if isinstance(game, GameFile):
        return game.arrays
    if isinstance(game, dict):
        missing = [k for k in ("time", "command", "tilt", "position", "velocity", "events") if k not in game]
        if missing:
            raise ValueError(f"game arrays lack {', '.join(missing)}")
        return game
    raise TypeError(f"segment_game takes a GameFile or a dict of arrays, not {type(game).__name__}")


def segment_game(
    game: GameFile | dict[str, np.ndarray],
    maze: Maze | str,
    config: SegmenterConfig | None = None,
    game_id: str = "",
    walls: WallSet | None = None,
) -> Segmentation:
    """Find the primitive instances in one observed game (see the module docstring)."""
    t0 = _time.perf_counter()
    cfg = config or SegmenterConfig()
    maze = load_maze(maze) if isinstance(maze, str) else maze
    arrays = _arrays_of(game)
    gravity = game.meta.physics.gravity if isinstance(game, GameFile) else cfg.detector.gravity
    wallset = walls or WallSet.from_maze(maze)
    track = Track.from_arrays(arrays, gravity=gravity)
    contacts = detect_contacts(track, wallset, cfg.detector)
    pieces = build_pieces(
        track,
        contacts,
        wallset,
        end_reach=cfg.detector.end_reach,
        corner_radius=cfg.corner_radius,
        corner_gap=cfg.corner_gap,
        settle_speed=cfg.settle_speed,
        bounce_seconds=cfg.bounce_seconds,
        bounce_gap=cfg.bounce_gap,
    )
    ctx = Context(track, contacts, wallset, pieces, cfg)
    claims = [c for find in RECOGNIZERS for c in find(ctx)]
    instances = _resolve(claims, ctx, game_id)
    covered = np.zeros(track.steps, dtype=bool)
    for inst in instances:
        covered[inst.start : inst.end] = True
    gaps = true_runs(~covered)
    elapsed = (_time.perf_counter() - t0) * 1000
    return Segmentation(
        instances,
        contacts.intervals,
        contacts.events,
        gaps,
        track.steps,
        track.dt,
        track.noise,
        track.position,
        pieces,
        elapsed,
        game_id,
    )


def _resolve(claims: list[Claim], ctx: Context, game_id: str) -> list[PrimitiveInstance]:
    """Paint claims onto the time line by priority (then time); each keeps its longest free run."""
    track, cfg = ctx.track, ctx.config
    n = track.steps
    owner = np.full(n, -1, dtype=np.int64)
    kept: list[tuple[Claim, int, int]] = []
    for c in sorted(claims, key=lambda c: (c.priority, c.start, c.end)):
        s, e = max(0, c.start), min(n, c.end)
        if e <= s:
            continue
        free = owner[s:e] < 0
        runs = true_runs(free)
        if not runs:
            continue
        a, b = max(runs, key=lambda r: (r[1] - r[0], -r[0]))
        a, b = a + s, b + s
        if b - a < cfg.min_steps:
            continue
        if c.kind is PrimitiveType.GUIDE and not guide_ok(ctx, a, b):
            continue
        owner[a:b] = len(kept)
        kept.append((c, a, b))
    states = game_states(track.position, track.velocity, track.tilt)
    breaks = {b - 1: int(track.events[b - 1]) for _, b in track.runs[:-1]}
    out = []
    for c, a, b in sorted(kept, key=lambda x: x[1]):
        extra = dict(c.info)
        if b - 1 in breaks:
            goal_row = b - 1
            extra["failed"] = "hole" if breaks[b - 1] & int(Event.HOLE) else "reset"
        else:
            goal_row = min(b, n - 1)
        subgoal = states[goal_row].copy()
        if cfg.subgoal_velocity == "arrival":
            subgoal[2:4] = states[b - 1, 2:4]  # b - 1 >= a: an instance has at least one row
        out.append(
            PrimitiveInstance(
                kind=c.kind,
                start=a,
                end=b,
                state=states[a].copy(),
                subgoal=subgoal,
                states=states[a:b].copy(),
                commands=track.command[a:b].copy(),
                walls=c.walls,
                normals=c.normals,
                game_id=game_id,
                extra=extra,
            )
        )
    return out
