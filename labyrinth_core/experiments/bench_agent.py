"""Speed of the learner: one selection with subgoal, one action step, a whole headless game, and a
practice game (local tables, and LWPR) against an observation-only game."""

from __future__ import annotations

import gc
import time
from typing import NamedTuple

import numpy as np

from ..demos.store import DemoStore
from ..learning.agent import PrimitiveAgent
from ..learning.build import agent_from_instances, database_listing, observed_instances, pick_demos
from ..learning.config import LearnerConfig
from ..learning.memory import PrimitiveMemory
from ..learning.practice.config import PracticeLearnerConfig
from ..learning.practice.learner import PracticeLearner
from ..learning.practice.loop import play_game
from ..learning.subgoal import decide
from ..segmentation.primitives import PrimitiveInstance
from ..sim.game import Game
from ..sim.maze import Maze, load_maze


def memory_of_size(instances: list[PrimitiveInstance], size: int, rng: np.random.Generator) -> PrimitiveMemory:
    """A memory of exactly `size` instances drawn from the observed ones (repeated, with their
    start states jittered by 1 mm and 1 cm/s so no two are tied, when there are fewer)."""
    pick = rng.permutation(len(instances))
    out = [instances[i] for i in pick[:size]]
    while len(out) < size:
        src = instances[int(rng.integers(len(instances)))]
        jitter = rng.normal(0.0, [0.001, 0.001, 0.01, 0.01, 0.001, 0.001])
        out.append(
            PrimitiveInstance(
                src.kind,
                src.start,
                src.end,
                src.state + jitter,
                src.subgoal,
                src.states,
                src.commands,
                src.walls,
                src.normals,
                src.game_id,
            )
        )
    return PrimitiveMemory(out)


def time_selection(memory: PrimitiveMemory, queries: np.ndarray, config: LearnerConfig, repeats: int = 5) -> float:
    """µs per selection + subgoal (median over repeats of the mean over the queries)."""
    sg = config.subgoal
    runs = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        for q in queries:
            decide(memory, q, sg.neighbours, sg.kernel_width)
        runs.append((time.perf_counter() - t0) / len(queries) * 1e6)
    return float(np.median(runs))


def time_agent_game(maze: Maze, agent: PrimitiveAgent, seed: int) -> dict:
    """One headless game under the game protocol (recorded, like `labyrinth play`), timing every act()."""
    game = Game(maze, progress=agent.path)  # the agent's path table: building another takes longer than a game
    obs = game.reset()
    agent.reset(seed)
    act_times: list[float] = []
    began: list[bool] = []
    clock = time.perf_counter
    t_start = clock()
    while not game.done:
        n = len(agent.log.records)
        t0 = clock()
        cx, cy = agent.act(obs)
        act_times.append(clock() - t0)
        began.append(len(agent.log.records) != n)
        game.step(cx, cy)
        obs = game.observation()
    wall = clock() - t_start
    a = np.array(act_times) * 1e6
    b = np.array(began)
    return {
        "wall_s": wall,
        "play_time": game.play_time,
        "steps": game.steps,
        "completed": game.completed,
        "action_us": float(a[~b].mean()) if (~b).any() else float("nan"),
        "act_with_selection_us": float(a[b].mean()) if b.any() else float("nan"),
    }


def cpu_and_game_seconds(maze: Maze, agent: PrimitiveAgent, seed: int) -> tuple[float, float, int]:
    """This process's CPU seconds, the game seconds and the agent's decisions (primitives begun) of one
    unrecorded headless game (as the experiments play them): CPU time, so other work on a shared
    machine moves it less."""
    t0 = time.process_time()
    game = play_game(maze, agent, seed=seed, game=Game(maze, progress=agent.path, record=False))
    return time.process_time() - t0, game.play_time, len(agent.log.records)


class PracticeCost(NamedTuple):
    ratio: float  # CPU seconds per game second, practice over observation-only
    observe_decisions_per_s: float  # decisions per game second, observation-only games ...
    practice_decisions_per_s: float  # ... and practice games (each decision is where practice's work is done)
    update_us: float  # CPU microseconds per update of the Q function (one per primitive that ended) ...
    ratio_without_update: float  # ... and the ratio with the updates' CPU time taken out: what the rest costs


class _TimedUpdates:
    """Wraps a Q function's `update`, adding up its calls and their CPU seconds."""

    def __init__(self, update) -> None:
        self._update, self.calls, self.seconds = update, 0, 0.0

    def __call__(self, *args, **kwargs):
        t0 = time.process_time()
        try:
            return self._update(*args, **kwargs)
        finally:
            self.seconds += time.process_time() - t0
            self.calls += 1


def practice_cost_ratio(
    maze: Maze,
    agent: PrimitiveAgent,
    games: int,
    seed: int,
    config: PracticeLearnerConfig | None = None,
    warm_games: int = 0,
) -> PracticeCost:
    """What a practice game (learning on; local tables by default) costs per game second over an
    observation-only game of the same agent (CPU seconds per game second over all games of each
    kind), the games of each kind taken in turn so a change in the machine's load hits both.

    The learner first practises `warm_games` untimed games: a fresh learner has no Q to ask, and an
    LWPR learner's cost grows with its receptive fields, so a ratio from fresh understates what
    the games of a 300-game practice run cost. `labyrinth bench agent --warm-games 0` against the
    default (100) shows by how much."""
    learner = PracticeLearner.attach(agent, config)
    for i in range(warm_games):
        play_game(maze, agent, seed=seed + 10_000 + i, game=Game(maze, progress=agent.path, record=False))
    # The set-up's garbage collected now: a full collection scans every object of the process (the demo
    # database, ~0.1 s on brio-medium's) and would otherwise fall into whichever timed game came next.
    gc.collect()
    updates = learner.q.update = _TimedUpdates(learner.q.update)  # the timed games' updates (the timer: < 1 µs)
    observe, practice = [], []
    for i in range(games):
        agent.practice = None
        observe.append(cpu_and_game_seconds(maze, agent, seed + i))
        agent.practice = learner
        practice.append(cpu_and_game_seconds(maze, agent, seed + i))
    agent.practice = None
    del learner.q.update
    (observe_cpu, observe_play, observe_n), (practice_cpu, practice_play, practice_n) = (
        np.sum(r, axis=0) for r in (observe, practice)
    )
    observe_rate = float(observe_cpu / observe_play)
    return PracticeCost(
        float(practice_cpu / practice_play) / observe_rate,
        float(observe_n / observe_play),
        float(practice_n / practice_play),
        updates.seconds / max(updates.calls, 1) * 1e6,
        float((practice_cpu - updates.seconds) / practice_play) / observe_rate,
    )


def bench_agent(
    maze_name: str = "brio-medium",
    demos: int = 5,
    games: int = 10,
    seed: int = 0,
    demos_dir: str | None = None,
    memory_size: int = 1500,
    queries: int = 2000,
    database_games: int | None = None,
    warm_games: int = 100,
) -> dict:
    """The figures of `labyrinth bench agent`: selection_us, action_us, realtime_factor,
    practice_cost_ratio (local tables), practice_cost_ratio_lwpr (each after `warm_games` practice
    games), and context (skipped_files: the database's unreadable files, each {path, reason})."""
    maze = load_maze(maze_name)
    store = DemoStore(demos_dir)
    usable, skipped = database_listing(store, maze)
    entries = usable[:database_games]
    rng = np.random.default_rng(seed)
    all_games = [store.load(e.id, maze) for e in entries]
    pool = observed_instances(all_games, maze)
    config = LearnerConfig()
    memory = memory_of_size(pool, memory_size, rng)
    states = np.concatenate([np.concatenate([g.position, g.velocity, g.tilt], axis=1) for g in all_games])
    q = states[rng.choice(len(states), size=min(queries, len(states)), replace=False)]
    selection_us = time_selection(memory, q, config)

    picked = {e.id for e in pick_demos(entries, demos, np.random.default_rng(seed))}
    instances = [p for p in pool if p.game_id in picked] or observed_instances(
        [g for g in all_games if g.id in picked], maze
    )
    agent = agent_from_instances(maze, instances, config)
    gc.collect()  # as in practice_cost_ratio
    runs = [time_agent_game(maze, agent, seed + i) for i in range(games)]
    cost_ratio = practice_cost_ratio(maze, agent, games, seed, warm_games=warm_games)
    cost_ratio_lwpr = practice_cost_ratio(maze, agent, games, seed, PracticeLearnerConfig(q="lwpr"), warm_games)
    wall = sum(r["wall_s"] for r in runs)
    play = sum(r["play_time"] for r in runs)
    return {
        "selection_us": round(selection_us, 2),
        "action_us": round(float(np.median([r["action_us"] for r in runs])), 2),
        "realtime_factor": round(play / wall, 1),
        "practice_cost_ratio": round(cost_ratio.ratio, 3),
        "practice_cost_ratio_lwpr": round(cost_ratio_lwpr.ratio, 3),
        # a practice game's extra cost is paid per decision, and practised agents decide more often
        "decisions_per_game_s": {
            "observe": round(cost_ratio.observe_decisions_per_s, 3),
            "tables": round(cost_ratio.practice_decisions_per_s, 3),
            "lwpr": round(cost_ratio_lwpr.practice_decisions_per_s, 3),
        },
        # the Q functions' updates (Eq. 5, after every primitive), in CPU time: each update's cost, and the
        # ratios they would leave if they cost nothing (how much of each ratio is the update's)
        "practice_update_us": {"tables": round(cost_ratio.update_us, 1), "lwpr": round(cost_ratio_lwpr.update_us, 1)},
        "practice_cost_ratio_without_update": {
            "tables": round(cost_ratio.ratio_without_update, 3),
            "lwpr": round(cost_ratio_lwpr.ratio_without_update, 3),
        },
        "act_with_selection_us": round(float(np.median([r["act_with_selection_us"] for r in runs])), 2),
        "steps_per_s": round(sum(r["steps"] for r in runs) / wall),
        "memory_instances": len(memory),
        "observed_instances": len(pool),
        "agent_instances": len(agent.memory),
        "agent_demos": demos,
        "games": games,
        "practice_warm_games": warm_games,
        "games_completed": sum(r["completed"] for r in runs),
        "maze": maze.name,
        "targets": {
            "selection_us": "<= 100",
            "action_us": "<= 30",
            "realtime_factor": ">= 600",
            "practice_cost_ratio": "<= 1.3",
            "practice_cost_ratio_lwpr": "<= 1.3",
        },
        "skipped_files": [b.to_json() for b in skipped],
    }
