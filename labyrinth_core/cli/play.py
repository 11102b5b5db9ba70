"""`labyrinth play`: one headless game with a built-in policy."""

from __future__ import annotations

import argparse

from ..demos.gamefile import GameMeta, save_game
from ..policies import make_policy, policy_help
from ..sim.game import GameRules, run_game
from ..sim.maze import load_maze
from .evaluate import check_maze
from .options import (
    add_deprecated,
    add_game_cap,
    add_json,
    add_maze,
    add_seed,
    check_output,
    game_cap_of,
    print_json,
    print_skipped,
)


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
    add_game_cap(p, "the game")
    p.add_argument("--npz", metavar="OUT.npz", help="write the game to this game file")
    add_deprecated(p, "--out", "--npz")
    add_json(p, "print the result as JSON (capped: the game reached --max-seconds)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    cap = game_cap_of(args)
    if args.npz:
        check_output("--npz", args.npz)  # the shipped database: `play` has no --demos-dir
    maze = load_maze(args.maze)
    policy = make_policy(args.policy)
    check_maze(policy, maze)
    print_skipped(getattr(policy, "skipped_files", []))  # what the agent policy could not read
    game = run_game(maze, policy, seed=args.seed, rules=GameRules(max_game_seconds=cap))
    result = game.result()
    if args.npz:
        save_game(args.npz, game, GameMeta.for_game(game, player=f"policy:{args.policy}:{args.seed}"))
    if args.json:
        print_json(
            {
                "maze": maze.name,
                "policy": args.policy,
                "seed": args.seed,
                "max_seconds": cap,
                "capped": not result.completed,
                **result.model_dump(),
            }
        )
    else:
        status = "reached the goal" if result.completed else f"gave up at the --max-seconds cap of {cap:g} s"
        print(
            f"{maze.name}, {args.policy} (seed {args.seed}): {status} after {result.time:.2f} s "
            f"({result.play_time:.2f} s play + {result.penalties} x {GameRules().penalty_seconds:.0f} s penalties: "
            f"{result.hole_falls} hole falls, {result.resets} no-progress resets)"
        )
        if args.npz:
            print(f"wrote {args.npz}")
    return 0
