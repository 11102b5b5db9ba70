"""The `labyrinth` command line: one parser tree, built here in the order `--help` lists it.

Each command group's module adds its parsers with `add_commands(subparsers)`; every leaf
parser's `func` is called with the parsed arguments. User mistakes raise `LabyrinthError`
(or are argparse's usage errors) and print one line, never a traceback; both exit 2.
SIGTERM (what `kill`, a batch scheduler or a container stop sends) ends a command as Ctrl-C does:
its worker processes are stopped and what it finished is kept; it exits 143.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
from collections.abc import Sequence
from types import FrameType

from .. import __version__
from ..errors import LabyrinthError, Terminated
from . import bench, demos, evaluate, experiment, maze_check, mazes, play, practice, segment, serve, teacher


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="labyrinth",
        description=(
            "Teach a marble maze to a learning agent by playing it, then watch it learn from "
            "observation and practice (Bentivegna, Atkeson & Cheng). Every command runs headless "
            "except `serve`, which opens the web app."
        ),
    )
    parser.add_argument("--version", action="version", version=f"labyrinth {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    mazes.add_commands(sub)
    play.add_commands(sub)
    evaluate.add_commands(sub)
    bench.add_commands(sub)
    demos.add_commands(sub)
    teacher.add_commands(sub)
    segment.add_commands(sub)  # segment, segment-stats
    maze_check.add_commands(sub)
    experiment.add_commands(sub)
    practice.add_commands(sub)
    serve.add_commands(sub)
    return parser


def _terminate(signum: int, frame: FrameType | None) -> None:
    raise Terminated


def main(argv: Sequence[str] | None = None) -> int:
    in_main_thread = threading.current_thread() is threading.main_thread()  # where signal handlers can be set
    previous = signal.signal(signal.SIGTERM, _terminate) if in_main_thread else None
    try:
        args = build_parser().parse_args(argv)  # the options' checking types raise LabyrinthError
        result = args.func(args)
    except LabyrinthError as exc:
        print(f"labyrinth: error: {exc}", file=sys.stderr)
        return 2
    except Terminated:
        print("labyrinth: terminated (SIGTERM)", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("labyrinth: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `labyrinth ... | head`: the reader left; that is not an error
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no second error at exit
        return 0
    finally:
        if in_main_thread and previous is not None:  # main() called in-process (tests): the caller's handler back
            signal.signal(signal.SIGTERM, previous)
    return int(result or 0)
