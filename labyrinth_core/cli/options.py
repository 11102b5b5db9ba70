"""The options many commands share, each declared once: its flag, type, default and checks.

A command passes its own help text (and metavar, where its --help has always shown one), so
`--help` reads as before. The `add_*` functions add an option where the command lists it:
argparse puts a parent parser's options before the command's own, so parents serve only the
groups whose commands all lead with the same options (`demos`: --demos-dir; `segment`:
--demos-dir, --noise-mm, --seed), while --json, for one, comes last everywhere. Checking types raise `LabyrinthError`, which argparse lets through
(it catches only ValueError, TypeError and ArgumentTypeError), so `main` prints the mistake as
one `labyrinth: error: ...` line rather than argparse's usage block. A value argparse cannot
convert at all (`--seed x`) stays argparse's own usage error; both exit 2.

A flag has one name and one meaning in every command (tests/cli/test_flag_consistency.py walks the
parser tree to keep it so); an old spelling stays as a hidden `DeprecatedAlias` that sets the new flag
and says so in one stderr line, so scripts written for it keep working.

Outputs and reports every command treats alike are here too: `check_output` (never into the
demonstration database, never onto a device), `writing` (a failed write names its flag),
`print_json` (standard JSON only) and `print_skipped` (the one stderr line of a reader that
skipped unreadable game files).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..demos.store import BadFile, DemoStore, default_demos_dir, describe_skipped
from ..errors import LabyrinthError
from ..experiments.config import UNCAPPED_GAME_SECONDS
from ..experiments.executors import make_executor
from ..files import not_regular_reason
from ..sim.maze import DEFAULT_MAZE, load_maze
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


class DemoIds(list[str]):
    """Demonstration ids given where counts were asked for (`practice start`'s old `--demos a,b,c`)."""


class DemoCounts:
    """`--demos`, a number of demonstrations everywhere: '5' -> [5]; '1..5' -> [1, 2, 3, 4, 5]; '1,3,5' ->
    [1, 3, 5] (`one_count` for a command that runs one). `old_ids=True`: text that is not counts is taken
    as ids, the old meaning of `practice start --demos`, with a deprecation note (`--demo-ids` is new)."""

    def __init__(self, old_ids: bool = False) -> None:
        self.old_ids = old_ids

    def __call__(self, text: str) -> list[int] | DemoIds:
        try:
            return self._counts(text)
        except LabyrinthError:
            numbers = all(part.strip().isdigit() for part in text.split(","))
            if not self.old_ids or numbers or ".." in text:  # counts out of range, or a mistyped range: no ids
                raise
        print("labyrinth: warning: --demos with ids is deprecated, use --demo-ids a,b,c", file=sys.stderr)
        return DemoIds(demo_ids(text, "--demos"))

    @staticmethod
    def _counts(text: str) -> list[int]:
        try:
            out: list[int] = []
            for part in text.split(","):
                lo, sep, hi = part.strip().partition("..")
                if sep:
                    a, b = int(lo), int(hi)
                    if b < a:
                        raise LabyrinthError(
                            f"--demos range {part.strip()!r} is empty: write the smaller number first, e.g. {b}..{a}"
                        )
                    out.extend(range(a, b + 1))
                else:
                    out.append(int(lo))
        except ValueError:
            raise LabyrinthError(
                f"--demos takes a number, a range like 1..5, or a list like 1,3,5 (got {text!r})"
            ) from None
        if any(k < 1 for k in out):
            raise LabyrinthError(f"--demos must be at least 1 (got {text!r})")
        return sorted(set(out))


demo_counts = DemoCounts()


def one_count(counts: list[int], flag: str = "--demos") -> int:
    """The one number of demonstrations a command that runs one k takes."""
    if len(counts) != 1:
        raise LabyrinthError(f"{flag} takes one number here, got {','.join(map(str, counts))}")
    return counts[0]


def demo_ids(text: str, flag: str = "--demo-ids") -> list[str]:
    """`--demo-ids a,b,c`: exactly those demonstrations."""
    ids = [part.strip() for part in text.split(",")]
    if not text.strip() or any(not part for part in ids):
        raise LabyrinthError(f"{flag} takes demonstration ids a,b,c, got {text!r}")
    return ids


def demos_dir(text: str) -> Path:
    """The root of a demonstration database: a folder, or a path where one will be made."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise LabyrinthError(f"--demos-dir {path} is a file, not a folder")
    return path


def sessions_db(text: str) -> Path:
    """`--sessions-db`: the practice sessions' SQLite file (made if missing), never a folder."""
    path = Path(text)
    if path.is_dir():
        raise LabyrinthError(f"--sessions-db {path} is a folder: give the database's file name")
    return path


def picture_file(text: str) -> str:
    """`--png`: a file name whose suffix names a format the pictures can be written in (none: PNG)."""
    from ..viz.maze_picture import picture_format_problem  # lazy: matplotlib loads only to draw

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


def maze_name_or_file(text: str) -> str:
    """`--maze`: a built-in maze name or a maze JSON file, checked (it loads) before any work; the text is kept
    (a command or config loads it again: maze files are small)."""
    load_maze(text)
    return text


def add_maze(
    p: argparse.ArgumentParser, help: str | None = None, default: str | None = DEFAULT_MAZE, metavar: str | None = None
) -> None:
    """`--maze`: a built-in maze name or a maze file, in every command (a command that files games by maze
    reads the file's name and geometry); `help` defaults to `maze_help()` and must start with MAZE_HELP
    (tests/cli/test_flag_consistency.py checks it)."""
    p.add_argument("--maze", type=maze_name_or_file, default=default, metavar=metavar, help=help or maze_help())


def add_seed(p: argparse.ArgumentParser, help: str, metavar: str | None = None) -> None:
    p.add_argument("--seed", type=seed, default=0, metavar=metavar, help=help)


def game_seconds(text: str) -> float:
    """`--max-seconds`: a cap on a game's clock; an endless one never ends an agent's game that goes nowhere."""
    try:
        value = float(text)
    except ValueError:
        raise LabyrinthError(f"--max-seconds takes a number of seconds, got {text!r}") from None
    if not 0 < value < math.inf:
        raise LabyrinthError(f"--max-seconds must be a positive finite number, got {value:g}")
    return value


def add_game_cap(p: argparse.ArgumentParser, games: str = "a game") -> None:
    """`--max-seconds` (None: the one default, `UNCAPPED_GAME_SECONDS`, see `game_cap_of`). Every command
    that takes it says when a game reached it: in its text, its --json and (experiments) summary.json."""
    p.add_argument(
        "--max-seconds",
        type=game_seconds,
        default=None,
        metavar="S",
        help=f"give {games} up when its clock (penalties included) reaches S seconds; the report says how many "
        f"games did (default: {UNCAPPED_GAME_SECONDS:,.0f} s, far above any game: the paper's games have no cap)",
    )


def game_cap_of(args: argparse.Namespace) -> float:
    """The cap `--max-seconds` sets, or the one default every command shares."""
    return UNCAPPED_GAME_SECONDS if args.max_seconds is None else args.max_seconds


def practice_games(text: str) -> int | dict[str, int]:
    """`--practice-games`: N (every learner), or NAME=N,NAME=N for a command that runs several learners."""
    try:
        if "=" not in text:
            games: int | dict[str, int] = int(text)
        else:
            games = {name.strip(): int(n) for name, n in (part.split("=") for part in text.split(","))}
    except ValueError:
        raise LabyrinthError(f"--practice-games takes N or NAME=N,NAME=N (got {text!r})") from None
    if isinstance(games, int) and games < 1:
        raise LabyrinthError(f"--practice-games must be at least 1, got {games}")
    if isinstance(games, dict) and min(games.values()) < 1:
        raise LabyrinthError(f"--practice-games must be at least 1 for every learner (got {text!r})")
    return games


def one_game_count(games: int | dict[str, int], flag: str = "--practice-games") -> int:
    """The one number of games a command with one learner takes (NAME=N is for `experiment compare`)."""
    if isinstance(games, dict):
        raise LabyrinthError(f"{flag} takes one number here (NAME=N is for experiment compare's several learners)")
    return games


def add_practice_games(p: argparse.ArgumentParser, help: str, default: int | None = 300) -> None:
    """`--practice-games`: the games that practise (learning on), as against the --test-games that measure."""
    p.add_argument("--practice-games", type=practice_games, default=default, metavar="N", help=help)


def add_lockstep(p: argparse.ArgumentParser, help: str) -> None:
    """`--lockstep`: how many learners share one batched simulator."""
    p.add_argument("--lockstep", type=int, default=30, metavar="N", help=help)


def add_no_progress(p: argparse.ArgumentParser) -> None:
    p.add_argument("--no-progress", action="store_true", help="no progress bar (on stderr)")


def add_restart(p: argparse.ArgumentParser, what: str = "finished trials") -> None:
    """`--restart` (old spelling `--fresh`): start a resumable run again from nothing."""
    p.add_argument("--restart", action="store_true", help=f"discard the {what} in --out and start again")
    add_deprecated(p, "--fresh", "--restart", nargs=0)


# -- old spellings ---------------------------------------------------------------------------
class DeprecatedAlias(argparse.Action):
    """An old flag spelling: hidden from --help, it sets what the new flag sets and says so on stderr,
    so scripts written for the old spelling keep working."""

    def __init__(self, option_strings: Sequence[str], dest: str, new: str, **kwargs: Any) -> None:
        self.new = new
        if kwargs.get("nargs") == 0:
            kwargs.setdefault("const", True)
        super().__init__(option_strings, dest, default=argparse.SUPPRESS, help=argparse.SUPPRESS, **kwargs)

    def __call__(
        self,
        parser: argparse.ArgumentParser,
        namespace: argparse.Namespace,
        values: Any,
        option_string: str | None = None,
    ) -> None:
        print(f"labyrinth: warning: {option_string} is deprecated, use {self.new}", file=sys.stderr)
        setattr(namespace, self.dest, self.const if self.nargs == 0 else values)


def add_deprecated(p: argparse.ArgumentParser, old: str, new: str, **kwargs: Any) -> None:
    """`old`, a deprecated spelling of the flag `new` already added to `p` (same dest unless `dest=`);
    `type=` converts its value (the new flag's type unless given), `nargs=0` makes it a switch."""
    target = next(a for a in p._actions if new in a.option_strings)
    kwargs.setdefault("dest", target.dest)
    if kwargs.get("nargs") != 0:
        kwargs.setdefault("type", target.type)
        kwargs.setdefault("metavar", target.metavar)
    p.add_argument(old, action=DeprecatedAlias, new=new, **kwargs)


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
        help="with --executor ray: the Ray cluster's head (default: start a local Ray with --jobs CPUs)",
    )


def executor_of(args: argparse.Namespace) -> Executor:
    """The executor `add_executor`'s options name; a --ray-address that does not answer fails here, in seconds."""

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
