"""A practice learner's state as plain arrays (npz, no pickle) and JSON, loaded back exactly."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...demos.atomic import atomic_write_bytes, atomic_write_text
from ...errors import one_line
from ...files import read_regular_file
from ...npz_bytes import unpack_arrays
from ...strict_json import parse_json
from .errors import PracticeError
from .learner import PracticeLearner

MAX_CHECKPOINT_BYTES = 1 << 30  # a learner's tables and memory scales: far below this

if TYPE_CHECKING:
    from ..agent import PrimitiveAgent


def save_checkpoint(learner: PracticeLearner, path: Path) -> tuple[Path, Path]:
    """`path`.npz and `path`.json."""
    arrays, meta = learner.state_dict()
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    npz, js = path.with_suffix(".npz"), path.with_suffix(".json")
    atomic_write_bytes(npz, buf.getvalue())
    atomic_write_text(js, json.dumps(meta, indent=1))
    return npz, js


def load_checkpoint(agent: PrimitiveAgent, path: Path) -> PracticeLearner:
    """The learner saved at `path` (.npz and .json), into `agent`; PracticeError in one line if either file is
    missing, not a regular file (a FIFO is refused, not waited on), over its limit, or does not load."""
    npz, js = path.with_suffix(".npz"), path.with_suffix(".json")
    raw = read_regular_file(npz, MAX_CHECKPOINT_BYTES, "practice checkpoint", PracticeError)
    meta = read_regular_file(js, MAX_CHECKPOINT_BYTES, "practice checkpoint's settings", PracticeError)
    try:
        arrays = unpack_arrays(raw, MAX_CHECKPOINT_BYTES)
        state = parse_json(meta)
    except ValueError as exc:
        raise PracticeError(f"{path}: the practice checkpoint does not load: {one_line(exc)}") from None
    return PracticeLearner.from_state(agent, arrays, state)
