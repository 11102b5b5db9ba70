"""`labyrinth mazes list|show`: the built-in mazes and maze files."""

from __future__ import annotations

import argparse

from ..errors import LabyrinthError
from ..sim.maze import builtin_maze_names, load_maze
from .options import add_json, print_json


def add_commands(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("mazes", help="list the built-in mazes, or draw one", description="List or draw mazes.")
    msub = p.add_subparsers(dest="mazes_command", metavar="ACTION")
    msub.required = True
    lp = msub.add_parser("list", help="list the built-in mazes")
    add_json(lp, "print a JSON list")
    lp.set_defaults(func=run_list)
    sp = msub.add_parser("show", help="describe a maze and optionally draw it")
    sp.add_argument("maze", metavar="NAME_OR_FILE", help="built-in maze name or maze JSON file")
    sp.add_argument("--png", metavar="OUT.png", help="write a top-view picture (walls, holes, path, start, goal)")
    add_json(sp, "print the summary as JSON")
    sp.set_defaults(func=run_show)


def _summary(name: str) -> dict:
    maze = load_maze(name)
    return {
        "name": maze.name,
        "description": maze.description,
        "holes": len(maze.holes),
        "walls": len(maze.walls),
        "path_length_m": round(maze.path_length, 4),
        "field_size_m": list(maze.field_size),
        "geometry_hash": maze.geometry_hash(),
    }


def run_list(args: argparse.Namespace) -> int:
    rows = [_summary(n) for n in builtin_maze_names()]
    if args.json:
        print_json(rows)
    else:
        for r in rows:
            print(f"{r['name']:<14} {r['holes']:>3} holes {r['walls']:>3} walls  path {r['path_length_m']:.2f} m  {r['description']}")
    return 0


def run_show(args: argparse.Namespace) -> int:
    summary = _summary(args.maze)
    if args.png:
        from ..viz.maze_picture import save_maze_png

        try:
            save_maze_png(load_maze(args.maze), args.png)
        except OSError as exc:  # a folder, a path under a file, a folder we cannot write
            raise LabyrinthError(f"cannot write --png {args.png}: {exc.strerror or exc}") from None
        except ValueError as exc:  # matplotlib: a suffix it cannot write
            raise LabyrinthError(f"--png {args.png}: {exc}") from None
    if args.json:
        print_json(summary)
    else:
        print(
            f"{summary['name']}: {summary['field_size_m'][0]} x {summary['field_size_m'][1]} m field, "
            f"{summary['walls']} walls, {summary['holes']} holes, path {summary['path_length_m']:.3f} m"
        )
        if args.png:
            print(f"wrote {args.png}")
    return 0
