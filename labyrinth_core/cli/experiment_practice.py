"""`labyrinth experiment practice` (Figure 5, Figure 4's bottom panel, the learning curve) and
`labyrinth experiment weights` (Figure 6): learning from practice on the command line.

Both wrap the library's experiments (experiments.practice, experiments.weights) as `experiment
observe` wraps its own: every mistake is one line naming its flag, before any work.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING

from ..demos.store import DemoStore
from ..errors import LabyrinthError
from ..sim.maze import load_maze
from ..strict_json import parse_json
from .experiment_options import (
    add_learner_settings,
    add_preset,
    add_resume_and_output,
    add_run_options,
    add_test_games,
    distance_weights,
    experiment_errors,
    game_cap,
    learner_config,
    one_of,
    overridden,
    preset_of,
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

if TYPE_CHECKING:
    from ..experiments.practice import PracticeConfig
    from ..experiments.weights import WeightsConfig
    from ..learning.config import LearnerConfig

RESUME = (
    "run the same command again to resume, or with a larger --trials or other --demos to add trials (refused "
    "if other settings or the demonstrations changed; --restart starts again)."
)

PRACTICE_DESCRIPTION = (
    "For each number of demonstrations k and each trial, pick k games at random (seeded: the same picks and test "
    "games as `experiment observe`) and play the test games three ways: with the agent learned from observation "
    "alone, and, for each --q learner, with a fresh agent of the same demonstrations after --practice-games games "
    "of learning from practice (Q values on every experience; learning frozen in the test games). Writes "
    "results.csv, summary.json, practice_bars.png (Figure 5), practice_curve.png (the learning curve) and, with "
    "more than 30 practice games, practice_games.png (Figure 4 bottom: 10 games after 30 practice games from "
    "--figure-demos observed games) into --out; prints mean ± std over the trials' means of the game time with "
    "penalties, and hole falls per game, per k. Finished units are kept in --out/trials: " + RESUME
)

WEIGHTS_DESCRIPTION = (
    "Figure 6: the distance weight on position, velocity and tilt each varied over its list, the others at their "
    "defaults; for each setting, the practice experiment with --demos observed games (observation alone against "
    "practice with each --q learner), in its own sub-folder of --out (the default weights run once for all three "
    "panels). Writes summary.json and weights.png into --out; prints mean ± std over the trials' means of the game "
    "time with penalties per setting. Finished units are kept in each setting's trials/: " + RESUME
)


def add_commands(esub: argparse._SubParsersAction) -> None:
    practice = esub.add_parser(
        "practice",
        help="learning from practice with 1..5 demonstrations (Figure 5, Figure 4 bottom, the learning curve)",
        description=PRACTICE_DESCRIPTION,
    )
    add_maze(practice)
    practice.add_argument(
        "--demos",
        type=demo_counts,
        default="1..5",
        help="numbers of demonstrations: N, A..B or A,B,C (default: %(default)s)",
    )
    _add_practice_options(practice, "k")
    add_run_options(practice)
    practice.add_argument(
        "--figure-demos",
        type=int,
        default=3,
        help="k whose first trial Figure 4's bottom panel shows (default: %(default)s, or the largest k)",
    )
    _add_finish(practice)
    practice.set_defaults(func=run_practice_command)

    weights = esub.add_parser(
        "weights",
        help="the distance weights varied, before and after practice (Figure 6)",
        description=WEIGHTS_DESCRIPTION,
    )
    add_maze(weights)
    weights.add_argument(
        "--demos",
        type=demo_counts,
        default="5",
        help="number of demonstrations observed per trial (default: %(default)s)",
    )
    _add_practice_options(weights, "weight setting")
    _add_weight_lists(weights)
    add_run_options(weights)
    _add_finish(weights)
    weights.set_defaults(func=run_weights_command)


def _add_practice_options(p: argparse.ArgumentParser, per: str) -> None:
    """--trials, --practice-games, --test-games, --q, --scale, --reward, --seed."""
    p.add_argument(
        "--trials",
        type=int,
        default=30,
        help=f"trials per {per}, each a random pick of demonstrations (default: %(default)s)",
    )
    add_practice_games(p, "practice games per trial and learner (default: %(default)s)")
    add_test_games(
        p, "test games per trial, of observation alone and of each learner (learning frozen) (default: %(default)s)"
    )
    p.add_argument(
        "--q",
        type=one_of("--q", ("tables", "lwpr", "both")),
        default="both",
        metavar="tables|lwpr|both",
        help="how each experience's Q is held: local tables, LWPR, or both side by side (default: %(default)s)",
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
    add_seed(p, "seed of every pick, practice game and test game (default: %(default)s)")


def _add_weight_lists(p: argparse.ArgumentParser) -> None:
    from ..experiments.weights import (  # lazy: the learning stack (numba kernels) loads only for the command that runs
        DIMENSIONS,
        WeightsConfig,
    )

    defaults = WeightsConfig()
    for dim in DIMENSIONS:
        p.add_argument(
            f"--{dim}",
            type=distance_weights(f"--{dim}"),
            metavar="W,W,...",
            default=",".join(f"{w:g}" for w in getattr(defaults, dim)),
            help=f"the weights on {dim} to try, the others at their defaults (default: %(default)s)",
        )


def _add_finish(p: argparse.ArgumentParser) -> None:
    """--max-seconds, --learner-settings, --practice, --restart, --no-progress, --json."""
    add_game_cap(p, "a game (practice or test)")
    add_preset(p)
    add_learner_settings(p)
    p.add_argument(
        "--practice",
        metavar="JSON",
        default=None,
        help="override the practice settings (labyrinth_core/learning/practice/config.py) other than "
        '--q, --scale and --reward, e.g. \'{"beta": 10000}\' or \'{"edges": {"velocity": '
        "[-1, -0.4, 0.4, 1]}}'",
    )
    add_resume_and_output(p)


_PRACTICE_FLAGS = {"q": "--q", "scale": "--scale"}


def _practice_settings(args: argparse.Namespace, q: str) -> PracticeConfig:
    """--q, --scale, --reward and --practice, as one PracticeConfig (its q and practice fields)."""
    from ..experiments.practice import (
        PracticeConfig,  # lazy: the learning stack (numba kernels) loads only for the command that runs
    )

    base = overridden(args.practice, preset_of(args).practice, "--practice", '{"beta": 10000}')
    if args.practice:  # a key that one of the flags sets would be overwritten by the flag's default
        given = parse_json(args.practice)
        flags = [flag for key, flag in _PRACTICE_FLAGS.items() if key in given]
        flags += ["--reward"] if isinstance(given.get("reward"), dict) and "kind" in given["reward"] else []
        if flags:
            raise LabyrinthError(f"--practice: set {flags[0].lstrip('-')} with {flags[0]}, not in --practice")
    return PracticeConfig.from_options(q=q, scale=args.scale, reward=args.reward, practice=base)


def _preset_learner(args: argparse.Namespace) -> LearnerConfig:
    """The observation learner of --preset as practice runs it: within-game failure avoidance off."""
    return preset_of(args).learner.model_copy(update={"failure_scale": None})


def _shared_fields(args: argparse.Namespace) -> dict:
    """The config fields both commands set alike, checked (counts, game cap, output) before any work."""
    args.practice_games = one_game_count(args.practice_games)
    require_at_least_one(args, "trials", "test_games", "jobs")
    cap = game_cap(args)
    check_output("--out", args.out, args.demos_dir)
    return dict(
        maze=args.maze,
        trials=args.trials,
        practice_games=args.practice_games,
        test_games=args.test_games,
        seed=args.seed,
        player=args.player,
        demos_dir=None if args.demos_dir is None else str(args.demos_dir),
        **cap,
    )


def _run_options(args: argparse.Namespace) -> dict:
    """How both commands run their experiment: where, how many at once, resumed or fresh, what they say."""
    return {
        "jobs": args.jobs,
        "progress": not args.no_progress,
        "fresh": args.restart,
        "log": progress_log(args),
        "executor": executor_of(args),
    }


def run_practice_command(args: argparse.Namespace) -> int:
    from ..experiments.practice import (  # lazy: the learning stack (numba kernels) loads only for the command that runs
        PracticeConfig,
        format_summary,
        run_practice,
    )
    from ..viz.practice_figures import draw_practice_figures  # lazy: matplotlib loads only to draw

    learner = learner_config(args.learner_settings, _preset_learner(args))
    practised = _practice_settings(args, args.q)
    cfg = PracticeConfig(
        q=practised.q,
        practice=practised.practice,
        demos=args.demos,
        figure_demos=max(1, args.figure_demos),
        figure_scale=preset_of(args).figure_scale,
        preset=args.preset,
        learner=learner,
        **_shared_fields(args),
    )
    with experiment_errors():
        summary = run_practice(cfg, args.out, draw=draw_practice_figures, **_run_options(args))
    figures = "practice_bars.png, practice_curve.png" + (", practice_games.png" if summary["figure4"] else "")
    report(args, summary, format_summary(summary), f"results.csv, summary.json, {figures}")
    return 0


def run_weights_command(args: argparse.Namespace) -> int:
    from ..experiments.weights import (  # lazy: the learning stack (numba kernels) loads only for the command that runs
        WeightsConfig,
        format_weights_summary,
        run_weights,
    )
    from ..viz.practice_figures import draw_weights_figure  # lazy: matplotlib loads only to draw

    learner = learner_config(args.learner_settings, _preset_learner(args))
    shared = _shared_fields(args)
    practised = _practice_settings(args, args.q)  # as `practice` reads them
    cfg = WeightsConfig(
        demos=one_count(args.demos),
        q=practised.q,
        practice=practised.practice,
        position=args.position,
        velocity=args.velocity,
        tilt=args.tilt,
        preset=args.preset,
        learner=learner,
        **shared,
    )
    with experiment_errors():
        _check_database(cfg)
        summary = run_weights(cfg, args.out, draw=draw_weights_figure, **_run_options(args))
    report(
        args,
        summary,
        format_weights_summary(summary),
        f"summary.json, weights.png; each setting's results in {', '.join(summary['settings'].values())}",
    )
    return 0


def _check_database(cfg: WeightsConfig) -> None:
    """Refuse a database too small for --demos before the first setting starts (each setting's experiment
    would too, but only after the line saying that it starts)."""
    from ..experiments.observe import (
        TooFewDemonstrations,  # lazy: the learning stack (numba kernels) loads only for the command that runs
    )
    from ..learning.build import (
        database_listing,  # lazy: the learning stack (numba kernels) loads only for the command that runs
    )

    entries, _ = database_listing(
        DemoStore(cfg.demos_dir), load_maze(cfg.maze), cfg.player, cfg.learner.learn_from_failed_games
    )
    if cfg.demos > len(entries):
        raise TooFewDemonstrations(cfg.demos, len(entries))
