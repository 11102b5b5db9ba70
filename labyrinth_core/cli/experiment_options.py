"""The options and checks the paper's experiments (`experiment observe`, `practice`, `weights`, `compare`) share.

Checking types raise `LabyrinthError`, so a mistake is one `labyrinth: error: ...` line naming
its flag, before any work (see options.py). `experiment_errors` turns what a running experiment
refuses (too few demonstrations, a folder made with other settings) into such a line too.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

from pydantic import ValidationError

from ..demos.store import BadFile
from ..errors import LabyrinthError
from ..experiments.trials import ResumeRefused
from ..strict_json import parse_json
from .options import (
    add_demos_dir,
    add_deprecated,
    add_executor,
    add_json,
    add_no_progress,
    add_restart,
    file_on_the_path,
    print_json,
    print_skipped,
)

if TYPE_CHECKING:
    from pydantic import BaseModel

    from ..learning.config import LearnerConfig
    from ..learning.presets import Preset

M = TypeVar("M", bound="BaseModel")

# learning.presets.PRESETS, spelled here so that --help loads no learning stack (a test keeps them equal)
PRESET_NAMES = ("default", "paper")


# -- checking types ------------------------------------------------------------------------
def results_folder(text: str) -> Path:
    """`--out`: a folder, or a path where one can be made."""
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise LabyrinthError(f"--out {out} exists and is not a folder")
    blocker = file_on_the_path(out)
    if blocker is not None:
        raise LabyrinthError(f"cannot create --out {out}: {blocker} is a file, not a folder")
    return out


def one_of(flag: str, names: Sequence[str]) -> Callable[[str], str]:
    """A checking type for a flag that takes one of `names` (argparse's `choices` would print its usage block)."""

    def check(text: str) -> str:
        if text not in names:
            raise LabyrinthError(f"{flag} takes {', '.join(names[:-1])} or {names[-1]} (got {text!r})")
        return text

    return check


def distance_weights(flag: str) -> Callable[[str], list[float]]:
    """A checking type for a comma-separated list of distance weights, each finite and 0 or more."""

    def check(text: str) -> list[float]:
        try:
            values = [float(part) for part in text.split(",")]
        except ValueError:
            raise LabyrinthError(f"{flag} takes comma-separated weights, e.g. 1,10,100 (got {text!r})") from None
        for v in values:
            if not 0 <= v < math.inf:
                raise LabyrinthError(f"{flag}: a distance weight must be a finite number, 0 or more (got {v:g})")
        return values

    return check


def overridden(text: str | None, base: M, flag: str, example: str) -> M:
    """`base` (a pydantic model) with the overrides of `flag`'s JSON object, nested like the model;
    a clear error naming `flag` for bad JSON or a value the model refuses."""

    if not text:
        return base
    try:
        update = parse_json(text)
    except ValueError as exc:  # any failure, deep nesting and overlong numbers included
        raise LabyrinthError(f"{flag} is not valid JSON: {exc}") from None
    if not isinstance(update, dict):
        raise LabyrinthError(f"{flag} must be a JSON object, e.g. '{example}'")
    merged = base.model_dump()

    def merge(into: dict, new: dict) -> None:
        for key, value in new.items():
            if isinstance(value, dict) and isinstance(into.get(key), dict):
                merge(into[key], value)
            else:
                into[key] = value

    merge(merged, update)
    try:
        return type(base).model_validate(merged)
    except ValidationError as err:
        e = err.errors()[0]
        loc = ".".join(str(x) for x in e["loc"])
        raise LabyrinthError(f"{flag}: {loc}: {e['msg'].removeprefix('Value error, ')}") from None


def learner_config(text: str | None, base: LearnerConfig | None = None) -> LearnerConfig:
    """`base` (default: the default learner settings) with the overrides of a JSON object (nested like LearnerConfig)."""
    from ..learning.config import (
        LearnerConfig,  # lazy: the learning stack (numba kernels) loads only for the command that runs
    )

    return overridden(text, base or LearnerConfig(), "--learner-settings", '{"metric": {"position": 50}}')


# -- the shared options, in the order each experiment's --help lists them ---------------------
def add_out_and_jobs(p: argparse.ArgumentParser) -> None:
    """--out, --jobs, --executor/--ray-address: where an experiment's results go and its trials run."""
    p.add_argument(
        "--out", type=results_folder, required=True, help="folder for the results (created; reused to resume)"
    )
    p.add_argument("--jobs", type=int, default=2, help="parallel worker processes (default: %(default)s)")
    add_executor(p)


def add_run_options(p: argparse.ArgumentParser) -> None:
    """--out, --jobs, --executor/--ray-address, --player, --demos-dir: where the trials run and what they read."""
    add_out_and_jobs(p)
    p.add_argument("--player", help="use only these demonstrations: a player id, a kind (teacher, human) or a prefix")
    add_demos_dir(p, "demonstration database folder (default: the shipped demos/)")


def add_test_games(p: argparse.ArgumentParser, help: str) -> None:
    """`--test-games`: the games that measure a trial's learner (learning frozen)."""
    p.add_argument("--test-games", type=int, default=10, metavar="N", help=help)


def game_cap(args: argparse.Namespace) -> dict[str, float]:
    """The config field `--max-seconds` sets (none: the config's own default, the same 3,600 s)."""
    return {} if args.max_seconds is None else {"max_game_seconds": args.max_seconds}


def add_learner_settings(p: argparse.ArgumentParser) -> None:
    """`--learner-settings JSON` (old spelling `--learner`, which `practice start` uses for a learner's name)."""
    p.add_argument(
        "--learner-settings",
        metavar="JSON",
        default=None,
        help='override learner settings, e.g. \'{"metric": {"velocity": 1}}\' or, for the paper\'s plain '
        'memory lookup, \'{"subgoal": {"progress_window": null}, "failure_scale": null}\' '
        "(see labyrinth_core/learning/config.py)",
    )
    add_deprecated(p, "--learner", "--learner-settings")


def add_preset(p: argparse.ArgumentParser) -> None:
    """`--preset default|paper`: the named settings every other learner option starts from."""
    p.add_argument(
        "--preset",
        type=one_of("--preset", PRESET_NAMES),
        default="default",
        metavar="|".join(PRESET_NAMES),
        help="the learner settings preset the other options start from: default (this code's choices, not the "
        "paper's method) or paper (the paper's method; docs/paper-preset.md) (default: %(default)s)",
    )


def preset_of(args: argparse.Namespace) -> Preset:
    """The preset `--preset` names, resolved."""
    from ..learning.presets import (
        preset,  # lazy: the learning stack (numba kernels) loads only for the command that runs
    )

    return preset(args.preset)


def add_resume_and_output(p: argparse.ArgumentParser, restarts: str = "finished trials") -> None:
    """--restart, --no-progress, --json: the last options of every resumable experiment."""
    add_restart(p, restarts)
    add_no_progress(p)
    add_json(p, "print summary.json instead of the table")


# -- running and reporting -----------------------------------------------------------------
@contextmanager
def experiment_errors() -> Iterator[None]:
    """What a running experiment refuses, as one line naming the flag to change."""
    from ..experiments.observe import (
        TooFewDemonstrations,  # lazy: the learning stack (numba kernels) loads only for the command that runs
    )

    try:
        yield
    except TooFewDemonstrations as exc:
        raise LabyrinthError(
            f"--demos goes up to {exc.wanted} but the database has {exc.available} usable games"
        ) from None
    except ResumeRefused as exc:
        raise LabyrinthError(f"{exc.problem}: use another --out, or --restart to discard its trials") from None


def progress_log(args: argparse.Namespace) -> Callable[[str], None]:
    """Where an experiment's progress lines go: stdout beside the table, stderr when stdout is --json."""
    if args.json:
        return lambda line: print(line, file=sys.stderr)
    return print


def report(args: argparse.Namespace, summary: dict[str, Any], table: str, wrote: str) -> None:
    """The skipped database files on stderr, then summary.json (--json) or the table and what was written."""
    print_skipped([BadFile.from_json(b) for b in summary["skipped_files"]])
    if args.json:
        print_json(summary)
    else:
        print(table)
        print(f"wrote {args.out}/{wrote}")
