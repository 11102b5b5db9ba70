"""Learning from observation alone: the paper's Figure 4 and the left bars of Figure 5.

For each number of demonstrations k and each trial, k games are picked at random (seeded) from
the database, an agent learns from them, and it plays test games under the game protocol.
Every (k, trial) is one trial of `trials.run_trials`, run in parallel processes; each finished
trial is written to `trials/` at once, so an interrupted run resumes where it stopped (with the
same settings on the same demonstrations: `TrialFolder` refuses anything else).

Outputs in the folder: `results.csv` (one row per test game), `summary.json` (config, seeds,
per-k statistics, the database files skipped as unreadable) and the agent's games of the
Figure-4 trial as game files in `figure/`; the caller's `draw` makes the pictures from them
(`viz.observe_figures`: observe_bars.png and observe_games.png).
"""

from __future__ import annotations

import csv
import functools
import hashlib
import io
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..demos.gamefile import GameMeta, load_game, save_game
from ..demos.store import BadFile, DemoEntry, DemoStore, inputs_fingerprint
from ..errors import GameFileError
from ..learning.build import agent_from_instances, database, database_listing, observed_instances, pick_demos
from ..learning.config import LearnerConfig
from ..learning.practice.loop import play_game
from ..learning.presets import DEFAULT_PRESET, PresetName
from ..settings_history import SettingsBefore, drop_before
from ..sim.game import Game, GameResult, GameRules
from ..sim.maze import load_maze
from ..sim.physics import PhysicsConfig
from ..sim.progress import PathProgress
from ..strict_json import dumps_json
from .config import DemoCounts, ExperimentConfig, check_jobs
from .errors import ExperimentError
from .executors import Executor
from .trials import TrialFolder, run_trials, trial_seeds

SUMMARY_FORMAT = 1


class ObserveConfig(ExperimentConfig):
    dump_order = ("maze", "demos", "trials", "games", "seed", "player", "demos_dir", "max_game_seconds")

    demos: DemoCounts = Field(default_factory=lambda: [1, 2, 3, 4, 5])
    games: int = Field(10, ge=1, description="test games per trial")
    figure_demos: int = Field(3, ge=1, description="k of the trial drawn in the Figure-4 picture")
    preset: PresetName = Field(DEFAULT_PRESET, description="the preset `learner` started from (learning.presets)")
    learner: LearnerConfig = Field(default_factory=LearnerConfig)
    failure_avoidance: bool = Field(
        False,
        description="keep the learner's within-game failure avoidance (failure_scale): that is learning "
        "from practice, so the observation-only bars leave it off",
    )

    def fingerprint(self) -> str:
        # A trial's numbers depend on (seed, k, trial) alone: more trials, or other numbers of
        # demonstrations, later extend the folder.
        keep = self.model_dump(mode="json", exclude={"trials", "demos", "figure_demos"})
        # a setting added since, at its value before, is left out: folders made before it still resume
        drop_before(keep, OBSERVE_SETTINGS_BEFORE)
        return hashlib.sha256(dumps_json(keep, sort_keys=True).encode()).hexdigest()[:16]


# settings added since folders were made, and the value of each that behaves as the code did before it
OBSERVE_SETTINGS_BEFORE: SettingsBefore = {("preset",): DEFAULT_PRESET, ("learner", "learn_from_failed_games"): True}


class TooFewDemonstrations(ExperimentError):
    """More demonstrations asked for (`demos`) than the database has usable games."""

    def __init__(self, wanted: int, available: int) -> None:
        self.wanted, self.available = wanted, available
        super().__init__(f"demos goes up to {wanted} but the database has {available} games")


class GameRecord(GameResult):
    """One test game of a trial, as `run_trial` records it."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)

    game: int
    seed: int
    primitives: int


class TrialRecord(BaseModel):
    """What `run_trial` returns and trials/<k>-<t>.json holds: a file that does not fit is run again."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)

    demos: int
    trial: int
    demo_ids: list[str]
    instances: int
    games: list[GameRecord]


def observation_learner(learner: LearnerConfig, failure_avoidance: bool) -> LearnerConfig:
    """The learner as the experiment runs it: without within-game failure avoidance unless asked."""
    return learner if failure_avoidance else learner.model_copy(update={"failure_scale": None})


# --- one trial (runs in a worker process) ---------------------------------------------------------

_WORKER: dict = {}


def worker_context(cfg: ObserveConfig) -> dict:
    """The maze, demonstration database and path progress of `cfg` (any config with maze, demos_dir,
    player and fingerprint()), made once per worker process."""
    if _WORKER.get("key") != cfg.fingerprint():
        maze = load_maze(cfg.maze)
        store = DemoStore(cfg.demos_dir)
        _WORKER.clear()
        # One PathProgress per process (building its table takes longer than an agent game): it only
        # answers lookups, so every test game and agent can share it.
        _WORKER.update(
            key=cfg.fingerprint(),
            maze=maze,
            store=store,
            entries=database(store, maze, cfg.player, cfg.learner.learn_from_failed_games),
            instances={},
            progress=PathProgress(maze),
        )
    return _WORKER


class TrialAgent(NamedTuple):
    agent: object  # learning.agent.PrimitiveAgent
    demo_ids: list[str]
    instances: int
    test_seeds: list[int]


def trial_agent(
    ctx: dict, seed: int, k: int, trial: int, games: int, learner: LearnerConfig, name: str, physics: PhysicsConfig
) -> TrialAgent:
    """The agent of trial (k, trial): k demonstrations picked at random (seeded), and its test games' seeds."""
    maze, store = ctx["maze"], ctx["store"]
    rng, seeds = trial_seeds(seed, (k, trial), games)
    picked = pick_demos(ctx["entries"], k, rng)
    instances = []
    for e in picked:  # each process segments a demonstration once (per segmenter setting)
        key = (e.id, learner.segmenter)
        if key not in ctx["instances"]:
            ctx["instances"][key] = observed_instances([store.load(e.id, maze)], maze, learner.segmenter)
        instances.extend(ctx["instances"][key])
    agent = agent_from_instances(maze, instances, learner, name=name, progress=ctx["progress"], physics=physics)
    return TrialAgent(agent, [e.id for e in picked], len(instances), seeds)


def play_test_games(
    ctx: dict,
    agent,
    seeds: Sequence[int],
    rules: GameRules,
    physics: PhysicsConfig,
    save_to: Callable[[int], Path] | None = None,
) -> list[dict]:
    """The agent's test games, one record each; `save_to(j)`: where to save game j (None: not recorded)."""
    maze = ctx["maze"]
    games = []
    for j, s in enumerate(seeds):
        game = play_game(
            maze, agent, seed=s, game=Game(maze, rules, physics, progress=ctx["progress"], record=save_to is not None)
        )
        r = game.result()
        games.append({"game": j, "seed": s, **r.model_dump(), "primitives": len(agent.log.records)})
        if save_to is not None:
            meta = GameMeta.for_game(game, player=agent.name, created="2000-01-01T00:00:00+00:00")
            save_game(save_to(j), game, meta)
    return games


def run_trial(cfg: ObserveConfig, k: int, trial: int, figure_dir: Path | None = None) -> dict:
    """Learn from k random demonstrations and play the test games; the unit's record."""
    ctx = worker_context(cfg)
    physics = PhysicsConfig()  # the games' and so the agent's
    made = trial_agent(
        ctx,
        cfg.seed,
        k,
        trial,
        cfg.games,
        observation_learner(cfg.learner, cfg.failure_avoidance),
        f"agent:observe-k{k}-t{trial}",
        physics,
    )
    save_to = None if figure_dir is None else functools.partial(figure_game, figure_dir, k, trial)
    games = play_test_games(
        ctx, made.agent, made.test_seeds, GameRules(max_game_seconds=cfg.max_game_seconds), physics, save_to
    )
    return {"demos": k, "trial": trial, "demo_ids": made.demo_ids, "instances": made.instances, "games": games}


class ObserveTrial(NamedTuple):
    demos: int
    trial: int
    figure_dir: Path | None  # where to save the test games, for the trial the Figure-4 picture shows


def _run_observe_trial(cfg: ObserveConfig, spec: ObserveTrial) -> dict:
    return run_trial(cfg, spec.demos, spec.trial, spec.figure_dir)


def _trial_name(k: int, trial: int) -> str:
    return f"k{k}-t{trial}"


# --- the whole experiment ------------------------------------------------------------------------


def open_experiment(
    cfg, out: Path, jobs: int, fresh: bool, record: type[BaseModel]
) -> tuple[list[DemoEntry], list[BadFile], TrialFolder]:
    """The database of `cfg` (any experiment config with maze, demos, demos_dir, player and
    fingerprint()) checked against its demos and jobs, the files skipped, and its results folder,
    whose trial files must fit `record`."""
    maze = load_maze(cfg.maze)
    entries, skipped = database_listing(DemoStore(cfg.demos_dir), maze, cfg.player, cfg.learner.learn_from_failed_games)
    if max(cfg.demos) > len(entries):
        raise TooFewDemonstrations(max(cfg.demos), len(entries))
    check_jobs(jobs)
    # Trials resume only on the same games: one added, removed or rewritten since refuses it.
    inputs = {f"{e.maze}/{e.id}": e.content_hash for e in entries}
    folder = TrialFolder(out, cfg.fingerprint(), cfg.model_dump(mode="json"), fresh, inputs=inputs, record=record)
    return entries, skipped, folder


DrawFigures = Callable[[ObserveConfig, dict, dict, Path], None]
"""draw(cfg, summary, record of the Figure-4 trial, out folder): the caller's pictures."""


def run_experiment(
    cfg: ObserveConfig,
    out: str | Path,
    jobs: int = 2,
    fresh: bool = False,
    progress: bool = True,
    log: Callable[[str], None] = print,
    draw: DrawFigures | None = None,
    executor: Executor | None = None,
) -> dict:
    """Run (or resume) the experiment into `out`, then `draw` its figures; returns the summary."""
    out = Path(out)
    entries, skipped, folder = open_experiment(cfg, out, jobs, fresh, TrialRecord)
    fig_k = cfg.figure_demos if cfg.figure_demos in cfg.demos else max(cfg.demos)
    figure_dir = figure_folder(out)
    records: dict[tuple[int, int], dict] = {}
    todo = []
    for k in cfg.demos:
        for t in range(cfg.trials):
            fig = (k, t) == (fig_k, 0)
            # The Figure-4 trial runs again if its games are gone or damaged; a trial that did not
            # finish writing runs again too.
            if not (fig and not figure_games_readable(figure_dir, k, cfg.games)):
                rec = folder.load(_trial_name(k, t))
                if rec is not None and (rec["demos"], rec["trial"], len(rec["games"])) == (k, t, cfg.games):
                    records[(k, t)] = rec
                    continue
            todo.append(ObserveTrial(k, t, figure_dir if fig else None))
    if records and todo:
        log(f"resuming: {len(records)} of {len(records) + len(todo)} trials already done")

    def keep(rec: dict) -> None:
        folder.save(_trial_name(rec["demos"], rec["trial"]), rec)
        records[(rec["demos"], rec["trial"])] = rec

    run_trials(
        todo,
        functools.partial(_run_observe_trial, cfg),
        keep,
        jobs=jobs,
        progress=progress,
        desc="observe trials",
        executor=executor,
    )
    summary = summarise(cfg, records, entries, skipped)
    folder.write_text("results.csv", results_csv(records))
    folder.write_text("summary.json", dumps_json(summary, indent=1) + "\n")
    if draw is not None:
        draw(cfg, summary, records[(fig_k, 0)], out)
    return summary


def figure_folder(out: Path) -> Path:
    """Where the experiment in `out` keeps the test games of the trial the Figure-4 picture shows."""
    return out / "figure"


def figure_game(figure_dir: Path, k: int, trial: int, game: int) -> Path:
    """The file of one test game in the figure folder."""
    return figure_dir / f"agent-k{k}-t{trial}-g{game}.npz"


def figure_games_readable(figure_dir: Path, k: int, games: int) -> bool:
    """Whether every test game of the Figure-4 trial (trial 0 of k) is in the figure folder and loads."""
    try:
        for j in range(games):
            load_game(figure_game(figure_dir, k, 0, j))
    except GameFileError:
        return False
    return True


def summarise(
    cfg: ObserveConfig, records: dict[tuple[int, int], dict], entries: Sequence[DemoEntry], skipped: Sequence[BadFile]
) -> dict:
    """summary.json: per-k statistics, the teacher's, the seeds, and which database files were skipped."""
    by: dict[str, dict] = {}
    for k in cfg.demos:
        trials = [records[(k, t)] for t in range(cfg.trials)]
        games = [g for r in trials for g in r["games"]]
        time = np.array([g["time"] for g in games])
        trial_means = np.array([np.mean([g["time"] for g in r["games"]]) for r in trials])
        by[str(k)] = {
            "mean_time": float(time.mean()),
            "std_time": float(time.std()),
            "std_trial_means": float(trial_means.std()),
            "mean_play_time": float(np.mean([g["play_time"] for g in games])),
            "mean_falls": float(np.mean([g["hole_falls"] for g in games])),
            "mean_resets": float(np.mean([g["resets"] for g in games])),
            "mean_penalties": float(np.mean([g["penalties"] for g in games])),
            "completed": int(sum(g["completed"] for g in games)),
            "capped_games": int(sum(not g["completed"] for g in games)),
            "games": len(games),
            "trials": len(trials),
            "mean_instances": float(np.mean([r["instances"] for r in trials])),
        }
    teacher = np.array([e.meta.result.time for e in entries])
    return {
        "format": SUMMARY_FORMAT,
        "experiment": "observe",
        "maze": cfg.maze,
        "by_demos": by,
        "teacher_mean_time": float(teacher.mean()),
        "teacher_std_time": float(teacher.std()),
        "database_games": len(entries),
        "inputs_fingerprint": inputs_fingerprint(entries),
        "skipped_files": [b.to_json() for b in skipped],
        "config": cfg.model_dump(mode="json"),
        "seeds": {
            f"{k}-{t}": {
                "demo_ids": records[(k, t)]["demo_ids"],
                "game_seeds": [g["seed"] for g in records[(k, t)]["games"]],
            }
            for k in cfg.demos
            for t in range(cfg.trials)
        },
        "notes": "time is the game clock with 10 s per hole fall or reset; std_time is over all test games of k, "
        "std_trial_means over the trials' mean times; capped_games did not reach the goal within "
        "max_game_seconds",
    }


CSV_FIELDS = [
    "demos",
    "trial",
    "game",
    "seed",
    "demo_ids",
    "completed",
    "time",
    "play_time",
    "penalties",
    "hole_falls",
    "resets",
    "steps",
    "primitives",
]


def results_csv(records: dict[tuple[int, int], dict]) -> str:
    """results.csv: one row per test game."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for k, t in sorted(records):
        rec = records[(k, t)]
        for g in rec["games"]:
            w.writerow({"demos": k, "trial": t, "demo_ids": "+".join(rec["demo_ids"]), **g})
    return buf.getvalue()


def format_summary(summary: dict) -> str:
    title = f"learning from observation on {summary['maze']}: test game time with penalties"
    lines = [f"{title} (mean ± std over trial means)"]
    lines.append(f"{'demos':>5}  {'time (s)':>15}  {'hole falls':>10}  {'resets':>7}  {'capped':>6}")
    for k, s in summary["by_demos"].items():
        lines.append(
            f"{k:>5}  {s['mean_time']:7.1f} ± {s['std_trial_means']:5.1f}  {s['mean_falls']:10.2f}  "
            f"{s['mean_resets']:7.2f}  {s['capped_games']:>3}/{s['games']}"
        )
    lines.append(
        f"teacher (database of {summary['database_games']}): {summary['teacher_mean_time']:.1f} ± "
        f"{summary['teacher_std_time']:.1f} s (std over its games)"
    )
    return "\n".join(lines)
