"""`labyrinth experiment`: the paper's experiments, each writing its table, summary and figures.

`observe` and `compare` are here; `practice` and `weights` (learning from practice) in
experiment_practice.py; the options they share in experiment_options.py."""

from __future__ import annotations

import argparse
import math

from pydantic import ValidationError

from ..errors import LabyrinthError
from . import experiment_ablation, experiment_practice
from .experiment_options import (
    add_learner_settings,
    add_out_and_jobs,
    add_preset,
    add_resume_and_output,
    add_run_options,
    add_test_games,
    experiment_errors,
    game_cap,
    learner_config,
    overridden,
    preset_of,
    progress_log,
    report,
)
from .options import (
    add_demos_dir,
    add_deprecated,
    add_game_cap,
    add_lockstep,
    add_maze,
    add_practice_games,
    add_seed,
    check_output,
    command_group,
    demo_counts,
    executor_of,
    game_cap_of,
    print_json,
    require_at_least_one,
)

OBSERVE_DESCRIPTION = (
    "For each number of demonstrations k and each trial, pick k games at random (seeded) from "
    "the database, learn from them (segment into primitives, memory, action generator) and play test games "
    "under the game protocol. Writes results.csv, summary.json, observe_bars.png and observe_games.png "
    "into --out, prints the game time with penalties (mean over test games ± std over the trials' means), hole "
    "falls and resets per k. "
    "Finished trials are kept in --out/trials: run the same command again to resume, or with a larger --trials "
    "or other --demos to add trials (refused if other settings or the demonstrations changed; --restart starts again)."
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
    experiment_ablation.add_commands(esub)


# -- experiment observe --------------------------------------------------------------------
def _add_observe_options(p: argparse.ArgumentParser) -> None:
    add_maze(p)
    p.add_argument(
        "--demos",
        type=demo_counts,
        default="1..5",
        help="numbers of demonstrations: N, A..B or A,B,C (default: %(default)s)",
    )
    p.add_argument(
        "--trials",
        type=int,
        default=30,
        help="trials per k, each a random pick of demonstrations (default: %(default)s)",
    )
    add_test_games(p, "test games per trial (default: %(default)s)")
    add_deprecated(p, "--games", "--test-games")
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
    add_preset(p)
    add_learner_settings(p)
    p.add_argument(
        "--failure-avoidance",
        action="store_true",
        help="keep the learner's within-game failure avoidance (its failure_scale): that is learning from "
        "practice, so by default the observation-only bars leave it off",
    )
    add_resume_and_output(p)


def run_observe(args: argparse.Namespace) -> int:
    from ..experiments.observe import (  # lazy: the learning stack (numba kernels) loads only for the command that runs
        ObserveConfig,
        format_summary,
        run_experiment,
    )
    from ..viz.observe_figures import draw_observe_figures  # lazy: matplotlib loads only to draw

    require_at_least_one(args, "trials", "test_games", "jobs")
    learner = learner_config(args.learner_settings, preset_of(args).learner)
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
        games=args.test_games,
        seed=args.seed,
        player=args.player,
        demos_dir=demos_dir,
        figure_demos=max(1, args.figure_demos),
        preset=args.preset,
        learner=learner,
        failure_avoidance=args.failure_avoidance,
        **cap,
    )
    with experiment_errors():
        summary = run_experiment(
            cfg,
            args.out,
            jobs=args.jobs,
            fresh=args.restart,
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
    "simulator and saves a checkpoint every --checkpoint-minutes: run the same command again to resume "
    "(--restart starts again)."
)


def learner_names(text: str) -> list[str]:
    """`--learners`: a comma-separated list of learner names."""
    return [name.strip() for name in text.split(",") if name.strip()]


def _add_compare(esub: argparse._SubParsersAction) -> None:
    from ..experiments.compare import (  # lazy: the learning stack (numba kernels) loads only for the command that runs
        LEARNERS,
        PAPER_LEARNERS,
    )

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
    add_practice_games(
        p,
        "practice games per trial, the curve's length: N, or NAME=N,... (default: 20000 for the direct learners, "
        "2000 for the primitive ones)",
        default=None,
    )
    add_deprecated(p, "--games", "--practice-games")
    add_seed(p, "seed of every trial (default: %(default)s)")
    add_out_and_jobs(p)
    add_lockstep(p, "trials that learn together on one batched simulator (default: %(default)s)")
    add_game_cap(p)
    p.add_argument(
        "--checkpoint-minutes",
        type=float,
        default=5.0,
        metavar="M",
        help="wall-clock minutes between checkpoints of a lockstep group (default: %(default)s)",
    )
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
    add_preset(p)
    add_resume_and_output(p, "finished groups and checkpoints")
    p.set_defaults(func=run_compare_command)


def run_compare_command(args: argparse.Namespace) -> int:

    from ..experiments.compare import (  # lazy: the learning stack (numba kernels) loads only for the command that runs
        CompareConfig,
        format_summary,
        run_compare,
        teacher_mean_time,
    )
    from ..learning.direct.config import (
        DirectQConfig,  # lazy: the learning stack (numba kernels) loads only for the command that runs
    )
    from ..viz.compare_figures import draw_compare_figure  # lazy: matplotlib loads only to draw

    require_at_least_one(args, "trials", "jobs", "lockstep")
    if not 0 < args.checkpoint_minutes < math.inf:
        raise LabyrinthError(f"--checkpoint-minutes must be a positive finite number, got {args.checkpoint_minutes}")
    games = args.practice_games or {}
    if isinstance(games, int):
        games = {name: games for name in args.learners}
    chosen = preset_of(args)
    # the default preset's settings are the practice experiment's defaults: left unset, as before presets
    resolved = (
        {}
        if args.preset == "default"
        else {"learner": chosen.learner.model_copy(update={"failure_scale": None}), "practice": chosen.practice}
    )
    try:
        cfg = CompareConfig(
            maze=args.maze,
            learners=args.learners,
            trials=args.trials,
            games=games,
            seed=args.seed,
            lockstep=args.lockstep,
            max_game_seconds=game_cap_of(args),
            player=args.player,
            direct=overridden(args.direct, DirectQConfig(), "--direct", '{"max_speed": 0.5}'),
            demos_dir=None if args.demos_dir is None else str(args.demos_dir),
            preset=args.preset,
            **resolved,
        )
    except ValidationError as err:
        raise LabyrinthError(err.errors()[0]["msg"].removeprefix("Value error, ")) from None
    summary = run_compare(
        cfg,
        args.out,
        jobs=args.jobs,
        progress=not args.no_progress,
        draw=draw_compare_figure,
        fresh=args.restart,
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
