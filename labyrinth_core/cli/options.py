"""The options many commands share, each declared once: its flag, type, default and checks.

A command passes its own help text (and metavar, where its --help has always shown one), so
`--help` reads as before. The `add_*` functions add an option where the command lists it:
argparse puts a parent parser's options before the command's own, so parents serve only the
groups whose commands all lead with the same options (`demos`: --demos-dir; `segment`:
--demos-dir, --noise-mm, --seed), while --json, for one, comes last everywhere. Checking types raise `LabyrinthError`, which argparse lets through
(it catches only ValueError, TypeError and ArgumentTypeError), so `main` prints the mistake as
one `labyrinth: error: ...` line rather than argparse's usage block. A value argparse cannot
convert at all (`--seed x`) stays argparse's own usage error; both exit 2.

Outputs and reports every command treats alike are here too: `check_output` (never into the
demonstration database, never onto a device), `writing` (a failed write names its flag),
`print_json` (standard JSON only) and `print_skipped` (the one stderr line of a reader that
skipped unreadable game files).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..demos.store import BadFile, DemoStore, default_demos_dir, describe_skipped
from ..errors import LabyrinthError
from ..files import not_regular_reason
from ..sim.maze import DEFAULT_MAZE
from ..strict_json import dumps_json

if TYPE_CHECKING:
    from ..experiments.executors import Executor

MAZE_HELP = "built-in maze name or maze JSON file"


# -- checking types ------------------------------------------------------------------------


def command_group(
    sub: argparse._SubParsersAction, name: str, help: str, description: str, metavar: str
) -> argparse._SubParsersAction:
    """`labyrinth NAME ACTION ...`: a command whose first argument picks one of its subcommands."""
    p = sub.add_parser(name, help=help, description=description)
    group = p.add_subparsers(dest=f"{name}_command", metavar=metavar)
    group.required = True
    return group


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


def picture_file(text: str) -> str:
    """`--png`: a file name whose suffix names a format the pictures can be written in (none: PNG)."""
    from ..viz.maze_picture import picture_format_problem

    problem = picture_format_problem(Path(text))
    if problem:
        raise LabyrinthError(f"--png {text}: {problem}")
    return text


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
def maze_help(default: str = "%(default)s", purpose: str = "") -> str:
    """The one `--maze` help text: what it takes, what it is for where that is not plain, and the default."""
    return f"{MAZE_HELP}{purpose} (default: {default})"


def add_maze(
    p: argparse.ArgumentParser, help: str | None = None, default: str | None = DEFAULT_MAZE, metavar: str | None = None
) -> None:
    """`--maze`: a built-in maze name or a maze file, in every command (a command that files games by maze
    reads the file's name and geometry); `help` defaults to `maze_help()` and must start with MAZE_HELP
    (tests/cli/test_flag_consistency.py checks it)."""
    p.add_argument("--maze", default=default, metavar=metavar, help=help or maze_help())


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
    p.add_argument(
        "--executor",
        choices=["local", "ray"],
        default="local",
        help="where trials run: local worker processes (--jobs of them) or tasks on a Ray cluster "
        "(default: %(default)s)",
    )
    p.add_argument(
        "--ray-address",
        metavar="HOST:PORT",
        default=None,
        help="with --executor ray: the cluster's head (default: start a local Ray with --jobs CPUs)",
    )


def executor_of(args: argparse.Namespace) -> Executor:
    """The executor `add_executor`'s options name; a --ray-address that does not answer fails here, in seconds."""
    from ..experiments.executors import make_executor

    return make_executor(args.executor, args.jobs, args.ray_address)


def print_json(data: Any) -> None:
    """Standard JSON only: a non-finite number is written as null, never NaN or Infinity."""
    sys.stdout.write(dumps_json(data, indent=2, default=str) + "\n")


def print_skipped(skipped: Sequence[BadFile], hint: str = "") -> None:
    """One line on stderr saying how many unreadable game files a reader skipped, and which
    (then `hint`, e.g. the command that says why)."""
    if skipped:
        print(f"labyrinth: {describe_skipped(skipped)}" + (f"; {hint}" if hint else ""), file=sys.stderr)


# -- outputs ------------------------------------------------------------------------------
def check_output(flag: str, path: str | Path, demos_dir: Path | None = None) -> None:
    """Refuse, before any work, an output (`--png`, `--html`, `--out`) that must not be written:
    one inside the demonstration database (a page written over a game file replaces it, and a
    picture among the games is a file every reader skips), or an existing target that is neither
    a regular file nor a folder (a device or FIFO; each command says what it makes of a folder)."""
    store = DemoStore(demos_dir)
    if store.contains(path):
        raise LabyrinthError(f"{flag} {path} is inside the demonstration database {store.root}: write it elsewhere")
    try:
        kind = None if os.path.isdir(path) else not_regular_reason(os.stat(path).st_mode)
    except OSError:  # nothing there yet (or a dangling link): a new file
        kind = None
    if kind is not None:
        raise LabyrinthError(f"{flag} {path} is {kind}, not a regular file: give a file name")


@contextmanager
def writing(flag: str, path: str | Path) -> Iterator[None]:
    """Say a failure to write an output in one line naming its flag (a folder, a path under a file, a device)."""
    try:
        yield
    except OSError as exc:
        raise LabyrinthError(f"cannot write {flag} {path}: {exc.strerror or exc}") from None
