"""What a 3D view needs to draw a segmentation over the board (plain JSON-able data).

`overlay_data(seg)` gives, in metres in the board frame:
- `contacts`: for each detected wall contact, the ball-centre polyline while touching (draw it
  thick), the wall's index and how the contact ended;
- `primitives`: for each instance its type, title, the paper's symbol, a colour, start/end
  steps and times, where it starts and its subgoal position;
- `gaps`: step ranges no primitive explains; `trajectory`: the whole ball path, split at the
  places where the ball was moved (hole falls, resets).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..demos.gamefile import GameFile
from ..segmentation.primitives import SYMBOLS, PrimitiveType
from ..segmentation.segmenter import Segmentation, segment_game
from ..sim.maze import Maze
from .figure3 import COLOURS

# Plain-text names of the paper's symbols (the matplotlib markers are in primitives.SYMBOLS).
SYMBOL_NAMES = {"o": "circle", "s": "square", "D": "diamond", "*": "star", "x": "cross"}


def _pts(p: np.ndarray) -> list[list[float]]:
    return np.round(p, 5).tolist()


def overlay_data(seg: Segmentation) -> dict[str, Any]:
    pos = seg.position
    cuts = [e.step for e in seg.events if e.kind == "break"]
    pieces = [(a, b) for a, b in zip([0, *cuts], [*cuts, seg.steps]) if b > a]
    contacts = []
    for c in seg.contacts:
        contacts.append(
            {
                "wall": c.wall,
                "start": c.start,
                "end": c.end,
                "impact": c.impact,
                "exit": c.exit,
                "points": _pts(pos[c.start : max(c.end, c.start + 1)]),
            }
        )
    prims = []
    for inst in seg.instances:
        kind = PrimitiveType(inst.kind)
        prims.append(
            {
                "kind": kind.value,
                "title": kind.title,
                "symbol": SYMBOLS[kind],
                "symbol_name": SYMBOL_NAMES[SYMBOLS[kind]],
                "colour": COLOURS[kind],
                "start": inst.start,
                "end": inst.end,
                "start_time": round(inst.start * seg.dt, 4),
                "end_time": round(inst.end * seg.dt, 4),
                "position": _pts(inst.state[:2]),
                "subgoal": _pts(inst.subgoal[:2]),
                "walls": list(inst.walls),
            }
        )
    return {
        "steps": seg.steps,
        "dt": seg.dt,
        "coverage": round(seg.coverage, 4),
        "trajectory": [_pts(pos[a:b]) for a, b in pieces],
        "contacts": contacts,
        "primitives": prims,
        "gaps": [list(g) for g in seg.gaps],
        "legend": {
            k.value: {
                "title": k.title,
                "symbol": SYMBOLS[k],
                "symbol_name": SYMBOL_NAMES[SYMBOLS[k]],
                "colour": COLOURS[k],
            }
            for k in PrimitiveType
        },
    }


def overlay_for_game(game: GameFile, maze: Maze) -> dict[str, Any]:
    """Segment a stored game and return its overlay (the app's one call)."""
    return overlay_data(segment_game(game, maze, game_id=game.id))
