"""Measuring the segmenter over a database: instances per type, coverage, agreement, speed.

Agreement compares, step by step, the primitive the segmenter found with the manoeuvre the
teacher says it intended (`GameMeta.intent`). This module is the only place that reads those
labels; the segmenter never does.

The teacher names the phases of what it does (`wall_roll`: riding along a wall; `into_corner`:
into a corner and settling; `off_wall_end`: off a wall's end; `off_wall`: leaving a wall it
is on; `guide`: free), while a primitive is named for its whole manoeuvre, and the paper names a
ride along a wall by how it ends. So the labels are translated into primitives first
(`reference_kinds`), run by run:

    guide         -> Guide
    into_corner   -> Corner
    off_wall_end  -> Roll Off Wall
    off_wall      -> Roll From Wall
    wall_roll     -> by what ends the ride: followed by into_corner -> Roll To Corner;
                     by off_wall_end -> Roll Off Wall; by the end of the game -> Roll To Corner;
                     otherwise (the ball leaves the wall's side) -> Roll From Wall

`agreement` is the fraction of labelled steps where the segmenter's primitive equals that
reference; steps in a gap never agree. `agreement_one_to_one` is the plain label-for-label
version (Roll To Corner = wall_roll, Corner = into_corner, Roll Off Wall = off_wall_end,
Roll From Wall = off_wall, Guide = guide), which counts the ride of a Roll Off Wall or a
Roll From Wall as wrong.
"""

from __future__ import annotations

import time
from collections.abc import Iterable, Sequence

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from ..demos.gamefile import GameFile
from ..sim.maze import Maze
from .noise import observe_with_noise
from .primitives import PrimitiveType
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
PRIMITIVE_OF_LABEL: dict[str, PrimitiveType] = {
    "guide": PrimitiveType.GUIDE,
    "into_corner": PrimitiveType.CORNER,
    "off_wall_end": PrimitiveType.ROLL_OFF_WALL,
    "off_wall": PrimitiveType.ROLL_FROM_WALL,
}
RIDE_ENDED_BY: dict[str | None, PrimitiveType] = {
    "into_corner": PrimitiveType.ROLL_TO_CORNER,
    "off_wall_end": PrimitiveType.ROLL_OFF_WALL,
    None: PrimitiveType.ROLL_TO_CORNER,  # the game ended during the ride (the goal is reached on a wall)
}


def intent_labels(game: GameFile) -> np.ndarray | None:
    """(N,) the teacher's label per step ('' where it gave none), or None for unlabelled games."""
    if not game.meta.intent:
        return None
    out = np.full(game.steps, "", dtype=object)
    for span in game.meta.intent:
        out[span.start : min(span.end, game.steps)] = span.label
    return out


def reference_kinds(labels: np.ndarray) -> np.ndarray:
    """(N,) index into `KINDS` of the primitive each labelled step belongs to (see the module
    docstring), -1 where there is no label or an unknown one."""
    labels = np.asarray(labels, dtype=object)
    out = np.full(len(labels), -1, dtype=np.int8)
    if len(labels) == 0:
        return out
    edges = [0, *(np.flatnonzero(labels[1:] != labels[:-1]) + 1).tolist(), len(labels)]
    runs = [(a, b, labels[a]) for a, b in zip(edges[:-1], edges[1:])]
    for i, (a, b, label) in enumerate(runs):
        if label == "wall_roll":
            following = runs[i + 1][2] if i + 1 < len(runs) else None
            kind = RIDE_ENDED_BY.get(following, PrimitiveType.ROLL_FROM_WALL)
        elif label in PRIMITIVE_OF_LABEL:
            kind = PRIMITIVE_OF_LABEL[label]
        else:
            continue
        out[a:b] = KINDS.index(kind)
    return out


def step_agreement(seg: Segmentation, labels: np.ndarray) -> tuple[int, int, int]:
    """(steps agreeing with the translated labels, steps agreeing one-to-one, labelled steps)."""
    kinds = seg.step_kinds()
    labels = np.asarray(labels, dtype=object)
    labelled = labels != ""
    ref = reference_kinds(labels)
    by_manoeuvre = (kinds >= 0) & (kinds == ref)
    strict = np.zeros(len(labels), dtype=bool)
    for i, kind in enumerate(KINDS):
        strict |= (kinds == i) & (labels == TEACHER_LABEL[kind])
    return int((by_manoeuvre & labelled).sum()), int((strict & labelled).sum()), int(labelled.sum())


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
    agreement: float | None = Field(
        description="per-step agreement with the teacher's labels translated into "
        "primitives (0-1); None without labelled games"
    )
    agreement_one_to_one: float | None = Field(description="the same, label for label (0-1)")
    gap_fraction: float
    ms_per_game: float = Field(description="mean time to segment one game (ms), loading excluded")
    ms_median: float
    ms_max: float
    cpu_ms_per_game: float = Field(
        description="mean CPU time of this process per game (ms): what other work on a shared machine does not inflate"
    )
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
    covered = total = agree = strict = labelled = labelled_games = 0
    ms: list[float] = []
    cpu: list[float] = []
    seconds = 0.0
    rng = np.random.default_rng(seed)
    segment_game(games[0].arrays, maze, config, walls=walls)  # warm-up: first-call costs are not per game
    iterator = progress if progress is not None else games
    for game in iterator:
        arrays = game.arrays
        if noise_m > 0:
            arrays = observe_with_noise(arrays, noise_m, int(rng.integers(2**32)))
        t0, c0 = time.perf_counter(), time.process_time()
        seg = segment_game(arrays, maze, config, game_id=game.id, walls=walls)
        ms.append((time.perf_counter() - t0) * 1000)
        cpu.append((time.process_time() - c0) * 1000)
        for k, v in seg.counts().items():
            counts[k] += v
        covered += sum(i.duration_steps for i in seg.instances)
        total += seg.steps
        seconds += seg.steps * seg.dt
        labels = intent_labels(game)
        if labels is not None:
            a, s, n = step_agreement(seg, labels)
            agree, strict, labelled = agree + a, strict + s, labelled + n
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
        agreement=round(agree / labelled, 4) if labelled else None,
        agreement_one_to_one=round(strict / labelled, 4) if labelled else None,
        gap_fraction=round(1 - covered / total, 4),
        ms_per_game=round(float(np.mean(ms)), 3),
        ms_median=round(float(np.median(ms)), 3),
        ms_max=round(float(np.max(ms)), 3),
        cpu_ms_per_game=round(float(np.mean(cpu)), 3),
        seconds_per_game=round(seconds / len(games), 3),
    )
