"""A natively vectorised Gymnasium environment: N Labyrinth games stepped together on the batched simulator.

    import gymnasium as gym
    import labyrinth_core.sim.env  # registers "labyrinth/Labyrinth-v0"
    envs = gym.make_vec("labyrinth/Labyrinth-v0", num_envs=32, vectorization_mode="vector_entry_point")
    obs, info = envs.reset(seed=0)  # obs (32, 6); sub-env i's np_random seeded with 0 + i
    obs, rewards, terminated, truncated, info = envs.step(envs.action_space.sample())

or `LabyrinthVectorEnv(32, maze="brio-hard", rules=GameRules(max_game_seconds=60))` directly (the
keyword arguments of `LabyrinthEnv`, and `max_episode_steps`; `make_vec` passes its own on).

Each sub-environment is one `LabyrinthEnv` (same spaces, reward, events and info keys), and the
whole is what `gymnasium.vector.SyncVectorEnv` over N of them returns, observation for observation
and reward for reward, to the bit (a test): the boards run in `BatchedGame`, whose physics and game
protocol are `Game`'s arithmetic, and rewards, clocks and progress are computed here with
`LabyrinthEnv`'s operations as numpy ufuncs over the boards.

- Autoreset: Gymnasium's default, `AutoresetMode.NEXT_STEP` (`metadata["autoreset_mode"]`): the
  step after a sub-environment terminated or truncated resets it and returns its first
  observation, reward 0, terminated and truncated False, and its reset info; its action is ignored.
- Seeding: `reset(seed=s)` seeds sub-environment i's `np_random` with s + i, `reset(seed=[s0, s1,
  ...])` with the given seeds (None: unchanged), as SyncVectorEnv does; `np_random` and
  `np_random_seed` are tuples, one per sub-environment. The game itself has no randomness: the
  generators are for the caller's exploration.
- Infos: the keys of `LabyrinthEnv`'s info as arrays (N,), each with its `_key` mask, and "result"
  (a dict of arrays with masks) for the sub-environments whose game ended in this step, as
  SyncVectorEnv gathers them.
- `max_episode_steps` (which `make_vec` passes on, as it does to gymnasium's `TimeLimit` of each
  single env in the sync mode): a sub-environment is also truncated at that many steps of its
  episode, its game left unfinished (no "result" info).
- `reset(options={"reset_mask": mask})` resets only the sub-environments where the boolean array
  `mask` (N,) is True (the others play on; the infos have only the reset ones), as SyncVectorEnv
  does. No other option: the single env's "start" is not offered (the batched game starts every
  game at the maze start).

gymnasium is the optional extra `gym`: without it the class stands alone, with `env.Box` spaces
and the same methods.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from .batched_game import CAPPED, GOAL, HOLE, RESET, BatchedGame
from .env import REWARD_GOAL, REWARD_HOLE, REWARD_PER_CM, REWARD_PER_STEP, Box, LabyrinthEnv, env_spaces
from .game import GameResult, GameRules
from .maze import DEFAULT_MAZE, Maze, load_maze
from .physics import PhysicsConfig

try:  # the optional extra `gym`
    from gymnasium.error import ResetNeeded as _ResetNeeded
    from gymnasium.utils import seeding as _seeding
    from gymnasium.vector import VectorEnv as _VectorEnv
    from gymnasium.vector.utils import batch_space as _batch_space
    from gymnasium.vector.vector_env import AutoresetMode as _AutoresetMode
except ImportError:  # pragma: no cover - exercised only without the extra
    _VectorEnv = None
    _seeding = None
    _ResetNeeded = RuntimeError
    _AutoresetMode = None
    _batch_space = None

_Base: Any = _VectorEnv if _VectorEnv is not None else object
_RESULT_KEYS = tuple(GameResult.model_fields)


def _new_rng(seed: int | None) -> tuple[np.random.Generator, int]:
    """A generator and its seed, as `gymnasium.utils.seeding.np_random` makes them."""
    if _seeding is not None:
        return _seeding.np_random(seed)
    seq = np.random.SeedSequence(seed)  # pragma: no cover - without gymnasium
    return np.random.Generator(np.random.PCG64(seq)), int(seq.entropy)  # pragma: no cover


class LabyrinthVectorEnv(_Base):
    """num_envs Labyrinth games in lockstep; see the module docstring."""

    metadata: ClassVar[dict[str, Any]] = {
        **LabyrinthEnv.metadata,
        "autoreset_mode": _AutoresetMode.NEXT_STEP if _AutoresetMode is not None else "NextStep",
    }
    render_mode = None
    closed = False

    def __init__(
        self,
        num_envs: int = 1,
        maze: Maze | str = DEFAULT_MAZE,
        rules: GameRules | None = None,
        physics: PhysicsConfig | None = None,
        max_episode_steps: int | None = None,
    ) -> None:
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs must be a whole number of at least 1, got {num_envs!r}")
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, (int, np.integer))
            or max_episode_steps < 1
        ):
            raise ValueError(f"max_episode_steps must be a whole number of at least 1, got {max_episode_steps!r}")
        self.max_episode_steps = None if max_episode_steps is None else int(max_episode_steps)
        self.num_envs = n = int(num_envs)
        self.maze = load_maze(maze) if isinstance(maze, str) else maze
        self.game = game = BatchedGame(self.maze, n, rules, physics)
        # The single env's spaces (the same bounds), and their batched forms.
        single = env_spaces(self.maze, game.sim.config)
        self.single_observation_space, self.single_action_space = single
        if _batch_space is not None:
            self.observation_space = _batch_space(self.single_observation_space, n)
            self.action_space = _batch_space(self.single_action_space, n)
        else:  # pragma: no cover - without gymnasium
            obs, act = single
            self.observation_space = Box(np.tile(obs.low, (n, 1)), np.tile(obs.high, (n, 1)))
            self.action_space = Box(np.tile(act.low, (n, 1)), np.tile(act.high, (n, 1)))
        self._length = game.progress.length
        self._penalty = game.rules.penalty_seconds
        self._s = np.zeros(n)  # each board's progress where its ball is now (LabyrinthEnv._s)
        self._autoreset = np.zeros(n, dtype=bool)  # boards whose game ended in the last step
        self._started = False
        self._rngs: list[np.random.Generator | None] = [None] * n
        self._seeds: list[int | None] = [None] * n
        self._all = np.arange(n).tolist()

    # -- the Gymnasium protocol ---------------------------------------------------------

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start a new game on every board (or on those of options["reset_mask"]); seed sub-env i's
        np_random with seed + i (or seed[i])."""
        n = self.num_envs
        if seed is None:
            seeds: list[int | None] = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, bool):
            seeds = [int(seed) + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(f"a list of seeds needs one per sub-environment ({n}), got {len(seeds)}")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if options:
            raise ValueError(f"the vector env takes no reset options but reset_mask, got {sorted(options)}")
        if mask is None:
            boards = self._all
        else:
            mask = self._checked_mask(mask)
            boards = np.flatnonzero(mask).tolist()
        for i in boards:
            if seeds[i] is not None:
                self._rngs[i], self._seeds[i] = _new_rng(seeds[i])
        game = self.game
        game.start(boards)
        self._s[boards] = game.arc[boards]
        self._autoreset[boards] = False
        self._started = True
        return self._obs(), self._infos(np.zeros(n, dtype=np.int64), mask)

    def step(self, actions: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One control step of every board: (obs (N, 6), rewards, terminated, truncated, infos)."""
        if not self._started:
            raise _ResetNeeded("call reset() before step()")
        a = np.asarray(actions, dtype=np.float64)
        n = self.num_envs
        if a.shape != (n, 2):
            raise ValueError(f"actions must be {n} tilt commands [bx, by] (shape ({n}, 2)), got shape {a.shape}")
        if not np.isfinite(a).all():
            raise ValueError("actions must be finite")
        game = self.game
        restart = np.flatnonzero(self._autoreset).tolist()
        if self.max_episode_steps is not None:
            game.stop(restart)  # a board cut off by max_episode_steps was still playing: it waits as the others
        events = game.step(a)  # boards waiting for their autoreset hold their tilt, without events
        # LabyrinthEnv.step's reward, board by board: step_reward(events, arc length travelled).
        rewards = (game.arc_end - self._s) * 100.0 * REWARD_PER_CM + REWARD_PER_STEP
        terminated = np.zeros(n, dtype=bool)
        truncated = np.zeros(n, dtype=bool)
        ended: list[int] = []
        if game.eventful:
            rewards[(events & GOAL) != 0] = REWARD_GOAL
            rewards[(events & HOLE) != 0] = REWARD_HOLE
            terminated = (events & GOAL) != 0
            truncated = ((events & CAPPED) != 0) & ~terminated
            ended = np.flatnonzero(terminated | truncated).tolist()
        if self.max_episode_steps is not None:  # as gymnasium's TimeLimit: truncated, whatever else happened
            cut = game.steps >= self.max_episode_steps
            cut[restart] = False
            truncated = truncated | cut
        # After a hole or a reset the ball was moved forward: progress counts from there (game.arc).
        self._s[:] = game.arc
        events = events & (HOLE | RESET | GOAL)
        if restart:  # NEXT_STEP: the boards that ended last step begin a new game instead
            game.start(restart)
            self._s[restart] = game.arc[restart]
            rewards[restart] = 0.0
            events[restart] = 0
        infos = self._infos(events)
        if ended:
            self._add_results(infos, ended)
        self._autoreset = terminated | truncated
        return self._obs(), rewards, terminated, truncated, infos

    def render(self) -> None:
        return None

    def close_extras(self, **kwargs: Any) -> None:
        pass

    @property
    def np_random(self) -> tuple[np.random.Generator, ...]:
        """The sub-environments' generators (seeded by `reset(seed=...)`; random until then)."""
        for i, rng in enumerate(self._rngs):
            if rng is None:
                self._rngs[i], self._seeds[i] = _new_rng(None)
        return tuple(self._rngs)  # type: ignore[arg-type]

    @property
    def np_random_seed(self) -> tuple[int, ...]:
        self.np_random  # noqa: B018 - makes the missing generators
        return tuple(self._seeds)  # type: ignore[arg-type]

    # -- helpers ------------------------------------------------------------------------

    def _obs(self) -> np.ndarray:
        sim = self.game.sim
        return np.concatenate((sim.motion_rows, sim.tilt_rows)).T.copy()

    def _checked_mask(self, mask: Any) -> np.ndarray:
        """options["reset_mask"], checked as SyncVectorEnv checks it."""
        n = self.num_envs
        if not self._started:
            raise _ResetNeeded("reset every sub-environment (without reset_mask) before a partial reset")
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,):
            raise ValueError(f'options["reset_mask"] must be a numpy bool array of shape ({n},)')
        if not mask.any():
            raise ValueError('options["reset_mask"] must be True for at least one sub-environment')
        return mask

    def _infos(self, events: np.ndarray, mask: np.ndarray | None = None) -> dict[str, Any]:
        """LabyrinthEnv's info keys as arrays with their masks: every board has every key, or (after a
        partial reset) only the boards in `mask`, the others' values 0 as SyncVectorEnv leaves them."""
        game = self.game
        time = game.steps * game.dt
        values = {
            "events": events,
            "time": time,
            "clock": time + self._penalty * (game.hole_falls + game.resets),
            "hole_falls": game.hole_falls.copy(),
            "resets": game.resets.copy(),
            "progress_m": self._s.copy(),
            "to_go_m": self._length - self._s,
        }
        infos: dict[str, Any] = {}
        for key, value in values.items():
            if mask is None:
                infos[key] = value
                infos[f"_{key}"] = np.ones(self.num_envs, dtype=np.bool_)
            else:
                infos[key] = np.where(mask, value, np.zeros_like(value))
                infos[f"_{key}"] = mask.copy()
        return infos

    def _add_results(self, infos: dict[str, Any], boards: list[int]) -> None:
        """info["result"] (GameResult's fields as arrays with masks) for the boards whose game ended."""
        game, n = self.game, self.num_envs
        mask = np.zeros(n, dtype=np.bool_)
        mask[boards] = True
        arrays: dict[str, np.ndarray] = {}
        for b in boards:
            result = GameResult(
                completed=bool(game.events[b] & GOAL),
                time=round(float(infos["clock"][b]), 9),
                play_time=round(float(infos["time"][b]), 9),
                penalties=int(game.hole_falls[b] + game.resets[b]),
                hole_falls=int(game.hole_falls[b]),
                resets=int(game.resets[b]),
                steps=int(game.steps[b]),
            ).model_dump()
            for key, value in result.items():
                if key not in arrays:
                    arrays[key] = np.zeros(n, dtype=type(value))
                arrays[key][b] = value
        result_info: dict[str, Any] = {}
        for key in _RESULT_KEYS:
            result_info[key] = arrays[key]
            result_info[f"_{key}"] = mask.copy()
        infos["result"] = result_info
        infos["_result"] = mask


if _VectorEnv is None:  # pragma: no cover - without gymnasium, VectorEnv's close (and its `closed` flag)

    def _close(self: LabyrinthVectorEnv, **kwargs: Any) -> None:
        self.close_extras(**kwargs)
        self.closed = True

    LabyrinthVectorEnv.close = _close  # type: ignore[attr-defined]
