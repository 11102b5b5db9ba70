"""Shapes drawn on the board (board frame, metres) by the features' overlays: the symbols of the
paper's Figure 3 as line segments for viser's `add_line_segments`, rings, points lifted to a
height, and the same symbols as SVG for the GUI's legend."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from labyrinth_core.segmentation.primitives import PrimitiveType


def hex_rgb(colour: str) -> tuple[int, int, int]:
    """'#d62728' -> (214, 39, 40)."""
    c = colour.lstrip("#")
    if len(c) != 6:
        raise ValueError(f"not a #rrggbb colour: {colour!r}")
    return int(c[0:2], 16), int(c[2:4], 16), int(c[4:6], 16)


def _polygon(centre: np.ndarray, radius: float, sides: int, phase: float) -> list[tuple[np.ndarray, np.ndarray]]:
    ang = phase + np.arange(sides) * 2 * math.pi / sides
    pts = [centre + radius * np.array([math.cos(t), math.sin(t)]) for t in ang]
    return [(pts[i], pts[(i + 1) % sides]) for i in range(sides)]


def _spokes(centre: np.ndarray, radius: float, angles_deg: Sequence[float]) -> list[tuple[np.ndarray, np.ndarray]]:
    out = []
    for a in angles_deg:
        u = radius * np.array([math.cos(math.radians(a)), math.sin(math.radians(a))])
        out.append((centre - u, centre + u))
    return out


def symbol_strokes(kind: PrimitiveType, centre: Sequence[float], size: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """The paper's symbol of a primitive type as straight strokes (a, b), `size` m across:
    o Roll To Corner, square Roll Off Wall, diamond Guide, * Roll From Wall, x Corner."""
    c = np.asarray(centre, float)
    r = size / 2
    if kind is PrimitiveType.ROLL_TO_CORNER:
        return _polygon(c, r, 20, 0.0)
    if kind is PrimitiveType.ROLL_OFF_WALL:
        return _polygon(c, r * math.sqrt(2) * 0.8, 4, math.pi / 4)
    if kind is PrimitiveType.GUIDE:
        return _polygon(c, r, 4, 0.0)
    if kind is PrimitiveType.ROLL_FROM_WALL:
        return _spokes(c, r * 1.1, (90, 30, 150))
    return _spokes(c, r, (45, 135))  # CORNER


def symbol_segments(kind: PrimitiveType, centres: np.ndarray, size: float, z: float) -> np.ndarray:
    """(S, 2, 3) line segments of the symbol at each centre, for viser's `add_line_segments`
    (drawn unlit, so the board shows exactly the legend's colours)."""
    strokes = [s for c in np.asarray(centres, float).reshape(-1, 2) for s in symbol_strokes(kind, c, size)]
    return lift(strokes, z)


def ring_segments(centre: Sequence[float], radius: float, z: float, sides: int = 28) -> np.ndarray:
    return lift(_polygon(np.asarray(centre, float), radius, sides, 0.0), z)


def lift(strokes: Sequence[tuple[Sequence[float], Sequence[float]]], z: float) -> np.ndarray:
    """2-D strokes (a, b) to (S, 2, 3) segments at height z."""
    if not strokes:
        return np.zeros((0, 2, 3), np.float32)
    ab = np.asarray(strokes, float).reshape(-1, 2, 2)
    return np.concatenate([ab, np.full((len(ab), 2, 1), z)], axis=2).astype(np.float32)


def at_height(points: Sequence[Sequence[float]] | np.ndarray, z: float) -> np.ndarray:
    """(N, 3) float32 points: 2-D board points at height z (for point clouds)."""
    p = np.asarray(points, float).reshape(-1, 2)
    return np.column_stack([p, np.full(len(p), z)]).astype(np.float32)


def polyline_segments(points: Sequence[Sequence[float]], z: float) -> np.ndarray:
    """(N-1, 2, 3) segments joining consecutive points of a polyline at height z."""
    q = at_height(points, z)
    if len(q) < 2:
        return np.zeros((0, 2, 3), np.float32)
    return np.stack([q[:-1], q[1:]], axis=1)


# SVG paths of the same symbols, for the legend in the GUI (a 16 x 16 box).
SVG_SYMBOL = {
    PrimitiveType.ROLL_TO_CORNER: '<circle cx="8" cy="8" r="5.5" fill="none" stroke="{c}" stroke-width="2"/>',
    PrimitiveType.ROLL_OFF_WALL: '<rect x="3" y="3" width="10" height="10" fill="none" stroke="{c}" stroke-width="2"/>',
    PrimitiveType.GUIDE: '<path d="M8 2 L14 8 L8 14 L2 8 Z" fill="none" stroke="{c}" stroke-width="2"/>',
    PrimitiveType.ROLL_FROM_WALL: (
        '<path d="M8 1.5 V14.5 M2.4 4.8 L13.6 11.2 M2.4 11.2 L13.6 4.8" stroke="{c}" stroke-width="2"/>'
    ),
    PrimitiveType.CORNER: '<path d="M3 3 L13 13 M13 3 L3 13" stroke="{c}" stroke-width="2"/>',
}


def svg_icon(body: str, size: int = 16) -> str:
    return f'<svg width="{size}" height="{size}" viewBox="0 0 16 16" style="vertical-align:middle">{body}</svg>'
