"""Learning from practice: the paper's Figure 5 (all bars), Figure 4's bottom panel and the
learning curve (the PRIMITIVES line of Figure 7).

For each number of demonstrations k and each trial, k games are picked at random (seeded, the
same picks and test games as `experiment observe` with the same seed), and three parts run as
separate units of `trials.run_trials` (in parallel, each saved to `trials/` when it finishes,
so an interrupted run resumes):

- `observe`: the agent learned from observation alone plays the test games;
- `tables`, `lwpr`: a fresh agent of the same demonstrations practises `practice_games` games
  with learning on (Eq. 5 and 6 after every primitive), then plays the same test games with
  learning frozen. Within-game failure avoidance is off in every part.

The Figure-4 trial (k = figure_demos, trial 0, the first practised learner) also plays
`figure_games` frozen test games after `figure_after` practice games and saves them in
`figure/`. Each practised part saves its learner's final state in `checkpoints/` (npz + JSON).

Outputs: `results.csv` (one row per game, practice and test), `summary.json` and the caller's
pictures (`draw`, e.g. viz.practice_figures).
"""

from __future__ import annotations

import csv
import functools
import hashlib
import io
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Literal, NamedTuple

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from ..demos.store import inputs_fingerprint
from ..learning.config import LearnerConfig
from ..learning.practice.checkpoint import save_checkpoint
from ..learning.practice.config import PracticeLearnerConfig, RewardConfig
from ..learning.practice.learner import PracticeLearner
from ..learning.practice.loop import play_game
from ..learning.presets import DEFAULT_PRESET, PresetName
from ..settings_history import SettingsBefore, drop_before
from ..sim.game import Game, GameResult, GameRules
from ..sim.physics import PhysicsConfig
from ..strict_json import dumps_json
from .config import PRACTICE_DUMP_ORDER, DemoCounts, ExperimentConfig
from .errors import ExperimentError
from .executors import Executor
from .observe import GameRecord, open_experiment, play_test_games, trial_agent, worker_context
from .trials import run_trials, trial_seeds

SUMMARY_FORMAT = 1
Learner = Literal["tables", "lwpr"]
PARTS: tuple[str, ...] = ("observe", "tables", "lwpr")
_PRACTICE_KEY = 1  # trial_seeds key suffix of the practice games' seeds (the test games use (k, trial))


class PracticeConfig(ExperimentConfig):
    dump_order = PRACTICE_DUMP_ORDER

    demos: DemoCounts = Field(default_factory=lambda: [1, 2, 3, 4, 5])
    practice_games: int = Field(300, ge=1, description="practice games per trial and learner")
    test_games: int = Field(10, ge=1, description="test games per trial and part, learning frozen")
    q: list[Learner] = Field(
        default_factory=lambda: ["tables", "lwpr"],
        min_length=1,
        description="the practised learners (the CLI's --q tables|lwpr|both)",
    )
    figure_demos: int = Field(3, ge=1, description="k of the trial drawn in Figure 4's bottom panel")
    figure_after: int = Field(30, ge=0, description="practice games before Figure 4's test games")
    figure_games: int = Field(10, ge=1, description="test games in Figure 4's bottom panel")
    figure_scale: Literal["v1", "v2"] | None = Field(
        None,
        description="Figure 4's bottom panel: None, the run's first practised learner after figure_after games "
        "(with practice.scale); 'v1' or 'v2', a learner of its own, tables with that version of the scale, "
        "practised figure_after games (the paper's panel: version 1 and tables); it is not in the bars",
    )
    preset: PresetName = Field(
        DEFAULT_PRESET, description="the preset `learner` and `practice` started from (learning.presets)"
    )
    learner: LearnerConfig = Field(default_factory=lambda: LearnerConfig(failure_scale=None))
    practice: PracticeLearnerConfig = Field(default_factory=PracticeLearnerConfig)

    @model_validator(mode="after")
    def _distinct(self) -> PracticeConfig:
        if len(set(self.q)) != len(self.q):
            raise ValueError(f"q lists a learner twice: {self.q}")
        return self

    @classmethod
    def from_options(cls, q: str = "both", scale: str = "v2", reward: str = "paper", **rest) -> PracticeConfig:
        """The CLI's --q tables|lwpr|both, --scale v1|v2 and --reward paper|direct, with any other field."""
        if q not in ("tables", "lwpr", "both"):
            raise ExperimentError(f"--q takes tables, lwpr or both (got {q!r})")
        base: PracticeLearnerConfig = rest.pop("practice", PracticeLearnerConfig())
        reward_cfg = RewardConfig.model_validate({**base.reward.model_dump(), "kind": reward})
        practice = PracticeLearnerConfig.model_validate(
            {**base.model_dump(), "scale": scale, "reward": reward_cfg.model_dump()}
        )
        return cls(q=["tables", "lwpr"] if q == "both" else [q], practice=practice, **rest)

    def fingerprint(self) -> str:
        # A unit's numbers depend on (seed, k, trial) alone, so the trial count and the k asked are
        # left out: a folder run again with more trials, or more k (`--demos 5`, then `--demos 1..5`),
        # keeps the units it has and runs only the new ones.
        keep = self.model_dump(
            mode="json", exclude={"trials", "demos", "figure_demos", "figure_after", "figure_games", "figure_scale"}
        )
        # a setting added since, at its value before, is left out: folders made before it still resume
        drop_before(keep, PRACTICE_SETTINGS_BEFORE)
        return hashlib.sha256(dumps_json(keep, sort_keys=True).encode()).hexdigest()[:16]

    def parts(self) -> list[str]:
        return ["observe", *self.q]

    def learner_for(self, part: str) -> PracticeLearnerConfig:
        if part.startswith("figure-"):  # Figure 4's own learner: tables, its version of the scale
            return self.practice.model_copy(update={"q": "tables", "scale": part.removeprefix("figure-")})
        return self.practice.model_copy(update={"q": part})

    def figure_part(self) -> str:
        """The unit whose learner plays Figure 4's bottom panel: the first practised one, or its own."""
        return self.q[0] if self.figure_scale is None else f"figure-{self.figure_scale}"


# settings added since folders were made, and the value of each that behaves as the code did before it
PRACTICE_SETTINGS_BEFORE: SettingsBefore = {
    ("preset",): DEFAULT_PRESET,
    ("learner", "learn_from_failed_games"): True,
    ("practice", "reward", "corner_stall_is_failure"): True,
    ("practice", "reward", "direct_corner_restart"): True,
}


class PracticeGame(GameResult):
    """One practice game of a unit, with the wall time it took."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)

    game: int
    seed: int
    wall_s: float
    cpu_s: float | None = None  # this thread's CPU seconds (trials from before it was kept have none)


class PracticeRecord(BaseModel):
    """What `run_part` returns and trials/<k>-<t>-<part>.json holds: a file that does not fit is run again."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)

    demos: int
    trial: int
    part: Literal["observe", "tables", "lwpr", "figure-v1", "figure-v2"]
    demo_ids: list[str]
    instances: int
    games: list[GameRecord]
    test_wall_s: float
    practice_wall_s: float
    test_cpu_s: float | None = None  # as PracticeGame.cpu_s
    practice: list[PracticeGame] | None = None
    figure: list[GameRecord] | None = None
    updates: int | None = None


class PracticeTrial(NamedTuple):
    demos: int
    trial: int
    part: str  # observe, tables, lwpr, or figure-v1 / figure-v2 (Figure 4's own learner)
    out: Path  # the experiment's folder (checkpoints/, figure/)
    figure: bool  # this unit also plays Figure 4's test games


def trial_name(k: int, trial: int, part: str) -> str:
    return f"k{k}-t{trial}-{part}"


def figure_game(out: Path, game: int) -> Path:
    """One of Figure 4's bottom-panel games (after `figure_after` practice games)."""
    return out / "figure" / f"practice-g{game}.npz"


def _game_row(j: int, seed: int, game, wall: float, cpu: float) -> dict:
    return {"game": j, "seed": seed, **game.result().model_dump(), "wall_s": round(wall, 4), "cpu_s": round(cpu, 4)}


def run_part(cfg: PracticeConfig, spec: PracticeTrial) -> dict:
    """One unit: the observation-only test games, or one learner's practice and test games."""
    ctx = worker_context(cfg)
    physics = PhysicsConfig()  # the games' and so the agent's
    k, t, part = spec.demos, spec.trial, spec.part
    made = trial_agent(
        ctx, cfg.seed, k, t, cfg.test_games, cfg.learner, f"agent:practice-{trial_name(k, t, part)}", physics
    )
    agent, maze = made.agent, ctx["maze"]
    rules = GameRules(max_game_seconds=cfg.max_game_seconds)
    record = {"demos": k, "trial": t, "part": part, "demo_ids": made.demo_ids, "instances": made.instances}
    t0 = time.perf_counter()
    figure_only = part.startswith("figure-")
    if part != "observe":
        learner = PracticeLearner.attach(agent, cfg.learner_for(part))
        practice_seeds = trial_seeds(cfg.seed, (k, t, _PRACTICE_KEY), cfg.practice_games)[1]
        rows = []
        for j, s in enumerate(practice_seeds):
            if figure_only and j == cfg.figure_after:
                break  # Figure 4's own learner: the panel's games below, then no more practice
            if spec.figure and j == cfg.figure_after:
                learner.learning = False
                _, fig_seeds = trial_seeds(cfg.seed, (k, t, _PRACTICE_KEY + 1), cfg.figure_games)
                record["figure"] = play_test_games(
                    ctx, agent, fig_seeds, rules, physics, functools.partial(figure_game, spec.out)
                )
                learner.learning = True
            g0, c0 = time.perf_counter(), time.thread_time()
            game = play_game(
                maze, agent, seed=s, game=Game(maze, rules, physics, progress=ctx["progress"], record=False)
            )
            rows.append(_game_row(j, s, game, time.perf_counter() - g0, time.thread_time() - c0))
        record["practice"] = rows
        learner.learning = False
        record["updates"] = learner.updates
        if figure_only:
            _, fig_seeds = trial_seeds(cfg.seed, (k, t, _PRACTICE_KEY + 1), cfg.figure_games)
            record["figure"] = play_test_games(
                ctx, agent, fig_seeds, rules, physics, functools.partial(figure_game, spec.out)
            )
            return {**record, "games": [], "test_wall_s": 0.0, "practice_wall_s": round(time.perf_counter() - t0, 3)}
        save_checkpoint(learner, spec.out / "checkpoints" / trial_name(k, t, part))
    t1, c1 = time.perf_counter(), time.thread_time()
    record["games"] = play_test_games(ctx, agent, made.test_seeds, rules, physics)
    record["test_wall_s"] = round(time.perf_counter() - t1, 3)
    record["test_cpu_s"] = round(time.thread_time() - c1, 4)
    record["practice_wall_s"] = round(t1 - t0, 3)
    return record


# --- the whole experiment ------------------------------------------------------------------------

DrawFigures = Callable[[PracticeConfig, dict, Path], None]
"""draw(cfg, summary, out folder): the caller's pictures."""


def run_practice(
    cfg: PracticeConfig,
    out: str | Path,
    jobs: int = 2,
    progress: bool = True,
    fresh: bool = False,
    log: Callable[[str], None] = print,
    draw: DrawFigures | None = None,
    executor: Executor | None = None,
) -> dict:
    """Run (or resume) the experiment into `out`, then `draw` its figures; returns the summary.
    The units run on `executor` (default: `jobs` local processes)."""
    out = Path(out)
    entries, skipped, folder = open_experiment(cfg, out, jobs, fresh, PracticeRecord)
    fig_k = cfg.figure_demos if cfg.figure_demos in cfg.demos else max(cfg.demos)
    fig_part = cfg.figure_part()
    fig_wanted = cfg.figure_after < cfg.practice_games
    records: dict[tuple[int, int, str], dict] = {}
    todo: list[PracticeTrial] = []
    for k in cfg.demos:
        for t in range(cfg.trials):
            own_figure = fig_wanted and cfg.figure_scale is not None and (k, t) == (fig_k, 0)
            for part in [*cfg.parts(), *([fig_part] if own_figure else [])]:
                fig = fig_wanted and (k, t, part) == (fig_k, 0, fig_part)
                rec = folder.load(trial_name(k, t, part))
                own = part.startswith("figure-")  # Figure 4's own learner plays the panel's games only
                if rec is not None and (
                    len(rec["games"]) != (0 if own else cfg.test_games)
                    or (own and len(rec["figure"] or []) != cfg.figure_games)
                ):
                    rec = None
                if rec is not None and not (fig and not figure_game(out, 0).exists()):
                    records[(k, t, part)] = rec
                    continue
                todo.append(PracticeTrial(k, t, part, out, fig))
    # Figure 4's own learner is in no bar, table or results.csv: only in the summary's figure4
    figure_records = {key: records.pop(key) for key in list(records) if key[2].startswith("figure-")}
    if records and todo:
        log(f"resuming: {len(records)} of {len(records) + len(todo)} units already done")
    # The practised units take ~30 times longer than the observation ones: start them first.
    todo.sort(key=lambda s: s.part == "observe")

    def keep(rec: dict) -> None:
        folder.save(trial_name(rec["demos"], rec["trial"], rec["part"]), rec)
        into = figure_records if rec["part"].startswith("figure-") else records
        into[(rec["demos"], rec["trial"], rec["part"])] = rec

    run_trials(
        todo,
        functools.partial(run_part, cfg),
        keep,
        jobs=jobs,
        progress=progress,
        desc="practice units",
        executor=executor,
    )
    summary = summarise(cfg, {**records, **figure_records}, entries, skipped)
    folder.write_text("results.csv", results_csv(records))
    folder.write_text("summary.json", dumps_json(summary, indent=1) + "\n")
    if draw is not None:
        draw(cfg, summary, out)
    return summary


def _stats(trials: Sequence[dict], key: str = "games") -> dict:
    games = [g for r in trials for g in r[key]]
    means = np.array([np.mean([g["time"] for g in r[key]]) for r in trials])
    return {
        "mean_time": float(np.mean([g["time"] for g in games])),
        "std_time": float(means.std()),
        "std_games": float(np.std([g["time"] for g in games])),
        "hole_falls": float(np.mean([g["hole_falls"] for g in games])),
        "resets": float(np.mean([g["resets"] for g in games])),
        "completed": int(sum(g["completed"] for g in games)),
        "capped_games": int(sum(not g["completed"] for g in games)),
        "games": len(games),
        "trials": len(trials),
    }


def summarise(
    cfg: PracticeConfig, records: dict[tuple[int, int, str], dict], entries: Sequence, skipped: Sequence
) -> dict:
    by: dict[str, dict] = {}
    # (wall seconds, CPU seconds, game seconds) of the observation agents' test games and of each learner's
    # practice games; CPU seconds are None once a trial from before they were kept is among them
    spent: dict[str, list] = {part: [0.0, 0.0, 0.0] for part in ("observe", *cfg.q)}

    def add(part: str, wall: float, cpu: float | None, play: float) -> None:
        acc = spent[part]
        acc[0] += wall
        acc[1] = None if cpu is None or acc[1] is None else acc[1] + cpu
        acc[2] += play

    for k in cfg.demos:
        row: dict[str, dict] = {}
        for part in cfg.parts():
            trials = [records[(k, t, part)] for t in range(cfg.trials)]
            s = _stats(trials)
            if part == "observe":
                for r in trials:
                    add("observe", r["test_wall_s"], r.get("test_cpu_s"), sum(g["play_time"] for g in r["games"]))
            if part != "observe":
                curve = np.array([[g["time"] for g in r["practice"]] for r in trials])
                s["curve"] = [round(float(v), 3) for v in curve.mean(axis=0)]
                s["curve_std"] = [round(float(v), 3) for v in curve.std(axis=0)]
                s["practice_capped_games"] = int(sum(not g["completed"] for r in trials for g in r["practice"]))
                s["practice_hole_falls"] = float(np.mean([g["hole_falls"] for r in trials for g in r["practice"]]))
                for r in trials:
                    games = r["practice"]
                    cpu = None if any(g.get("cpu_s") is None for g in games) else sum(g["cpu_s"] for g in games)
                    add(part, sum(g["wall_s"] for g in games), cpu, sum(g["play_time"] for g in games))
            row[part] = s
        by[str(k)] = row
    teacher = np.array([e.meta.result.time for e in entries])
    # CPU time where every unit kept it: a run beside other work, or grown later under another load, times
    # the same; wall time (as older folders have it) is slowed by whatever else the machine ran
    clock = 1 if all(acc[1] is not None for acc in spent.values()) else 0

    def rate(parts: Sequence[str]) -> float:
        return sum(spent[p][clock] for p in parts) / max(sum(spent[p][2] for p in parts), 1e-9)

    test_rate, practice_rate = rate(["observe"]), rate(cfg.q)
    fig_k = cfg.figure_demos if cfg.figure_demos in cfg.demos else max(cfg.demos)
    fig = records.get((fig_k, 0, cfg.figure_part()), {}).get("figure")
    fig_learner = cfg.q[0] if cfg.figure_scale is None else f"tables, scale {cfg.figure_scale}"
    return {
        "format": SUMMARY_FORMAT,
        "experiment": "practice",
        "maze": cfg.maze,
        "by_demos": by,
        "teacher_mean_time": float(teacher.mean()),
        "teacher_best_time": float(teacher.min()),
        "teacher_std_time": float(teacher.std()),
        "database_games": len(entries),
        "capped_games": int(
            sum(
                p.get("capped_games", 0) + p.get("practice_capped_games", 0)
                for row in by.values()
                for p in row.values()
            )
        ),
        "figure4": None
        if fig is None
        else {"demos": fig_k, "learner": fig_learner, "after_practice_games": cfg.figure_after, "games": fig},
        # what a practice game costs per game second over an observation agent's test game, over the whole run
        "speed": {
            "clock": "cpu" if clock else "wall",
            "observe_seconds_per_game_second": round(test_rate, 6),
            "practice_seconds_per_game_second": round(practice_rate, 6),
            "practice_cost_ratio": round(practice_rate / test_rate, 3),
            "practice_cost_ratio_by_learner": {part: round(rate([part]) / test_rate, 3) for part in cfg.q},
        },
        "config": cfg.model_dump(mode="json"),
        "inputs_fingerprint": inputs_fingerprint(entries),
        "skipped_files": [b.to_json() for b in skipped],
        "seeds": {
            trial_name(k, t, "observe"): {
                "demo_ids": records[(k, t, "observe")]["demo_ids"],
                "game_seeds": [g["seed"] for g in records[(k, t, "observe")]["games"]],
            }
            for k in cfg.demos
            for t in range(cfg.trials)
        },
        "notes": "time is the game clock with 10 s per hole fall or reset; mean_time is over all test games, "
        "std_time over the trials' mean times (the paper's error bars), std_games over the test games; "
        "hole_falls per game; curve: per practice game, the mean time over the trials; capped_games did "
        "not reach the goal within max_game_seconds; speed: time per game second of the practice games "
        "over that of the observation agents' test games, of all learners and of each, in the worker's CPU "
        "time (clock: cpu) or, when a trial from before that was kept is among them, in wall time "
        "(clock: wall, slowed by whatever else the machine ran)",
    }


CSV_FIELDS = [
    "demos",
    "trial",
    "part",
    "phase",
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
]


def results_csv(records: dict[tuple[int, int, str], dict]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for key in sorted(records, key=lambda x: (x[0], x[1], PARTS.index(x[2]))):
        rec = records[key]
        base = {
            "demos": rec["demos"],
            "trial": rec["trial"],
            "part": rec["part"],
            "demo_ids": "+".join(rec["demo_ids"]),
        }
        for phase in ("practice", "test"):
            for g in rec.get("practice" if phase == "practice" else "games", []):
                w.writerow({**base, "phase": phase, **g})
    return buf.getvalue()


def format_summary(summary: dict) -> str:
    lines = [
        (
            f"learning from practice on {summary['maze']}: test game time with penalties "
            f"(mean ± std over trial means), hole falls per game"
        )
    ]
    parts = [p for p in PARTS if p in next(iter(summary["by_demos"].values()))]
    lines.append(f"{'demos':>5}  " + "  ".join(f"{p:>24}" for p in parts))
    for k, row in summary["by_demos"].items():
        lines.append(
            f"{k:>5}  "
            + "  ".join(
                f"{row[p]['mean_time']:7.1f} ± {row[p]['std_time']:5.1f} ({row[p]['hole_falls']:.2f})" for p in parts
            )
        )
    lines.append(
        f"teacher (database of {summary['database_games']}): mean {summary['teacher_mean_time']:.1f} s, "
        f"best {summary['teacher_best_time']:.1f} s; games that reached the cap: {summary['capped_games']}"
    )
    return "\n".join(lines)
