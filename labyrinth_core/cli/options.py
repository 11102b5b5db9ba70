"""The options many commands share, each declared once: its flag, type, default and checks.

A command passes its own help text (and metavar, where its --help has always shown one), so
`--help` reads as before. The `add_*` functions add an option where the command lists it:
argparse puts a parent parser's options before the command's own, so parents serve only the
groups whose commands all lead with the same options (`demos`: --demos-dir; `segment`:
--demos-dir, --noise-mm, --seed), while --json, for one, comes last everywhere. Checking types raise `LabyrinthError`, which argparse lets through
(it catches only ValueError, TypeError and ArgumentTypeError), so `main` prints the mistake as
one `labyrinth: error: ...` line rather than argparse's usage block. A value argparse cannot
convert at all (`--seed x`) stays argparse's own usage error; both exit 2.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..demos.store import default_demos_dir
from ..errors import LabyrinthError
from ..sim.maze import DEFAULT_MAZE

if TYPE_CHECKING:
    from ..experiments.executors import Executor

MAZE_HELP = "built-in maze name or maze JSON file"


# -- checking types ------------------------------------------------------------------------
def seed(text: str) -> int:
    """A seed: numpy's generators take non-negative integers only."""
    value = int(text)
    if value < 0:
        raise LabyrinthError(f"--seed must be 0 or more, got {value}")
    return value


def demos_dir(text: str) -> Path:
    """The root of a demonstration database: a folder, or a path where one will be made."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise LabyrinthError(f"--demos-dir {path} is a file, not a folder")
    return path


def file_on_the_path(path: Path) -> Path | None:
    """The nearest existing folder above `path` if it is a file (then nothing can be made there)."""
    for parent in path.parents:
        if parent.exists():
            return None if parent.is_dir() else parent
    return None


def require_at_least_one(args: argparse.Namespace, *names: str) -> None:
    """Counts that must be 1 or more: `--NAME must be at least 1, got N` for the first that is not."""
    for name in names:
        value = getattr(args, name)
        if value < 1:
            raise LabyrinthError(f"--{name.replace('_', '-')} must be at least 1, got {value}")


# -- the shared options --------------------------------------------------------------------
def add_maze(
    p: argparse.ArgumentParser, help: str, default: str | None = DEFAULT_MAZE, metavar: str | None = None
) -> None:
    """`--maze`: a built-in maze name or a maze file (commands that file games by maze take a name)."""
    p.add_argument("--maze", default=default, metavar=metavar, help=help)


def add_seed(p: argparse.ArgumentParser, help: str, metavar: str | None = None) -> None:
    p.add_argument("--seed", type=seed, default=0, metavar=metavar, help=help)


def add_demos_dir(p: argparse.ArgumentParser, help: str, metavar: str | None = None) -> None:
    """`--demos-dir`: the demonstration database (None: the shipped one, `default_demos_dir()`)."""
    p.add_argument("--demos-dir", type=demos_dir, default=None, metavar=metavar, help=help)


def default_demos_help(what: str) -> str:
    """`--demos-dir` help that shows where the default database is."""
    return f"{what} (default: {default_demos_dir()})"


def add_json(p: argparse.ArgumentParser, help: str) -> None:
    """`--json`: print the command's result with `print_json` instead of text."""
    p.add_argument("--json", action="store_true", help=help)


def add_executor(p: argparse.ArgumentParser) -> None:
    """`--executor local|ray` and `--ray-address`: where an experiment's trials run (see `executor_of`)."""
    p.add_argument("--executor", choices=["local", "ray"], default="local",
                   help="where trials run: local worker processes (--jobs of them) or tasks on a Ray cluster "
                   "(default: %(default)s)")
    p.add_argument("--ray-address", metavar="HOST:PORT", default=None,
                   help="with --executor ray: the cluster's head (default: start a local Ray with --jobs CPUs)")


def executor_of(args: argparse.Namespace) -> Executor:
    """The executor `add_executor`'s options name; a --ray-address that does not answer fails here, in seconds."""
    from ..experiments.executors import make_executor

    return make_executor(args.executor, args.jobs, args.ray_address)


def print_json(data: Any) -> None:
    json.dump(data, sys.stdout, indent=2, sort_keys=False, default=str)
    sys.stdout.write("\n")
