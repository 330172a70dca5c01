"""Argument checks shared by the engines and the layers above: counts, sizes and real settings.

Each check returns the value in its plain Python type or raises an exception whose message names
the argument: :class:`TypeError` for a value of the wrong kind (a string, None, a boolean where a
number belongs, a float where a count belongs), :class:`ValueError` for one of the right kind out of
range (NaN, infinite, not positive, a size beyond what can be allocated).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping
from typing import TypeVar

T = TypeVar("T")

__all__ = ["MAX_SIZE", "integer", "named", "real", "positive", "pair", "interval", "choose"]

#: The largest count or discretisation size any entry point accepts (a mesh of this many intervals
#: already asks for gigabytes); larger ones are refused before anything is allocated.
MAX_SIZE = 100_000


def integer(name: str, value: object, minimum: int, maximum: int = MAX_SIZE) -> int:
    """``value`` as an ``int`` in ``[minimum, maximum]``.

    Raises
    ------
    TypeError
        Unless ``value`` is an integer (booleans, floats such as ``2.5`` or ``4.0`` and strings are refused).
    ValueError
        If it lies outside ``[minimum, maximum]``.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer, got {value!r} ({type(value).__name__})")
    if not minimum <= value <= maximum:
        raise ValueError(f"{name} must be an integer in [{minimum}, {maximum}], got {value!r}")
    return int(value)


def real(name: str, value: object) -> float:
    """``value`` as a finite ``float``.

    Raises
    ------
    TypeError
        Unless ``value`` is a real number (booleans, strings, complex numbers and None are refused).
    ValueError
        If it is NaN or infinite.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number, got {value!r} ({type(value).__name__})")
    number = float(value)
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return number


def positive(name: str, value: object, maximum: float = math.inf) -> float:
    """``value`` as a finite ``float`` with ``0 < value <= maximum``; errors as :func:`real`."""
    number = real(name, value)
    if not 0 < number <= maximum:
        bound = "" if maximum == math.inf else f" and at most {maximum:g}"
        raise ValueError(f"{name} must be positive{bound}, got {value!r}")
    return number


def pair(name: str, value: object) -> tuple[float, float]:
    """``value`` as a pair of finite floats; :class:`TypeError` naming ``name`` unless it is a pair of
    real numbers, :class:`ValueError` for NaN or infinite ones."""
    try:
        a, b = value  # type: ignore[misc]
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a pair of numbers, got {value!r}") from None
    return real(name, a), real(name, b)


def interval(name: str, value: object, positive_low: bool = False) -> tuple[float, float]:
    """``value`` as an increasing pair ``(lo, hi)`` of finite floats, ``lo`` positive if ``positive_low``.

    Raises
    ------
    TypeError
        Naming ``name`` unless ``value`` is a pair of real numbers.
    ValueError
        Naming ``name`` for NaN or infinite ends, a ``lo`` that is not positive where it must be, or
        ``lo >= hi``.
    """
    lo, hi = pair(name, value)
    if positive_low:
        positive(name, lo)
    if not lo < hi:
        raise ValueError(f"{name} must be increasing, got {value!r}")
    return lo, hi


def named(name: str, value: object, names: tuple[str, ...], what: str) -> int:
    """The position of ``value`` in ``names`` (e.g. a parameter's name among a system's
    ``params``; ``what`` says which kind, "parameter" or "state"). :class:`TypeError` naming
    ``name`` unless ``value`` is a string (a position is not accepted), :class:`ValueError` naming
    it and listing ``names`` if it is not one of them."""
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a {what} name (one of {list(names)}), got {value!r}")
    if value not in names:
        raise ValueError(f"{name}: {value!r} is not a {what} of the system (its {what}s: {list(names)})")
    return names.index(value)


def choose(table: Mapping[str, T], key: object, name: str = "quality") -> T:
    """``table[key]``: one entry of a table of settings (a notebook quality's preset, for one).

    :class:`ValueError` naming ``name`` and listing the keys if ``key`` is not one of them.

    >>> choose({"test": 1, "book": 2}, "book")
    2
    """
    if not isinstance(key, str) or key not in table:
        raise ValueError(f"{name} must be one of {sorted(table)}, got {key!r}")
    return table[key]
