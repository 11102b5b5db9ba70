"""Measuring the segmenter over a database: instances per type, coverage, agreement, speed.

Agreement compares, step by step, the primitive the segmenter found with the manoeuvre the
teacher says it intended (`GameMeta.intent`). This module is the only place that reads those
labels; the segmenter never does. The mapping between the five primitives and the teacher's
five labels is one-to-one:

    Roll To Corner  <->  wall_roll      (rolling along a wall; the teacher's rides end in corners
                                         or turns, the segmenter's in the corner they reach)
    Corner          <->  into_corner    (moving into a corner and settling there)
    Roll Off Wall   <->  off_wall_end   (rolling off the end of a wall)
    Roll From Wall  <->  off_wall       (manoeuvring the ball off a wall it is on)
    Guide           <->  guide          (free rolling, no wall)

A step agrees when the segmenter's primitive maps to the teacher's label there; steps in a gap
never agree. The teacher labels a whole ride along a wall `wall_roll` whatever ends it and only
the last centimetre or two by how it ends, while a primitive is named for its whole manoeuvre;
`agreement_by_manoeuvre` therefore also counts the ride part of a Roll Off Wall (`wall_roll`)
and the approach of a Roll To Corner (`into_corner`) as agreeing. Both are reported.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..gamefile import GameFile
from ..maze import Maze
from ..primitives import PrimitiveType
from .noise import observe_with_noise
from .recognizers import SegmenterConfig
from .segmenter import KINDS, Segmentation, segment_game
from .walls import WallSet

TEACHER_LABEL: dict[PrimitiveType, str] = {
    PrimitiveType.ROLL_TO_CORNER: "wall_roll",
    PrimitiveType.CORNER: "into_corner",
    PrimitiveType.ROLL_OFF_WALL: "off_wall_end",
    PrimitiveType.ROLL_FROM_WALL: "off_wall",
    PrimitiveType.GUIDE: "guide",
}
BY_MANOEUVRE: dict[PrimitiveType, frozenset[str]] = {
    PrimitiveType.ROLL_TO_CORNER: frozenset({"wall_roll", "into_corner"}),
    PrimitiveType.CORNER: frozenset({"into_corner"}),
    PrimitiveType.ROLL_OFF_WALL: frozenset({"wall_roll", "off_wall_end"}),
    PrimitiveType.ROLL_FROM_WALL: frozenset({"off_wall"}),
    PrimitiveType.GUIDE: frozenset({"guide"}),
}


def intent_labels(game: GameFile) -> np.ndarray | None:
    """(N,) the teacher's label per step ('' where it gave none), or None for unlabelled games."""
    if not game.meta.intent:
        return None
    out = np.full(game.steps, "", dtype=object)
    for span in game.meta.intent:
        out[span.start:min(span.end, game.steps)] = span.label
    return out


def step_agreement(seg: Segmentation, labels: np.ndarray) -> tuple[int, int, int]:
    """(steps agreeing one-to-one, steps agreeing by manoeuvre, labelled steps)."""
    kinds = seg.step_kinds()
    labelled = labels != ""
    strict = np.zeros(len(labels), dtype=bool)
    loose = np.zeros(len(labels), dtype=bool)
    for i, kind in enumerate(KINDS):
        here = kinds == i
        strict |= here & (labels == TEACHER_LABEL[kind])
        loose |= here & np.isin(labels, list(BY_MANOEUVRE[kind]))
    return int((strict & labelled).sum()), int((loose & labelled).sum()), int(labelled.sum())


class SegmentStats(BaseModel):
    """The output contract of `labyrinth segment-stats --json`."""

    model_config = ConfigDict(extra="forbid")

    maze: str
    games: int
    labelled_games: int
    steps: int
    noise_mm: float
    seed: int
    instances_per_type: dict[str, int]
    coverage: float = Field(description="fraction of game time covered by primitives (0-1)")
    agreement: float | None = Field(description="per-step agreement with the teacher's labels, one-to-one (0-1)")
    agreement_by_manoeuvre: float | None = Field(description="the same, counting a ride's parts (0-1)")
    gap_fraction: float
    ms_per_game: float = Field(description="mean time to segment one game (ms), loading excluded")
    ms_max: float
    seconds_per_game: float = Field(description="mean game length (s of play)")


def segment_many(
    games: Sequence[GameFile],
    maze: Maze,
    noise_m: float = 0.0,
    seed: int = 0,
    config: SegmenterConfig | None = None,
    progress: Iterable | None = None,
) -> SegmentStats:
    """Segment every game (after the camera noise model, if `noise_m` > 0) and measure."""
    if not games:
        raise ValueError("no games to segment")
    walls = WallSet.from_maze(maze)
    counts = {k.value: 0 for k in KINDS}
    covered = total = strict = loose = labelled = labelled_games = 0
    ms: list[float] = []
    seconds = 0.0
    rng = np.random.default_rng(seed)
    iterator = progress if progress is not None else games
    for game in iterator:
        arrays = game.arrays
        if noise_m > 0:
            arrays = observe_with_noise(arrays, noise_m, int(rng.integers(2**32)))
        t0 = time.perf_counter()
        seg = segment_game(arrays, maze, config, game_id=game.id, walls=walls)
        ms.append((time.perf_counter() - t0) * 1000)
        for k, v in seg.counts().items():
            counts[k] += v
        covered += sum(i.duration_steps for i in seg.instances)
        total += seg.steps
        seconds += seg.steps * seg.dt
        labels = intent_labels(game)
        if labels is not None:
            s, lo, n = step_agreement(seg, labels)
            strict, loose, labelled = strict + s, loose + lo, labelled + n
            labelled_games += 1
    return SegmentStats(
        maze=maze.name,
        games=len(games),
        labelled_games=labelled_games,
        steps=total,
        noise_mm=round(noise_m * 1000, 6),
        seed=seed,
        instances_per_type=counts,
        coverage=round(covered / total, 4),
        agreement=round(strict / labelled, 4) if labelled else None,
        agreement_by_manoeuvre=round(loose / labelled, 4) if labelled else None,
        gap_fraction=round(1 - covered / total, 4),
        ms_per_game=round(float(np.mean(ms)), 3),
        ms_max=round(float(np.max(ms)), 3),
        seconds_per_game=round(seconds / len(games), 3),
    )
