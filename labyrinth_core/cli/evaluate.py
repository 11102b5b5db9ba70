"""`labyrinth eval`: a policy's games on a maze, their mean and spread, as LeRobot's eval reports a policy.

Any policy `play` knows, a practice session's player among them (`session:N`): N test games seeded
S, S+1, ..., learning frozen, under the paper's rules. Prints the mean, std, min, median and max of
the game time (penalties included), the hole falls and resets a game, and how many games reached
the goal or the --max-seconds cap.
"""

from __future__ import annotations

import argparse
import statistics

from tqdm import tqdm

from ..errors import PolicyError
from ..policies import make_policy, policy_help
from ..sim.game import GameRules, Policy, run_game
from ..sim.maze import Maze, load_maze
from .experiment_options import add_test_games
from .options import add_game_cap, add_json, add_maze, add_no_progress, add_seed, game_cap_of, print_json, print_skipped


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "eval",
        help="play a policy's test games and print their mean and spread",
        description=__doc__.split("\n\n", 1)[1].replace("\n", " "),
    )
    p.add_argument("--policy", default="constant:0,0", help=f"policy to play: {policy_help()} (default: %(default)s)")
    add_maze(p)
    add_test_games(p, "test games to play, seeded --seed, --seed + 1, ... (default: %(default)s)")
    add_seed(p, "seed of the first test game (default: %(default)s)")
    add_game_cap(p, "a game")
    add_no_progress(p)
    add_json(p, "print the figures and every game's result as one JSON object")
    p.set_defaults(func=run)


def check_maze(policy: Policy, maze: Maze) -> None:
    """A practised player knows only the maze it practised on (`trained_on`): another is refused."""
    trained_on = getattr(policy, "trained_on", None)
    if trained_on is not None and load_maze(trained_on).name != maze.name:
        raise PolicyError(f"the policy practised on maze {trained_on!r}, not {maze.name!r}: give --maze {trained_on}")


def evaluate(maze: Maze, policy: Policy, games: int, seed: int, cap: float, progress: bool = False) -> dict:
    """The figures of `games` games seeded seed, seed + 1, ...: mean, std (over games), min, median, max time."""
    rules = GameRules(max_game_seconds=cap)
    results = [
        run_game(maze, policy, seed=seed + i, rules=rules).result()
        for i in tqdm(range(games), desc="test games", unit="game", disable=not progress, leave=False)
    ]
    times = [r.time for r in results]
    return {
        "maze": maze.name,
        "games": games,
        "seed": seed,
        "max_seconds": cap,
        "mean_time": statistics.fmean(times),
        "std_time": statistics.pstdev(times),
        "min_time": min(times),
        "median_time": statistics.median(times),
        "max_time": max(times),
        "mean_falls": statistics.fmean(r.hole_falls for r in results),
        "mean_resets": statistics.fmean(r.resets for r in results),
        "completed": sum(r.completed for r in results),
        "capped": sum(not r.completed for r in results),
        "results": [{"seed": seed + i, **r.model_dump()} for i, r in enumerate(results)],
    }


def run(args: argparse.Namespace) -> int:
    if args.test_games < 1:
        raise PolicyError(f"--test-games must be at least 1, got {args.test_games}")
    maze = load_maze(args.maze)
    policy = make_policy(args.policy)
    check_maze(policy, maze)
    print_skipped(getattr(policy, "skipped_files", []))
    figures = evaluate(maze, policy, args.test_games, args.seed, game_cap_of(args), progress=not args.no_progress)
    if args.json:
        print_json({"policy": args.policy, **figures})
        return 0
    print(
        f"{maze.name}, {args.policy}: {figures['mean_time']:.2f} ± {figures['std_time']:.2f} s a game "
        f"(± the std over {figures['games']} games seeded {args.seed}..{args.seed + figures['games'] - 1}); "
        f"min {figures['min_time']:.2f}, median {figures['median_time']:.2f}, max {figures['max_time']:.2f} s; "
        f"{figures['mean_falls']:.2f} hole falls and {figures['mean_resets']:.2f} resets a game; "
        f"{figures['completed']} of {figures['games']} reached the goal"
        + (f", {figures['capped']} stopped at the {figures['max_seconds']:g} s cap" if figures["capped"] else "")
    )
    return 0
