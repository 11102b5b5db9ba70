"""`labyrinth experiment observe`: the paper's experiments, each writing its table, summary and figures."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ..demos.store import BadFile
from ..errors import LabyrinthError
from .options import (
    add_executor, command_group, executor_of,
    add_demos_dir, add_json, add_maze, add_seed, check_output, file_on_the_path, print_json, print_skipped,
    require_at_least_one,
)

OBSERVE_DESCRIPTION = (
    "For each number of demonstrations k and each trial, pick k games at random (seeded) from "
    "the database, learn from them (segment into primitives, memory, action generator) and play test games "
    "under the game protocol. Writes results.csv, summary.json, observe_bars.png and observe_games.png "
    "into --out, prints mean ± std of the game time with penalties, hole falls and resets per k. "
    "Finished trials are kept in --out/trials: run the same command again to resume (refused if the settings or "
    "the demonstrations changed; --fresh, or its alias --restart, starts again)."
)


def add_commands(sub: argparse._SubParsersAction) -> None:
    esub = command_group(
        sub, "experiment", "run one of the paper's experiments",
        "Run one of the paper's experiments; each writes a results table, summary.json and its figures into --out.",
        "EXPERIMENT",
    )
    observe = esub.add_parser(
        "observe",
        help="learning from observation with 1..5 demonstrations (Figure 4, left bars of Figure 5)",
        description=OBSERVE_DESCRIPTION,
    )
    _add_observe_options(observe)
    observe.set_defaults(func=run_observe)
    _add_compare(esub)


# -- checking types ------------------------------------------------------------------------
def demo_counts(text: str) -> list[int]:
    """`--demos`: '5' -> [5]; '1..5' -> [1, 2, 3, 4, 5]; '1,3,5' -> [1, 3, 5]."""
    try:
        out: list[int] = []
        for part in text.split(","):
            lo, sep, hi = part.strip().partition("..")
            if sep:
                a, b = int(lo), int(hi)
                if b < a:
                    raise LabyrinthError(f"--demos range {part.strip()!r} is empty: write the smaller number first, "
                                         f"e.g. {b}..{a}")
                out.extend(range(a, b + 1))
            else:
                out.append(int(lo))
    except ValueError:
        raise LabyrinthError(f"--demos takes a number, a range like 1..5, or a list like 1,3,5 (got {text!r})") from None
    if any(k < 1 for k in out):
        raise LabyrinthError(f"--demos must be at least 1 (got {text!r})")
    return sorted(set(out))


def results_folder(text: str) -> Path:
    """`--out`: a folder, or a path where one can be made."""
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise LabyrinthError(f"--out {out} exists and is not a folder")
    blocker = file_on_the_path(out)
    if blocker is not None:
        raise LabyrinthError(f"cannot create --out {out}: {blocker} is a file, not a folder")
    return out


def learner_config(text: str | None):  # noqa: ANN201 - LearnerConfig
    """The default learner settings with the overrides of a JSON object (nested like LearnerConfig)."""
    from pydantic import ValidationError

    from ..learning.config import LearnerConfig
    from ..strict_json import parse_json

    if not text:
        return LearnerConfig()
    try:
        update = parse_json(text)
    except ValueError as exc:  # any failure, deep nesting and overlong numbers included
        raise LabyrinthError(f"--learner is not valid JSON: {exc}") from None
    if not isinstance(update, dict):
        raise LabyrinthError("--learner must be a JSON object, e.g. '{\"metric\": {\"position\": 50}}'")
    base = LearnerConfig().model_dump()

    def merge(into: dict, new: dict) -> None:
        for key, value in new.items():
            if isinstance(value, dict) and isinstance(into.get(key), dict):
                merge(into[key], value)
            else:
                into[key] = value

    merge(base, update)
    try:
        return LearnerConfig.model_validate(base)
    except ValidationError as err:
        e = err.errors()[0]
        loc = ".".join(str(x) for x in e["loc"])
        raise LabyrinthError(f"--learner: {loc}: {e['msg']}") from None


# -- experiment observe --------------------------------------------------------------------
def _add_observe_options(p: argparse.ArgumentParser) -> None:
    add_maze(p, "built-in maze name or maze file (default: %(default)s)")
    p.add_argument("--demos", type=demo_counts, default="1..5",
                   help="numbers of demonstrations: N, A..B or A,B,C (default: %(default)s)")
    p.add_argument("--trials", type=int, default=30, help="random picks of demonstrations per k (default: %(default)s)")
    p.add_argument("--games", type=int, default=10, help="test games per trial (default: %(default)s)")
    add_seed(p, "seed of every pick and test game (default: %(default)s)")
    p.add_argument("--out", type=results_folder, required=True, help="folder for the results (created; reused to resume)")
    p.add_argument("--jobs", type=int, default=2, help="parallel worker processes (default: %(default)s)")
    add_executor(p)
    p.add_argument("--player", help="use only these demonstrations: a player id, a kind (teacher, human) or a prefix")
    add_demos_dir(p, "demonstration database folder (default: the shipped demos/)")
    p.add_argument("--figure-demos", type=int, default=3,
                   help="k whose first trial the Figure-4 picture shows (default: %(default)s, or the largest k)")
    p.add_argument("--max-seconds", type=float, default=None,
                   help="give a test game up when its clock reaches this (default: the protocol's 180 s)")
    p.add_argument("--neighbours", type=int, default=None, help="N experiences per subgoal, 2..6 (default: 4)")
    p.add_argument("--learner", metavar="JSON", default=None,
                   help="override learner settings, e.g. '{\"metric\": {\"velocity\": 1}}' or, for the paper's plain "
                   "memory lookup, '{\"subgoal\": {\"progress_window\": null}, \"failure_scale\": null}' "
                   "(see labyrinth_core/learning/config.py)")
    p.add_argument("--fresh", "--restart", action="store_true", help="discard finished trials in --out and start again")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_json(p, "print summary.json instead of the table")


def run_observe(args: argparse.Namespace) -> int:
    from ..experiments.observe import ObserveConfig, TooFewDemonstrations, format_summary, run_experiment
    from ..experiments.trials import ResumeRefused
    from ..viz.observe_figures import draw_observe_figures

    require_at_least_one(args, "trials", "games", "jobs")
    learner = learner_config(args.learner)
    if args.neighbours is not None:
        if not 2 <= args.neighbours <= 6:
            raise LabyrinthError(f"--neighbours must be 2..6, got {args.neighbours}")
        learner = learner.model_copy(update={"subgoal": learner.subgoal.model_copy(update={"neighbours": args.neighbours})})
    extra = {}
    if args.max_seconds is not None:
        if not 0 < args.max_seconds < math.inf:  # an endless cap never ends an agent's game that goes nowhere
            raise LabyrinthError(f"--max-seconds must be a positive finite number, got {args.max_seconds}")
        extra["max_game_seconds"] = args.max_seconds
    check_output("--out", args.out, args.demos_dir)
    demos_dir = None if args.demos_dir is None else str(args.demos_dir)
    cfg = ObserveConfig(maze=args.maze, demos=args.demos, trials=args.trials, games=args.games,
                        seed=args.seed, player=args.player, demos_dir=demos_dir,
                        figure_demos=max(1, args.figure_demos), learner=learner, **extra)
    try:
        summary = run_experiment(cfg, args.out, jobs=args.jobs, fresh=args.fresh, progress=not args.no_progress,
                                 draw=draw_observe_figures, executor=executor_of(args))
    except TooFewDemonstrations as exc:
        raise LabyrinthError(f"--demos goes up to {exc.wanted} but the database has {exc.available} usable games"
                             ) from None
    except ResumeRefused as exc:
        raise LabyrinthError(f"{exc.problem}: use another --out, or --fresh to discard its trials") from None
    print_skipped([BadFile.from_json(b) for b in summary["skipped_files"]])
    if args.json:
        print_json(summary)
    else:
        print(format_summary(summary))
        print(f"wrote {args.out}/results.csv, summary.json, observe_bars.png, observe_games.png")
    return 0


# -- experiment compare --------------------------------------------------------------------
COMPARE_DESCRIPTION = (
    "Figure 7: learning curves of the direct Q-learner (DIRECT), the same after observing 5 games "
    "(DIRECT: observed 5 games) and the primitive learners (PRIMITIVES, PRIMITIVES2). Per learner and game: "
    "mean and std over trials of the game time with penalties, and its running average. Writes curves.csv, "
    "summary.json and fig7.png into --out. Each group of --lockstep trials learns together on one batched "
    "simulator and saves a checkpoint every --checkpoint-minutes: run the same command again to resume."
)


def learner_names(text: str) -> list[str]:
    """`--learners`: a comma-separated list of learner names."""
    return [name.strip() for name in text.split(",") if name.strip()]


def learner_games(text: str) -> dict[str, int]:
    """`--games`: N for every learner, or NAME=N,NAME=N."""
    try:
        if "=" not in text:
            return {"*": int(text)}
        return {name.strip(): int(n) for name, n in (part.split("=") for part in text.split(","))}
    except ValueError:
        raise LabyrinthError(f"--games takes N or NAME=N,NAME=N (got {text!r})") from None


def _add_compare(esub: argparse._SubParsersAction) -> None:
    from ..experiments.compare import LEARNERS, PAPER_LEARNERS

    p = esub.add_parser("compare", help="learning curves: direct Q-learning vs primitives (Figure 7)",
                        description=COMPARE_DESCRIPTION)
    add_maze(p, "built-in maze name or maze file (default: %(default)s)")
    p.add_argument("--learners", type=learner_names, default=",".join(PAPER_LEARNERS),
                   help=f"comma-separated, from {', '.join(LEARNERS)} (default: %(default)s)")
    p.add_argument("--trials", type=int, default=30, help="trials per learner (default: %(default)s)")
    p.add_argument("--games", type=learner_games, default=None,
                   help="games per trial: N, or NAME=N,... (default: 20000 for the direct learners, 2000 for the "
                   "primitive ones)")
    add_seed(p, "seed of every trial (default: %(default)s)")
    p.add_argument("--out", type=results_folder, required=True, help="folder for the results (created; reused to resume)")
    p.add_argument("--jobs", type=int, default=2, help="parallel worker processes (default: %(default)s)")
    add_executor(p)
    p.add_argument("--lockstep", type=int, default=30, help="trials that learn together on one batched simulator "
                   "(default: %(default)s)")
    p.add_argument("--max-seconds", type=float, default=3600.0,
                   help="game clock cap, far above any game (default: %(default)s; summary.json counts capped games)")
    p.add_argument("--checkpoint-minutes", type=float, default=5.0, help="between checkpoints (default: %(default)s)")
    p.add_argument("--player", help="direct-observed: use only these demonstrations (a player id, kind or prefix)")
    add_demos_dir(p, "demonstration database folder (default: the shipped demos/)")
    p.add_argument("--fresh", action="store_true", help="discard finished groups and checkpoints in --out and start again")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_json(p, "print summary.json instead of the table")
    p.set_defaults(func=run_compare_command)


def run_compare_command(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from ..experiments.compare import CompareConfig, format_summary, run_compare, teacher_mean_time
    from ..viz.compare_figures import draw_compare_figure

    require_at_least_one(args, "trials", "jobs", "lockstep")
    if not (args.max_seconds > 0 and args.checkpoint_minutes > 0):
        raise LabyrinthError("--max-seconds and --checkpoint-minutes must be positive")
    games = args.games or {}
    if "*" in games:
        games = {name: games["*"] for name in args.learners}
    if any(n < 1 for n in games.values()):
        raise LabyrinthError(f"--games must be at least 1 (got {games})")
    try:
        cfg = CompareConfig(maze=args.maze, learners=args.learners, trials=args.trials, games=games, seed=args.seed,
                            lockstep=args.lockstep, max_game_seconds=args.max_seconds, player=args.player,
                            demos_dir=None if args.demos_dir is None else str(args.demos_dir))
    except ValidationError as err:
        raise LabyrinthError(err.errors()[0]["msg"].removeprefix("Value error, ")) from None
    summary = run_compare(cfg, args.out, jobs=args.jobs, progress=not args.no_progress, draw=draw_compare_figure,
                          fresh=args.fresh, executor=executor_of(args), checkpoint_seconds=60 * args.checkpoint_minutes)
    if args.json:
        print_json(summary)
    else:
        print(format_summary(summary, teacher_mean_time(cfg)))
        print(f"wrote {args.out}/curves.csv, summary.json, fig7.png")
    return 0
