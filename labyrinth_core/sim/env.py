"""A Gymnasium-style environment: one game of the Labyrinth under the paper's rules.

    env = LabyrinthEnv("brio-medium")
    obs, info = env.reset(seed=0)
    obs, reward, terminated, truncated, info = env.step(np.array([0.02, -0.01]))

- observation: [x, y, vx, vy, tilt_x, tilt_y] (m, m/s, rad), float64, as `Observation.as_array()`
  (speeds are declared within ±VELOCITY_BOUND);
- action: the commanded tilt [bx, by] in radians, within ±max_tilt (the board follows it at
  its limited rate; values outside the box are clamped by the board, as a real one would);
- reward: the paper's direct Q-learning reward (section 4): distance travelled along the
  marked path in centimetres × 10 − 1 per step (negative when going backwards), −1000 for
  a fall into a hole, 0 on reaching the goal;
- an episode is one game: a hole fall or 15 s without progress moves the ball forward with
  a 10 s penalty and play goes on (`info["events"]` tells); `terminated` when the ball is in
  the goal region, `truncated` when the game clock (penalties included) reaches the cap.

With the optional extra `gym` (gymnasium) installed, `LabyrinthEnv` is a real
`gymnasium.Env` with `gymnasium.spaces.Box` spaces, registered as "labyrinth/Labyrinth-v0"
(with `vector_env.LabyrinthVectorEnv` as its natively vectorised form, which
`gymnasium.make_vec(ENV_ID, num_envs=N)` returns); without it the same class stands alone
with small Box stand-ins of the same interface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from .game import Event, Game, GameRules
from .maze import DEFAULT_MAZE, Maze, load_maze
from .physics import BoardState, PhysicsConfig
from .raster import TopView

try:  # the optional extra `gym`
    import gymnasium as _gym
    from gymnasium import spaces as _spaces
except ImportError:  # pragma: no cover - exercised only without the extra
    _gym = None
    _spaces = None

ENV_ID = "labyrinth/Labyrinth-v0"
REWARD_PER_CM = 10.0
REWARD_PER_STEP = -1.0
REWARD_HOLE = -1000.0
REWARD_GOAL = 0.0
# A marble that rolled the whole diagonal at the tilt limit moves at < 1 m/s: a generous box.
VELOCITY_BOUND = 5.0
_OPTION_KEYS = {"start"}
_START_KEYS = {"position", "velocity", "tilt"}


@dataclass(frozen=True)
class Box:
    """A box in R^n (the stand-in for gymnasium.spaces.Box when gymnasium is absent)."""

    low: np.ndarray
    high: np.ndarray
    dtype: type = np.float64

    @property
    def shape(self) -> tuple[int, ...]:
        return self.low.shape

    def contains(self, x: Any) -> bool:
        x = np.asarray(x)
        return x.shape == self.shape and bool(np.all(x >= self.low) and np.all(x <= self.high))

    def sample(self, rng: np.random.Generator | None = None) -> np.ndarray:
        """Uniform in the bounded directions, standard normal in unbounded ones."""
        rng = rng or np.random.default_rng()
        lo = np.where(np.isfinite(self.low), self.low, 0.0)
        hi = np.where(np.isfinite(self.high), self.high, 0.0)
        bounded = np.isfinite(self.low) & np.isfinite(self.high)
        return np.where(bounded, rng.uniform(lo, hi), rng.normal(size=self.shape)).astype(self.dtype)


def _box(low: np.ndarray, high: np.ndarray) -> Any:
    if _spaces is not None:
        return _spaces.Box(low=low, high=high, dtype=np.float64)
    return Box(low, high)


def env_spaces(maze: Maze, cfg: PhysicsConfig) -> tuple[Any, Any]:
    """The observation and action spaces of one board of this maze (Box, or gymnasium's Box)."""
    width, height = maze.field_size
    m = cfg.max_tilt
    v = VELOCITY_BOUND
    observation = _box(np.array([0.0, 0.0, -v, -v, -m, -m]), np.array([width, height, v, v, m, m]))
    return observation, _box(np.array([-m, -m]), np.array([m, m]))


def step_reward(events: Event, travelled_m: float) -> float:
    """The direct Q-learner's reward for one control step (paper, section 4)."""
    if events & Event.HOLE:
        return REWARD_HOLE
    if events & Event.GOAL:
        return REWARD_GOAL
    return travelled_m * 100.0 * REWARD_PER_CM + REWARD_PER_STEP


_Base: Any = _gym.Env if _gym is not None else object


class LabyrinthEnv(_Base):
    """One Labyrinth game per episode; see the module docstring for the spaces and reward."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 60}  # the control rate

    def __init__(
        self,
        maze: Maze | str = DEFAULT_MAZE,
        rules: GameRules | None = None,
        physics: PhysicsConfig | None = None,
        render_mode: str | None = None,
    ) -> None:
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self.render_mode = render_mode
        self.maze = load_maze(maze) if isinstance(maze, str) else maze
        self._view: TopView | None = None  # drawn on the first render
        self.game = Game(self.maze, rules, physics, record=False)
        self.observation_space, self.action_space = env_spaces(self.maze, self.game.sim.config)
        self._s = self.game.last_arc_length  # progress where the ball is now
        self._np_random_fallback: np.random.Generator | None = None

    # -- the Gymnasium protocol ---------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict]:
        """Start a new game. options: {"start": {"position": (x, y), "velocity": ..., "tilt": ...}}.

        The game itself has no randomness; `seed` seeds `np_random` (for the caller's
        exploration, as Gymnasium does) and is otherwise recorded only.
        """
        if _gym is not None:
            super().reset(seed=seed)
        elif seed is not None or self._np_random_fallback is None:
            self._np_random_fallback = np.random.default_rng(seed)
        start = self._start_from(options)
        self.game.reset(start)
        self._s = self.game.last_arc_length
        return self._obs(), self._info(Event(0))

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,):
            raise ValueError(f"action must be a tilt command [bx, by] (shape (2,)), got shape {a.shape}")
        bx, by = float(a[0]), float(a[1])
        if not (math.isfinite(bx) and math.isfinite(by)):
            raise ValueError(f"action must be finite, got [{bx}, {by}]")
        game = self.game
        if game.done:
            raise RuntimeError("the episode is over (terminated or truncated); call reset()")
        events = game.step(bx, by)
        reward = step_reward(events, game.last_arc_length - self._s)
        # After a hole or a reset the ball was moved forward: progress counts from there.
        self._s = (
            game.progress.arc_length(*game.sim.position)
            if events & (Event.HOLE | Event.RESET)
            else (game.last_arc_length)
        )
        terminated = game.completed
        truncated = game.given_up
        info = self._info(events)
        if terminated or truncated:
            info["result"] = game.result().model_dump()
        return self._obs(), reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """With render_mode "rgb_array": the board from above with the ball, uint8 (H, W, 3); else None."""
        if self.render_mode != "rgb_array":
            return None
        if self._view is None:
            self._view = TopView(self.maze)
        return self._view.frame(self.game.sim.position)

    def close(self) -> None:
        pass

    # -- helpers ------------------------------------------------------------------------

    def _obs(self) -> np.ndarray:
        sim = self.game.sim
        (x, y), (vx, vy), (tx, ty) = sim.position, sim.velocity, sim.tilt
        return np.array([x, y, vx, vy, tx, ty], dtype=np.float64)

    def _info(self, events: Event) -> dict[str, Any]:
        g = self.game
        return {
            "events": int(events),
            "time": g.play_time,
            "clock": g.clock,
            "hole_falls": g.hole_falls,
            "resets": g.resets,
            "progress_m": self._s,
            "to_go_m": g.progress.length - self._s,
        }

    def _start_from(self, options: dict[str, Any] | None) -> BoardState | None:
        if not options:
            return None
        unknown = set(options) - _OPTION_KEYS
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; known: {sorted(_OPTION_KEYS)}")
        start = options.get("start")
        if start is None:
            return None
        if isinstance(start, BoardState):
            return start
        if not isinstance(start, dict) or "position" not in start:
            raise ValueError(
                'options["start"] must be a BoardState or a dict with "position" (and optional "velocity", "tilt")'
            )
        unknown = set(start) - _START_KEYS
        if unknown:
            raise ValueError(f'unknown key(s) {sorted(unknown)} in options["start"]; known: {sorted(_START_KEYS)}')
        vals = {k: tuple(float(v) for v in start.get(k, (0.0, 0.0))) for k in _START_KEYS}
        for k, v in vals.items():
            if len(v) != 2 or not all(math.isfinite(c) for c in v):
                raise ValueError(f'options["start"]["{k}"] must be two finite numbers, got {start.get(k)!r}')
        width, height = self.maze.field_size
        x, y = vals["position"]
        if not (0.0 <= x <= width and 0.0 <= y <= height):
            raise ValueError(f'options["start"]["position"] {vals["position"]} is outside the {width}x{height} m field')
        m = self.game.sim.config.max_tilt
        if any(abs(t) > m for t in vals["tilt"]):
            raise ValueError(f'options["start"]["tilt"] {vals["tilt"]} exceeds the tilt limit {m} rad')
        return BoardState(vals["position"], vals["velocity"], vals["tilt"])


if _gym is None:  # pragma: no cover - without gymnasium, a seeded generator like gymnasium's

    def _np_random(self: LabyrinthEnv) -> np.random.Generator:
        if self._np_random_fallback is None:
            self._np_random_fallback = np.random.default_rng()
        return self._np_random_fallback

    LabyrinthEnv.np_random = property(_np_random)  # type: ignore[attr-defined]


def register() -> None:
    """Register ENV_ID with gymnasium (done on import when gymnasium is installed)."""
    if _gym is not None and ENV_ID not in _gym.registry:
        _gym.register(
            id=ENV_ID,
            entry_point="labyrinth_core.sim.env:LabyrinthEnv",
            vector_entry_point="labyrinth_core.sim.vector_env:LabyrinthVectorEnv",
        )


register()
