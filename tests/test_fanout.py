"""runtime.fanout: one fan-out, in the order of the calls, whatever the back end; the grids built on it."""

import functools
import warnings

import numpy as np
import pytest

from shimmylib.runtime.fanout import fan_out, with_warnings


def _power(base, exponent=2):
    return base ** exponent


def _warn_then(value):
    warnings.warn("first", UserWarning)
    warnings.warn("first", UserWarning)
    warnings.warn("second", RuntimeWarning)
    return value


@pytest.mark.parametrize("jobs, kind", [(1, "process"), (2, "thread"), (2, "process")])
def test_fan_out_is_the_list_comprehension_in_order(jobs, kind):
    calls = [{"base": b, "exponent": e} for b, e in [(3, 2), (2, 5), (7, 1), (1, 9), (5, 3)]]
    assert fan_out(_power, calls, jobs=jobs, kind=kind) == [9, 32, 7, 1, 125]
    assert fan_out(_power, [(b, e) for b, e in [(2, 3), (4, 0.5)]], jobs=jobs, kind=kind) == [8, 2.0]


def test_fan_out_failures_raise_or_take_their_place():
    with pytest.raises(ZeroDivisionError):
        fan_out(_power, [(0, -1), (2,)])
    out = fan_out(_power, [(2,), (0, -1), (3,)], jobs=2, kind="thread", return_exceptions=True)
    assert out[0] == 4 and isinstance(out[1], ZeroDivisionError) and out[2] == 9


def test_a_serial_fan_out_stops_at_the_first_failure():
    ran = []

    def record(x):
        ran.append(x)
        return 1 / x

    with pytest.raises(ZeroDivisionError):
        fan_out(record, [(2,), (0,), (4,)])
    assert ran == [2, 0]
    assert fan_out(record, [(2,), (0,), (4,)], return_exceptions=True)[2] == 0.25 and ran[-1] == 4


def test_fan_out_names_bad_arguments():
    with pytest.raises(TypeError, match="fn"):
        fan_out(3, [(1,)])
    with pytest.raises(TypeError, match="calls"):
        fan_out(_power, [[1, 2]])
    for jobs in (0, 1.5, True):
        with pytest.raises(ValueError, match="jobs"):
            fan_out(_power, [(1,)], jobs=jobs)
    assert fan_out(_power, []) == []


def test_with_warnings_returns_the_distinct_warnings_in_order():
    assert with_warnings(_warn_then, 4) == (4, ["UserWarning: first", "RuntimeWarning: second"])
    got = fan_out(functools.partial(with_warnings, _warn_then), [{"value": 1}], jobs=2)
    assert got == [(1, ["UserWarning: first", "RuntimeWarning: second"])]


@pytest.mark.parametrize("name", ["paper", "rigid"])
def test_a_lim_grid_on_two_processes_is_the_serial_grid_bit_for_bit(tmp_path, monkeypatch, name):
    """integrity.lim_grid's chunks through fan_out: on two worker processes (the model pickled to them)
    they give the arrays of the in-process run exactly (each cell's seed is fixed by its place in the grid)."""
    from shimmylib.analyses import integrity
    from shimmylib.engines.basins.lim import DynIn
    from shimmylib.models import wheels
    from shimmylib.models.paper import paper_params

    args = (paper_params(), [-0.05, 0.0], [0.5, 1.0], DynIn(n_runs=3, t_final=10.0))
    grids = {}
    for workers in (1, 2):  # each in an empty cache, so that both are computed
        monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path / str(workers)))
        grids[workers] = integrity.lim_grid(*args, seeds=(0,), workers=workers, chunk=1, progress=False,
                                            model=wheels.model(name))
    serial, parallel = grids[1], grids[2]
    assert np.isfinite(serial.radius).any()
    for key in ("per_seed", "stable", "runs"):
        np.testing.assert_array_equal(getattr(parallel, key), getattr(serial, key), err_msg=key)
