"""`labyrinth experiment ablation` (issue 28): what each departure of the default preset from the paper
buys, as the library's experiments.ablation measures it; every mistake is one line naming its flag."""

from __future__ import annotations

import argparse

from pydantic import ValidationError

from ..errors import LabyrinthError
from .experiment_options import (
    add_resume_and_output,
    add_run_options,
    add_test_games,
    experiment_errors,
    game_cap,
    one_of,
    progress_log,
    report,
)
from .options import (
    add_game_cap,
    add_maze,
    add_practice_games,
    add_seed,
    check_output,
    demo_counts,
    executor_of,
    one_count,
    one_game_count,
    require_at_least_one,
)

# experiments.ablation.DEPARTURE_NAMES, spelled here so that --help loads no learning stack (a test keeps them equal)
DEPARTURE_NAMES = (
    "pieces.split",
    "pieces.continuation_every",
    "subgoal.progress_window",
    "command_noise",
    "failure_scale",
    "learn_from_failed_games",
    "candidates",
    "reward.corner_stall_is_failure",
    "reward.direct_corner_restart",
)

ABLATION_DESCRIPTION = (
    "Issue 28's ablation: per departure of the default preset from the paper (docs/paper-preset.md), the "
    "default preset with that one switch flipped and the paper preset with it flipped, and the two presets "
    "themselves. Each variant is the practice experiment at one k (observation alone, and --q after "
    "--practice-games games of practice) in its own sub-folder of --out. Writes ablation.csv, ablation.md and "
    "summary.json into --out; prints per variant the mean ± standard error over the trials' means of the game "
    "time with penalties, × the teacher's mean, and the difference against its preset. Finished units are kept "
    "in each variant's trials/: run the same command again to resume (refused if other settings or the "
    "demonstrations changed; --restart starts again)."
)


def departure_names(text: str) -> list[str]:
    """`--departures`: comma-separated names from DEPARTURE_NAMES."""
    names = [part.strip() for part in text.split(",") if part.strip()]
    if not names:
        raise LabyrinthError(f"--departures takes names from {', '.join(DEPARTURE_NAMES)}")
    for name in names:
        if name not in DEPARTURE_NAMES:
            raise LabyrinthError(f"--departures: unknown departure {name!r}: choose from {', '.join(DEPARTURE_NAMES)}")
    if len(set(names)) != len(names):
        raise LabyrinthError(f"--departures names one twice: {text}")
    return names


def add_commands(esub: argparse._SubParsersAction) -> None:
    p = esub.add_parser(
        "ablation",
        help="what each departure from the paper buys: the presets with one switch flipped (issue 28)",
        description=ABLATION_DESCRIPTION,
    )
    add_maze(p)
    p.add_argument(
        "--demos",
        type=demo_counts,
        default="5",
        help="number of demonstrations observed per trial (default: %(default)s)",
    )
    p.add_argument(
        "--trials", type=int, default=10, help="trials per variant, each a random pick of demonstrations (default: 10)"
    )
    add_practice_games(p, "practice games per trial (default: %(default)s)")
    add_test_games(p, "test games per trial, of observation alone and after practice (default: %(default)s)")
    p.add_argument(
        "--q",
        type=one_of("--q", ("tables", "lwpr")),
        default="tables",
        metavar="tables|lwpr",
        help="how each experience's Q is held while practising: local tables or LWPR (default: %(default)s)",
    )
    p.add_argument(
        "--scale",
        type=one_of("--scale", ("v1", "v2")),
        default="v2",
        metavar="v1|v2",
        help="how Q scales an experience's distance: v1, d·C/Q; v2, d·exp((C − Q)/β), as in the paper's "
        "simulations (default: %(default)s)",
    )
    p.add_argument(
        "--reward",
        type=one_of("--reward", ("paper", "direct")),
        default="paper",
        metavar="paper|direct",
        help="the paper's reward terms, or the direct Q-learner's (PRIMITIVES2) (default: %(default)s)",
    )
    p.add_argument(
        "--departures",
        type=departure_names,
        default=None,
        metavar="NAME,...",
        help=f"run only these departures (default: all: {', '.join(DEPARTURE_NAMES)})",
    )
    add_seed(p, "seed of every pick, practice game and test game (default: %(default)s)")
    add_run_options(p)
    add_game_cap(p, "a game (practice or test)")
    add_resume_and_output(p, "finished units of every variant")
    p.set_defaults(func=run_ablation_command)


def run_ablation_command(args: argparse.Namespace) -> int:
    from ..experiments.ablation import (  # lazy: the learning stack (numba kernels) loads only for the command that runs
        AblationConfig,
        format_ablation,
        run_ablation,
    )

    args.practice_games = one_game_count(args.practice_games)
    args.demos = one_count(args.demos)
    require_at_least_one(args, "trials", "test_games", "jobs")
    check_output("--out", args.out, args.demos_dir)
    try:
        cfg = AblationConfig(
            maze=args.maze,
            demos=args.demos,
            trials=args.trials,
            practice_games=args.practice_games,
            test_games=args.test_games,
            q=args.q,
            scale=args.scale,
            reward=args.reward,
            seed=args.seed,
            player=args.player,
            demos_dir=None if args.demos_dir is None else str(args.demos_dir),
            **({} if args.departures is None else {"departures": args.departures}),
            **game_cap(args),
        )
    except ValidationError as err:
        raise LabyrinthError(err.errors()[0]["msg"].removeprefix("Value error, ")) from None
    with experiment_errors():
        summary = run_ablation(
            cfg,
            args.out,
            jobs=args.jobs,
            progress=not args.no_progress,
            fresh=args.restart,
            log=progress_log(args),
            executor=executor_of(args),
        )
    report(
        args, summary, format_ablation(summary), "ablation.csv, ablation.md, summary.json; each variant's in its folder"
    )
    return 0
