"""`labyrinth experiment`: the paper's experiments, each writing its table, summary and figures.

`observe` and `compare` are here; `practice` and `weights` (learning from practice) in
experiment_practice.py; the options they share in experiment_options.py."""

from __future__ import annotations

import argparse

from ..errors import LabyrinthError
from . import experiment_practice
from .experiment_options import (
    add_game_cap,
    add_learner,
    add_resume_and_output,
    add_run_options,
    demo_counts,
    experiment_errors,
    game_cap,
    learner_config,
    overridden,
    progress_log,
    report,
    results_folder,
)
from .options import (
    add_demos_dir,
    add_executor,
    add_json,
    add_maze,
    add_seed,
    check_output,
    command_group,
    executor_of,
    print_json,
    require_at_least_one,
)

OBSERVE_DESCRIPTION = (
    "For each number of demonstrations k and each trial, pick k games at random (seeded) from "
    "the database, learn from them (segment into primitives, memory, action generator) and play test games "
    "under the game protocol. Writes results.csv, summary.json, observe_bars.png and observe_games.png "
    "into --out, prints mean ± std of the game time with penalties, hole falls and resets per k. "
    "Finished trials are kept in --out/trials: run the same command again to resume, or with a larger --trials "
    "or other --demos to add trials (refused if other settings or the demonstrations changed; --fresh, or its "
    "alias --restart, starts again)."
)


def add_commands(sub: argparse._SubParsersAction) -> None:
    esub = command_group(
        sub,
        "experiment",
        "run one of the paper's experiments",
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
    experiment_practice.add_commands(esub)
    _add_compare(esub)


# -- experiment observe --------------------------------------------------------------------
def _add_observe_options(p: argparse.ArgumentParser) -> None:
    add_maze(p)
    p.add_argument(
        "--demos",
        type=demo_counts,
        default="1..5",
        help="numbers of demonstrations: N, A..B or A,B,C (default: %(default)s)",
    )
    p.add_argument("--trials", type=int, default=30, help="random picks of demonstrations per k (default: %(default)s)")
    p.add_argument("--games", type=int, default=10, help="test games per trial (default: %(default)s)")
    add_seed(p, "seed of every pick and test game (default: %(default)s)")
    add_run_options(p)
    p.add_argument(
        "--figure-demos",
        type=int,
        default=3,
        help="k whose first trial the Figure-4 picture shows (default: %(default)s, or the largest k)",
    )
    add_game_cap(p, "a test game")
    p.add_argument("--neighbours", type=int, default=None, help="N experiences per subgoal, 2..6 (default: 4)")
    add_learner(p)
    p.add_argument(
        "--failure-avoidance",
        action="store_true",
        help="keep the learner's within-game failure avoidance (its failure_scale): that is learning from "
        "practice, so by default the observation-only bars leave it off",
    )
    add_resume_and_output(p)


def run_observe(args: argparse.Namespace) -> int:
    from ..experiments.observe import ObserveConfig, format_summary, run_experiment
    from ..viz.observe_figures import draw_observe_figures

    require_at_least_one(args, "trials", "games", "jobs")
    learner = learner_config(args.learner)
    if args.neighbours is not None:
        if not 2 <= args.neighbours <= 6:
            raise LabyrinthError(f"--neighbours must be 2..6, got {args.neighbours}")
        learner = learner.model_copy(
            update={"subgoal": learner.subgoal.model_copy(update={"neighbours": args.neighbours})}
        )
    cap = game_cap(args)
    check_output("--out", args.out, args.demos_dir)
    demos_dir = None if args.demos_dir is None else str(args.demos_dir)
    cfg = ObserveConfig(
        maze=args.maze,
        demos=args.demos,
        trials=args.trials,
        games=args.games,
        seed=args.seed,
        player=args.player,
        demos_dir=demos_dir,
        figure_demos=max(1, args.figure_demos),
        learner=learner,
        failure_avoidance=args.failure_avoidance,
        **cap,
    )
    with experiment_errors():
        summary = run_experiment(
            cfg,
            args.out,
            jobs=args.jobs,
            fresh=args.fresh,
            progress=not args.no_progress,
            draw=draw_observe_figures,
            executor=executor_of(args),
            log=progress_log(args),
        )
    report(args, summary, format_summary(summary), "results.csv, summary.json, observe_bars.png, observe_games.png")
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

    p = esub.add_parser(
        "compare", help="learning curves: direct Q-learning vs primitives (Figure 7)", description=COMPARE_DESCRIPTION
    )
    add_maze(p)
    p.add_argument(
        "--learners",
        type=learner_names,
        default=",".join(PAPER_LEARNERS),
        help=f"comma-separated, from {', '.join(LEARNERS)} (default: %(default)s)",
    )
    p.add_argument("--trials", type=int, default=30, help="trials per learner (default: %(default)s)")
    p.add_argument(
        "--games",
        type=learner_games,
        default=None,
        help="games per trial: N, or NAME=N,... (default: 20000 for the direct learners, 2000 for the primitive ones)",
    )
    add_seed(p, "seed of every trial (default: %(default)s)")
    p.add_argument(
        "--out", type=results_folder, required=True, help="folder for the results (created; reused to resume)"
    )
    p.add_argument("--jobs", type=int, default=2, help="parallel worker processes (default: %(default)s)")
    add_executor(p)
    p.add_argument(
        "--lockstep",
        type=int,
        default=30,
        help="trials that learn together on one batched simulator (default: %(default)s)",
    )
    p.add_argument(
        "--max-seconds",
        type=float,
        default=3600.0,
        help="game clock cap, far above any game (default: %(default)s; summary.json counts capped games)",
    )
    p.add_argument("--checkpoint-minutes", type=float, default=5.0, help="between checkpoints (default: %(default)s)")
    p.add_argument(
        "--direct",
        metavar="JSON",
        default=None,
        help="override the direct learners' settings (labyrinth_core/learning/direct/config.py), e.g. "
        "'{\"hole_ends_lookahead\": false}' (a fall's Q update looks ahead from where the ball is put "
        "back, rather than ending there; the paper does not say which) or '{\"max_speed\": 0.5}' (the "
        "velocity range of the cells, m/s)",
    )
    p.add_argument("--player", help="direct-observed: use only these demonstrations (a player id, kind or prefix)")
    add_demos_dir(p, "demonstration database folder (default: the shipped demos/)")
    p.add_argument(
        "--fresh", action="store_true", help="discard finished groups and checkpoints in --out and start again"
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    add_json(p, "print summary.json instead of the table")
    p.set_defaults(func=run_compare_command)


def run_compare_command(args: argparse.Namespace) -> int:
    from pydantic import ValidationError

    from ..experiments.compare import CompareConfig, format_summary, run_compare, teacher_mean_time
    from ..learning.direct.config import DirectQConfig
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
        cfg = CompareConfig(
            maze=args.maze,
            learners=args.learners,
            trials=args.trials,
            games=games,
            seed=args.seed,
            lockstep=args.lockstep,
            max_game_seconds=args.max_seconds,
            player=args.player,
            direct=overridden(args.direct, DirectQConfig(), "--direct", '{"max_speed": 0.5}'),
            demos_dir=None if args.demos_dir is None else str(args.demos_dir),
        )
    except ValidationError as err:
        raise LabyrinthError(err.errors()[0]["msg"].removeprefix("Value error, ")) from None
    summary = run_compare(
        cfg,
        args.out,
        jobs=args.jobs,
        progress=not args.no_progress,
        draw=draw_compare_figure,
        fresh=args.fresh,
        executor=executor_of(args),
        checkpoint_seconds=60 * args.checkpoint_minutes,
        log=progress_log(args),
    )
    if args.json:
        print_json(summary)
    else:
        print(format_summary(summary, teacher_mean_time(cfg)))
        print(f"wrote {args.out}/curves.csv, summary.json, fig7.png")
    return 0
