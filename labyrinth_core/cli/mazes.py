"""`labyrinth mazes list|show`: the built-in mazes and maze files."""

from __future__ import annotations

import argparse

from ..sim.maze import builtin_maze_names, load_maze
from .options import add_json, check_output, command_group, picture_file, print_json, writing


def add_commands(sub: argparse._SubParsersAction) -> None:
    msub = command_group(sub, "mazes", "list the built-in mazes, or draw one", "List or draw mazes.", "ACTION")
    lp = msub.add_parser("list", help="list the built-in mazes")
    add_json(lp, "print a JSON list")
    lp.set_defaults(func=run_list)
    sp = msub.add_parser("show", help="describe a maze and optionally draw it")
    sp.add_argument("maze", metavar="NAME_OR_FILE", help="built-in maze name or maze JSON file")
    sp.add_argument(
        "--png", metavar="OUT.png", type=picture_file, help="write a top-view picture (walls, holes, path, start, goal)"
    )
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
            print(
                f"{r['name']:<14} {r['holes']:>3} holes {r['walls']:>3} walls  path {r['path_length_m']:.2f} m  {r['description']}"
            )
    return 0


def run_show(args: argparse.Namespace) -> int:
    summary = _summary(args.maze)
    if args.png:
        from ..viz.maze_picture import save_maze_png  # lazy: matplotlib loads only to draw

        check_output("--png", args.png)  # the shipped database: this command has no --demos-dir
        with writing("--png", args.png):  # a folder, a path under a file, a folder we cannot write
            save_maze_png(load_maze(args.maze), args.png)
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
