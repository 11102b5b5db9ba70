"""Top view of one recorded game: the maze, the trajectory coloured by time, failures marked
(`labyrinth demos show --png`)."""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection

from ..demos.gamefile import GameFile
from ..sim.game import Event
from ..sim.maze import Maze
from .maze_picture import draw_maze, save_figure


def draw_game_png(game: GameFile, maze: Maze, out: str | Path) -> Path:
    """Top view: the maze, the trajectory coloured by time, hole falls and resets marked (OSError if
    `out` cannot be written)."""
    fig, ax = plt.subplots(figsize=(8, 7), dpi=120)
    draw_maze(ax, maze)
    start = np.asarray(game.meta.start.position, float)
    pos = np.vstack([start, game.position]) * 100
    t = np.concatenate([[0.0], game.time])
    fail = game.events & int(Event.HOLE | Event.RESET)
    # Row k + 1 of `pos` is step k; after a failure at step k the ball jumps: drop that segment.
    seg_ok = np.ones(len(pos) - 1, dtype=bool)
    seg_ok[1:] = fail[:-1] == 0
    segs = np.stack([pos[:-1], pos[1:]], axis=1)[seg_ok]
    lc = LineCollection(segs, cmap="viridis", linewidths=1.6, zorder=4)
    lc.set_array(t[1:][seg_ok])
    ax.add_collection(lc)
    fig.colorbar(lc, ax=ax, fraction=0.04, pad=0.02, label="time of play (s)")
    for ev, marker, color, label in (
        (Event.HOLE, "X", "#d62728", "hole fall"),
        (Event.RESET, "s", "#ff7f0e", "no-progress reset"),
    ):
        steps = game.steps_with(ev)
        if len(steps):
            p = game.position[steps] * 100
            ax.scatter(
                p[:, 0],
                p[:, 1],
                marker=marker,
                s=70,
                color=color,
                edgecolor="black",
                linewidth=0.6,
                zorder=6,
                label=f"{label} ({len(steps)})",
            )
            nxt = game.position[np.minimum(steps + 1, game.steps - 1)] * 100
            for a, b in zip(p, nxt):
                ax.annotate(
                    "",
                    xy=b,
                    xytext=a,
                    zorder=5,
                    arrowprops={"arrowstyle": "->", "color": color, "linestyle": "--", "linewidth": 1},
                )
    r = game.meta.result
    status = "completed" if r.completed else "gave up"
    ax.set_title(
        f"{game.id or 'game'}: {game.meta.player} on {maze.name}, {status} in {r.time:.1f} s "
        f"({r.hole_falls} falls, {r.resets} resets)",
        fontsize=9,
    )
    ax.legend(loc="upper right", fontsize=7, framealpha=0.9)
    return save_figure(fig, out)
