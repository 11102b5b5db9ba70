"""`labyrinth play`: one headless game with a built-in policy."""

from __future__ import annotations

import argparse
import math

from ..errors import LabyrinthError
from ..policies import make_policy, policy_help
from ..sim.game import GameRules, run_game
from ..sim.maze import load_maze
from .options import add_json, add_maze, add_seed, check_output, print_json, print_skipped


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "play",
        help="play one game headless with a policy and print the result",
        description="Play one game headless under the paper's rules (hole falls and 15 s without "
        "progress move the ball forward and add 10 s) and print its result.",
    )
    add_maze(p)
    p.add_argument("--policy", default="constant:0,0", help=f"policy to play: {policy_help()} (default: %(default)s)")
    add_seed(p, "seed for the policy's random choices (default: %(default)s)")
    p.add_argument(
        "--max-seconds",
        type=float,
        default=GameRules().max_game_seconds,
        help="give up when the game clock (penalties included) reaches this (default: %(default)s)",
    )
    p.add_argument("--out", help="write the game to this .npz file")
    add_json(p, "print the result as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not 0 < args.max_seconds < math.inf:
        raise LabyrinthError(f"--max-seconds must be a positive finite number, got {args.max_seconds}")
    if args.out:
        check_output("--out", args.out)  # the shipped database: `play` has no --demos-dir
    maze = load_maze(args.maze)
    policy = make_policy(args.policy)
    print_skipped(getattr(policy, "skipped_files", []))  # what the agent policy could not read
    game = run_game(maze, policy, seed=args.seed, rules=GameRules(max_game_seconds=args.max_seconds))
    result = game.result()
    if args.out:
        from ..demos.gamefile import GameMeta, save_game

        save_game(args.out, game, GameMeta.for_game(game, player=f"policy:{args.policy}:{args.seed}"))
    if args.json:
        print_json({"maze": maze.name, "policy": args.policy, "seed": args.seed, **result.model_dump()})
    else:
        status = "reached the goal" if result.completed else "gave up"
        print(
            f"{maze.name}, {args.policy} (seed {args.seed}): {status} after {result.time:.2f} s "
            f"({result.play_time:.2f} s play + {result.penalties} x {GameRules().penalty_seconds:.0f} s penalties: "
            f"{result.hole_falls} hole falls, {result.resets} no-progress resets)"
        )
        if args.out:
            print(f"wrote {args.out}")
    return 0
