"""`labyrinth experiment observe` (learning from observation, Figures 4 and 5) and `bench agent`."""

from __future__ import annotations

import argparse

from ..errors import LabyrinthError
from ..sim.maze import DEFAULT_MAZE


def add_commands(sub: argparse._SubParsersAction) -> None:
    from .bench import add_bench_command
    from ..experiments import add_experiment_command, add_experiment_parser
    from ..learning import policy  # noqa: F401 - registers `--policy agent:...`

    add_bench_command("agent", "learner speed: one primitive selection with subgoal over 1,500 stored instances, "
                      "one action step, and a whole headless agent game (x real time)", run_bench_agent,
                      configure_bench_agent)

    add_experiment_command(
        "observe",
        "learning from observation with 1..5 demonstrations (Figure 4, left bars of Figure 5)",
        run_observe,
        configure_observe,
        description="For each number of demonstrations k and each trial, pick k games at random (seeded) from "
        "the database, learn from them (segment into primitives, memory, action generator) and play test games "
        "under the game protocol. Writes results.csv, summary.json, observe_bars.png and observe_games.png "
        "into --out, prints mean ± std of the game time with penalties, hole falls and resets per k. "
        "Finished trials are kept in --out/trials: run the same command again to resume.",
    )
    add_experiment_parser(sub)


def configure_observe(p: argparse.ArgumentParser) -> None:
    p.add_argument("--maze", default=DEFAULT_MAZE, help="built-in maze name or maze file (default: %(default)s)")
    p.add_argument("--demos", default="1..5", help="numbers of demonstrations: N, A..B or A,B,C (default: %(default)s)")
    p.add_argument("--trials", type=int, default=30, help="random picks of demonstrations per k (default: %(default)s)")
    p.add_argument("--games", type=int, default=10, help="test games per trial (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="seed of every pick and test game (default: %(default)s)")
    p.add_argument("--out", required=True, help="folder for the results (created; reused to resume)")
    p.add_argument("--jobs", type=int, default=2, help="parallel worker processes (default: %(default)s)")
    p.add_argument("--player", help="use only these demonstrations: a player id, a kind (teacher, human) or a prefix")
    p.add_argument("--demos-dir", help="demonstration database folder (default: the shipped demos/)")
    p.add_argument("--figure-demos", type=int, default=3,
                   help="k whose first trial the Figure-4 picture shows (default: %(default)s, or the largest k)")
    p.add_argument("--max-seconds", type=float, default=None,
                   help="give a test game up when its clock reaches this (default: the protocol's 180 s)")
    p.add_argument("--neighbours", type=int, default=None, help="N experiences per subgoal, 2..6 (default: 4)")
    p.add_argument("--learner", metavar="JSON", default=None,
                   help="override learner settings, e.g. '{\"metric\": {\"velocity\": 1}}' or, for the paper's plain "
                   "memory lookup, '{\"subgoal\": {\"progress_window\": null}, \"failure_scale\": null}' "
                   "(see labyrinth_core/learning/config.py)")
    p.add_argument("--fresh", action="store_true", help="discard finished trials in --out and start again")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--json", action="store_true", help="print summary.json instead of the table")


def _check_seed(seed: int) -> None:
    if seed < 0:  # numpy's SeedSequence takes non-negative integers only
        raise LabyrinthError(f"--seed must be 0 or more, got {seed}")


def learner_config(text: str | None):  # noqa: ANN201 - LearnerConfig
    """The default learner settings with the overrides of a JSON object (nested like LearnerConfig)."""
    import json

    from pydantic import ValidationError

    from ..learning.config import LearnerConfig

    if not text:
        return LearnerConfig()
    try:
        update = json.loads(text)
    except json.JSONDecodeError as exc:
        raise LabyrinthError(f"--learner is not valid JSON: {exc.msg} at column {exc.colno}") from None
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


def run_observe(args: argparse.Namespace) -> int:
    from .main import print_json
    from ..experiments.observe import ObserveConfig, format_summary, parse_demos, run_experiment
    from ..viz.observe_figures import draw_observe_figures

    for name in ("trials", "games"):
        if getattr(args, name) < 1:
            raise LabyrinthError(f"--{name} must be at least 1, got {getattr(args, name)}")
    _check_seed(args.seed)
    learner = learner_config(args.learner)
    if args.neighbours is not None:
        if not 2 <= args.neighbours <= 6:
            raise LabyrinthError(f"--neighbours must be 2..6, got {args.neighbours}")
        learner = learner.model_copy(update={"subgoal": learner.subgoal.model_copy(update={"neighbours": args.neighbours})})
    extra = {}
    if args.max_seconds is not None:
        if not args.max_seconds > 0:
            raise LabyrinthError(f"--max-seconds must be positive, got {args.max_seconds}")
        extra["max_game_seconds"] = args.max_seconds
    cfg = ObserveConfig(maze=args.maze, demos=parse_demos(args.demos), trials=args.trials, games=args.games,
                        seed=args.seed, player=args.player, demos_dir=args.demos_dir,
                        figure_demos=max(1, args.figure_demos), learner=learner, **extra)
    summary = run_experiment(cfg, args.out, jobs=args.jobs, fresh=args.fresh, progress=not args.no_progress,
                             draw=draw_observe_figures)
    if args.json:
        print_json(summary)
    else:
        print(format_summary(summary))
        print(f"wrote {args.out}/results.csv, summary.json, observe_bars.png, observe_games.png")
    return 0


def configure_bench_agent(p: argparse.ArgumentParser) -> None:
    p.add_argument("--maze", default=DEFAULT_MAZE, help="built-in maze name or maze file (default: %(default)s)")
    p.add_argument("--demos", type=int, default=5, help="demonstrations the timed agent learns from (default: %(default)s)")
    p.add_argument("--games", type=int, default=3, help="timed agent games (default: %(default)s)")
    p.add_argument("--memory", type=int, default=1500, help="instances in the memory for the selection timing (default: %(default)s)")
    p.add_argument("--seed", type=int, default=0, help="seed of the picks and games (default: %(default)s)")
    p.add_argument("--demos-dir", help="demonstration database folder (default: the shipped demos/)")
    p.add_argument("--json", action="store_true", help="print the figures as one JSON object")


def run_bench_agent(args: argparse.Namespace) -> int:
    from .main import print_json
    from ..experiments.bench_agent import bench_agent

    for name in ("demos", "games", "memory"):
        if getattr(args, name) < 1:
            raise LabyrinthError(f"--{name} must be at least 1, got {getattr(args, name)}")
    _check_seed(args.seed)
    f = bench_agent(args.maze, args.demos, args.games, args.seed, args.demos_dir, args.memory)
    if args.json:
        print_json(f)
        return 0
    print(f"{f['maze']}: agent learned from {f['agent_demos']} demonstrations ({f['agent_instances']} stored experiences)")
    print(f"  selection + subgoal over {f['memory_instances']} instances: {f['selection_us']:8.1f} us   (target <= 100)")
    print(f"  one action step:                          {f['action_us']:8.1f} us   (target <= 30)")
    print(f"  headless agent game:                      {f['realtime_factor']:8.1f} x real time (target >= 200), "
          f"{f['steps_per_s']:,} steps/s, {f['games_completed']}/{f['games']} games completed")
    return 0
