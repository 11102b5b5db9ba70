"""The compare experiment's picture, the paper's Figure 7: running average of the game time against
games played (log x), with the standard deviation over trials as error bars and the teacher's mean."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..experiments.compare import CompareConfig, teacher_mean_time
from .maze_picture import plt, save_figure

ERROR_BARS_PER_DECADE = 6


def draw_compare_figure(cfg: CompareConfig, summary: dict, out: Path) -> Path:
    """fig7.png in `out` (the experiment's folder)."""
    fig, ax = plt.subplots(figsize=(7, 4.5), dpi=120)
    for name, s in summary["learners"].items():
        games = np.arange(1, s["games"] + 1)
        rm, std = np.array(s["running_mean"]), np.array(s["std_time"])
        label = f"DIRECT: observed {cfg.observed_games} games" if name == "direct-observed" else name.upper()
        (line,) = ax.plot(games, rm, label=f"{label} ({s['trials']} trials)", linewidth=1.2)
        # Error bars spread evenly on the log axis, not crowded at the right.
        marks = (
            np.unique(
                np.geomspace(1, s["games"], max(2, int(np.log10(s["games"]) * ERROR_BARS_PER_DECADE) + 1)).astype(int)
            )
            - 1
        )
        ax.errorbar(
            games[marks],
            rm[marks],
            yerr=std[marks],
            fmt="none",
            ecolor=line.get_color(),
            alpha=0.6,
            capsize=2,
            linewidth=0.8,
        )
    ax.axhline(teacher_mean_time(cfg), color="#444444", linestyle="--", linewidth=1, label="teacher's mean")
    ax.set_xscale("log")
    ax.set_xlabel("games played")
    ax.set_ylabel("game time with penalties (s), running average")
    ax.set_title(f"{cfg.maze}: learning curves (Figure 7)")
    ax.legend(fontsize=8)
    return save_figure(fig, out / "fig7.png")
