"""Learning from observation alone: the paper's Figure 4 and the left bars of Figure 5.

For each number of demonstrations k and each trial, k games are picked at random (seeded) from
the database, an agent learns from them, and it plays test games under the game protocol.
Every (k, trial) is one unit of work, run in parallel processes; each finished unit is written
to `trials/` at once, so an interrupted run resumes where it stopped.

Outputs in the folder: `results.csv` (one row per test game), `summary.json` (config, seeds,
per-k statistics), `observe_bars.png` (mean game time with penalties, ± std, per k, against the
teacher), `observe_games.png` (Figure-4 style: observed games above, the agent's games below,
hole falls marked) and the agent's games drawn there as game files in `figure/`.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import multiprocessing as mp
import signal
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..demos.atomic import atomic_write_text
from ..errors import LabyrinthError
from ..sim.game import GameRules
from ..learning.config import LearnerConfig

SUMMARY_FORMAT = 1


class ExperimentError(LabyrinthError):
    pass


class ObserveConfig(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)

    maze: str = "brio-medium"
    demos: list[int] = Field(default_factory=lambda: [1, 2, 3, 4, 5], min_length=1)
    trials: int = Field(30, ge=1)
    games: int = Field(10, ge=1, description="test games per trial")
    seed: int = 0
    player: str | None = Field(None, description="use only this player's demonstrations (e.g. 'teacher')")
    demos_dir: str | None = None
    max_game_seconds: float = Field(GameRules().max_game_seconds, gt=0)
    figure_demos: int = Field(3, ge=1, description="k of the trial drawn in the Figure-4 picture")
    learner: LearnerConfig = Field(default_factory=LearnerConfig)

    def fingerprint(self) -> str:
        keep = self.model_dump(mode="json", exclude={"figure_demos"})
        return hashlib.sha256(json.dumps(keep, sort_keys=True).encode()).hexdigest()[:16]


def trial_seeds(seed: int, k: int, trial: int, games: int) -> tuple[np.random.Generator, list[int]]:
    """The generator that picks the trial's demonstrations, and its test games' seeds."""
    ss = np.random.SeedSequence([seed, k, trial])
    pick, games_ss = ss.spawn(2)
    return np.random.default_rng(pick), [int(s) for s in games_ss.generate_state(games)]


# --- one unit of work (runs in a worker process) -------------------------------------------------

_WORKER: dict = {}


def _worker_context(cfg: ObserveConfig) -> dict:
    if _WORKER.get("key") != cfg.fingerprint():
        from ..learning.build import database
        from ..sim.maze import load_maze
        from ..sim.progress import PathProgress
        from ..demos.store import DemoStore

        maze = load_maze(cfg.maze)
        store = DemoStore(cfg.demos_dir)
        _WORKER.clear()
        # One PathProgress per process (building its table takes longer than an agent game): it only
        # answers lookups, so every test game and agent can share it.
        _WORKER.update(key=cfg.fingerprint(), maze=maze, store=store, entries=database(store, maze, cfg.player),
                       instances={}, progress=PathProgress(maze))
    return _WORKER


def run_trial(cfg: ObserveConfig, k: int, trial: int, figure_dir: Path | None = None) -> dict:
    """Learn from k random demonstrations and play the test games; the unit's record."""
    from ..sim.game import Game, run_game
    from ..learning.build import agent_from_instances, observed_instances, pick_demos

    ctx = _worker_context(cfg)
    maze, store = ctx["maze"], ctx["store"]
    rng, seeds = trial_seeds(cfg.seed, k, trial, cfg.games)
    picked = pick_demos(ctx["entries"], k, rng)
    instances = []
    for e in picked:  # each process segments a demonstration once
        if e.id not in ctx["instances"]:
            ctx["instances"][e.id] = observed_instances([store.load(e.id, maze)], maze)
        instances.extend(ctx["instances"][e.id])
    agent = agent_from_instances(maze, instances, cfg.learner, name=f"agent:observe-k{k}-t{trial}",
                                 progress=ctx["progress"])
    rules = GameRules(max_game_seconds=cfg.max_game_seconds)
    games = []
    for j, s in enumerate(seeds):
        game = run_game(maze, agent, seed=s, game=Game(maze, rules, record=figure_dir is not None,
                                                       progress=ctx["progress"]))
        r = game.result()
        games.append({"game": j, "seed": s, **r.model_dump(), "primitives": len(agent.log.records)})
        if figure_dir is not None:
            from ..demos.gamefile import GameMeta, save_game

            meta = GameMeta.for_game(game, player=f"agent:observe-k{k}-t{trial}", created="2000-01-01T00:00:00+00:00")
            save_game(figure_dir / f"agent-k{k}-t{trial}-g{j}.npz", game, meta)
    return {"demos": k, "trial": trial, "demo_ids": [e.id for e in picked], "instances": len(instances),
            "games": games}


def _ignore_sigint() -> None:
    """Workers leave Ctrl-C to the parent, which stops them (finished trials are already saved)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _unit(job: tuple[str, int, int, str | None]) -> dict:
    cfg_json, k, trial, figure_dir = job
    cfg = ObserveConfig.model_validate_json(cfg_json)
    return run_trial(cfg, k, trial, Path(figure_dir) if figure_dir else None)


# --- the whole experiment ------------------------------------------------------------------------

def _write_atomic(path: Path, text: str) -> None:
    atomic_write_text(path, text)


def _unit_path(out: Path, k: int, trial: int) -> Path:
    return out / "trials" / f"k{k}-t{trial}.json"


def run_experiment(
    cfg: ObserveConfig, out: str | Path, jobs: int = 2, fresh: bool = False, progress: bool = True,
    log: Callable[[str], None] = print,
) -> dict:
    """Run (or resume) the experiment into `out`; returns the summary."""
    from tqdm import tqdm

    from ..learning.build import database
    from ..sim.maze import load_maze
    from ..demos.store import DemoStore

    out = Path(out)
    maze = load_maze(cfg.maze)
    entries = database(DemoStore(cfg.demos_dir), maze, cfg.player)
    if max(cfg.demos) > len(entries):
        raise ExperimentError(f"demos goes up to {max(cfg.demos)} but the database has {len(entries)} games")
    if jobs < 1:
        raise ExperimentError(f"jobs must be at least 1, got {jobs}")
    if out.exists() and not out.is_dir():
        raise ExperimentError(f"the results folder {out} exists and is not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ExperimentError(f"cannot create the results folder {out}: {exc.strerror or exc}") from None
    state_path = out / "config.json"
    if state_path.exists() and not fresh:
        try:
            old = json.loads(state_path.read_text()).get("fingerprint")
        except (OSError, json.JSONDecodeError):
            old = None
        if old != cfg.fingerprint():
            raise ExperimentError(f"{out} holds an experiment with other settings: use another folder, or fresh=True to discard it")
    if fresh and (out / "trials").exists():
        for p in (out / "trials").glob("*.json"):
            p.unlink()
    _write_atomic(state_path, json.dumps({"fingerprint": cfg.fingerprint(), "config": cfg.model_dump(mode="json")}, indent=1))

    fig_k = cfg.figure_demos if cfg.figure_demos in cfg.demos else max(cfg.demos)
    figure_dir = out / "figure"
    records: dict[tuple[int, int], dict] = {}
    todo = []
    for k in cfg.demos:
        for t in range(cfg.trials):
            p = _unit_path(out, k, t)
            fig = (k, t) == (fig_k, 0)
            if p.exists() and not (fig and not (figure_dir / f"agent-k{k}-t0-g0.npz").exists()):
                try:
                    records[(k, t)] = json.loads(p.read_text())
                    continue
                except (OSError, json.JSONDecodeError):
                    pass  # a unit that did not finish writing: run it again
            todo.append((cfg.model_dump_json(), k, t, str(figure_dir) if fig else None))
    if records and todo:
        log(f"resuming: {len(records)} of {len(records) + len(todo)} trials already done")
    bar = tqdm(total=len(todo), desc="observe trials", unit="trial", disable=not progress or not todo)
    pool = None
    try:
        if jobs == 1 or len(todo) <= 1:
            results = map(_unit, todo)
        else:
            pool = mp.get_context("fork").Pool(min(jobs, len(todo)), initializer=_ignore_sigint)
            results = pool.imap_unordered(_unit, todo)
        for rec in results:
            _write_atomic(_unit_path(out, rec["demos"], rec["trial"]), json.dumps(rec))
            records[(rec["demos"], rec["trial"])] = rec
            bar.update(1)
        if pool is not None:
            pool.close()
            pool.join()
    except BaseException:
        if pool is not None:
            pool.terminate()
            pool.join()
        raise
    finally:
        bar.close()
    summary = summarise(cfg, records, entries)
    write_results_csv(out / "results.csv", records)
    _write_atomic(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    draw_bars(summary, out / "observe_bars.png")
    draw_games(cfg, records[(fig_k, 0)], figure_dir, out / "observe_games.png")
    return summary


def summarise(cfg: ObserveConfig, records: dict[tuple[int, int], dict], entries: Sequence) -> dict:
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
        "config": cfg.model_dump(mode="json"),
        "seeds": {f"{k}-{t}": {"demo_ids": records[(k, t)]["demo_ids"], "game_seeds": [g["seed"] for g in records[(k, t)]["games"]]}
                  for k in cfg.demos for t in range(cfg.trials)},
        "notes": "time is the game clock with 10 s per hole fall or reset; std_time is over all test games of k, "
                 "std_trial_means over the trials' mean times; capped_games did not reach the goal within "
                 "max_game_seconds",
    }


CSV_FIELDS = ["demos", "trial", "game", "seed", "demo_ids", "completed", "time", "play_time", "penalties",
              "hole_falls", "resets", "steps", "primitives"]


def write_results_csv(path: Path, records: dict[tuple[int, int], dict]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for (k, t) in sorted(records):
        rec = records[(k, t)]
        for g in rec["games"]:
            w.writerow({"demos": k, "trial": t, "demo_ids": "+".join(rec["demo_ids"]), **g})
    _write_atomic(path, buf.getvalue())


def format_summary(summary: dict) -> str:
    lines = [f"learning from observation on {summary['maze']}: game time with penalties (mean ± std over test games)"]
    lines.append(f"{'demos':>5}  {'time (s)':>15}  {'hole falls':>10}  {'resets':>7}  {'capped':>6}")
    for k, s in summary["by_demos"].items():
        lines.append(f"{k:>5}  {s['mean_time']:7.1f} ± {s['std_time']:5.1f}  {s['mean_falls']:10.2f}  "
                     f"{s['mean_resets']:7.2f}  {s['capped_games']:>3}/{s['games']}")
    lines.append(f"teacher (database of {summary['database_games']}): {summary['teacher_mean_time']:.1f} ± "
                 f"{summary['teacher_std_time']:.1f} s")
    return "\n".join(lines)


# --- pictures --------------------------------------------------------------------------------------

def draw_bars(summary: dict, out: Path) -> Path:
    import matplotlib.pyplot as plt

    from ..viz.maze_picture import save_figure

    ks = list(summary["by_demos"])
    mean = [summary["by_demos"][k]["mean_time"] for k in ks]
    std = [summary["by_demos"][k]["std_time"] for k in ks]
    falls = [summary["by_demos"][k]["mean_penalties"] for k in ks]
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ax.bar(ks, mean, yerr=std, capsize=4, color="#6a8fc7", label="learning from observation")
    ax.axhline(summary["teacher_mean_time"], color="#c0392b", linestyle="--", label="teacher (database mean)")
    for i, p in enumerate(falls):
        ax.text(i, 1.0, f"{p:.2f}\npenalties", ha="center", va="bottom", fontsize=7, color="white")
    ax.set_xlabel("observed games")
    ax.set_ylabel("game time with penalties (s)")
    c = summary["config"]
    ax.set_title(f"{summary['maze']}: {c['trials']} trials x {c['games']} games per bar")
    ax.legend(fontsize=8)
    return save_figure(fig, out)


def _draw_track(ax, game, color: str, alpha: float) -> None:  # noqa: ANN001
    from ..sim.game import Event

    pos = game.position * 100
    ev = game.events
    cut = np.flatnonzero(ev & int(Event.HOLE | Event.RESET)) + 1
    for part in np.split(np.arange(len(pos)), cut):
        if len(part) > 1:
            ax.plot(pos[part, 0], pos[part, 1], color=color, linewidth=0.8, alpha=alpha, zorder=4)
    holes = np.flatnonzero(ev & int(Event.HOLE))
    if len(holes):
        ax.scatter(pos[holes, 0], pos[holes, 1], s=60, facecolors="none", edgecolors="#e02020", linewidths=1.5,
                   zorder=6)


def draw_games(cfg: ObserveConfig, record: dict, figure_dir: Path, out: Path) -> Path:
    import matplotlib.pyplot as plt

    from ..viz.maze_picture import draw_maze, save_figure
    from ..demos.gamefile import load_game
    from ..sim.maze import load_maze
    from ..demos.store import DemoStore

    maze = load_maze(cfg.maze)
    store = DemoStore(cfg.demos_dir)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 11.5), dpi=120)
    colors = plt.get_cmap("tab10").colors
    draw_maze(top, maze, path=False)
    for i, gid in enumerate(record["demo_ids"]):
        _draw_track(top, store.load(gid, maze), colors[i % 10], 0.9)
    top.set_title(f"the {len(record['demo_ids'])} observed games: " + ", ".join(record["demo_ids"]), fontsize=9)
    draw_maze(bottom, maze, path=False)
    games = record["games"]
    for j in range(len(games)):
        _draw_track(bottom, load_game(figure_dir / f"agent-k{record['demos']}-t{record['trial']}-g{j}.npz"),
                    colors[j % 10], 0.7)
    done = sum(g["completed"] for g in games)
    falls = sum(g["hole_falls"] for g in games)
    fall_text = "1 hole fall" if falls == 1 else f"{falls} hole falls"
    bottom.set_title(f"the agent's {len(games)} games after observing them: {done} reached the goal, "
                     f"{fall_text} (red circles)", fontsize=9)
    return save_figure(fig, out)
