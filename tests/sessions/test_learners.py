"""The session learners: one game per call, state saved and loaded back to the same numbers."""

from __future__ import annotations

import numpy as np
import pytest

from labyrinth_core.demos.store import DemoStore
from labyrinth_core.learning.agent import PrimitiveAgent
from labyrinth_core.learning.practice.scaling import distance_scale
from labyrinth_core.sessions.config import SessionConfig, SessionConfigError
from labyrinth_core.sessions.direct import DirectSessionLearner, GreedyTablePolicy
from labyrinth_core.sessions.learners import PrimitiveSessionLearner, game_seed, make_learner
from labyrinth_core.sim.game import GameRules, Observation, Policy, run_game
from labyrinth_core.sim.maze import load_maze

MAZE = "brio-easy"
LEARNERS = ["primitives", "primitives2", "direct", "direct-observed"]
TRAJECTORY_KEYS = {"t", "x", "y", "tilt_x", "tilt_y"}


@pytest.fixture(scope="module")
def demo_ids() -> list[str]:
    return [e.id for e in DemoStore().list(MAZE)[:3]]


def config(learner: str, games: int = 4, **kw) -> SessionConfig:
    # Direct games are capped short: the untrained learner wanders for minutes of game time.
    cap = 600.0 if learner.startswith("primitives") else 20.0
    return SessionConfig(maze=MAZE, learner=learner, demos=3, games=games, max_game_seconds=cap, **kw)


def without_wall(rows) -> list[dict]:
    return [r.model_dump(exclude={"wall_s"}) for r in rows]


@pytest.mark.parametrize("learner", LEARNERS)
def test_a_loaded_learner_plays_on_as_one_that_never_stopped(learner: str, demo_ids: list[str]) -> None:
    cfg = config(learner)
    straight = make_learner(cfg, demo_ids)
    rows = [straight.play(g)[0] for g in range(4)]
    first = make_learner(cfg, demo_ids)
    before = [first.play(g)[0] for g in range(2)]
    arrays, meta = first.state()
    assert all(a.dtype != object for a in arrays.values())
    resumed = make_learner(cfg, demo_ids)
    resumed.load({k: v.copy() for k, v in arrays.items()}, meta)
    after = [resumed.play(g)[0] for g in (2, 3)]
    assert without_wall(before + after) == without_wall(rows)
    end_a, end_b = straight.state()[0], resumed.state()[0]
    assert end_a.keys() == end_b.keys()
    for k in end_a:
        np.testing.assert_array_equal(end_a[k], end_b[k], err_msg=k)


@pytest.mark.parametrize("learner", LEARNERS)
def test_a_game_gives_its_row_and_trajectory(learner: str, demo_ids: list[str]) -> None:
    row, path = make_learner(config(learner), demo_ids).play(0)
    assert row.game == 0 and row.wall_s > 0
    assert (row.primitives is None) == learner.startswith("direct")
    assert set(path) == TRAJECTORY_KEYS
    assert all(a.dtype == np.float32 and a.shape == path["t"].shape for a in path.values())
    # the last step's time is the play time: the row's time less 10 s per fall or reset
    assert path["t"][-1] + 10.0 * (row.hole_falls + row.resets) == pytest.approx(row.time, abs=1e-3)
    maze = load_maze(MAZE)
    assert np.all((path["x"] >= 0) & (path["x"] <= maze.field_size[0]))


def test_game_seeds_differ_by_game_and_learner() -> None:
    seeds = {game_seed(config(n), g) for n in LEARNERS for g in range(3)}
    assert len(seeds) == 12
    assert game_seed(config("primitives"), 1) == game_seed(config("primitives", games=9), 1)


def test_the_direct_learner_refuses_a_game_out_of_turn(demo_ids: list[str]) -> None:
    learner = make_learner(config("direct"), demo_ids)
    with pytest.raises(ValueError, match="stands at game 0"):
        learner.play(1)


def test_direct_observed_starts_from_the_demonstrations(demo_ids: list[str]) -> None:
    plain, observed = (DirectSessionLearner(config(n), demo_ids) for n in ("direct", "direct-observed"))
    assert len(plain.state()[0]["keys"]) == 0
    assert len(observed.state()[0]["keys"]) > 100  # cells the demonstrations visited


def test_a_checkpoint_of_another_learner_is_refused(demo_ids: list[str]) -> None:
    arrays, meta = make_learner(config("direct"), demo_ids).state()
    with pytest.raises(SessionConfigError, match="direct-observed"):
        make_learner(config("direct-observed"), demo_ids).load(arrays, meta)
    with pytest.raises(SessionConfigError, match="learner 'direct'"):
        make_learner(config("primitives"), demo_ids).load(arrays, meta)


def test_the_practised_agent_plays_with_learning_frozen(demo_ids: list[str]) -> None:
    learner = PrimitiveSessionLearner(config("primitives"), demo_ids)
    learner.play(0)
    agent = learner.practised()
    assert isinstance(agent, PrimitiveAgent)
    updates = learner.learner.updates
    game = run_game(agent.maze, agent, seed=3, rules=GameRules(max_game_seconds=120))
    assert game.steps > 0 and learner.learner.updates == updates


def test_the_greedy_table_policy_follows_the_best_action(demo_ids: list[str]) -> None:
    learner = DirectSessionLearner(config("direct-observed"), demo_ids)
    learner.play(0)
    policy = learner.practised()
    assert isinstance(policy, GreedyTablePolicy) and isinstance(policy, Policy)
    game = run_game(learner.world.maze, policy, rules=GameRules(max_game_seconds=10))
    assert game.steps > 0
    # At the start (a cell every demonstration visits) the command is the tilt plus the best action's step.
    table, cells, maze = learner.table, learner.cells, learner.world.maze
    obs = Observation(maze.start, (0.0, 0.0), (0.0, 0.0), 0.0)
    row = table.rows[int(table.global_keys(cells.keys(np.array([[*maze.start, 0, 0, 0, 0]], dtype=float).T))[0])]
    best = int(np.argmax(table.q[row]))
    step = learner.config.direct.tilt_step
    assert policy.act(obs) == pytest.approx(((best // 3 - 1) * step, (best % 3 - 1) * step))


def test_experience_scales_are_practice_at_each_experience_own_state(demo_ids: list[str]) -> None:
    learner = PrimitiveSessionLearner(config("primitives"), demo_ids)
    positions, scales = learner.experience_scales()
    assert positions.shape == (len(learner.agent.memory), 2) and np.all(scales == 1.0)
    for g in range(2):
        learner.play(g)
    positions, scales = learner.experience_scales()
    assert np.any(scales != 1.0)
    i = int(np.flatnonzero(scales != 1.0)[0])
    q = learner.learner.q_values(learner.agent.memory.states[i], np.array([i]))
    assert scales[i] == pytest.approx(distance_scale(q, learner.learner.config)[0])
    np.testing.assert_array_equal(positions, learner.agent.memory.states[:, :2])
