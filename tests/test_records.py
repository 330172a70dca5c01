"""The codec of typed results (shimmylib.runtime.records) and the cache of typed results."""

from __future__ import annotations

import enum
import math
import warnings
from dataclasses import dataclass, field

import numpy as np
import pytest

from shimmylib.engines.continuation import PointKind
from shimmylib.engines.intervals import IntervalSet
from shimmylib.runtime import records
from shimmylib.runtime.cache import CacheWarning, cache_path, cached_result


class Colour(enum.Enum):
    RED = "red"
    BLUE = 2


@dataclass(frozen=True)
class Inner:
    x: np.ndarray
    kind: Colour
    note: str | None = None


@dataclass(frozen=True)
class Outer:
    value: float
    count: int
    flag: bool
    z: complex
    inner: Inner
    pieces: list = field(default_factory=list)
    pair: tuple = ()
    table: dict = field(default_factory=dict)


def _example() -> Outer:
    inner = Inner(np.arange(6.0).reshape(2, 3), Colour.BLUE, "n")
    return Outer(value=math.nan, count=-3, flag=True, z=1 - 2j, inner=inner,
                 pieces=[Inner(np.array([1 + 1j]), Colour.RED), None, np.float64(0.1)],
                 pair=(math.inf, "s", PointKind.LPC), table={"a": np.int64(7), "b": [1.5, (2,)]})


def _same(a, b) -> bool:
    """Equal values of the same types, arrays compared by dtype, shape and bits, NaN equal to NaN."""
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
    if type(a) is not type(b) and not (isinstance(a, np.generic) or isinstance(b, np.generic)):
        return False
    if isinstance(a, (list, tuple)):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if hasattr(a, "__dataclass_fields__"):
        return all(_same(getattr(a, k), getattr(b, k)) for k in a.__dataclass_fields__)
    if isinstance(a, float) and math.isnan(a):
        return math.isnan(b)
    return a == b


def test_round_trip_keeps_types_bits_and_nesting():
    value = _example()
    back = records.decode(records.encode(value))
    assert _same(value.inner, back.inner) and back.inner.kind is Colour.BLUE
    assert math.isnan(back.value) and type(back.count) is int and back.flag is True and back.z == 1 - 2j
    assert back.pieces[1] is None and back.pieces[2] == 0.1 and type(back.pieces[2]) is float
    assert back.pair == (math.inf, "s", PointKind.LPC) and isinstance(back.pair, tuple)
    assert back.table == {"a": 7, "b": [1.5, (2,)]}
    assert _same(back.pieces[0], value.pieces[0])


def test_a_library_type_round_trips_through_its_constructor():
    s = IntervalSet([(0.5, 1.0), (2.0, 3.5)])
    back = records.decode(records.encode({"s": s}))["s"]
    assert isinstance(back, IntervalSet) and back == s


@pytest.mark.parametrize("bad, where", [(object(), "value"), ({"k": {1: 2}}, "value['k']"),
                                        ([np.array([object()])], "value[0]")])
def test_unsupported_values_are_named_by_path(bad, where):
    with pytest.raises(TypeError, match=where.replace("[", r"\[").replace("]", r"\]")):
        records.encode(bad)


def test_a_class_defined_in_a_function_is_refused():
    @dataclass
    class Local:
        a: int

    with pytest.raises(TypeError, match="inside a function"):
        records.encode(Local(1))


def test_a_module_outside_shimmylib_is_never_imported_for_an_entry():
    arrays = records.encode(Inner(np.zeros(1), Colour.RED))
    arrays[records.SCHEMA_KEY] = np.array(str(arrays[records.SCHEMA_KEY]).replace(__name__, "antigravity"))
    with pytest.raises(ValueError, match="not imported"):
        records.decode(arrays)


def test_cached_result_computes_once_and_rebuilds_the_value(tmp_path):
    calls = []

    def compute():
        calls.append(1)
        return _example()

    first = cached_result("typed", {"p": 1}, compute, tmp_path)
    second = cached_result("typed", {"p": 1}, compute, tmp_path)
    assert len(calls) == 1 and _same(first, second) and second is not first
    cached_result("typed", {"p": 2}, compute, tmp_path)
    assert len(calls) == 2


def test_an_entry_that_cannot_be_rebuilt_is_recomputed(tmp_path):
    calls = []

    def compute():
        calls.append(1)
        return Inner(np.ones(2), Colour.RED)

    cached_result("typed", {}, compute, tmp_path)
    path = cache_path("typed", {}, [compute], tmp_path)
    # an entry written by an older shape of the class: a field it no longer has
    from shimmylib.runtime.cache import _encode, _identity, _load
    identity = _identity("typed", {}, [compute])
    arrays = _load(path, identity)
    arrays[records.SCHEMA_KEY] = np.array(str(arrays[records.SCHEMA_KEY]).replace('"note"', '"gone"'))
    path.write_bytes(_encode(arrays, identity))
    with pytest.warns(CacheWarning, match="cannot be rebuilt"):
        again = cached_result("typed", {}, compute, tmp_path)
    assert len(calls) == 2 and again.kind is Colour.RED
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cached_result("typed", {}, compute, tmp_path)
    assert len(calls) == 2


def test_keep_sees_the_typed_result(tmp_path):
    calls = []

    def compute():
        calls.append(1)
        return Inner(np.ones(2), Colour.BLUE, note="partial")

    for _ in range(2):
        cached_result("typed", {}, compute, tmp_path, keep=lambda r: r.note != "partial")
    assert len(calls) == 2
