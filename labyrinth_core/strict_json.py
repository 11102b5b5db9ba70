"""JSON in and out without surprises: any text parses or fails with one line; output is standard JSON.

`json.loads` raises more than `JSONDecodeError`: `RecursionError` for deep nesting and a bare
`ValueError` for integers over Python's digit limit. `parse_json` turns every failure into a
`ValueError` with a one-line reason, for the caller to wrap in its own error type.
`dumps_json` never writes NaN or Infinity (which strict parsers reject): non-finite
numbers become `null`, and NumPy values and paths become plain JSON values.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping
from pathlib import PurePath
from typing import Any

import numpy as np


def parse_json(text: str | bytes) -> Any:
    """The value of a JSON document; ValueError with a one-line reason for anything else."""
    try:
        if isinstance(text, bytes):
            text = text.decode("utf-8")
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{exc.msg} at line {exc.lineno} column {exc.colno}") from None
    except UnicodeDecodeError:
        raise ValueError("not UTF-8 text") from None
    except RecursionError:
        raise ValueError("nested too deeply") from None
    except MemoryError:
        raise ValueError("too large to parse") from None
    except ValueError as exc:  # int() refuses numbers over sys.get_int_max_str_digits()
        raise ValueError(f"a number is too long ({exc})" if "digits" in str(exc) else str(exc)) from None


def to_json_value(value: Any, default: Callable[[Any], Any] | None = None) -> Any:
    """`value` as plain JSON data: non-finite floats become None; NumPy scalars, arrays, paths converted.

    Anything else goes through `default` (like json.dumps's), or raises TypeError.
    """
    if value is None or isinstance(value, (str, bool, int)):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        # Keys stay as json.dumps writes them (it quotes numbers and booleans itself).
        return {(k.item() if isinstance(k, np.generic) else k): to_json_value(v, default) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_json_value(v, default) for v in value]
    if isinstance(value, (np.generic, np.ndarray)):
        return to_json_value(value.tolist(), default)
    if isinstance(value, PurePath):
        return str(value)
    if default is not None:
        return to_json_value(default(value), default)
    raise TypeError(f"{type(value).__name__} is not JSON data")


def dumps_json(value: Any, *, default: Callable[[Any], Any] | None = None, **kwargs: Any) -> str:
    """`json.dumps` that can only write standard JSON (`allow_nan=False` after converting)."""
    return json.dumps(to_json_value(value, default), allow_nan=False, **kwargs)
