"""Typed results as plain arrays: a codec between a result value and the arrays of a cache entry.

The cache (:mod:`.cache`) stores NumPy arrays and no pickles, since loading a pickle executes code.
:func:`encode` turns a result (a frozen dataclass, or any nesting of the supported values below) into
a dict of arrays plus one JSON schema that records each value's type; :func:`decode` rebuilds an
equal value from them. Supported values: dataclasses (rebuilt through their constructor, so their own
validation runs), enums (by value), ndarrays (dtype and shape kept), Python and NumPy scalars (bool,
int, float, complex: stored as 0-d arrays, so NaN, infinities and every bit of a float survive),
strings, None, and lists, tuples and dicts with string keys of supported values.

A class is found again by its module and qualified name. Modules of :mod:`shimmylib` are imported on
demand; a module outside it must already be imported (an entry never causes the import of a module
it names), otherwise :func:`decode` raises.
"""

from __future__ import annotations

import dataclasses
import enum
import importlib
import json
import sys
from typing import Any

import numpy as np

__all__ = ["SCHEMA_KEY", "encode", "decode"]

#: The array of :func:`encode`'s result that holds the schema (a 0-d string array of JSON).
SCHEMA_KEY = "__schema__"

_SCALARS = {bool: "bool", int: "int", float: "float", complex: "complex"}


def encode(value: Any) -> dict[str, np.ndarray]:
    """``value`` as arrays: ``{"a0": ..., "a1": ..., SCHEMA_KEY: json}`` (see the module docstring).

    Raises
    ------
    TypeError
        Naming the path of the first value that is not supported (for example ``value.branch[3].f``),
        or a dict key that is not a string.
    """
    arrays: dict[str, np.ndarray] = {}
    schema = _node(value, "value", arrays)
    arrays[SCHEMA_KEY] = np.array(json.dumps(schema, sort_keys=True))
    return arrays


def _store(array: np.ndarray, arrays: dict[str, np.ndarray]) -> str:
    key = f"a{len(arrays)}"
    arrays[key] = array
    return key


def _node(value: Any, where: str, arrays: dict[str, np.ndarray]) -> dict[str, Any]:
    """The schema node of ``value`` (at the path ``where``), its arrays added to ``arrays``."""
    if value is None:
        return {"t": "none"}
    if isinstance(value, enum.Enum):  # before the scalars: an IntEnum is an int
        return {"t": "enum", "cls": _class_name(type(value)), "v": _node(value.value, f"{where}.value", arrays)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields = {f.name: _node(getattr(value, f.name), f"{where}.{f.name}", arrays)
                  for f in dataclasses.fields(value) if f.init}
        return {"t": "dataclass", "cls": _class_name(type(value)), "f": fields}
    if isinstance(value, np.ndarray):
        if value.dtype.hasobject:
            raise TypeError(f"{where}: an object array cannot be stored (no pickles), got dtype {value.dtype}")
        return {"t": "array", "k": _store(value, arrays)}
    if isinstance(value, np.generic):
        value = value.item()
    for kind, name in _SCALARS.items():
        if type(value) is kind:
            return {"t": name, "k": _store(np.array(value), arrays)}
    if isinstance(value, str):
        return {"t": "str", "v": value}
    if isinstance(value, (list, tuple)):
        items = [_node(v, f"{where}[{i}]", arrays) for i, v in enumerate(value)]
        return {"t": "tuple" if isinstance(value, tuple) else "list", "items": items}
    if isinstance(value, dict):
        bad = [k for k in value if not isinstance(k, str)]
        if bad:
            raise TypeError(f"{where}: dict keys must be strings to be stored, got {bad[0]!r}")
        return {"t": "dict", "items": {k: _node(v, f"{where}[{k!r}]", arrays) for k, v in value.items()}}
    raise TypeError(f"{where}: a {type(value).__name__} cannot be stored in the cache "
                    "(dataclasses, enums, arrays, scalars, strings, None, lists, tuples, dicts)")


def _class_name(cls: type) -> str:
    if "<locals>" in cls.__qualname__:
        raise TypeError(f"{cls.__qualname__} is defined inside a function: it cannot be found again")
    return f"{cls.__module__}:{cls.__qualname__}"


def _class(name: str) -> type:
    module, _, qualname = name.partition(":")
    if module not in sys.modules:
        if not (module == "shimmylib" or module.startswith("shimmylib.")):
            raise ValueError(f"the entry names the class {name}, whose module is not imported "
                             "(only shimmylib's modules are imported for an entry)")
        importlib.import_module(module)
    obj: Any = sys.modules[module]
    for part in qualname.split("."):
        obj = getattr(obj, part)
    if not isinstance(obj, type):
        raise ValueError(f"the entry names {name}, which is not a class")
    return obj


def decode(arrays: dict[str, np.ndarray]) -> Any:
    """The value that :func:`encode` turned into ``arrays``.

    Raises
    ------
    ValueError or KeyError or TypeError
        If the arrays are not :func:`encode`'s (no schema, an array missing, a class that no longer
        has the stored fields): the cache treats the entry as unreadable and recomputes it.
    """
    return _value(json.loads(str(arrays[SCHEMA_KEY])), arrays)


def _value(node: dict[str, Any], arrays: dict[str, np.ndarray]) -> Any:
    t = node["t"]
    if t == "none":
        return None
    if t == "str":
        return node["v"]
    if t == "array":
        return arrays[node["k"]]
    if t in _SCALARS.values():
        scalar = arrays[node["k"]]
        if scalar.shape != ():
            raise ValueError(f"a stored {t} has shape {scalar.shape}")
        return {"bool": bool, "int": int, "float": float, "complex": complex}[t](scalar.item())
    if t in ("list", "tuple"):
        items = [_value(n, arrays) for n in node["items"]]
        return items if t == "list" else tuple(items)
    if t == "dict":
        return {k: _value(n, arrays) for k, n in node["items"].items()}
    if t == "enum":
        return _class(node["cls"])(_value(node["v"], arrays))
    if t == "dataclass":
        cls = _class(node["cls"])
        if not dataclasses.is_dataclass(cls):
            raise ValueError(f"{node['cls']} is no longer a dataclass")
        return cls(**{k: _value(n, arrays) for k, n in node["f"].items()})
    raise ValueError(f"unknown stored type {t!r}")
