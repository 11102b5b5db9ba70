"""The paper's Figure 7: learning curves of the direct Q-learner and the primitive learners.

Each learner's trials learn in lockstep groups (`CompareConfig.lockstep` trials on one batched
simulator; each group is one unit of `trials.run_trials`, so groups spread over processes or a
Ray cluster). A group saves a checkpoint (`learning.direct.checkpoint`) every
`checkpoint_seconds` at game boundaries, and its finished record in `trials/`, so an
interrupted run resumes to the same numbers. A learner is looked up in the learner registry
(`learning.registry`: its seed key and default number of games), and its kind in `RUNNERS`: how
to run one group of its trials.

Outputs: `curves.csv` (per learner and game: mean and std over trials of the game time with
penalties and its running average), `summary.json` and the
caller's `draw` picture (viz.compare_figures: fig7.png).
"""

from __future__ import annotations

import csv
import functools
import hashlib
import io
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from pydantic import Field, field_validator, model_validator
from tqdm import tqdm

from ..demos.atomic import atomic_write_text
from ..demos.store import DemoStore
from ..learning.build import database, pick_demos
from ..learning.config import LearnerConfig
from ..learning.direct.cells import StateCells
from ..learning.direct.checkpoint import load_checkpoint, save_checkpoint
from ..learning.direct.config import DirectQConfig
from ..learning.direct.lockstep import LearnerRun, LockstepStats, play_curves
from ..learning.direct.observed import game_transitions, pretrain
from ..learning.direct.table import QTable
from ..learning.practice.config import PracticeLearnerConfig
from ..learning.presets import DEFAULT_PRESET, PresetName
from ..learning.registry import PRACTICE_LEARNERS, REGISTRY, LearnerEntry
from ..settings_history import SettingsBefore, drop_before
from ..sim.batched_game import BatchedGame
from ..sim.game import GameRules
from ..sim.maze import load_maze
from ..sim.progress import PathProgress
from ..strict_json import dumps_json
from .config import ExperimentConfig, check_jobs
from .executors import Executor
from .practice import PracticeConfig, PracticeTrial, run_part
from .trials import TrialFolder, run_trials, trial_seeds

if TYPE_CHECKING:
    from ..learning.direct.observed import Transitions

PAPER_LEARNERS = ["direct", "direct-observed", "primitives", "primitives2"]


class CompareConfig(ExperimentConfig):
    dump_order = (
        "maze",
        "learners",
        "trials",
        "games",
        "seed",
        "lockstep",
        "max_game_seconds",
        "observed_games",
        "demos_dir",
        "player",
    )

    learners: list[str] = Field(default_factory=lambda: list(PAPER_LEARNERS), min_length=1)
    games: dict[str, int] = Field(default_factory=dict, description="games per learner (default: the learner's)")
    lockstep: int = Field(30, ge=1, description="trials that learn together on one batched simulator")
    observed_games: int = Field(5, ge=1, description="demonstrations for direct-observed")
    running_window: int = Field(20, ge=1, description="games in the running average")
    direct: DirectQConfig = Field(default_factory=DirectQConfig)
    preset: PresetName = Field(
        DEFAULT_PRESET, description="the preset `learner` and `practice` started from (learning.presets)"
    )
    learner: LearnerConfig | None = Field(
        None, description="the primitive learners' observation settings (None: the practice experiment's default)"
    )
    practice: PracticeLearnerConfig | None = Field(
        None,
        description="the primitive learners' practice settings (None: the default; q, scale, reward kind set per learner)",
    )

    @field_validator("learners")
    @classmethod
    def _known(cls, names: list[str]) -> list[str]:
        unknown = [n for n in names if n not in LEARNERS]
        if unknown:
            raise ValueError(f"unknown learner {unknown[0]!r}: choose from {', '.join(LEARNERS)}")
        if len(set(names)) != len(names):
            raise ValueError("a learner is named twice")
        return names

    @model_validator(mode="after")
    def _games_named(self) -> CompareConfig:
        stray = [n for n in self.games if n not in self.learners]
        if stray:
            raise ValueError(f"games given for {stray[0]!r}, which is not among the learners")
        if any(g < 1 for g in self.games.values()):
            raise ValueError("games must be at least 1")
        return self

    def games_of(self, learner: str) -> int:
        return self.games.get(learner, LEARNERS[learner].default_games)

    def fingerprint(self) -> str:
        keep = self.model_dump(mode="json", exclude={"running_window"})
        keep["games"] = {n: self.games_of(n) for n in self.learners}
        # a setting added since, at its value before, is left out: folders made before it still resume
        drop_before(keep, COMPARE_SETTINGS_BEFORE)
        return hashlib.sha256(dumps_json(keep, sort_keys=True).encode()).hexdigest()[:16]


# settings added since folders were made, and the value of each that behaves as the code did before it
COMPARE_SETTINGS_BEFORE: SettingsBefore = {
    ("direct", "reset_reward"): None,
    ("preset",): DEFAULT_PRESET,
    ("learner",): None,
    ("practice",): None,
}


class CompareUnit(NamedTuple):
    learner: str
    trials: tuple[int, ...]
    position: int  # of its progress bar


# --- the learners --------------------------------------------------------------------------------

_WORKER: dict = {}


def _worker_context(cfg: CompareConfig) -> dict:
    if _WORKER.get("key") != cfg.fingerprint():
        maze = load_maze(cfg.maze)
        _WORKER.clear()
        _WORKER.update(key=cfg.fingerprint(), maze=maze, progress=PathProgress(maze))
    return _WORKER


def _observed_transitions(cfg: CompareConfig, ctx: dict, trial: int, cells: StateCells) -> list[Transitions]:
    maze = ctx["maze"]
    store = DemoStore(cfg.demos_dir)
    entries = ctx.setdefault("entries", database(store, maze, cfg.player, _failed_games(cfg)))
    rng, _ = trial_seeds(cfg.seed, (LEARNERS["direct-observed"].key, trial), 0)
    return [
        game_transitions(store.load(e.id, maze), maze, cells, cfg.direct, ctx["progress"])
        for e in pick_demos(entries, cfg.observed_games, rng)
    ]


def _run_direct_group(
    cfg: CompareConfig, unit: CompareUnit, checkpoints: Path, progress: bool, checkpoint_seconds: float
) -> dict:
    """One lockstep group of direct Q-learners: every trial's game results."""
    t0 = time.perf_counter()
    ctx = _worker_context(cfg)
    maze, learner = ctx["maze"], LEARNERS[unit.learner]
    games = cfg.games_of(unit.learner)
    n = len(unit.trials)
    game = BatchedGame(maze, n, GameRules(max_game_seconds=cfg.max_game_seconds), progress=ctx["progress"])
    cells = StateCells(maze, cfg.direct, game.max_tilt)
    table = QTable(cfg.direct, n, cells.n_cells)
    runs = [LearnerRun(seed=(cfg.seed, learner.key, t), games=games) for t in unit.trials]
    path = checkpoints / f"{unit_name(unit)}.npz"
    if path.exists():
        load_checkpoint(path, cfg.fingerprint(), runs, table)
    elif learner.observed:
        for b, t in enumerate(unit.trials):
            pretrain(table, b, _observed_transitions(cfg, ctx, t, cells), cfg.direct.observed_passes)
    stats = LockstepStats()
    t_play = time.perf_counter()
    bar = tqdm(
        total=n * games,
        initial=sum(len(r.played) for r in runs),
        desc=unit_name(unit),
        unit="game",
        position=unit.position,
        leave=False,
        disable=not progress,
    )

    def on_game(b: int, rec: object) -> None:
        bar.update(1)
        bar.set_postfix_str(
            f"{stats.learn_steps / max(time.perf_counter() - t_play, 1e-9):,.0f} steps/s", refresh=False
        )

    while any(len(r.played) < r.games for r in runs):
        deadline = time.monotonic() + checkpoint_seconds
        play_curves(
            game,
            cells,
            table,
            cfg.direct,
            runs,
            on_game=on_game,
            pause=lambda until=deadline: time.monotonic() >= until,
            stats=stats,
        )
        save_checkpoint(path, cfg.fingerprint(), runs, table)
    bar.close()
    return {
        "learner": unit.learner,
        "trials": list(unit.trials),
        "time": [[g.time for g in r.played] for r in runs],
        "completed": [[g.completed for g in r.played] for r in runs],
        "falls": [[g.falls for g in r.played] for r in runs],
        "resets": [[g.resets for g in r.played] for r in runs],
        "steps": int(stats.learn_steps),
        "seconds": time.perf_counter() - t0,
        "table_cells": table.cells_of().tolist(),
        "policy": table.policy_stats(),
    }


def _failed_games(cfg: CompareConfig) -> bool:
    """Whether the database admits demonstrations with failures (the preset's learner says)."""
    return True if cfg.learner is None else cfg.learner.learn_from_failed_games


def _practice_config(cfg: CompareConfig, learner: str) -> PracticeConfig:
    """The practice experiment that one trial of `primitives` (the paper's reward) or `primitives2`
    (the direct learner's reward) is: observe `observed_games` demonstrations, then practise."""
    chosen: dict = {"preset": cfg.preset}
    if cfg.learner is not None:
        chosen["learner"] = cfg.learner
    if cfg.practice is not None:
        chosen["practice"] = cfg.practice
    return PracticeConfig.from_options(
        q="tables",
        scale="v2",
        reward=LEARNERS[learner].reward,
        maze=cfg.maze,
        demos=[cfg.observed_games],
        trials=cfg.trials,
        practice_games=cfg.games_of(learner),
        test_games=1,
        seed=cfg.seed,
        player=cfg.player,
        demos_dir=cfg.demos_dir,
        max_game_seconds=cfg.max_game_seconds,
        figure_after=cfg.games_of(learner),  # no Figure-4 games
        **chosen,
    )


def _run_primitives_group(
    cfg: CompareConfig, unit: CompareUnit, checkpoints: Path, progress: bool, checkpoint_seconds: float
) -> dict:
    """The trials of a primitive learner, one after another: each is the practice experiment's own
    unit (learning from observation, then `games` practice games with learning on), whose
    practice games make the curve. A unit resumes from its start (its trials are short)."""
    t0 = time.perf_counter()
    pcfg = _practice_config(cfg, unit.learner)
    k = cfg.observed_games
    times, completed, falls, resets = [], [], [], []
    for t in unit.trials:
        rec = run_part(pcfg, PracticeTrial(k, t, "tables", checkpoints / unit.learner, False))
        times.append([g["time"] for g in rec["practice"]])
        completed.append([g["completed"] for g in rec["practice"]])
        falls.append([g["hole_falls"] for g in rec["practice"]])
        resets.append([g["resets"] for g in rec["practice"]])
    return {
        "learner": unit.learner,
        "trials": list(unit.trials),
        "time": times,
        "completed": completed,
        "falls": falls,
        "resets": resets,
        "steps": 0,
        "seconds": time.perf_counter() - t0,
        "table_cells": [],
        "settings": pcfg.fingerprint(),
    }


def _primitives_settings(cfg: CompareConfig, learner: str) -> str:
    """A primitive learner's practice experiment's fingerprint: the observation learner's and the practice
    learner's settings, whose defaults live in the code, not in `CompareConfig`."""
    return _practice_config(cfg, learner).fingerprint()


@dataclass(frozen=True)
class GroupRunner:
    """How compare runs the trials of one kind of learner (the registry's `kind`)."""

    run_group: Callable[[CompareConfig, CompareUnit, Path, bool, float], dict]
    lockstep: bool = True  # its trials learn together in groups of `CompareConfig.lockstep`; else one unit each
    # what its groups were made with beyond CompareConfig (the direct learners: nothing, `direct` is all theirs)
    settings: Callable[[CompareConfig, str], str | None] = lambda cfg, learner: None


RUNNERS: dict[str, GroupRunner] = {
    "direct": GroupRunner(_run_direct_group),
    "primitive": GroupRunner(_run_primitives_group, lockstep=False, settings=_primitives_settings),
}

# the registry's learners that practise: the ones compare runs (each's seed key and default games are the registry's)
LEARNERS: dict[str, LearnerEntry] = {n: REGISTRY[n] for n in PRACTICE_LEARNERS}


def runner(learner: str) -> GroupRunner:
    return RUNNERS[LEARNERS[learner].kind]


def _run_unit(
    cfg: CompareConfig, checkpoints: Path, progress: bool, checkpoint_seconds: float, unit: CompareUnit
) -> dict:
    return runner(unit.learner).run_group(cfg, unit, checkpoints, progress, checkpoint_seconds)


def unit_name(unit: CompareUnit) -> str:
    return f"{unit.learner}-t{unit.trials[0]}-{unit.trials[-1]}"


# --- the whole experiment ------------------------------------------------------------------------

DrawCompare = Callable[[CompareConfig, dict, Path], None]
"""draw(cfg, summary, out folder): the caller's picture."""


def run_compare(
    cfg: CompareConfig,
    out: str | Path,
    jobs: int = 2,
    progress: bool = True,
    draw: DrawCompare | None = None,
    fresh: bool = False,
    executor: Executor | None = None,
    checkpoint_seconds: float = 300.0,
    log: Callable[[str], None] = print,
) -> dict:
    """Run (or resume) the comparison into `out`, then `draw` its figure; returns the summary."""
    check_jobs(jobs)
    t0 = time.perf_counter()
    out = Path(out)
    folder = TrialFolder(out, cfg.fingerprint(), cfg.model_dump(mode="json"), fresh)
    checkpoints = out / "checkpoints"
    checkpoints.mkdir(exist_ok=True)
    if fresh:
        for p in checkpoints.glob("*.npz"):
            p.unlink()
    units = [
        CompareUnit(n, tuple(range(lo, min(lo + size, cfg.trials))), 0)
        for n in cfg.learners
        for size in [cfg.lockstep if runner(n).lockstep else 1]
        for lo in range(0, cfg.trials, size)
    ]
    records: dict[str, dict] = {}
    todo = []
    # what each learner's groups are made with beyond the folder's settings: a group made otherwise (after the
    # learner changed) runs again instead of mixing the curves of two learners
    settings = {name: runner(name).settings(cfg, name) for name in cfg.learners}
    outdated: dict[str, int] = {}
    for u in units:
        rec = folder.load(unit_name(u))
        if rec is not None and rec.get("settings") != settings[u.learner]:
            outdated[u.learner] = outdated.get(u.learner, 0) + 1
            rec = None
        if rec is None:
            todo.append(u._replace(position=len(todo) + 1))
        else:
            records[unit_name(u)] = rec
    for name, n in outdated.items():
        log(
            f"{name}: {n} of its groups were made with other learner settings (or before they were kept): "
            "running them again"
        )
    if records and todo:
        log(f"resuming: {len(records)} of {len(units)} lockstep groups already done")

    def keep(rec: dict) -> None:
        name = unit_name(CompareUnit(rec["learner"], tuple(rec["trials"]), 0))
        folder.save(name, rec)
        records[name] = rec
        (checkpoints / f"{name}.npz").unlink(missing_ok=True)  # the record holds all it is needed for

    run_trials(
        todo,
        functools.partial(_run_unit, cfg, checkpoints, progress, checkpoint_seconds),
        keep,
        jobs=jobs,
        progress=progress,
        desc="compare groups",
        executor=executor,
    )
    wall = time.perf_counter() - t0
    steps = sum(records[unit_name(u)]["steps"] for u in todo)
    summary = summarise(cfg, [records[unit_name(u)] for u in units], wall, steps)
    write_curves_csv(out / "curves.csv", summary)
    atomic_write_text(out / "summary.json", dumps_json(summary, indent=1) + "\n")
    if draw is not None:
        draw(cfg, summary, out)
    return summary


def running_mean(values: np.ndarray, window: int) -> np.ndarray:
    """Mean of the last `window` values at each game (fewer at the start)."""
    c = np.concatenate([[0.0], np.cumsum(values)])
    hi = np.arange(1, len(values) + 1)
    lo = np.maximum(hi - window, 0)
    return (c[hi] - c[lo]) / (hi - lo)


# Spans of games whose mean time the summary gives, as the paper's log axis reads: the first few
# games, the first hundreds, the first thousand, then on to 20,000.
BLOCKS = ((1, 10), (11, 100), (101, 300), (301, 1000), (1001, 2000), (2001, 5000), (5001, 10_000), (10_001, 20_000))


def block_means(
    mean_time: Sequence[float], blocks: Sequence[tuple[int, int]] = BLOCKS, key: str = "mean_time"
) -> list[dict]:
    """The mean over each span of games (counted from 1) that the curve reaches, the last one cut at its end."""
    values = np.asarray(mean_time, dtype=float)
    out = []
    for first, last in blocks:
        if first > len(values):
            break
        last = min(last, len(values))
        out.append({"games": [first, last], key: float(values[first - 1 : last].mean())})
    return out


def _per_game_counts(recs: Sequence[dict], field: str) -> np.ndarray | None:
    """(trials, games) of a per-game count, or None where some game's is not on record (a record
    made before the count was kept)."""
    rows = [row for r in recs for row in r.get(field) or [None] * len(r["time"])]
    if any(row is None or any(v is None for v in row) for row in rows):
        return None
    return np.array(rows, dtype=float)


def _policy_totals(recs: Sequence[dict]) -> dict | None:
    """The groups' `QTable.policy_stats` added up (None unless every group has them)."""
    stats = [r.get("policy") for r in recs]
    if not stats or any(s is None for s in stats):
        return None
    out = dict(stats[0])
    for s in stats[1:]:
        for k in ("cells", "actions_tried", "decided_cells"):
            out[k] += s[k]
        out["q_minus_init_counts"] = [a + b for a, b in zip(out["q_minus_init_counts"], s["q_minus_init_counts"])]
    return out


def summarise(cfg: CompareConfig, records: Sequence[dict], wall_seconds: float, steps: int) -> dict:
    learners = {}
    for name in cfg.learners:
        recs = [r for r in records if r["learner"] == name]
        times = np.array([t for r in recs for t in r["time"]])  # (trials, games)
        completed = np.array([c for r in recs for c in r["completed"]], dtype=bool)
        mean = times.mean(axis=0)
        learners[name] = {
            "games": int(times.shape[1]),
            "trials": int(times.shape[0]),
            "mean_time": mean.tolist(),
            "std_time": times.std(axis=0).tolist(),
            "running_mean": running_mean(mean, cfg.running_window).tolist(),
            "block_means": block_means(mean),
            "capped_games": int(np.count_nonzero(~completed)),
        }
        for field, key in (("falls", "falls_per_game"), ("resets", "resets_per_game")):
            counts = _per_game_counts(recs, field)
            if counts is not None:
                learners[name][key] = block_means(counts.mean(axis=0), key=key)
        policy = _policy_totals(recs)
        if policy is not None:
            learners[name]["policy"] = policy
    return {
        "learners": learners,
        "wall_seconds": round(wall_seconds, 3),
        "steps_per_s": round(steps / wall_seconds, 1) if wall_seconds > 0 else 0.0,
    }


CSV_FIELDS = ["learner", "game", "mean_time", "std_time", "running_mean"]


def write_curves_csv(path: Path, summary: dict) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_FIELDS)
    for name, s in summary["learners"].items():
        for g, row in enumerate(zip(s["mean_time"], s["std_time"], s["running_mean"]), start=1):
            w.writerow([name, g, *(f"{v:.6g}" for v in row)])
    atomic_write_text(path, buf.getvalue())


def first_reaching(curve: Sequence[float], level: float) -> int | None:
    """The first game (counted from 1) at which the curve is at or below `level`."""
    hit = np.flatnonzero(np.asarray(curve) <= level)
    return int(hit[0]) + 1 if hit.size else None


def format_summary(summary: dict, teacher_mean: float | None = None) -> str:
    lines = ["learning curves: game time with penalties (running average; mean over trials)"]
    head = f"{'learner':<16} {'games':>6} {'trials':>6} {'first':>8} {'last':>8} {'capped':>7}"
    if teacher_mean is not None:
        head += f" {'1.5x teacher':>13} {'1.1x teacher':>13}"
    lines.append(head)
    for name, s in summary["learners"].items():
        rm = s["running_mean"]
        line = f"{name:<16} {s['games']:>6} {s['trials']:>6} {rm[0]:8.1f} {rm[-1]:8.1f} {s['capped_games']:>7}"
        if teacher_mean is not None:
            for f in (1.5, 1.1):
                g = first_reaching(rm, f * teacher_mean)
                line += f" {'-' if g is None else g:>13}"
        lines.append(line)
    spans = max((s["block_means"] for s in summary["learners"].values()), key=len)
    lines.append("mean time over spans of games (s)")
    lines.append(f"{'learner':<16}" + "".join(f" {f'{b[0]}-{b[1]}':>11}" for b in (m["games"] for m in spans)))
    for name, s in summary["learners"].items():
        lines.append(f"{name:<16}" + "".join(f" {m['mean_time']:11.1f}" for m in s["block_means"]))
    for key, what in (("falls_per_game", "hole falls"), ("resets_per_game", "resets (15 s without progress)")):
        known = {n: s[key] for n, s in summary["learners"].items() if key in s}
        if known:
            lines.append(f"{what} per game over the same spans")
            lines.extend(f"{n:<16}" + "".join(f" {m[key]:11.2f}" for m in v) for n, v in known.items())
    for name, s in summary["learners"].items():
        if "policy" in s:
            p = s["policy"]
            near = p["q_minus_init_counts"][p["q_minus_init_edges"].index(1.0)]  # the bin (-1, 1]
            lines.append(
                f"{name}: {p['cells']:,} cells at the end, {p['actions_tried'] / max(9 * p['cells'], 1):.0%} of "
                f"their actions tried, {near / max(p['actions_tried'], 1):.0%} of those within 1 of Qinit; "
                f"the soft-max picks the best action with p >= 1/2 in {p['decided_cells'] / max(p['cells'], 1):.1%} "
                "of the cells"
            )
    if teacher_mean is not None:
        lines.append(f"teacher's mean: {teacher_mean:.1f} s")
    lines.append(f"{summary['wall_seconds']:.1f} s wall, {summary['steps_per_s']:,.0f} learner steps/s")
    return "\n".join(lines)


def teacher_mean_time(cfg: CompareConfig) -> float:
    """The mean game time of the demonstrations (the figure's line)."""
    entries = database(DemoStore(cfg.demos_dir), load_maze(cfg.maze), cfg.player, _failed_games(cfg))
    return float(np.mean([e.meta.result.time for e in entries]))
