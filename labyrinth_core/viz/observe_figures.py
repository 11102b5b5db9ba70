"""The observe experiment's pictures: mean game time per number of demonstrations (Figure 5's
left bars) and the observed games above the agent's (Figure 4)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..demos.gamefile import GameFile, load_game
from ..demos.store import DemoStore
from ..experiments.observe import ObserveConfig, figure_folder, figure_game
from ..sim.game import Event
from ..sim.maze import load_maze
from .maze_picture import draw_maze, plt, save_figure


def draw_observe_figures(cfg: ObserveConfig, summary: dict, figure_record: dict, out: Path) -> None:
    """observe_bars.png and observe_games.png in `out` (the experiment's folder)."""
    draw_bars(summary, out / "observe_bars.png")
    draw_games(cfg, figure_record, figure_folder(out), out / "observe_games.png")


def draw_bars(summary: dict, out: Path) -> Path:
    ks = list(summary["by_demos"])
    mean = [summary["by_demos"][k]["mean_time"] for k in ks]
    std = [summary["by_demos"][k]["std_trial_means"] for k in ks]  # the paper's caption: std of the trials' results
    falls = [summary["by_demos"][k]["mean_penalties"] for k in ks]
    fig, ax = plt.subplots(figsize=(6, 4), dpi=120)
    ax.bar(ks, mean, yerr=std, capsize=4, color="#6a8fc7", label="learning from observation")
    ax.axhline(summary["teacher_mean_time"], color="#c0392b", linestyle="--", label="teacher (database mean)")
    for i, p in enumerate(falls):
        ax.text(i, 1.0, f"{p:.2f}\npenalties", ha="center", va="bottom", fontsize=7, color="white")
    ax.set_xlabel("observed games")
    ax.set_ylabel("game time with penalties (s)")
    c = summary["config"]
    ax.set_title(
        f"{summary['maze']}: {c['trials']} trials x {c['games']} games per bar\n"
        f"error bars: std over the {c['trials']} trial means",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    return save_figure(fig, out)


def draw_track(ax: plt.Axes, game: GameFile, color: str, alpha: float) -> None:
    pos = game.position * 100
    ev = game.events
    cut = np.flatnonzero(ev & int(Event.HOLE | Event.RESET)) + 1
    for part in np.split(np.arange(len(pos)), cut):
        if len(part) > 1:
            ax.plot(pos[part, 0], pos[part, 1], color=color, linewidth=0.8, alpha=alpha, zorder=4)
    holes = np.flatnonzero(ev & int(Event.HOLE))
    if len(holes):
        ax.scatter(
            pos[holes, 0], pos[holes, 1], s=60, facecolors="none", edgecolors="#e02020", linewidths=1.5, zorder=6
        )


def draw_games(cfg: ObserveConfig, record: dict, figure_dir: Path, out: Path) -> Path:
    maze = load_maze(cfg.maze)
    store = DemoStore(cfg.demos_dir)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(7, 11.5), dpi=120)
    colors = plt.get_cmap("tab10").colors
    draw_maze(top, maze, path=False)
    for i, gid in enumerate(record["demo_ids"]):
        draw_track(top, store.load(gid, maze), colors[i % 10], 0.9)
    top.set_title(f"the {len(record['demo_ids'])} observed games: " + ", ".join(record["demo_ids"]), fontsize=9)
    draw_maze(bottom, maze, path=False)
    games = record["games"]
    for j in range(len(games)):
        draw_track(bottom, load_game(figure_game(figure_dir, record["demos"], record["trial"], j)), colors[j % 10], 0.7)
    done = sum(g["completed"] for g in games)
    falls = sum(g["hole_falls"] for g in games)
    fall_text = "1 hole fall" if falls == 1 else f"{falls} hole falls"
    bottom.set_title(
        f"the agent's {len(games)} games after observing them: {done} reached the goal, {fall_text} (red circles)",
        fontsize=9,
    )
    return save_figure(fig, out)
