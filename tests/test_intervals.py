"""engines.intervals.IntervalSet: the canonical form, exact set operations, and agreement with points.

Each operation is checked on hand-made sets with known answers and, on random sets, against the
membership of points (a point is in ``A | B`` exactly when it is in ``A`` or in ``B``, and so on)
and against the measure's additivity, ``|A| + |B| = |A | B| + |A & B|``.
"""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shimmylib.engines.intervals import IntervalSet


def test_the_canonical_form_sorts_joins_and_drops_empty_pieces():
    U = IntervalSet([(3.0, 4.0), (0.0, 1.0), (0.5, 2.0), (2.0, 2.5), (7.0, 7.0)])
    assert U.pieces == ((0.0, 2.5), (3.0, 4.0))  # overlapping and touching joined, (7, 7) empty
    assert U == IntervalSet(np.array([[0.0, 2.5], [3.0, 4.0]])) == IntervalSet(U)
    assert list(U) == [(0.0, 2.5), (3.0, 4.0)] and len(U) == 2 and U[-1] == (3.0, 4.0)
    assert np.array_equal(np.asarray(U), [[0.0, 2.5], [3.0, 4.0]]) and np.asarray(IntervalSet()).shape == (0, 2)
    assert not IntervalSet() and IntervalSet() == IntervalSet([(1.0, 1.0)])
    assert hash(U) == hash(IntervalSet([(0.0, 2.5), (3.0, 4.0)]))  # frozen: a value


def test_set_operations_on_known_sets():
    A, B = IntervalSet([(0.0, 10.0)]), IntervalSet([(1.0, 2.0), (5.0, 12.0)])
    assert A - B == IntervalSet([(0.0, 1.0), (2.0, 5.0)])
    assert A & B == IntervalSet([(1.0, 2.0), (5.0, 10.0)])
    assert A | B == IntervalSet([(0.0, 12.0)])
    assert IntervalSet([(1.0, 2.0)]) - IntervalSet([(0.0, 3.0)]) == IntervalSet()
    assert A.union(B) == A | B and A.intersection(B) == A & B and A.difference(B) == A - B


def test_measure_ends_bounds_and_membership():
    U = IntervalSet([(0.25, 1.0), (3.0, math.inf)])
    assert U.measure == math.inf and IntervalSet([(0.25, 1.0), (3.0, 4.0)]).measure == 1.75
    assert U.ends == (0.25, 1.0, 3.0) and (U.lower, U.upper) == (0.25, math.inf)
    assert (IntervalSet().lower, IntervalSet().upper, IntervalSet().measure) == (math.inf, -math.inf, 0.0)
    assert 0.5 in U and 1e9 in U and 2.0 not in U and 1.0 not in U  # the ends are boundaries
    assert U.contains(np.array([[0.5, 2.0], [1.0, 5.0]])).tolist() == [[True, False], [False, True]]


def test_bridging_fills_the_gaps_up_to_a_width():
    iv = IntervalSet([(0.0, 1.0), (1.5, 2.0), (3.0, 4.0), (4.5, 5.0)])
    assert iv.bridged(0.5) == IntervalSet([(0.0, 2.0), (3.0, 5.0)])  # gaps of 0.5 filled
    assert iv.bridged(0.99) == IntervalSet([(0.0, 2.0), (3.0, 5.0)])  # 2 to 3 is wider
    assert iv.bridged(0.0) == iv
    with pytest.raises(ValueError, match="gap"):
        iv.bridged(-1.0)


def test_repr_and_str_say_what_the_set_is():
    U = IntervalSet([(0.2247, 89.71)])
    assert repr(U) == "IntervalSet([(0.2247, 89.71)])" and eval(repr(U)) == U
    assert str(IntervalSet([(0.7466728, 5.4832757), (8.88, 9.01)])) == "[0.746673, 5.48328] U [8.88, 9.01]"
    assert str(IntervalSet()) == "empty"


@pytest.mark.parametrize("bad, error, word", [
    ([(1.0, 0.0)], ValueError, r"pieces\[0\] must have lo <= hi"),
    ([(0.0, 1.0), (math.nan, 2.0)], ValueError, r"pieces\[1\].*NaN"),
    ([(0.0, "1")], TypeError, r"pieces\[0\] must have real ends"),
    ([(True, 2.0)], TypeError, r"pieces\[0\] must have real ends"),
    ([(0.0, 1.0, 2.0)], TypeError, r"pieces\[0\] must be a pair"),
    ([3.0], TypeError, r"pieces\[0\] must be a pair"),
    (5.0, TypeError, "pieces must be an iterable"),
    ("ab", TypeError, "pieces must be an iterable"),
])
def test_bad_pieces_are_refused_naming_them(bad, error, word):
    with pytest.raises(error, match=word):
        IntervalSet(bad)


def test_operations_take_interval_sets_only():
    with pytest.raises(TypeError, match="other must be an IntervalSet"):
        IntervalSet([(0.0, 1.0)]) - [(0.5, 2.0)]


@st.composite
def interval_sets(draw):
    """Random sets of up to five pieces with ends on a grid of eighths (so pieces touch and overlap)."""
    ends = draw(st.lists(st.tuples(st.integers(0, 40), st.integers(0, 8)), max_size=5))
    return IntervalSet((a / 8, (a + w) / 8) for a, w in ends)


@settings(max_examples=200, deadline=None)
@given(A=interval_sets(), B=interval_sets())
def test_operations_agree_with_the_membership_of_points(A, B):
    x = np.linspace(-0.03, 6.03, 2417)  # never on an end (ends are eighths)
    a, b = A.contains(x), B.contains(x)
    for result, expected in ((A | B, a | b), (A & B, a & b), (A - B, a & ~b)):
        assert np.array_equal(result.contains(x), expected)
        lo, hi = np.asarray(result).T
        assert np.all(lo < hi) and np.all(hi[:-1] < lo[1:])  # canonical: sorted, disjoint, not touching
    assert (A | B).measure + (A & B).measure == pytest.approx(A.measure + B.measure, abs=1e-12)
    assert (A - B).measure == pytest.approx(A.measure - (A & B).measure, abs=1e-12)
