"""The reward of one primitive, summed when it ends, from what an observer sees.

An observer sees the ball (position, velocity), the board's tilt, the board itself (walls, holes
and the path line drawn on it) and whether the game is over. A hole fall and a reset both show as
the ball being put elsewhere; they are told apart by where the ball was last seen: at a drawn
hole's rim, moving into it, or not.

`paper`: cm moved along the path toward the goal; -10 x seconds taken; -50,000 for no progress;
-20,000 for not finishing within the timeout; +30,000 for rolling into and being stable in a
corner, the first time per corner per game; -50,000 for a hole; +10,000 at the goal.
`direct` (the baseline's, the paper's PRIMITIVES2): cm x 10 - 1 per step, -1,000 per hole, 0 at
the goal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...sim.maze import Maze
from ...sim.progress import PathProgress
from ..contact import WallProximity
from .config import RewardConfig

PAPER = {
    "time_per_s": -10.0,
    "no_progress": -50_000.0,
    "timeout": -20_000.0,
    "corner": 30_000.0,
    "hole": -50_000.0,
    "goal": 10_000.0,
}
DIRECT = {"per_cm": 10.0, "per_step": -1.0, "hole": -1_000.0, "goal": 0.0}
_PARALLEL = 0.9  # |n1 . n2| above this: two walls face the same way (a wall split in two, not a corner)


@dataclass(frozen=True)
class Outcome:
    """How one primitive went, as seen: its first and last states (6-D, before any move), its length
    in control steps, and how it ended."""

    start: tuple[float, ...]
    last: tuple[float, ...]
    steps: int
    timed_out: bool = False
    moved: bool = False  # the ball was put elsewhere right after `last` (a hole fall or a reset)
    goal: bool = False  # the game ended at the goal


@dataclass(frozen=True)
class Scored:
    reward: float
    terms: dict[str, float]
    restart: bool  # learning stops here and restarts from the next state (hole, reset, corner, goal): Q_hat = 0


@dataclass
class RewardModel:
    maze: Maze
    path: PathProgress
    config: RewardConfig
    dt: float
    contact_tolerance: float = 0.0015
    _visited: set[frozenset[int]] = field(default_factory=set)

    def __post_init__(self) -> None:
        self._walls = WallProximity(self.maze, self.contact_tolerance)
        self._hole_centres = self.maze.hole_centres
        self._hole_reach = self.maze.hole_radii

    def new_game(self) -> None:
        self._visited = set()

    def in_hole(self, state: tuple[float, ...]) -> bool:
        """The ball last seen at a hole: its centre, one step on at its velocity, inside the hole."""
        if len(self._hole_centres) == 0:
            return False
        x, y, vx, vy = state[:4]
        step = math.hypot(vx, vy) * self.dt
        d = np.hypot(self._hole_centres[:, 0] - x, self._hole_centres[:, 1] - y)
        return bool(np.any(d <= self._hole_reach + step + 1e-4))

    def corner(self, state: tuple[float, ...]) -> frozenset[int] | None:
        """The two (or more) walls the ball rests against, if it is stable in a corner."""
        x, y, vx, vy = state[:4]
        if vx * vx + vy * vy > self.config.corner_speed**2:
            return None
        touching = [(k, nx, ny) for k, nx, ny, gap in self._walls.contacts(x, y) if gap <= self.contact_tolerance]
        for i, (_, ax, ay) in enumerate(touching):
            for _, bx, by in touching[i + 1 :]:
                if abs(ax * bx + ay * by) < _PARALLEL:
                    return frozenset(k for k, _, _ in touching)
        return None

    def score(self, outcome: Outcome) -> Scored:
        s0 = self.path.arc_length(outcome.start[0], outcome.start[1])
        s1 = self.path.arc_length(outcome.last[0], outcome.last[1])
        cm = 100.0 * (s1 - s0)
        hole = outcome.moved and self.in_hole(outcome.last)
        corner = None if outcome.moved or outcome.goal else self.corner(outcome.last)
        # The paper rewards *rolling into* a corner and restarts learning there. A primitive that
        # began at rest in the same corner and never left it rolled into nothing: it is a failure
        # to move, scored as such, and its look-ahead goes on to the next choice. (Restarting there
        # capped the penalty of a primitive that stalls in a corner at one primitive's -70,000,
        # a distance scale of at most exp(4.5) = 90: measured on brio-medium, too little to move
        # the choice off an experience 150 times nearer than any other type's.)
        if self.config.corner_stall_is_failure and corner is not None and self.corner(outcome.start) == corner:
            corner = None
        first_corner = corner is not None and corner not in self._visited
        if corner is not None:
            self._visited.add(corner)
        terms: dict[str, float]
        if self.config.kind == "direct":
            terms = {"progress": DIRECT["per_cm"] * cm, "steps": DIRECT["per_step"] * outcome.steps}
            if hole:
                terms["hole"] = DIRECT["hole"]
            if outcome.goal:
                terms["goal"] = DIRECT["goal"]
        else:
            terms = {"progress": cm, "time": PAPER["time_per_s"] * outcome.steps * self.dt}
            if cm <= self.config.no_progress_cm and not outcome.goal:
                terms["no_progress"] = PAPER["no_progress"]
            if outcome.timed_out:
                terms["timeout"] = PAPER["timeout"]
            if first_corner:
                terms["corner"] = PAPER["corner"]
            if hole:
                terms["hole"] = PAPER["hole"]
            if outcome.goal:
                terms["goal"] = PAPER["goal"]
        corner_restart = corner is not None and (self.config.kind == "paper" or self.config.direct_corner_restart)
        restart = outcome.moved or outcome.goal or corner_restart
        return Scored(float(sum(terms.values())), terms, restart)
