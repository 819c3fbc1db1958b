"""JSON that is always JSON: NaN and ±inf become null, numpy values become plain ones, allow_nan=False.

Python's json writes NaN and Infinity by default, which no JSON parser accepts. Every line puckapp
prints with --json and every JSON file it writes goes through dumps() so a non-finite number reaching
output (a damaged stored value, an extreme input) is null, never invalid text.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from typing import Any


def plain(obj: Any) -> Any:
    """obj with non-finite floats as None, numpy values/arrays, tuples, sets, paths and dataclasses plain."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, str):
        from puckapp.display import without_surrogates

        return without_surrogates(obj)  # a non-UTF-8 file name: its bytes as \xNN, valid JSON text
    if isinstance(obj, (int, bool)) or obj is None:
        return obj
    if isinstance(obj, dict):
        return {str(k): plain(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if isinstance(obj, (set, frozenset)):
        return [plain(v) for v in sorted(obj, key=repr)]
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return plain(dataclasses.asdict(obj))
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return plain(obj.tolist())
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return obj


def dumps(value: Any, **kwargs: Any) -> str:
    """json.dumps of plain(value) with allow_nan=False (a default= hook still applies to other types)."""
    kwargs["allow_nan"] = False
    return json.dumps(plain(value), **kwargs)
