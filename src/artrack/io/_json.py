"""JSON output with NumPy values, written atomically."""

from __future__ import annotations

import json
import math

import numpy as np

from ._files import write_text_atomic


def _default(o):
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, (np.floating, np.integer, np.bool_)):
        return o.item()
    raise TypeError(f"not JSON serialisable: {type(o).__name__}")


def _clean(o):
    # JSON has no NaN/inf: write them as null rather than emit invalid JSON
    if isinstance(o, float) and not math.isfinite(o):
        return None
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, np.ndarray):
        return _clean(o.tolist())
    if isinstance(o, np.floating):
        return _clean(float(o))
    return o


def dumps(obj) -> str:
    return json.dumps(_clean(obj), indent=2, default=_default)


def write_json(path, obj) -> None:
    write_text_atomic(path, dumps(obj) + "\n")
