"""Finite unions of intervals of the real line: :class:`IntervalSet`, one frozen value type.

A set of unstable towing speeds, of bistable speeds or of quasiperiodic softenings is a finite union
of intervals. :class:`IntervalSet` holds one in its canonical form, its pieces sorted, disjoint and
non-touching, and gives the set operations (``|``, ``&``, ``-``), the measure, membership, the ends
and iteration as ``(lo, hi)`` pairs.

The pieces are known up to their ends, which are boundaries of measure zero: a piece is the open
interval ``lo < x < hi``, and two pieces that touch (``hi`` of one the ``lo`` of the next) are one.
So the set of speeds where the straight run is unstable, with a neutral speed between two unstable
pieces, is one piece; :meth:`IntervalSet.contains` answers for interior points.

>>> U = IntervalSet([(3.0, 4.0), (0.0, 1.0), (0.5, 2.0)])
>>> U
IntervalSet([(0.0, 2.0), (3.0, 4.0)])
>>> U.measure, U.ends, 3.5 in U
(3.0, (0.0, 2.0, 3.0, 4.0), True)
>>> list(U - IntervalSet([(1.0, 3.5)]))
[(0.0, 1.0), (3.5, 4.0)]
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Iterable, Iterator

import numpy as np
from numpy.typing import ArrayLike

from . import checks

__all__ = ["IntervalSet"]

Piece = tuple[float, float]


def _end(value: object, which: str, index: int) -> float:
    """``value`` as a float end (infinite allowed, NaN not); errors name the piece."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"pieces[{index}] must have real ends, got {which} = {value!r} ({type(value).__name__})")
    number = float(value)
    if math.isnan(number):
        raise ValueError(f"pieces[{index}] must have ends that are not NaN, got {which} = {value!r}")
    return number


def _canonical(pieces: Iterable) -> tuple[Piece, ...]:
    """``pieces`` validated, empty ones dropped, sorted, overlapping and touching ones joined."""
    if isinstance(pieces, (str, bytes)) or not isinstance(pieces, Iterable):
        raise TypeError(f"pieces must be an iterable of (lo, hi) pairs, got {pieces!r}")
    out: list[Piece] = []
    for i, piece in enumerate(pieces):
        try:
            lo, hi = piece
        except (TypeError, ValueError):
            raise TypeError(f"pieces[{i}] must be a pair (lo, hi), got {piece!r}") from None
        lo, hi = _end(lo, "lo", i), _end(hi, "hi", i)
        if lo > hi:
            raise ValueError(f"pieces[{i}] must have lo <= hi, got ({lo!r}, {hi!r})")
        if lo < hi:
            out.append((lo, hi))
    merged: list[Piece] = []
    for lo, hi in sorted(out):
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    return tuple(merged)


@dataclass(frozen=True)
class IntervalSet:
    """A finite union of open intervals ``lo < x < hi`` of the real line, in canonical form.

    ``IntervalSet(pieces)`` takes any iterable of ``(lo, hi)`` pairs (an array of shape ``(m, 2)``,
    another IntervalSet), in any order, overlapping or not; ``IntervalSet()`` is the empty set.

    Parameters
    ----------
    pieces : iterable of (float, float)
        Real ends, ``lo <= hi`` (``-inf`` and ``inf`` allowed, NaN not); a piece with ``lo == hi``
        is empty and dropped.

    Raises
    ------
    TypeError
        Naming the piece: not a pair, or an end that is no real number.
    ValueError
        Naming the piece: an end that is NaN, or ``lo > hi``.

    Attributes
    ----------
    pieces : tuple of (float, float)
        Sorted, disjoint and non-touching (overlapping and touching pieces joined).
    """

    pieces: tuple[Piece, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "pieces", _canonical(self.pieces))

    # ----------------------------------------------------------------------- a sequence of pairs
    def __iter__(self) -> Iterator[Piece]:
        return iter(self.pieces)

    def __len__(self) -> int:
        return len(self.pieces)

    def __getitem__(self, index: int) -> Piece:
        return self.pieces[index]

    def __array__(self, dtype: object = None, copy: object = None) -> np.ndarray:
        """The pieces as an array of shape ``(len(self), 2)``."""
        return np.array(self.pieces, dtype=float if dtype is None else dtype).reshape(len(self.pieces), 2)

    def __repr__(self) -> str:
        return f"IntervalSet({list(self.pieces)!r})"

    def __str__(self) -> str:
        """``[lo, hi] U [lo, hi]`` to six significant digits; ``empty`` for the empty set."""
        return " U ".join(f"[{a:.6g}, {b:.6g}]" for a, b in self.pieces) if self.pieces else "empty"

    # ----------------------------------------------------------------------- set operations
    def union(self, other: IntervalSet) -> IntervalSet:
        """The points in ``self`` or in ``other`` (also ``self | other``)."""
        return IntervalSet(self.pieces + _other(other).pieces)

    def intersection(self, other: IntervalSet) -> IntervalSet:
        """The points in both (also ``self & other``)."""
        other = _other(other)
        return IntervalSet((max(a, c), min(b, d)) for a, b in self.pieces for c, d in other.pieces
                           if max(a, c) < min(b, d))

    def difference(self, other: IntervalSet) -> IntervalSet:
        """The points of ``self`` outside ``other`` (also ``self - other``)."""
        out = list(self.pieces)
        for c, d in _other(other).pieces:
            out = [s for lo, hi in out for s in ((lo, min(hi, c)), (max(lo, d), hi)) if s[0] < s[1]]
        return IntervalSet(out)

    __or__ = union
    __and__ = intersection
    __sub__ = difference

    def bridged(self, gap: float) -> IntervalSet:
        """``self`` with the gaps of at most ``gap`` between consecutive pieces filled.

        ``gap`` must be a finite non-negative number (:class:`TypeError` / :class:`ValueError` naming
        it); ``gap = 0`` gives ``self``.
        """
        if checks.real("gap", gap) < 0:
            raise ValueError(f"gap must be non-negative, got {gap!r}")
        out: list[Piece] = []
        for lo, hi in self.pieces:
            if out and lo - out[-1][1] <= gap:
                out[-1] = (out[-1][0], hi)
            else:
                out.append((lo, hi))
        return IntervalSet(out)

    # ----------------------------------------------------------------------- measures and points
    @property
    def measure(self) -> float:
        """The total length of the pieces (``inf`` for an unbounded set, 0 for the empty set)."""
        return float(sum(hi - lo for lo, hi in self.pieces))

    @property
    def ends(self) -> tuple[float, ...]:
        """The finite ends of the pieces, sorted: the boundary points of the set."""
        return tuple(x for piece in self.pieces for x in piece if math.isfinite(x))

    @property
    def lower(self) -> float:
        """The infimum of the set: the first piece's ``lo`` (``inf`` for the empty set)."""
        return self.pieces[0][0] if self.pieces else math.inf

    @property
    def upper(self) -> float:
        """The supremum of the set: the last piece's ``hi`` (``-inf`` for the empty set)."""
        return self.pieces[-1][1] if self.pieces else -math.inf

    def contains(self, x: ArrayLike) -> bool | np.ndarray:
        """Whether ``x`` (a number or an array) lies inside a piece, ``lo < x < hi``; ends are outside.

        Returns a bool for a number, a bool array of the shape of ``x`` for an array.
        """
        values = np.asarray(x, dtype=float)
        inside = np.zeros(values.shape, dtype=bool)
        for lo, hi in self.pieces:
            inside |= (lo < values) & (values < hi)
        return bool(inside) if inside.ndim == 0 else inside

    def __contains__(self, x: object) -> bool:
        return bool(self.contains(checks.real("x", x)))


def _other(other: object) -> IntervalSet:
    """``other`` if it is an IntervalSet; else :class:`TypeError` naming it."""
    if not isinstance(other, IntervalSet):
        raise TypeError(f"other must be an IntervalSet, got {type(other).__name__}")
    return other
