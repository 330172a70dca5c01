"""Settings dataclasses that check their own fields: each field carries its rule.

A frozen dataclass of settings (a notebook quality's preset, a chapter's criteria, a classifier's
budget) derives from :class:`Checked` and declares each checked field with :func:`setting`, giving
the rule and the default; :meth:`Checked.__post_init__` applies every rule, so that a setting out of
range is refused when the object is made, with an error naming the class and the field:

>>> from dataclasses import dataclass
>>> @dataclass(frozen=True)
... class Grid(Checked):
...     n: int = setting(integer(2), 10)
...     step: float = setting(FRACTION, 0.5)
>>> Grid(n=1)
Traceback (most recent call last):
ValueError: Grid.n must be an integer in [2, 100000], got 1

A class with a check across fields (``ds <= ds_max``, say) overrides ``__post_init__``, calls
``super().__post_init__()`` first and adds that check. A table of presets by notebook quality is read
with :func:`~shimmylib.engines.checks.choose`, which names a bad quality.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

from . import checks

__all__ = ["Checked", "FRACTION", "INTERVAL", "POSITIVE", "Rule", "each", "integer", "positive", "setting"]

#: A rule: ``rule(name, value)`` raises :class:`TypeError` or :class:`ValueError` naming ``name``.
Rule = Callable[[str, Any], None]

_RULE = "shimmylib.rule"  # the key of a field's rule in its metadata


def setting(rule: Rule, default: Any = dataclasses.MISSING) -> Any:
    """A dataclass field checked by ``rule`` (no ``default``: the field must be given)."""
    return dataclasses.field(default=default, metadata={_RULE: rule})


def integer(minimum: int, maximum: float = checks.MAX_SIZE) -> Rule:
    """The rule of an integer in ``[minimum, maximum]`` (:func:`~shimmylib.engines.checks.integer`;
    ``maximum=math.inf`` for a budget without bound)."""
    def rule(name: str, value: Any) -> None:
        checks.integer(name, value, minimum, maximum)
    return rule


def positive(maximum: float = math.inf, finite: bool = True) -> Rule:
    """The rule of a real number in ``(0, maximum]`` (:func:`~shimmylib.engines.checks.positive`);
    ``finite=False`` also admits ``+inf`` (a box without bound)."""
    def rule(name: str, value: Any) -> None:
        if finite or isinstance(value, bool) or value != math.inf:
            checks.positive(name, value, maximum)
    return rule


#: A finite positive real number.
POSITIVE = positive()
#: A fraction, in ``(0, 1]``.
FRACTION = positive(maximum=1.0)


def _interval(name: str, value: Any) -> None:
    """The rule of an interval ``(lo, hi)`` with ``0 < lo < hi``."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an interval (lo, hi), got {value!r}") from None
    if not checks.positive(name, lo) < checks.positive(name, hi):
        raise ValueError(f"{name} must be an interval (lo, hi) with 0 < lo < hi, got {value!r}")


#: An interval ``(lo, hi)`` of positive numbers with ``lo < hi``.
INTERVAL: Rule = _interval


def each(rule: Rule) -> Rule:
    """The rule of a non-empty tuple whose every entry obeys ``rule``."""
    def rule_of_each(name: str, value: Any) -> None:
        if not isinstance(value, tuple) or not value:
            raise ValueError(f"{name} must be a non-empty tuple, got {value!r}")
        for entry in value:
            rule(name, entry)
    return rule_of_each


class Checked:
    """Base of a settings dataclass whose fields made with :func:`setting` are checked on creation."""

    def __post_init__(self) -> None:
        """Apply the rule of every field that has one, naming the field (``Class.field``)."""
        for f in dataclasses.fields(self):
            rule = f.metadata.get(_RULE)
            if rule is not None:
                rule(f"{type(self).__name__}.{f.name}", getattr(self, f.name))
