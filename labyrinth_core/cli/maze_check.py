"""`labyrinth check-maze`: can the ball get along each maze's marked path?"""

from __future__ import annotations

import argparse

from ..errors import LabyrinthError
from ..sim.maze import builtin_maze_names, load_maze
from ..sim.maze_check import DEFAULT_CELL, DEFAULT_CORRIDOR, passage_blockages
from .options import add_json, print_json


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "check-maze",
        help="check that the ball fits along a maze's marked path; exit 1 listing where it does not",
        description="Flood-fills the positions the ball's centre can take (touching no wall, over no hole, inside "
        "the frame) on a fine grid, in a corridor around the marked path, from the start to the goal, and lists "
        "every place along the path the ball cannot get past, with the two walls or holes that pinch it and the "
        "room they leave for the ball's centre (negative: the gap is narrower than the ball). A gap less than "
        "about one grid cell wider than the ball counts as blocked. --margin finds the tight spots: it demands "
        "every gap be that much wider than the ball. Exit status 1 if any maze is blocked.",
    )
    p.add_argument(
        "mazes",
        nargs="*",
        metavar="NAME_OR_FILE",
        help="built-in maze names or maze JSON files to check (default: every built-in maze)",
    )
    p.add_argument(
        "--margin",
        type=float,
        default=0.0,
        metavar="MM",
        help="demand gaps this many millimetres wider than the ball (default: %(default)s)",
    )
    p.add_argument(
        "--cell",
        type=float,
        default=DEFAULT_CELL * 1000,
        metavar="MM",
        help="grid spacing in millimetres (default: %(default)s)",
    )
    p.add_argument(
        "--corridor",
        type=float,
        default=DEFAULT_CORRIDOR * 1000,
        metavar="MM",
        help="how far from the marked path the ball may stray, millimetres (default: %(default)s)",
    )
    add_json(p, "print a JSON list, one entry per maze")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not 0 <= args.margin <= 20:
        raise LabyrinthError(f"--margin must be between 0 and 20 mm, got {args.margin}")
    if not 0.2 <= args.cell <= 5:
        raise LabyrinthError(f"--cell must be between 0.2 and 5 mm, got {args.cell}")
    if not 2 <= args.corridor <= 100:
        raise LabyrinthError(f"--corridor must be between 2 and 100 mm, got {args.corridor}")
    names = args.mazes or builtin_maze_names()
    mazes = [load_maze(n) for n in names]  # every name is checked before any work
    rows = []
    for name, maze in zip(names, mazes):
        found = passage_blockages(maze, cell=args.cell / 1000, corridor=args.corridor / 1000, margin=args.margin / 1000)
        rows.append(
            {
                "maze": maze.name,
                "source": name,
                "passable": not found,
                "blockages": [b.model_dump(mode="json") for b in found],
            }
        )
        if not args.json:
            print(f"{maze.name}: " + ("passable" if not found else f"{len(found)} blockage(s) along the marked path"))
            for b in found:
                print(f"  {b.describe()}")
    if args.json:
        print_json(rows)
    return 0 if all(r["passable"] for r in rows) else 1
