"""Straight pieces of observed primitives.

The action generator drives the ball towards the subgoal, so it can only reproduce a primitive
whose path runs roughly straight from start to subgoal. A long Guide that curves around an
obstacle is stored as a chain of instances of the same type, split where the path strays
farthest from the chord (Douglas-Peucker), each ending where the next begins: the subgoal of
each piece is the observed state at the split.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from ..segmentation.primitives import PrimitiveInstance, PrimitiveType
from ..sim.geometry import point_segment_distance

KEEP_WHOLE = (PrimitiveType.CORNER,)  # settling in a corner moves the ball a few millimetres: never split


def split_instance(inst: PrimitiveInstance, tolerance: float, min_steps: int) -> list[PrimitiveInstance]:
    """The instance as a chain of pieces whose paths stay within `tolerance` (m) of their chords."""
    n = len(inst.states)
    if PrimitiveType(inst.kind) in KEEP_WHOLE or n < 2 * min_steps:
        return [inst]
    pos = np.asarray(inst.states, dtype=float)[:, :2]
    dev = point_segment_distance(pos, pos[0], np.asarray(inst.subgoal, dtype=float)[:2])[:, 0]
    dev[:min_steps] = 0.0
    dev[n - min_steps + 1 :] = 0.0
    j = int(np.argmax(dev))
    if dev[j] <= tolerance:
        return [inst]
    states = np.asarray(inst.states, dtype=float)
    cmds = np.asarray(inst.commands, dtype=float)
    first = PrimitiveInstance(
        inst.kind,
        inst.start,
        inst.start + j,
        inst.state,
        states[j].copy(),
        states[:j],
        cmds[:j],
        inst.walls,
        inst.normals,
        inst.game_id,
        dict(inst.extra, piece=True),
    )
    rest = PrimitiveInstance(
        inst.kind,
        inst.start + j,
        inst.end,
        states[j].copy(),
        inst.subgoal,
        states[j:],
        cmds[j:],
        inst.walls,
        inst.normals,
        inst.game_id,
        dict(inst.extra, piece=True),
    )
    return split_instance(first, tolerance, min_steps) + split_instance(rest, tolerance, min_steps)


def straight_pieces(
    instances: Iterable[PrimitiveInstance], tolerance: float = 0.005, min_steps: int = 8
) -> list[PrimitiveInstance]:
    out: list[PrimitiveInstance] = []
    for inst in instances:
        out.extend(split_instance(inst, tolerance, min_steps))
    return out


def continuations(
    instances: Iterable[PrimitiveInstance], every: int = 10, min_remaining: int = 12, min_distance: float = 0.015
) -> list[PrimitiveInstance]:
    """What is left of each observed primitive, seen from every `every`-th of its states: the same
    primitive towards the same subgoal, from a state the ball passed through on the way. Stored
    beside the instances, they let a lookup from the middle of a demonstrated path (or from where
    the ball was put back after a fall) find how that path went on. States within `min_distance`
    or `min_remaining` steps of the subgoal are left out: from there the next primitive matters."""
    out: list[PrimitiveInstance] = []
    for inst in instances:
        states = np.asarray(inst.states, dtype=float)
        cmds = np.asarray(inst.commands, dtype=float)
        goal = np.asarray(inst.subgoal, dtype=float)[:2]
        for j in range(every, len(states) - min_remaining + 1, every):
            if np.hypot(*(goal - states[j, :2])) < min_distance:
                continue  # nearly there: from here the next primitive is what matters
            out.append(
                PrimitiveInstance(
                    inst.kind,
                    inst.start + j,
                    inst.end,
                    states[j].copy(),
                    inst.subgoal,
                    states[j:],
                    cmds[j:],
                    inst.walls,
                    inst.normals,
                    inst.game_id,
                    dict(inst.extra, continuation=j),
                )
            )
    return out
