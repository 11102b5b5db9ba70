"""A session's learner: plays one practice game at a time, and saves and loads its state as arrays.

`make_learner` builds the session's learner from its config and demonstrations:
- primitives / primitives2: the agent learned from observing the demonstrations, with a practice
  learner attached (the paper's reward, or the direct learner's for primitives2), as one trial of
  `experiment practice` is;
- direct / direct-observed: the tabular Q-learner on a batched game of one board, as one trial of
  `experiment compare` is (sessions/direct.py).

Game g's random numbers come from (config.seed, g) and the number of demonstrations alone, so a
learner loaded from a checkpoint taken after game g plays games g, g+1, ... exactly as one that
never stopped; and a session plays the games of trial 0 of the experiment it is one trial of
(`experiment practice` with k demonstrations and the same seed, `experiment compare` for direct).
"""

from __future__ import annotations

import time
from typing import Protocol

import numpy as np

from ..experiments.practice import _PRACTICE_KEY as PRACTICE_SEED_KEY
from ..experiments.trials import trial_seeds
from ..learning.agent import PrimitiveAgent
from ..sim.game import Game, Policy
from .config import SessionConfig
from .direct import DirectSessionLearner
from .store import GameRow
from .world import STATE_FORMAT, SessionWorld, check_meta, session_world, trajectory


class SessionLearner(Protocol):
    def play(self, game: int) -> tuple[GameRow, dict[str, np.ndarray] | None]:
        """Game `game` (0-based; the next one), learning on; its row and trajectory (t, x, y, tilt_x, tilt_y)."""
        ...

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        """Arrays and JSON-able meta for a checkpoint (no pickle), taken between games."""
        ...

    def load(self, arrays: dict[str, np.ndarray], meta: dict) -> None:
        """The state of a checkpoint, into a learner that has played no game yet."""
        ...

    def practised(self) -> PrimitiveAgent | Policy:
        """The practised player with learning frozen (to watch it play)."""
        ...


def game_seed(config: SessionConfig, game: int) -> int:
    """The seed of a primitive session's game `game`: from (seed, k demonstrations, game) alone, the
    seed of practice game `game` of trial 0 of `experiment practice` with k demonstrations (whose
    seeds are a prefix-stable stream: the first n are the same whatever the number of games)."""
    k = config.demos if config.demos is not None else len(config.demo_ids or ())
    return trial_seeds(config.seed, (k, 0, PRACTICE_SEED_KEY), game + 1)[1][game]


class PrimitiveSessionLearner:
    """The agent learned from observing the demonstrations, practising with a `PracticeLearner`."""

    def __init__(self, config: SessionConfig, demo_ids: list[str], world: SessionWorld | None = None) -> None:
        from ..learning.build import (  # lazy: the learning stack (numba kernels) loads only when a session plays
            agent_from_instances,
            observed_instances,
        )
        from ..learning.practice.learner import (
            PracticeLearner,  # lazy: the learning stack (numba kernels) loads only when a session plays
        )

        self.config = config
        self.world = w = world or session_world(config)
        games = [w.demos.load(i, w.maze) for i in demo_ids]
        self.agent = agent_from_instances(
            w.maze,
            observed_instances(games, w.maze, config.observation.segmenter),
            config.observation,
            name=f"agent:practice-{config.learner}",
            progress=w.progress,
            physics=w.physics,
        )
        # The config already carries q and the reward kind of the learner (SessionConfig normalises them).
        self.learner = PracticeLearner.attach(self.agent, config.practice)

    def play(self, game: int) -> tuple[GameRow, dict[str, np.ndarray] | None]:
        from ..learning.practice.loop import (
            play_game,  # lazy: the learning stack (numba kernels) loads only when a session plays
        )

        w = self.world
        t0 = time.perf_counter()
        played = play_game(
            w.maze,
            self.agent,
            seed=game_seed(self.config, game),
            game=Game(w.maze, w.rules, w.physics, progress=w.progress, record=True),
        )
        r = played.result()
        row = GameRow(
            game=game,
            time=r.time,
            completed=r.completed,
            hole_falls=r.hole_falls,
            resets=r.resets,
            primitives=len(self.agent.log.records),
            wall_s=round(time.perf_counter() - t0, 4),
        )
        rec = played.recording.arrays()
        return row, trajectory(rec["time"], rec["position"], rec["tilt"])

    def state(self) -> tuple[dict[str, np.ndarray], dict]:
        arrays, meta = self.learner.state_dict()
        return arrays, {"format": STATE_FORMAT, "learner": self.config.learner, "practice": meta}

    def load(self, arrays: dict[str, np.ndarray], meta: dict) -> None:
        from ..learning.practice.learner import (
            PracticeLearner,  # lazy: the learning stack (numba kernels) loads only when a session plays
        )

        check_meta(meta, self.config.learner)
        self.learner = PracticeLearner.from_state(self.agent, arrays, meta["practice"])

    def practised(self) -> PrimitiveAgent:
        self.learner.learning = False
        return self.agent

    def experience_scales(self) -> tuple[np.ndarray, np.ndarray]:
        """(positions (n, 2), practice's distance factor of each experience at its own stored state)."""
        from ..learning.practice.scaling import (
            distance_scale,  # lazy: the learning stack (numba kernels) loads only when a session plays
        )

        memory, learner = self.agent.memory, self.learner
        n = len(memory)
        q = learner.q.values(np.zeros((n, memory.states.shape[1])), np.arange(n))  # relative query 0
        return memory.states[:, :2].copy(), distance_scale(q, learner.config)


def make_learner(config: SessionConfig, demo_ids: list[str], world: SessionWorld | None = None) -> SessionLearner:
    """The session's learner, before its first game; `world`: the config's, if the caller has it."""
    if config.is_primitive:
        return PrimitiveSessionLearner(config, demo_ids, world)
    return DirectSessionLearner(config, demo_ids, world)
