"""The `labyrinth` command line.

Each feature module owns its subcommands: it defines `add_commands(subparsers)`, which adds
parsers whose `func` is called with the parsed arguments. User mistakes raise
`LabyrinthError` (or argparse errors) and print one line, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
from collections.abc import Sequence
from typing import Any

from ..errors import LabyrinthError

# Modules that contribute subcommands, in the order `--help` lists them.
COMMAND_MODULES = [
    "labyrinth_core.cli.mazes",
    "labyrinth_core.cli.play",
    "labyrinth_core.cli.bench",
    "labyrinth_core.cli.demos",
    "labyrinth_core.cli.teacher",
    "labyrinth_core.cli.segment",
    "labyrinth_core.cli.maze_check",
    "labyrinth_core.cli.learning",
    "labyrinth_core.cli.serve",
]


def print_json(data: Any) -> None:
    json.dump(data, sys.stdout, indent=2, sort_keys=False, default=str)
    sys.stdout.write("\n")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="labyrinth",
        description=(
            "Teach a marble maze to a learning agent by playing it, then watch it learn from "
            "observation and practice (Bentivegna, Atkeson & Cheng). Every command runs headless "
            "except `serve`, which opens the web app."
        ),
    )
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"labyrinth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    # Import every module first: some register policies (e.g. `agent:`) that others' help lists.
    modules = [importlib.import_module(name) for name in COMMAND_MODULES]
    for module in modules:
        module.add_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        result = args.func(args)
    except LabyrinthError as exc:
        print(f"labyrinth: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("labyrinth: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `labyrinth ... | head`: the reader left; that is not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 0
    return int(result or 0)

