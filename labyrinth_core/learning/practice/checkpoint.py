"""A practice learner's state as plain arrays (npz, no pickle) and JSON, loaded back exactly."""

from __future__ import annotations

import io
import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ...demos.atomic import atomic_write_bytes, atomic_write_text
from .learner import PracticeLearner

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
    with np.load(path.with_suffix(".npz"), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    return PracticeLearner.from_state(agent, arrays, json.loads(path.with_suffix(".json").read_text()))
