"""JSON text that is always valid JSON: a number that is not finite is written as null, and why.

json.dumps would write NaN and Infinity, which are not JSON and which most parsers refuse; here each
such value becomes null and the output object gets `null_reasons`: dotted key -> what the value was
(list elements are counted per list, `key[]`). Numpy scalars and arrays become numbers and lists.
"""

import json
import math
from pathlib import Path

import numpy as np

NULL_REASONS_KEY = "null_reasons"


def json_text(obj, indent: int | None = None) -> str:
    reasons: dict[str, dict[str, int]] = {}
    clean = _clean(obj, "", reasons)
    if reasons and isinstance(clean, dict):
        clean[NULL_REASONS_KEY] = {key: _reason(counts) for key, counts in reasons.items()}
    return json.dumps(clean, indent=indent, allow_nan=False)


def _clean(obj, key: str, reasons: dict):
    if isinstance(obj, dict):
        return {str(k): _clean(v, f"{key}.{k}" if key else str(k), reasons) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_clean(v, f"{key}[]", reasons) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        v = float(obj)
        if math.isfinite(v):
            return v
        counts = reasons.setdefault(key, {})
        counts[repr(v)] = counts.get(repr(v), 0) + 1
        return None
    if isinstance(obj, Path):
        return str(obj)
    return obj


def _reason(counts: dict[str, int]) -> str:
    parts = [f"{n} x {value}" if n > 1 else value for value, n in counts.items()]
    return "not a finite number: " + ", ".join(parts)
