"""The scripted teacher: plays the marble maze the way a person does, for the demonstration database.

It sees what a person sees and nothing else: the maze as drawn on the board (walls, holes,
the marked path) and, every step, the `Observation` (ball position and velocity, board tilt,
time). It never touches the simulator.

How it plays (the strategies human players use, from the paper's primitives):
- **Plan** once per maze (`plan_legs`): follow the marked path, but where a path segment runs
  beside a wall, ride on that wall instead (the ball centre one radius off the wall's face);
  where the path turns at a wall that blocks the way ahead, roll into that corner.
- **Play** each leg with a PD-like controller on the ball: a speed profile along the leg
  (cruise, brake for the turn or the corner) and a lateral correction towards the leg's line;
  on a wall leg it leans the board a little towards the wall so the ball rolls along it.
- In a corner it lets the ball settle, holds the board almost level for a moment, then
  pushes out along the next leg. Near holes it slows down.
- Each game is a different person, drawn from the seed (`TeacherStyle`): reaction delay,
  tilt noise, how boldly it tilts and rolls, how long it pauses in corners.

It records, per step, the manoeuvre it intends (`LABELS`); `intent_spans()` gives them as
run-length spans for the game's metadata: ground truth for measuring a segmenter, never
input to a learner.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from ..errors import LabyrinthError
from ..sim.game import Observation
from ..sim.geometry import closest_on_segments, point_segment_distance
from ..sim.maze import Maze

# The teacher's own names for its manoeuvres (close to, but not, the segmenter's primitives).
WALL_ROLL = "wall_roll"  # rolling along a wall
INTO_CORNER = "into_corner"  # rolling into a corner and settling there
OFF_WALL_END = "off_wall_end"  # rolling along a wall and off its end
OFF_WALL = "off_wall"  # manoeuvring the ball off a wall it is on
GUIDE = "guide"  # guiding the ball freely, touching no wall
LABELS = (WALL_ROLL, INTO_CORNER, OFF_WALL_END, OFF_WALL, GUIDE)

GRAVITY_57 = 5.0 / 7.0 * 9.81  # m/s² of ball acceleration per unit sin(tilt), as a person feels it
MAX_TILT = 0.14  # rad: the board's mechanical limit

# Planning constants (metres).
MAX_RIDE_SHIFT = 0.018  # how far from the marked path the ball may ride to use a wall
PARALLEL_SIN = 0.12  # |sin| of the angle under which a wall counts as running along a segment
HOLE_MARGIN = 0.005  # the planned line keeps this clear of a hole's rim
CORNER_REACH = 0.014  # a wall this close ahead of a turn makes it a corner to roll into
CORNER_MIN_TURN = math.radians(35)


@dataclass(frozen=True)
class Leg:
    """One straight manoeuvre of the plan: from `start` to `end` (ball-centre positions)."""

    start: tuple[float, float]
    end: tuple[float, float]
    wall_side: int = 0  # +1 wall on the left of the direction of travel, -1 on the right, 0 none
    wall_from: float = 0.0  # m along the leg where the supporting wall begins
    wall_to: float = 0.0  # ... and where it ends
    corner: bool = False  # the leg ends by rolling into a corner (a wall blocks the way ahead)
    starts_on_wall: bool = False  # the ball begins the leg touching a wall (e.g. in a corner)
    turn: float = 0.0  # rad: how sharply the next leg turns away
    hole_clearance: float = 1.0  # m: the closest a hole's rim comes to the leg's line
    last: bool = False  # the leg ends in the goal

    @property
    def length(self) -> float:
        return math.dist(self.start, self.end)

    @property
    def direction(self) -> tuple[float, float]:
        length = max(self.length, 1e-9)
        return ((self.end[0] - self.start[0]) / length, (self.end[1] - self.start[1]) / length)

    @property
    def wall_ends_early(self) -> bool:
        """The supporting wall stops before the leg does: the ball rolls off its end."""
        return self.wall_side != 0 and not self.corner and self.wall_to < self.length - 0.008


# ----------------------------------------------------------------------------- planning


class _Geometry:
    """The maze as a person sees it: wall capsules (frame included), holes, the ball's size."""

    def __init__(self, maze: Maze) -> None:
        walls = maze.all_walls
        self.a = np.array([w.a for w in walls], dtype=float)
        self.b = np.array([w.b for w in walls], dtype=float)
        self.half = np.array([w.thickness / 2 for w in walls])
        self.r = maze.ball_radius
        self.holes = maze.hole_centres
        self.hole_r = maze.hole_radii

    def wall_clearance(self, pts: np.ndarray) -> np.ndarray:
        """(P, W) gap between a ball centred at each point and each wall (negative: overlap)."""
        return point_segment_distance(pts, self.a, self.b) - self.half[None, :] - self.r

    def hole_clearance(self, a: np.ndarray, b: np.ndarray) -> float:
        """Closest distance from the segment a→b to a hole's rim (the ball centre falls in inside it)."""
        if len(self.holes) == 0:
            return 1.0
        return float((point_segment_distance(self.holes, a, b)[:, 0] - self.hole_r).min())

    def in_corner(self, p: np.ndarray, u: np.ndarray) -> bool:
        """The ball at p, rolling along u, sits in a corner: it rests against the flat face of a
        wall ahead (not a rounded end, where it would slip off) and touches a second wall."""
        gap = self.wall_clearance(p[None, :])[0]
        touching = np.nonzero(gap < 1e-3)[0]
        if len(touching) < 2:
            return False
        t, closest = closest_on_segments(p, self.a[touching], self.b[touching])
        face = (t[0] > 0.0) & (t[0] < 1.0)  # t is clamped to [0, 1]: strictly inside is the flat face
        normal = p - closest[0]
        normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
        return bool((face & (normal @ u < -0.85)).any())

    def free_line(self, a: np.ndarray, b: np.ndarray, skip: int = -1) -> bool:
        """A ball can roll along a→b without passing through a wall (touching is fine)."""
        pts = a + np.linspace(0.0, 1.0, 25)[:, None] * (b - a)
        gap = self.wall_clearance(pts)
        if skip >= 0:
            gap[:, skip] = 1.0
        return bool(gap.min() > -4e-4)


def _left(u: np.ndarray) -> np.ndarray:
    return np.array([-u[1], u[0]])


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def _find_support(geo: _Geometry, p: np.ndarray, q: np.ndarray) -> tuple[float, int, float, float]:
    """The wall the ball can ride along from p to q: (offset of the riding line to the left of
    the path, side +1/-1/0, where the wall starts and ends along the segment)."""
    length = float(np.linalg.norm(q - p))
    u = (q - p) / length
    n = _left(u)
    best: tuple[float, int, float, float] | None = None
    for k in range(len(geo.a)):
        a, b = geo.a[k], geo.b[k]
        wlen = float(np.linalg.norm(b - a))
        wd = (b - a) / wlen
        if abs(wd[0] * u[1] - wd[1] * u[0]) > PARALLEL_SIN:
            continue
        o = float(((a + b) / 2 - p) @ n)  # the wall's line, to the left of the path
        side = 1 if o > 0 else -1
        ride = o - side * (geo.half[k] + geo.r)  # the ball touching the wall
        if abs(ride) > MAX_RIDE_SHIFT:
            continue
        lo, hi = sorted((float((a - p) @ u), float((b - p) @ u)))
        lo, hi = max(lo, 0.0), min(hi, length)
        if hi - lo < max(min(0.45 * length, 0.025), 0.012):
            continue
        start, end = p + ride * n, q + ride * n
        if geo.hole_clearance(start, end) < HOLE_MARGIN or not geo.free_line(start, end, skip=k):
            continue
        if best is None or abs(ride) < abs(best[0]) - 1e-9:
            best = (ride, side, lo, hi)
    return best or (0.0, 0, 0.0, 0.0)


def _centre_line(geo: _Geometry, p: np.ndarray, q: np.ndarray) -> tuple[float, float]:
    """Sideways shifts (at p, at q) of the free segment p→q that keep the ball clear of walls
    and, more so, of holes: (0, 0), the marked path, unless the path itself passes close to them."""
    u = (q - p) / np.linalg.norm(q - p)
    n = _left(u)
    t = np.linspace(0.1, 0.9, 17)[:, None]

    def score(c0: float, c1: float) -> float:
        pts = p + t * (q - p) + ((1 - t) * c0 + t * c1) * n
        wall = float(geo.wall_clearance(pts).min()) + 0.003  # grazing a wall is only a nuisance
        if len(geo.holes) == 0:
            return wall
        rim = np.linalg.norm(pts[:, None, :] - geo.holes[None], axis=-1) - geo.hole_r[None]
        return min(wall, float(rim.min()) - 0.002)

    base = score(0.0, 0.0)
    if base >= 0.004:
        return 0.0, 0.0
    shifts = np.arange(-0.008, 0.00801, 0.001)
    best, choice = base + 5e-4, (0.0, 0.0)
    for c0 in shifts:
        for c1 in shifts:
            value = score(c0, c1) - 0.01 * (abs(c0) + abs(c1))  # prefer staying near the marked path
            if value > best:
                best, choice = value, (float(c0), float(c1))
    return choice


def _intersect(p1: np.ndarray, u1: np.ndarray, p2: np.ndarray, u2: np.ndarray) -> np.ndarray | None:
    det = u1[0] * u2[1] - u1[1] * u2[0]
    if abs(det) < 0.2:  # nearly parallel: no well-defined turning point
        return None
    t = ((p2[0] - p1[0]) * u2[1] - (p2[1] - p1[1]) * u2[0]) / det
    return p1 + t * u1


def _wall_ahead(geo: _Geometry, p: np.ndarray, u: np.ndarray) -> float | None:
    """How far the ball can roll from p along u before it touches a wall (within CORNER_REACH)."""
    steps = np.arange(0.0, CORNER_REACH, 0.0005)
    gap = geo.wall_clearance(p[None, :] + steps[:, None] * u[None, :])
    # Only walls the ball closes in on count: not the one it is rolling along.
    ahead = gap.min(axis=0) < gap[0] - 1e-3
    if not ahead.any():
        return None
    gap = gap[:, ahead].min(axis=1)
    hit = np.nonzero(gap <= 0.0)[0]
    if len(hit) == 0:
        return None
    if hit[0] == 0:
        return 0.0
    return float(steps[hit[0] - 1] + gap[hit[0] - 1])  # the last free sample plus its gap


def _turn(u1: np.ndarray, u2: np.ndarray) -> float:
    return float(math.acos(max(-1.0, min(1.0, float(u1 @ u2)))))


def plan_legs(maze: Maze) -> list[Leg]:
    """The teacher's route through the maze: straight legs along the marked path, riding on walls
    that run beside it and rolling into the corners where it turns at a wall."""
    geo = _Geometry(maze)
    pts = maze.path_points.copy()
    pts[0], pts[-1] = maze.start, maze.goal.centre
    segs = [(pts[i], pts[i + 1]) for i in range(len(pts) - 1) if np.linalg.norm(pts[i + 1] - pts[i]) > 1e-6]
    dirs = [(q - p) / np.linalg.norm(q - p) for p, q in segs]
    supports = [_find_support(geo, p, q) for p, q in segs]
    # The line the ball rides on each segment: beside its wall, or through the middle of the
    # gap between hazards where no wall helps.
    lines = []
    for (p, q), u, (ride, side, _, _) in zip(segs, dirs, supports):
        c0, c1 = (ride, ride) if side else _centre_line(geo, p, q)
        lines.append((p + c0 * _left(u), q + c1 * _left(u)))

    # Turning points: where consecutive riding lines cross, if that is near the marked corner
    # and a ball can sit there; otherwise halfway between the two lines' ends.
    via = [pts[0]]
    for i in range(1, len(segs)):
        (a1, b1), (a2, b2) = lines[i - 1], lines[i]
        x = _intersect(a1, _unit(b1 - a1), a2, _unit(b2 - a2))
        if x is None or np.linalg.norm(x - segs[i][0]) > 0.03 or geo.wall_clearance(x[None, :]).min() < -1e-4:
            x = (b1 + a2) / 2
        via.append(x)
    via.append(pts[-1])

    # Corners: a turn where a wall blocks the way straight on; the ball rolls until it touches it.
    corner = [False] * len(segs)
    for i in range(len(segs) - 1):
        u = via[i + 1] - via[i]
        if np.linalg.norm(u) < 1e-6:
            continue
        u = u / np.linalg.norm(u)
        if _turn(dirs[i], dirs[i + 1]) < CORNER_MIN_TURN:
            continue
        reach = _wall_ahead(geo, via[i + 1], u)
        if reach is not None:
            stop = via[i + 1] + (reach - 2e-4) * u
            nxt = via[i + 2] if i + 2 < len(via) else pts[-1]
            clear = min(geo.hole_clearance(via[i], stop), geo.hole_clearance(stop, nxt))
            if clear >= HOLE_MARGIN and geo.in_corner(stop, u):
                via[i + 1] = stop
                corner[i] = True

    legs = []
    for i in range(len(segs)):
        a, b = via[i], via[i + 1]
        if np.linalg.norm(b - a) < 1e-4:
            continue
        u = (b - a) / np.linalg.norm(b - a)
        ride, side, lo, hi = supports[i]
        p = segs[i][0]
        # The wall's extent measured along this leg (the leg may start/end a little off the segment).
        shift = float((a - p) @ dirs[i])
        turn = _turn(u, dirs[i + 1]) if i + 1 < len(segs) else 0.0
        legs.append(
            Leg(
                start=(float(a[0]), float(a[1])),
                end=(float(b[0]), float(b[1])),
                wall_side=side,
                wall_from=max(0.0, lo - shift),
                wall_to=max(0.0, hi - shift),
                corner=corner[i],
                starts_on_wall=bool(geo.wall_clearance(a[None, :]).min() < 1.5e-3),
                turn=turn,
                hole_clearance=geo.hole_clearance(a, b),
                last=i == len(segs) - 1,
            )
        )
    return legs


# ----------------------------------------------------------------------------- style


@dataclass(frozen=True)
class TeacherStyle:
    """How one person plays, drawn from the game's seed."""

    delay_steps: int  # reaction delay, in 1/60 s steps
    anticipation: float  # how much of the delay the player predicts ahead (0..1)
    noise: float  # rad: size of the hand's tilt wobble
    noise_tau: float  # s: how slowly the wobble drifts
    boldness: float  # scales speed, braking and how far the board is tilted (0.9..1.1)
    cruise: float  # m/s: preferred rolling speed on free and wall legs
    press: float  # m/s²: how hard the ball is leaned against a wall it rolls along
    dwell: float  # s: typical pause in a corner with the board almost level

    @classmethod
    def sample(cls, rng: np.random.Generator) -> TeacherStyle:
        boldness = float(rng.uniform(0.9, 1.1))
        return cls(
            delay_steps=int(rng.integers(2, 6)),
            anticipation=float(rng.uniform(0.6, 1.0)),
            noise=float(rng.uniform(0.001, 0.004)),
            noise_tau=float(rng.uniform(0.15, 0.5)),
            boldness=boldness,
            cruise=float(0.095 * boldness * rng.uniform(0.95, 1.05)),
            press=float(0.22 * boldness * rng.uniform(0.8, 1.2)),
            dwell=float(rng.uniform(0.4, 0.7)),
        )


# ----------------------------------------------------------------------------- playing


class Teacher:
    """A Policy (`reset(seed)`, `act(obs)`) that plays like a person, using only what one sees."""

    # Controller gains (per s², per s): a lateral spring soft enough to stay calm under a 0.1 s delay.
    KP = 14.0
    KD = 6.5
    KV = 5.0  # speed tracking along the leg
    BRAKE = 0.15  # m/s²: how hard a person plans to slow down before a turn
    HIT_SPEED = 0.07  # m/s: how fast the ball may arrive in a corner
    GOAL_SPEED = 0.06
    HOLE_ALERT = 0.008  # m from a hole's rim where a person starts steering away from it
    HOLE_PUSH = 0.5  # m/s² away from the hole at its rim
    HOLE_BRAKE = 4.0  # per s: how hard a ball heading into the hole is stopped
    LEAN = 0.08  # m/s²: in a corner, the board is tilted just this much into it (≈ 0.7°)
    KP_SETTLE = 15.0  # a soft hold on the corner point, to catch a bounce
    KD_SETTLE = 5.0

    def __init__(self, maze: Maze, legs: list[Leg] | None = None, control_hz: int = 60) -> None:
        self.maze = maze
        self.dt = 1.0 / control_hz  # a person knows how often they look, not the simulator's clock
        self.legs = legs if legs is not None else plan_legs(maze)
        if not self.legs:
            raise LabyrinthError(f"maze {maze.name!r}: the marked path gives the teacher no legs to play")
        self._holes = [(float(c[0]), float(c[1]), float(r)) for c, r in zip(maze.hole_centres, maze.hole_radii)]
        self.reset(0)

    # -- episode bookkeeping

    def reset(self, seed: int | None = None) -> None:
        self.seed = seed
        self._rng = np.random.default_rng(seed)
        self.style = TeacherStyle.sample(self._rng)
        self.leg = 0
        self._settle_left = 0.0  # s left of the pause in the current corner (when settling)
        self._settling = False
        self._history: deque[Observation] = deque(maxlen=self.style.delay_steps + 1)
        self._wobble = [0.0, 0.0]
        self.labels: list[str] = []

    def intent_spans(self, min_steps: int = 3) -> list[tuple[int, int, str]]:
        """The intended manoeuvres as run-length spans (start step, end step exclusive, label).

        A person's intent does not flicker for a frame or two: runs shorter than `min_steps`
        (a label toggling as the ball grazes a threshold) are merged into the run before them."""
        spans: list[list] = []
        for k, label in enumerate(self.labels):
            if spans and spans[-1][2] == label:
                spans[-1][1] = k + 1
            else:
                spans.append([k, k + 1, label])
        merged: list[list] = []
        for span in spans:
            if merged and (span[1] - span[0] < min_steps or merged[-1][2] == span[2]):
                merged[-1][1] = span[1]
            else:
                merged.append(span)
        return [(a, b, label) for a, b, label in merged]

    # -- one step

    def act(self, obs: Observation) -> tuple[float, float]:
        self._history.append(obs)
        seen = self._history[0]  # what the player has reacted to by now
        (x, y), (vx, vy) = self._perceive(seen)
        leg = self._current_leg(x, y, vx, vy)
        if self._settling:
            cmd, label = self._settle(leg, x, y, vx, vy), INTO_CORNER
        else:
            cmd, label = self._roll(leg, x, y, vx, vy)
        self.labels.append(label)
        return self._hand(cmd)

    def _perceive(self, obs: Observation) -> tuple[tuple[float, float], tuple[float, float]]:
        """The delayed observation, projected forward over the part of the delay the player
        anticipates, with the pull of the board's tilt as they feel it (walls aside)."""
        look = self.style.anticipation * (len(self._history) - 1) * self.dt
        (x, y), (vx, vy), (tx, ty) = obs.position, obs.velocity, obs.tilt
        ax, ay = GRAVITY_57 * math.sin(tx), GRAVITY_57 * math.sin(ty)
        return (
            (x + (vx + 0.5 * ax * look) * look, y + (vy + 0.5 * ay * look) * look),
            (vx + ax * look, vy + ay * look),
        )

    def _current_leg(self, x: float, y: float, vx: float, vy: float) -> Leg:
        """Move on to the next leg when this one is done (or the settle pause in its corner is)."""
        while True:
            leg = self.legs[self.leg]
            if self._settling:
                self._settle_left -= self.dt
                settled = math.hypot(x - leg.end[0], y - leg.end[1]) < 0.0015 and math.hypot(vx, vy) < 0.02
                if self._settle_left > 0 or not settled and self._settle_left > -2.0:
                    return leg
                self._settling = False
                self._next_leg()
                continue
            if self.leg == len(self.legs) - 1:
                return leg
            ux, uy = leg.direction
            s = (x - leg.start[0]) * ux + (y - leg.start[1]) * uy
            speed_along = vx * ux + vy * uy
            if leg.corner:
                # In the corner once the ball has hit the wall ahead (it cannot be seen beyond it).
                if s > leg.length - 0.0015:
                    self._settling = True
                    self._settle_left = self.style.dwell * float(self._rng.uniform(0.7, 1.3))
                    continue
                return leg
            # Turn a little before the turning point, as a person does who sees it coming.
            if s >= leg.length - min(0.01, max(speed_along, 0.0) * 0.12):
                self._next_leg()
                continue
            return leg

    def _next_leg(self) -> None:
        self.leg = min(self.leg + 1, len(self.legs) - 1)

    def _settle(self, leg: Leg, x: float, y: float, vx: float, vy: float) -> tuple[float, float]:
        """In the corner: hold the board almost level, leaning just enough into the corner to keep
        the ball there, and catch it gently if it bounced out."""
        ux, uy = leg.direction
        nx, ny = -uy * leg.wall_side, ux * leg.wall_side  # towards the wall alongside (if any)
        # The ball's distance out of the corner: along the leg (back from the wall ahead) and
        # away from the wall alongside. A prediction into either wall means "in the corner".
        rx, ry = leg.end[0] - x, leg.end[1] - y
        back = max(0.0, rx * ux + ry * uy)
        out = max(0.0, -(rx * nx + ry * ny)) if leg.wall_side else 0.0
        v_back = min(0.0, vx * ux + vy * uy)
        v_out = max(0.0, vx * nx + vy * ny) if leg.wall_side else 0.0
        push_in = self.LEAN + self.KP_SETTLE * back - self.KD_SETTLE * v_back
        push_side = (self.LEAN + self.KP_SETTLE * out + self.KD_SETTLE * v_out) if leg.wall_side else 0.0
        # Without a wall alongside, hold the ball on the leg's line.
        side_x, side_y = -uy, ux
        drift = -(rx * side_x + ry * side_y)
        v_drift = vx * side_x + vy * side_y
        hold = 0.0 if leg.wall_side else -self.KP_SETTLE * drift - self.KD_SETTLE * v_drift
        ax = push_in * ux + push_side * nx + hold * side_x
        ay = push_in * uy + push_side * ny + hold * side_y
        return self._tilt(ax), self._tilt(ay)

    def _roll(self, leg: Leg, x: float, y: float, vx: float, vy: float) -> tuple[tuple[float, float], str]:
        st = self.style
        ux, uy = leg.direction
        nx, ny = -uy, ux  # left of the direction of travel
        rx, ry = x - leg.start[0], y - leg.start[1]
        s = rx * ux + ry * uy
        e = rx * nx + ry * ny  # lateral offset from the leg's line, + to the left
        v_along = vx * ux + vy * uy
        v_side = vx * nx + vy * ny
        remaining = leg.length - s

        # Speed: cruise, slower near holes, braking so as to arrive at the turn slow enough.
        slow, away_x, away_y = self._caution(x, y, vx, vy)
        cruise = st.cruise * slow
        if leg.corner:
            v_end = self.HIT_SPEED * st.boldness
        elif leg.last:
            v_end = self.GOAL_SPEED
        else:
            v_end = cruise * max(0.2, 1.0 - 1.3 * leg.turn / math.pi)  # the sharper the turn, the slower
        v_want = min(cruise, math.sqrt(v_end * v_end + 2 * self.BRAKE * st.boldness * max(remaining, 0.0)))
        a_along = self.KV * (v_want - v_along)

        # Sideways: a spring to the line, plus a lean towards the wall where the ball rides on one.
        on_wall_part = leg.wall_side != 0 and leg.wall_from - 0.005 <= s <= leg.wall_to - 0.004
        was_rolling = bool(self.labels) and self.labels[-1] == WALL_ROLL
        at_wall = on_wall_part and leg.wall_side * e > (-0.003 if was_rolling else -0.001)
        if on_wall_part and 0.0 <= leg.wall_side * e < 0.006:
            # A person knows the ball cannot go through the wall: a prediction beyond it means
            # the ball is against it, not past it.
            e, v_side = 0.0, min(0.0, leg.wall_side * v_side) * leg.wall_side
        a_side = -self.KP * e - self.KD * v_side
        if on_wall_part:
            a_side += leg.wall_side * st.press

        ax = a_along * ux + a_side * nx + away_x
        ay = a_along * uy + a_side * ny + away_y
        return (self._tilt(ax), self._tilt(ay)), self._label(leg, s, remaining, at_wall)

    def _label(self, leg: Leg, s: float, remaining: float, at_wall: bool) -> str:
        """What the player means to do now (they see where the ball is, so a wall roll starts
        when the ball is at the wall, not while it is still on its way there)."""
        previous = self.labels[-1] if self.labels else GUIDE
        if leg.corner and remaining < 0.02:
            return INTO_CORNER
        near_wall_end = leg.wall_ends_early and leg.wall_to - 0.012 <= s <= leg.wall_to + 0.012
        if near_wall_end and (at_wall or previous in (WALL_ROLL, OFF_WALL_END)):
            return OFF_WALL_END
        if at_wall:
            return WALL_ROLL
        if leg.starts_on_wall and s < 0.012 and previous in (INTO_CORNER, WALL_ROLL, OFF_WALL):
            return OFF_WALL
        return GUIDE

    def _caution(self, x: float, y: float, vx: float, vy: float) -> tuple[float, float, float]:
        """Near holes: a speed factor (slow down) and, close to a rim, a push (m/s², x and y) away
        from the hole that grows with how fast the ball is heading in."""
        factor = 1.0
        away_x = away_y = 0.0
        for hx, hy, hr in self._holes:
            dx, dy = x - hx, y - hy
            d2 = dx * dx + dy * dy
            if d2 > 0.0009:  # farther than 3 cm from the centre: not a worry
                continue
            d = max(math.sqrt(d2), 1e-6)
            rim = d - hr
            factor = min(factor, max(0.5, min(1.0, 0.5 + rim / 0.025)))
            if rim < self.HOLE_ALERT:
                heading_in = max(0.0, -(vx * dx + vy * dy) / d)
                push = self.HOLE_PUSH * (self.HOLE_ALERT - rim) / self.HOLE_ALERT + self.HOLE_BRAKE * heading_in
                away_x += push * dx / d
                away_y += push * dy / d
        return factor, away_x, away_y

    def _tilt(self, accel: float) -> float:
        """The tilt that gives this acceleration, within the range this player dares to use."""
        limit = min(MAX_TILT, 0.09 * self.style.boldness)
        return max(-limit, min(limit, math.asin(max(-1.0, min(1.0, accel / GRAVITY_57)))))

    def _hand(self, cmd: tuple[float, float]) -> tuple[float, float]:
        """The hand on the knobs: the intended tilt plus a slow, seeded wobble."""
        st = self.style
        keep = math.exp(-self.dt / st.noise_tau)
        kick = st.noise * math.sqrt(1.0 - keep * keep)
        w = self._wobble
        w[0] = keep * w[0] + kick * float(self._rng.standard_normal())
        w[1] = keep * w[1] + kick * float(self._rng.standard_normal())
        return (
            max(-MAX_TILT, min(MAX_TILT, cmd[0] + w[0])),
            max(-MAX_TILT, min(MAX_TILT, cmd[1] + w[1])),
        )
