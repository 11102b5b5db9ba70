"""The practice experiments' pictures: Figure 5 (observation, tables and LWPR bars per number of
demonstrations), Figure 4's bottom panel (games after 30 practice games), the learning curve
(the PRIMITIVES line of Figure 7) and Figure 6 (the distance weights varied)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..demos.gamefile import load_game
from ..experiments.practice import PracticeConfig, figure_game
from ..sim.maze import load_maze
from .maze_picture import draw_maze, plt, save_figure
from .observe_figures import draw_track

COLORS = {"observe": "#6a8fc7", "tables": "#e39b3a", "lwpr": "#4aa05a"}
LABELS = {"observe": "observation", "tables": "practice, tables", "lwpr": "practice, LWPR"}
ERROR_BARS = "error bars: std over the {n} trial means"


def draw_practice_figures(cfg: PracticeConfig, summary: dict, out: Path) -> None:
    """practice_bars.png (Figure 5), practice_curve.png and, when it was played, practice_games.png (Figure 4)."""
    draw_bars(summary, out / "practice_bars.png")
    draw_curve(summary, out / "practice_curve.png")
    if summary.get("figure4"):
        draw_games(cfg, summary["figure4"], out, out / "practice_games.png")


def _grouped_bars(ax: plt.Axes, groups: list[str], rows: list[dict], parts: list[str]) -> None:
    width = 0.8 / len(parts)
    x = np.arange(len(groups))
    for i, part in enumerate(parts):
        mean = [r[part]["mean_time"] for r in rows]
        std = [r[part]["std_time"] for r in rows]
        ax.bar(
            x + (i - (len(parts) - 1) / 2) * width,
            mean,
            width,
            yerr=std,
            capsize=3,
            color=COLORS[part],
            label=LABELS[part],
        )
    ax.set_xticks(x, groups)


def draw_bars(summary: dict, out: Path) -> Path:
    by = summary["by_demos"]
    ks = list(by)
    parts = [p for p in ("observe", "tables", "lwpr") if p in by[ks[0]]]
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=120)
    _grouped_bars(ax, ks, [by[k] for k in ks], parts)
    ax.axhline(summary["teacher_mean_time"], color="#c0392b", linestyle="--", label="teacher (database mean)")
    ax.set_xlabel("observed games")
    ax.set_ylabel("game time with penalties (s)")
    c = summary["config"]
    ax.set_title(
        f"{summary['maze']}: {c['trials']} trials x {c['test_games']} test games per bar, "
        f"{c['practice_games']} practice games\n" + ERROR_BARS.format(n=c["trials"]),
        fontsize=9,
    )
    ax.legend(fontsize=8)
    return save_figure(fig, out)


def draw_curve(summary: dict, out: Path) -> Path:
    by = summary["by_demos"]
    fig, ax = plt.subplots(figsize=(7, 4.2), dpi=120)
    k = max(by, key=int)
    for part in ("tables", "lwpr"):
        if part in by[k]:
            mean, std = np.array(by[k][part]["curve"]), np.array(by[k][part]["curve_std"])
            games = np.arange(1, len(mean) + 1)
            ax.plot(games, mean, color=COLORS[part], label=f"PRIMITIVES ({LABELS[part]})")
            ax.fill_between(games, mean - std, mean + std, color=COLORS[part], alpha=0.2)
    ax.axhline(summary["teacher_mean_time"], color="#c0392b", linestyle="--", label="teacher (database mean)")
    ax.set_xlabel("practice games played")
    ax.set_ylabel("game time with penalties (s)")
    ax.set_title(
        f"{summary['maze']}: learning curve after observing {k} games "
        f"(mean and std over {summary['config']['trials']} trials)",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    return save_figure(fig, out)


def draw_games(cfg: PracticeConfig, figure: dict, folder: Path, out: Path) -> Path:
    maze = load_maze(cfg.maze)
    fig, ax = plt.subplots(figsize=(7, 6), dpi=120)
    colors = plt.get_cmap("tab10").colors
    draw_maze(ax, maze, path=False)
    games = figure["games"]
    for j in range(len(games)):
        draw_track(ax, load_game(figure_game(folder, j)), colors[j % 10], 0.7)
    done = sum(g["completed"] for g in games)
    falls = sum(g["hole_falls"] for g in games)
    ax.set_title(
        f"{len(games)} games after {figure['after_practice_games']} practice games ({figure['learner']}) "
        f"from {figure['demos']} observed games: {done} reached the goal, {falls} hole falls (red circles)",
        fontsize=9,
    )
    return save_figure(fig, out)


def draw_weights_figure(summary: dict, out: Path) -> Path:
    """Figure 6 as weights.png in `out` (the experiment's folder): one panel per weight (position,
    velocity, tilt), bars per value of it."""
    panels = summary["by_weight"]
    fig, axes = plt.subplots(1, len(panels), figsize=(5 * len(panels), 4.2), dpi=120, squeeze=False)
    for ax, (dim, by_value) in zip(axes[0], panels.items()):
        values = list(by_value)
        parts = [p for p in ("observe", "tables", "lwpr") if p in by_value[values[0]]]
        _grouped_bars(ax, values, [by_value[v] for v in values], parts)
        ax.axhline(summary["teacher_mean_time"], color="#c0392b", linestyle="--", label="teacher (database mean)")
        ax.set_xlabel(f"weight on {dim}")
        ax.set_ylabel("game time with penalties (s)")
    axes[0][0].legend(fontsize=8)
    c = summary["config"]
    fig.suptitle(
        f"{summary['maze']}: {c['demos']} observed games, {c['trials']} trials, {c['practice_games']} practice "
        f"games; " + ERROR_BARS.format(n=c["trials"]),
        fontsize=9,
    )
    return save_figure(fig, out / "weights.png")
