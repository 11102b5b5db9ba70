"""The agent that learned from observation: selects a primitive, generates its subgoal, performs
it with the learned action generator, and selects again when it ends.

A primitive ends when
- its subgoal is reached (within a tolerance; a Corner also waits for the ball to settle), or
  the ball has gone past it along the way from the primitive's start;
- a critical event ends it, seen as an observer sees it (the ball's distance to the walls drawn
  on the board): the wall contact a Roll To Corner or Roll Off Wall runs along ends; a Guide or
  a Roll From Wall touches a wall it did not start on; the ball was moved (a hole fall or a
  no-progress reset puts it elsewhere with the board level, which no tilt can do in one step);
- or it has run for 4 s.

The agent logs, per step, which primitive ran (an index into `records`), and per primitive its
type, subgoal, the stored experiences it used and why it ended.

A practice learner (`practice`, see learning/practice/) may scale every experience's distance at
each decision, and hears how each primitive went when it ends.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..errors import PolicyError
from ..segmentation.primitives import PrimitiveInstance, PrimitiveType
from ..sim.game import Observation
from ..sim.maze import Maze
from ..sim.physics import PhysicsConfig
from ..sim.progress import PathProgress
from .actions import ActionGenerator, primitive_frame
from .config import LearnerConfig
from .contact import WallProximity
from .memory import PrimitiveMemory
from .practice.reward import Outcome
from .subgoal import Decision, decide

WALL_RIDING = (PrimitiveType.ROLL_TO_CORNER, PrimitiveType.ROLL_OFF_WALL)
PASSABLE = (PrimitiveType.GUIDE, PrimitiveType.ROLL_OFF_WALL, PrimitiveType.ROLL_FROM_WALL)
_NO_WALLS: frozenset[int] = frozenset()


@dataclass
class PrimitiveRecord:
    """One primitive the agent performed."""

    kind: PrimitiveType
    start_step: int
    start_state: np.ndarray
    subgoal: np.ndarray
    nearest: int  # the stored experience that chose the type
    used: np.ndarray  # the stored experiences averaged into the subgoal
    weights: np.ndarray
    frame: np.ndarray  # canonical frame (2x2)
    end_step: int = -1
    reason: str = ""

    def to_dict(self) -> dict:
        return {
            "kind": self.kind.value,
            "start_step": self.start_step,
            "end_step": self.end_step,
            "reason": self.reason,
            "start_state": [round(float(v), 6) for v in self.start_state],
            "subgoal": [round(float(v), 6) for v in self.subgoal],
            "nearest": self.nearest,
            "used": [int(i) for i in self.used],
            "weights": [round(float(w), 6) for w in self.weights],
        }


@dataclass
class AgentLog:
    records: list[PrimitiveRecord] = field(default_factory=list)
    step_primitive: list[int] = field(default_factory=list)  # per step: index into records

    def per_step(self, k: int) -> PrimitiveRecord:
        return self.records[self.step_primitive[k]]


class PracticeHook(Protocol):
    """What the agent asks of a practice learner."""

    def new_game(self) -> None: ...

    candidates: (
        int | None
    )  # experiences of each type, nearest by the observed distance, that practice re-ranks (None: all)

    def scale(self, query: np.ndarray, experiences: np.ndarray) -> np.ndarray:
        """The distance multipliers of these experiences at `query`."""
        ...

    def primitive_ended(self, record: PrimitiveRecord, outcome: Outcome, next_record: PrimitiveRecord | None) -> object:
        """`record` ended as `outcome`; `next_record` is the primitive chosen next (None: the game is over)."""
        ...


class PrimitiveAgent:
    """A `Policy` built from a memory of observed primitive instances."""

    def __init__(
        self,
        maze: Maze,
        memory: PrimitiveMemory,
        actions: ActionGenerator,
        config: LearnerConfig | None = None,
        physics: PhysicsConfig | None = None,
        name: str = "agent",
        progress: PathProgress | None = None,  # the maze's, if the caller has one: building it takes ~0.2 s
    ) -> None:
        self.maze = maze
        self.memory = memory
        self.actions = actions
        self.config = config or LearnerConfig()
        physics = physics or PhysicsConfig()
        self.name = name
        self.check_start = False  # the `--policy agent:` factory sets this: games must start at the maze's start
        self.dt = physics.dt
        self.max_tilt = physics.max_tilt
        self._tilt_jump = 1.5 * physics.max_tilt_rate * physics.dt + 1e-9
        term = self.config.termination
        self._timeout_steps = int(round(term.timeout / self.dt))
        self._min_steps = term.min_steps
        self._reach2 = term.reach_tolerance**2
        self._settle2 = term.settle_speed**2
        self._walls = WallProximity(maze, term.release_tolerance)
        self.path = progress or PathProgress(maze)  # the path line drawn on the board
        if self.memory.progress is None:
            self.memory.set_progress(self.path.arc_length_many(self.memory.states[:, :2]))
        self._on_tol = term.contact_tolerance
        self.practice: PracticeHook | None = None
        self.reset()

    @classmethod
    def from_instances(
        cls,
        maze: Maze,
        instances: list[PrimitiveInstance],
        config: LearnerConfig | None = None,
        seed: int = 0,
        memory_instances: list[PrimitiveInstance] | None = None,
        **kw,
    ) -> PrimitiveAgent:
        """Memory and action generator from observed instances (the memory may hold more entries,
        e.g. continuations of the same instances, than the action generator learns from)."""
        config = config or LearnerConfig()
        memory = PrimitiveMemory(memory_instances if memory_instances is not None else instances, config.metric)
        return cls(maze, memory, ActionGenerator(instances, config.action, seed), config, **kw)

    # --- the Policy protocol -------------------------------------------------------------------
    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)
        self._noise: list[list[float]] = []
        self._noise_at = 0
        self.log = AgentLog()
        # Per game: experiences that led to a fall or reset look farther away for the rest of the
        # game, so the agent does not repeat one failure until the clock runs out.
        self._avoid = np.ones(len(self.memory)) if self.config.failure_scale else None
        self._step = 0
        self._prev: tuple[float, ...] | None = None
        self._rec: PrimitiveRecord | None = None
        if self.practice is not None:
            self.practice.new_game()

    def act(self, obs: Observation) -> tuple[float, float]:
        x, y = obs.position
        vx, vy = obs.velocity
        tx, ty = obs.tilt
        s = (x, y, vx, vy, tx, ty)
        rec = self._rec
        if rec is None:
            if self.check_start and math.dist((x, y), self.maze.start) > 0.01:
                raise PolicyError(
                    f"this agent learned on maze {self.maze.name!r}, but the game starts at ({x:.3f}, {y:.3f}), not at "
                    f"its start {tuple(self.maze.start)}: learn on the maze you play (agent:maze=NAME)"
                )
            self._begin(s)
        else:
            reason = self._ended(s)
            if reason:
                rec.end_step = self._step
                rec.reason = reason
                moved = reason == "moved"
                if moved and self._avoid is not None:  # each experience once, the nearest too
                    behind = rec.used if rec.nearest in rec.used else np.append(rec.used, rec.nearest)
                    self._avoid[behind] *= self.config.failure_scale
                self._begin(s)
                if self.practice is not None:
                    last = self._prev if moved else s  # where the ball was before it was put back
                    self.practice.primitive_ended(
                        rec,
                        Outcome(
                            tuple(rec.start_state.tolist()),
                            last,
                            rec.end_step - rec.start_step,
                            timed_out=reason == "timeout",
                            moved=moved,
                        ),
                        self._rec,
                    )
        self._prev = s
        c0, c1 = self._command(s)
        noise = self.config.command_noise
        if noise > 0:
            if self._noise_at >= len(self._noise):
                # Python floats: the command goes on into the simulator, where numpy scalars cost ~5x more.
                self._noise = self._rng.normal(0.0, noise, (4096, 2)).tolist()
                self._noise_at = 0
            n = self._noise[self._noise_at]
            self._noise_at += 1
            c0 += n[0]
            c1 += n[1]
        m = self.max_tilt
        self.log.step_primitive.append(self._rec_index)
        self._step += 1
        return (m if c0 > m else -m if c0 < -m else c0, m if c1 > m else -m if c1 < -m else c1)

    def end_game(self, obs: Observation, completed: bool) -> None:
        """The game is over (`obs` its last observation): end the running primitive, and tell the
        practice learner (`completed`: the ball is in the goal)."""
        rec = self._rec
        if rec is None or rec.end_step >= 0:
            return
        rec.end_step = self._step
        rec.reason = "goal" if completed else "game_over"
        if self.practice is not None:
            last = (*obs.position, *obs.velocity, *obs.tilt)
            self.practice.primitive_ended(
                rec, Outcome(tuple(rec.start_state.tolist()), last, rec.end_step - rec.start_step, goal=completed), None
            )

    # --- choosing and ending primitives ------------------------------------------------------
    def decide(self, state: np.ndarray) -> Decision:
        sg = self.config.subgoal
        s = None if sg.progress_window is None else self.path.arc_length(float(state[0]), float(state[1]))
        practice = self.practice
        if practice is None:
            return decide(self.memory, state, sg.neighbours, sg.kernel_width, s, sg.progress_window, self._avoid)
        return decide(
            self.memory,
            state,
            sg.neighbours,
            sg.kernel_width,
            s,
            sg.progress_window,
            self._avoid,
            functools.partial(practice.scale, state),
            # None: every experience is re-ranked (the paper)
            len(self.memory) if practice.candidates is None else max(practice.candidates, sg.neighbours),
        )

    def _begin(self, s: tuple[float, ...]) -> None:
        state = np.array(s)
        dec = self.decide(state)
        contacts = self._walls.contacts(s[0], s[1])
        r = primitive_frame(self._normals(dec, contacts), state, dec.subgoal)
        rec = PrimitiveRecord(dec.kind, self._step, state, dec.subgoal, dec.nearest, dec.used, dec.weights, r)
        self.log.records.append(rec)
        self._rec = rec
        self._rec_index = len(self.log.records) - 1
        # what `_ended` asks of the type, every step
        self._passable = dec.kind in PASSABLE
        self._wall_riding = dec.kind in WALL_RIDING
        self._model = self.actions.models[dec.kind]
        # Python floats from here on: arithmetic on numpy scalars costs ~10 times more, to the same numbers.
        self._r = r00, r01, r10, r11 = tuple(r.ravel().tolist())
        self._g = g = tuple(dec.subgoal.tolist())
        # The action model's input, its last four entries (the subgoal's velocity and tilt in the
        # frame) fixed for the whole primitive; `_command` fills in the first six each step.
        self._features = np.empty(10)
        self._features[6:] = (
            r00 * g[2] + r01 * g[3],
            r10 * g[2] + r11 * g[3],
            r00 * g[4] + r01 * g[5],
            r10 * g[4] + r11 * g[5],
        )
        ux, uy = g[0] - s[0], g[1] - s[1]
        norm = math.hypot(ux, uy)
        self._u = (ux / norm, uy / norm) if norm > 1e-6 else None
        self._start_walls = {c[0] for c in contacts}
        self._touching = {c[0] for c in contacts if c[3] <= self._on_tol}
        self._touched = bool(self._touching)

    def _normals(self, dec: Decision, contacts: list) -> list[tuple[float, float]]:
        """The walls that define the primitive's frame: those the ball touches now, and any other
        wall of the experience it imitates (e.g. the wall ahead a Roll To Corner stops at)."""
        if dec.kind is PrimitiveType.GUIDE:
            return []
        seen = list(self.memory.instances[int(dec.used[0])].normals) if len(dec.used) else []
        here = [(c[1], c[2]) for c in contacts if c[3] <= self._on_tol]
        if not here:
            return seen
        out = list(here)
        for n in seen:
            if all(abs(n[0] * m[0] + n[1] * m[1]) < 0.9 for m in out):
                out.append(n)
        return out

    def _ended(self, s: tuple[float, ...]) -> str:
        p = self._prev
        if p is not None:
            jump = (s[0] - p[0] - p[2] * self.dt) ** 2 + (s[1] - p[1] - p[3] * self.dt) ** 2
            if jump > 0.005**2 or abs(s[4] - p[4]) > self._tilt_jump or abs(s[5] - p[5]) > self._tilt_jump:
                return "moved"  # the ball was put back on the path: a fall or a reset
        rec = self._rec
        n = self._step - rec.start_step
        if n < self._min_steps:
            return ""
        if n >= self._timeout_steps:
            return "timeout"
        kind = rec.kind
        g = self._g
        dx, dy = s[0] - g[0], s[1] - g[1]
        speed2 = s[2] * s[2] + s[3] * s[3]
        near = dx * dx + dy * dy <= self._reach2
        # Contact with hysteresis: a wall is touched within contact_tolerance and let go beyond
        # release_tolerance, so a ball skimming a wall does not flicker in and out of contact.
        contacts = self._walls.contacts(s[0], s[1])
        if contacts:
            on = {c[0] for c in contacts if c[3] <= self._on_tol}
            before = self._touching  # (before & the walls near) | on
            touching = on | {c[0] for c in contacts if c[0] in before} if before else on
        else:  # most steps: no wall near
            on = touching = _NO_WALLS
        self._touching = touching
        if kind is PrimitiveType.CORNER:  # the ball has settled at the subgoal, or against both walls
            if (near or len(touching) >= 2) and speed2 <= self._settle2:
                return "subgoal"
            return ""
        if near:
            return "subgoal"
        u = self._u
        if u is not None and self._passable and dx * u[0] + dy * u[1] > 0:
            return "passed"
        if self._wall_riding:
            if touching:
                self._touched = True
                if (
                    kind is PrimitiveType.ROLL_TO_CORNER
                    and len(touching) >= 2
                    and touching - self._start_walls
                    and speed2 <= self._settle2
                ):
                    return "corner"  # stopped against a wall it did not start on
            elif self._touched:
                return "contact_end"
        elif on - self._start_walls:
            return "contact_start"
        return ""

    def _command(self, s: tuple[float, ...]) -> tuple[float, float]:
        r00, r01, r10, r11 = self._r
        g = self._g
        a, b = g[0] - s[0], g[1] - s[1]
        f = self._features
        f[:6] = (
            r00 * a + r01 * b,
            r10 * a + r11 * b,
            r00 * s[2] + r01 * s[3],
            r10 * s[2] + r11 * s[3],
            r00 * s[4] + r01 * s[5],
            r10 * s[4] + r11 * s[5],
        )
        c0, c1 = self._model.predict_pair(f)
        return r00 * c0 + r10 * c1, r01 * c0 + r11 * c1
