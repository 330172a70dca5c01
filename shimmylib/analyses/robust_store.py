"""The robust design's results on disk: cached as typed values, exported as JSON data.

:func:`cached` stores a computation of :mod:`shimmylib.analyses.robust` (a frozen dataclass of
numbers, strings, enums, tuples, dicts of arrays and nested such dataclasses) through
:func:`shimmylib.runtime.cache.cached_result`, keyed by the code of that module and all it imports;
:func:`encode` turns such a result into JSON data for the design report.
"""

from __future__ import annotations

import dataclasses
import enum
import math
from typing import Any, Callable, TypeVar

import numpy as np

from ..runtime.cache import cached_result

__all__ = ["encode", "cached"]

T = TypeVar("T")


def encode(obj: Any) -> Any:
    """``obj`` as JSON data: dataclasses as dicts, enums by value, arrays as nested lists, inf/NaN as strings."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: encode(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, enum.Enum):
        return obj.value
    if isinstance(obj, dict):
        return {str(k): encode(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [encode(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else str(float(obj))
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def cached(name: str, description: Any, compute: Callable[[], T]) -> T:
    """``compute()`` (a typed result), from the cache when this computation ran before.

    ``description`` holds every input (JSON data); the key also covers the code of
    :mod:`shimmylib.analyses.robust` and all it imports.
    """
    return cached_result(f"robust_{name}", description, compute, code=["shimmylib.analyses.robust"])
