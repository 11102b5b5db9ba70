"""Direct Q-learners in lockstep: a trial's games do not depend on the trials beside it, and a run
stopped at game boundaries and resumed from its checkpoint plays on to the same numbers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from labyrinth_core.learning.direct import lockstep
from labyrinth_core.learning.direct.cells import StateCells
from labyrinth_core.learning.direct.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from labyrinth_core.learning.direct.config import DirectQConfig
from labyrinth_core.learning.direct.lockstep import LearnerRun, play_curves
from labyrinth_core.learning.direct.table import QTable
from labyrinth_core.sim.batched_game import BatchedGame
from labyrinth_core.sim.game import GameRules
from labyrinth_core.sim.maze import Maze

CFG = DirectQConfig()
RULES = GameRules(max_game_seconds=12.0)  # short games: the test is about bookkeeping, not learning


UNCAPPED = GameRules(max_game_seconds=3600.0)


def _setup(maze: Maze, seeds: list[tuple[int, ...]], games: int, rules: GameRules = RULES) -> tuple:
    game = BatchedGame(maze, len(seeds), rules)
    cells = StateCells(maze, CFG, game.sim.config.max_tilt)
    table = QTable(CFG, len(seeds), cells.n_cells)
    return game, cells, table, [LearnerRun(seed=s, games=games) for s in seeds]


def _learner_cells(table: QTable, b: int) -> dict[int, tuple[float, ...]]:
    lo = b * table.n_cells
    keys, q = table.export()
    return {k - lo: tuple(row) for k, row in zip(keys.tolist(), q) if lo <= k < lo + table.n_cells}


def test_a_trial_gives_the_same_numbers_alone_and_with_others(maze: Maze) -> None:
    seeds = [(0, 0, t) for t in range(3)]
    game, cells, table, runs = _setup(maze, seeds, 3)
    play_curves(game, cells, table, CFG, runs)
    alone_game, alone_cells, alone_table, (alone,) = _setup(maze, [seeds[1]], 3)
    play_curves(alone_game, alone_cells, alone_table, CFG, [alone])
    assert [g.time for g in runs[1].played] == [g.time for g in alone.played]
    assert runs[1].played == alone.played
    assert _learner_cells(table, 1) == _learner_cells(alone_table, 0)
    assert runs[0].played != runs[1].played  # the trials' streams differ
    assert table.cells_of().sum() == table.cells > 0


def test_a_run_resumed_from_its_checkpoint_plays_on_to_the_same_numbers(maze: Maze, tmp_path: Path) -> None:
    seeds = [(4, t) for t in range(2)]
    game, cells, table, runs = _setup(maze, seeds, 3)
    play_curves(game, cells, table, CFG, runs)
    # The same, stopped after the first game of each trial (pause), saved, and resumed in a new table.
    game2, cells2, table2, runs2 = _setup(maze, seeds, 3)
    play_curves(game2, cells2, table2, CFG, runs2, pause=lambda: True)
    assert [len(r.played) for r in runs2] == [1, 1]
    save_checkpoint(tmp_path / "c.npz", "abc", runs2, table2)
    game3, cells3, table3, runs3 = _setup(maze, seeds, 3)
    load_checkpoint(tmp_path / "c.npz", "abc", runs3, table3)
    assert runs3[0].played == runs2[0].played
    assert all(np.array_equal(a, b) for a, b in zip(table3.export(), table2.export()))
    play_curves(game3, cells3, table3, CFG, runs3)
    assert [r.played for r in runs3] == [r.played for r in runs]
    assert all(_learner_cells(table3, b) == _learner_cells(table, b) for b in range(2))
    with pytest.raises(CheckpointError, match="other settings"):
        load_checkpoint(tmp_path / "c.npz", "xyz", [LearnerRun(s, 3) for s in seeds], QTable(CFG, 2, cells.n_cells))


def test_learners_stop_at_their_number_of_games_and_count_their_steps(maze: Maze) -> None:
    game, cells, table, runs = _setup(maze, [(1, 0), (1, 1)], 2)
    runs[0].games = 1
    stats = play_curves(game, cells, table, CFG, runs)
    assert [len(r.played) for r in runs] == [1, 2]
    assert stats.learn_steps == sum(g.steps for r in runs for g in r.played)
    assert all(g.time >= RULES.max_game_seconds - 1e-9 or g.completed for r in runs for g in r.played)
    assert not np.any(game.playing)


def test_a_run_paused_between_games_plays_on_to_the_numbers_of_one_not_paused() -> None:
    """A checkpoint pauses the run: learners whose game ended wait, their balls idle, until every game
    under way has ended. The ball's reset must not carry what Chipmunk's solver left from where it
    waited (its position correction): it did, and 1 of 30 brio-medium learners began its third game
    0.009 nm off, which grew into different Q values and, within 40 games, different games."""
    from labyrinth_core.sim.maze import load_maze

    maze = load_maze("brio-medium")
    seeds = [(0, 0, t) for t in range(30)]
    game, cells, table, runs = _setup(maze, seeds, 3, UNCAPPED)
    play_curves(game, cells, table, CFG, runs)
    game2, cells2, table2, runs2 = _setup(maze, seeds, 3, UNCAPPED)
    while any(len(r.played) < r.games for r in runs2):
        play_curves(game2, cells2, table2, CFG, runs2, pause=lambda: True)
    assert [r.played for r in runs2] == [r.played for r in runs]
    assert all(_learner_cells(table2, b) == _learner_cells(table, b) for b in range(30))  # rows differ in order


def test_a_fall_changes_the_update_only_where_the_look_ahead_goes_on(maze: Maze) -> None:
    """With γ = 0 there is no look-ahead, so ending it at a fall or not must give the same table;
    with the paper's γ a fall's update differs, and so does everything learnt after it."""

    def learn(**change: object) -> tuple[QTable, LearnerRun]:
        cfg = CFG.model_copy(update=change)
        game, cells, table, (run,) = _setup(maze, [(3, 1)], 1, GameRules(max_game_seconds=60.0))
        play_curves(game, cells, table, cfg, [run])
        return table, run

    def cells(table: QTable) -> dict[int, tuple[float, ...]]:
        return _learner_cells(table, 0)

    (a, _), (b, _) = learn(gamma=0.0), learn(gamma=0.0, hole_ends_lookahead=False)
    assert cells(a) == cells(b)
    (ends, run), (goes_on, _) = learn(), learn(hole_ends_lookahead=False)
    assert sum(g.time for g in run.played) > sum(g.steps for g in run.played) / 60 + 5  # a fall's +10 s: it fell
    # each game's record counts its falls and resets: its clock is its play plus 10 s for each
    assert sum(g.falls for g in run.played) >= 1
    for g in run.played:
        assert g.time == pytest.approx(g.steps / 60 + 10.0 * (g.falls + g.resets), abs=1e-6)
    assert cells(ends) != cells(goes_on)


def test_a_reset_scores_nothing_special_unless_the_config_says_so(maze: Maze) -> None:
    """The paper's reward has no term for a reset (the ball moved on after 15 s without progress):
    that step is an ordinary one. `reset_reward` scores it (with γ = 0 the target is the reward
    alone, so the entry updated at the reset is pulled far below anything an ordinary step gives)."""

    def learn(**change: object) -> tuple[QTable, LearnerRun]:
        cfg = CFG.model_copy(update={"gamma": 0.0, **change})
        game, cells, table, (run,) = _setup(maze, [(3, 0)], 1, GameRules(max_game_seconds=40.0))
        play_curves(game, cells, table, cfg, [run])
        return table, run

    (paper, run), (scored, _) = learn(), learn(reset_reward=-1e6)
    assert run.played[0].resets >= 1 and run.played[0].falls == 0
    assert table_min(paper) > -600.0  # ordinary steps only: targets near 0, from Qinit -500
    assert table_min(scored) < -1e5  # 0.2 of the way to -1e6
    assert learn(reset_reward=None)[0].q.tolist() == paper.q.tolist()


def table_min(table: QTable) -> float:
    return float(table.export()[1].min())


def test_the_kernels_read_each_setting_at_its_named_index() -> None:
    """StepParams' fields and the index constants the kernels read them at agree, and `of` puts each
    of the config's numbers in its field."""
    assert [getattr(lockstep, f.upper()) for f in lockstep.StepParams._fields] == list(
        range(len(lockstep.StepParams._fields))
    )
    cfg = CFG.model_copy(update={"reset_reward": -7.0, "hole_ends_lookahead": False})
    params = lockstep.StepParams.of(cfg).array()
    assert params[lockstep.PER_M] == cfg.reward_per_cm * 100.0 and params[lockstep.TAU] == cfg.tau
    assert params[lockstep.HOLE_ENDS] == 0.0 and params[lockstep.RESET_SCORED] == 1.0
    assert params[lockstep.RESET_REWARD] == -7.0 and params[lockstep.Q_INIT] == cfg.q_init
