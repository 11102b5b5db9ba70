"""The direct Q-learner: its update and soft-max against hand-computed values, its cells at their
edges, the action read from a recorded tilt change, and the observed-games pre-training."""

from __future__ import annotations

import math

import numpy as np
import pytest

from labyrinth_core.demos.gamefile import GameFile
from labyrinth_core.demos.store import DemoStore
from labyrinth_core.learning.build import database
from labyrinth_core.learning.direct.cells import CellKeys, StateCells
from labyrinth_core.learning.direct.config import DirectQConfig
from labyrinth_core.learning.direct.observed import Transitions, game_transitions, pretrain
from labyrinth_core.learning.direct.table import QTable, nearest_actions, softmax_choice, td_targets
from labyrinth_core.sim.game import Event
from labyrinth_core.sim.maze import Maze
from labyrinth_core.sim.progress import PathProgress

CFG = DirectQConfig()


def test_the_q_update_moves_a_fifth_of_the_way_to_the_target() -> None:
    table = QTable(CFG, 1, 100)
    (row,) = table.create([7])
    # r = -1, max Q(s') = Qinit: target = -1 + 0.999 * -500 = -500.5; Q = -500 + 0.2 * (-0.5) = -500.1
    target = td_targets(np.array([-1.0]), np.array([-1.0 + 0.999 * -500.0]), np.array([False]))
    table.update(np.array([row]), np.array([4]), target)
    assert table.q[row, 4] == pytest.approx(-500.1, abs=1e-12)
    assert np.all(table.q[row, [0, 1, 2, 3, 5, 6, 7, 8]] == -500.0)
    # A hole ends the look-ahead: the target is the -1000 alone; -500.1 + 0.2 * (-1000 + 500.1) = -600.08
    target = td_targets(np.array([-1000.0]), np.array([-1000.0 + 0.999 * 0.0]), np.array([True]))
    table.update(np.array([row]), np.array([4]), target)
    assert table.q[row, 4] == pytest.approx(-600.08, abs=1e-9)


def test_soft_max_picks_by_the_cumulative_weights_of_exp_q_minus_qinit_over_tau() -> None:
    # Q - Qinit = tau * ln 2 for action 4, 0 elsewhere: weights 1,1,1,1,2,1,1,1,1 (total 10),
    # cumulative 1,2,3,4,6,7,8,9,10: u picks the first action whose cumulative weight exceeds 10 u.
    q = np.full((1, 9), CFG.q_init)
    q[0, 4] += CFG.tau * math.log(2.0)
    for u, action in [(0.05, 0), (0.35, 3), (0.41, 4), (0.59, 4), (0.61, 5), (0.95, 8), (0.999999, 8)]:
        assert softmax_choice(q, np.array([u]), CFG.q_init, CFG.tau)[0] == action, u
    # All at Qinit: uniform. Far above the rest (Q = 0 near the goal): that action.
    assert softmax_choice(np.full((1, 9), CFG.q_init), np.array([0.5]), CFG.q_init, CFG.tau)[0] == 4
    q = np.full((1, 9), -1000.0)
    q[0, 2] = 0.0
    assert softmax_choice(q, np.array([0.999]), CFG.q_init, CFG.tau)[0] == 2


def test_the_frequencies_follow_the_soft_max_probabilities() -> None:
    q = np.full((1, 9), CFG.q_init) + np.arange(9) * 3.0
    u = np.random.default_rng(0).random(200_000)
    picks = softmax_choice(np.repeat(q, len(u), axis=0), u, CFG.q_init, CFG.tau)
    expected = np.exp((q[0] - CFG.q_init) / CFG.tau)
    expected /= expected.sum()
    assert np.allclose(np.bincount(picks, minlength=9) / len(u), expected, atol=0.004)


def test_cell_indices_at_cell_edges(maze: Maze) -> None:
    cells = StateCells(maze, CFG, 0.14)
    origin = cells.indices(np.zeros((6, 1)))[:, 0]

    def cell(x: float, y: float, vx: float, vy: float, tx: float, ty: float) -> list[int]:
        return (cells.indices(np.array([[x], [y], [vx], [vy], [tx], [ty]]))[:, 0] - origin).astype(int).tolist()

    assert origin[:2].tolist() == [0, 0]
    assert cell(0.03, 0.07, 0.1, -0.1, 0.01, -0.01) == [3, 7, 1, -1, 1, -1]  # an edge starts the cell above
    assert cell(0.0299999, 0.0699999, 0.0999, -0.0999, 0.00999, -0.00999) == [2, 6, 0, -1, 0, -1]
    # Tilts reached by steps of 0.01 sit on edges up to rounding: eleven steps are not 0.11.
    eleven_up = sum([0.01] * 11)
    assert eleven_up < 0.11 and math.floor(eleven_up / 0.01) == 10
    assert cell(0, 0, 0, 0, eleven_up, -eleven_up) == [0, 0, 0, 0, 11, -11]
    assert cell(0, 0, 0, 0, 0.14, -0.14) == [0, 0, 0, 0, 14, -14]  # the tilt limits are cells of their own
    # Off the field or beyond the speed limit: the outermost cells.
    top = cells.counts - 1 - origin.astype(int)
    assert cell(-0.5, 9.0, 7.0, -7.0, 0, 0)[:4] == [0, int(top[1]), int(top[2]), -int(origin[3])]
    keys = cells.keys(np.array([[0.03, 0.0299999], [0.07, 0.07], [0, 0], [0, 0], [0, 0], [0, 0]]))
    assert keys[0] != keys[1] and 0 <= keys.min() and keys.max() < cells.n_cells


def test_the_action_is_the_nearest_of_the_nine_tilt_changes() -> None:
    changes = np.array([[0.01, -0.01], [0.004, 0.006], [0.0, 0.0], [-0.03, 0.02], [-0.0051, 0.0049]])
    # action = 3 * (x step + 1) + (y step + 1)
    assert nearest_actions(changes, 0.01).tolist() == [6, 5, 4, 2, 1]


@pytest.fixture(scope="module")
def demo_transitions(maze: Maze) -> tuple[Transitions, GameFile]:
    store = DemoStore()
    entry = database(store, maze, "teacher")[0]
    game = store.load(entry.id, maze)
    cells = StateCells(maze, CFG, 0.14)
    return game_transitions(game, maze, cells, CFG, PathProgress(maze)), game


def test_a_recorded_game_gives_one_transition_per_step(demo_transitions: tuple[Transitions, GameFile]) -> None:
    t, game = demo_transitions
    assert len(t.keys) == len(t.actions) == len(t.rewards) == game.steps
    assert np.array_equal(t.keys[1:][~t.terminal[:-1]], t.next_keys[:-1][~t.terminal[:-1]])
    # The action is the nearest tilt change to the recorded one (the board follows within a step).
    before = np.vstack([[game.meta.start.tilt], game.tilt[:-1]])
    change = game.tilt - before
    dx, dy = t.actions // 3 - 1, t.actions % 3 - 1
    clear = np.all(np.abs(change) <= 0.015, axis=1)
    assert np.all(np.abs(change[clear, 0] - 0.01 * dx[clear]) <= 0.005 + 1e-12)
    assert np.all(np.abs(change[clear, 1] - 0.01 * dy[clear]) <= 0.005 + 1e-12)
    assert t.terminal[-1] and t.rewards[-1] == 0.0  # the teacher reached the goal
    assert np.all(t.rewards[t.terminal[:-1].nonzero()[0]] == -1000.0)


def test_twenty_passes_are_twenty_updates_of_every_transition(demo_transitions: tuple[Transitions, GameFile]) -> None:
    t, _ = demo_transitions
    once, twenty = QTable(CFG, 2, 10**12), QTable(CFG, 2, 10**12)
    for _ in range(20):
        pretrain(once, 1, [t], 1)
    assert pretrain(twenty, 1, [t], 20) == 20 * len(t.keys)
    assert all(np.array_equal(a, b) for a, b in zip(once.export(), twenty.export()))
    assert twenty.cells_of().tolist() == [0, len(set(t.keys.tolist()))]  # a cell per state seen, learner 1's only


def test_pre_training_one_transition_converges_as_the_closed_form() -> None:
    # One transition into a hole, 20 times: Q = r + (Qinit - r)(1 - alpha)^20.
    hole = Transitions(np.array([5]), np.array([4]), np.array([-1000.0]), np.array([6]), np.array([True]))
    table = QTable(CFG, 1, 100)
    pretrain(table, 0, [hole], 20)
    assert table.q[table.index.get(5), 4] == pytest.approx(-1000.0 + 500.0 * 0.8**20, rel=1e-12)
    assert table.cells == 1  # the state after it was never updated: no cell


def test_a_fall_that_does_not_end_the_look_ahead_looks_ahead_from_where_the_ball_is_put_back(
    demo_transitions: tuple[Transitions, GameFile], maze: Maze
) -> None:
    _, clean = demo_transitions
    # The teacher never falls: say it fell at step 300, as the recorder would have.
    events = clean.events.copy()
    events[300] |= Event.HOLE
    game = clean.model_copy(update={"arrays": {**clean.arrays, "events": events}})
    cfg = CFG.model_copy(update={"hole_ends_lookahead": False})
    cells, progress = StateCells(maze, CFG, 0.14), PathProgress(maze)
    ends = game_transitions(game, maze, cells, CFG, progress)
    goes_on = game_transitions(game, maze, cells, cfg, progress)
    assert (ends.rewards == -1000.0).nonzero()[0].tolist() == [300]
    assert ends.terminal[300] and not goes_on.terminal[300] and goes_on.terminal[-1]
    assert np.array_equal(goes_on.next_keys, ends.next_keys)  # the next cell is where the ball was put back
    put_back = game_transitions(clean, maze, cells, CFG, progress).keys[301]
    assert goes_on.next_keys[300] == goes_on.keys[301] != put_back  # ... ahead on the path, not where it rolled on to
    # One fall into a known cell: the target is -1000 + 0.999 * max Q(put back) = -1000 + 0.999 * -500.
    fall = Transitions(np.array([5]), np.array([4]), np.array([-1000.0]), np.array([6]), np.array([False]))
    table = QTable(cfg, 1, 100)
    table.create([6])
    pretrain(table, 0, [fall], 1)
    assert table.q[table.index.get(5), 4] == pytest.approx(-500.0 + 0.2 * (-1000.0 - 499.5 + 500.0), abs=1e-9)


def test_the_lockstep_keys_read_in_place_equal_the_cells_keys_plus_offsets(maze: Maze) -> None:
    cells = StateCells(maze, CFG, 0.14)
    rng = np.random.default_rng(2)
    n = 500
    states = np.concatenate(
        [rng.uniform(-0.05, 0.35, (2, n)), rng.uniform(-1.5, 1.5, (2, n)), rng.integers(-15, 16, (2, n)) * 0.01]
    )  # tilts on the lattice's edges, and beyond
    states[:, :50] = np.round(states[:, :50], 2)  # positions and speeds on cell edges too
    offsets = np.arange(n, dtype=np.int64) * cells.n_cells
    keys_of = CellKeys(cells, offsets)
    assert np.array_equal(keys_of(states[:4], states[4:]), cells.keys(states) + offsets)


def test_the_policy_stats_count_what_learning_moved_and_how_decided_each_cell_is() -> None:
    table = QTable(CFG, 2, 100)
    rows = table.create([3, 100 + 3, 50])  # learner 0's cell 3, learner 1's cell 3, learner 0's cell 50
    # row 0: one action 0.5 above Qinit (within 1), soft-max nearly uniform (p_best = e^0.05 / (8 + e^0.05))
    table.q[rows[0], 2] += 0.5
    # row 1: one action 30 above the rest: p_best = 1 / (1 + 8 e^-3) = 0.715; another 200 below
    table.q[rows[1], 7] += 30.0
    table.q[rows[1], 0] -= 200.0
    # row 2: two actions 5000 below Qinit: the best of the 7 untouched ties, p_best = 1/7
    table.q[rows[2], [1, 2]] -= 5000.0
    s = table.policy_stats(chunk=2)  # chunks of 2 rows: the counts add up across them
    assert s["cells"] == 3 and s["actions_tried"] == 5 and s["decided_cells"] == 1
    assert s["q_minus_init_edges"] == [-1000.0, -100.0, -10.0, -1.0, 1.0, 10.0, 100.0, 1000.0]
    # bins: < -1000 | -1000..-100 | -100..-10 | -10..-1 | -1..1 | 1..10 | 10..100 | 100..1000 | > 1000
    assert s["q_minus_init_counts"] == [2, 1, 0, 0, 1, 0, 1, 0, 0]
