"""`bench gym`'s measurement: the native vector env beside gymnasium's SyncVectorEnv of single envs.

Both come from `gymnasium.make_vec("labyrinth/Labyrinth-v0", num_envs=N, ...)`, one with
`vectorization_mode="vector_entry_point"` (`sim.vector_env.LabyrinthVectorEnv` on the batched
game), the other with `"sync"` (N `LabyrinthEnv`s stepped one after another, each in the checker
and order wrappers `gymnasium.make` puts around it: the sync env as a user gets it). They are reset with
the same seed and stepped with the same uniformly random actions from one seeded generator, so
they play the very same games (the native env equals the sync one to the bit; the figures say
whether the last observations agreed) and do the same work, autoresets included.

Each figure is the best of several rounds of the same number of steps, the two envs taken in
turn, so that other load on the machine hits both alike; by default timed by this process's CPU
time. A rate counts sub-environment steps: N per vector step.
"""

from __future__ import annotations

import platform
from collections.abc import Callable
from typing import Any

import numpy as np

from ..errors import LabyrinthError
from ..sim.env import ENV_ID  # registers it with gymnasium, when that is installed
from ..sim.maze import Maze, load_maze
from .bench_sim import CLOCKS

TARGET_RATIO = 3.0
MODES = ("vector_entry_point", "sync")


def _gymnasium() -> Any:
    try:
        import gymnasium  # lazy: gymnasium is optional (the extra `gym`)
    except ImportError:
        raise LabyrinthError("bench gym needs gymnasium: pip install 'labyrinth[gym]'") from None
    return gymnasium


def _timed_steps(envs: Any, actions: np.ndarray, clock: Callable[[], float]) -> float:
    """Step `envs` through `actions` (steps, N, 2); the seconds it took."""
    step = envs.step
    t0 = clock()
    for a in actions:
        step(a)
    return clock() - t0


def bench_gym(
    maze: Maze | str,
    num_envs: int = 32,
    round_steps: int = 300,
    rounds: int = 7,
    seed: int = 0,
    clock: str = "process",
) -> dict[str, Any]:
    """Sub-environment steps per second of both vector envs and their ratio; the flat figures `bench gym --json` prints."""
    gym = _gymnasium()
    maze = load_maze(maze) if isinstance(maze, str) else maze  # a name or a file: MazeError, once, for both
    timer = CLOCKS[clock]
    envs = {mode: gym.make_vec(ENV_ID, num_envs=num_envs, vectorization_mode=mode, maze=maze) for mode in MODES}
    space = envs["sync"].single_action_space
    rng = np.random.default_rng(seed)

    def actions() -> np.ndarray:
        return rng.uniform(space.low, space.high, (round_steps, num_envs, 2))

    for e in envs.values():
        e.reset(seed=seed)
    warm = actions()  # untimed: compiled kernels loaded, caches warm
    for e in envs.values():
        _timed_steps(e, warm, timer)
    best = dict.fromkeys(MODES, 0.0)
    for _ in range(rounds):
        batch = actions()
        for mode, e in envs.items():
            best[mode] = max(best[mode], round_steps * num_envs / max(_timed_steps(e, batch, timer), 1e-9))
    # One more step, with every sub-env's last observation compared: both played the same games.
    a = actions()[0]
    native_obs, sync_obs = (envs[mode].step(a)[0] for mode in MODES)
    same = bool(np.array_equal(native_obs, sync_obs))
    native, sync = best["vector_entry_point"], best["sync"]
    for e in envs.values():
        e.close()
    return {
        "maze": maze.name,
        "num_envs": num_envs,
        "steps_per_round": round_steps,
        "rounds": rounds,
        "seed": seed,
        "clock": clock,
        "native_steps_per_s": round(native),
        "sync_steps_per_s": round(sync),
        "ratio": round(native / sync, 3),
        "target_ratio": TARGET_RATIO,
        "same_observations": same,
        "gymnasium": gym.__version__,
        "python": platform.python_version(),
        "machine": platform.machine(),
    }
