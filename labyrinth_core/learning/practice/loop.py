"""One game of an agent, told at the end that the game is over (so a practice learner can make
its last update: at the goal, Q_hat = 0)."""

from __future__ import annotations

from ...sim.game import Game, GameRules, run_game
from ...sim.maze import Maze
from ..agent import PrimitiveAgent


def play_game(
    maze: Maze, agent: PrimitiveAgent, seed: int | None = None, rules: GameRules | None = None, game: Game | None = None
) -> Game:
    game = run_game(maze, agent, seed=seed, rules=rules, game=game)
    agent.end_game(game.observation(), game.completed)
    return game
