"""The robust design's results through the on-disk cache: frozen dataclasses to one JSON array and back.

:func:`cached` wraps :func:`shimmylib.runtime.cache.cached_arrays` for a computation returning a
frozen dataclass of numbers, strings, enums, tuples, dicts of arrays and nested such dataclasses
(:mod:`shimmylib.analyses.robust`'s results): it is stored as one JSON text (no pickle), and rebuilt
from the dataclass' type hints.
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
import types
import typing
from typing import Any, Callable, TypeVar

import numpy as np

from ..runtime.cache import cached_arrays

__all__ = ["encode", "decode", "cached"]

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


def _number(v: Any) -> Any:
    return float(v) if isinstance(v, str) and v in ("inf", "-inf", "nan") else v


def decode(kind: Any, data: Any) -> Any:
    """The value of type ``kind`` (a type hint) that :func:`encode` turned into ``data``."""
    origin, args = typing.get_origin(kind), typing.get_args(kind)
    if origin in (typing.Union, types.UnionType):
        if data is None:
            return None
        return decode(next(a for a in args if a is not type(None)), data)
    if dataclasses.is_dataclass(kind):
        hints = typing.get_type_hints(kind)
        return kind(**{f.name: decode(hints[f.name], data[f.name]) for f in dataclasses.fields(kind)})
    if isinstance(kind, type) and issubclass(kind, enum.Enum):
        return kind(data)
    if origin is tuple:
        item = args[0] if args else Any
        return tuple(decode(item, v) for v in data)
    if kind is dict or origin is dict:
        return {k: np.array([[_number(x) for x in row] for row in v], dtype=float) if v and isinstance(v[0], list)
                else np.array([_number(x) for x in v], dtype=float) for k, v in data.items()}
    if kind is float:
        return float(_number(data))
    return _number(data)


def cached(name: str, description: Any, kind: type[T], compute: Callable[[], T]) -> T:
    """``compute()`` (a ``kind`` dataclass), from the cache when this computation ran before.

    ``description`` holds every input (JSON data); the key also covers the code of
    :mod:`shimmylib.analyses.robust` and all it imports.
    """
    arrays = cached_arrays(f"robust_{name}", description, lambda: {"json": np.array(json.dumps(encode(compute())))},
                           code=["shimmylib.analyses.robust"])
    return decode(kind, json.loads(str(arrays["json"])))
