"""Limit cycles of the shimmy model, checked against independent computations.

Direct time integration (solve_ivp) for a stable cycle, the variational equations for its Floquet
multipliers, a finer mesh for a fold of cycles, the one-parameter branch for a point of the fold
curve, the exact Hopf points with the normal form for where a branch returns to the equilibrium, and
AUTO-07p's user zero for the crossing of the fold curve with the stability boundary. The paper's own
numbers are not used here (they are the notebook's claims).
"""

from __future__ import annotations

import dataclasses
import io
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from shimmylib import Params
from shimmylib.analyses import hopf, stability, tuning
from shimmylib.analyses import limit_cycles as lc
from shimmylib.engines.continuation import (Collocation, CycleRecord, FoldCurveProblem, PointKind, Settings, StopReason,
                                            correct, multipliers, nontrivial)
from shimmylib.engines.dynamics import monodromy_variational
from shimmylib.models import towed_wheel as model
from shimmylib.runtime import records
from shimmylib.models.paper import paper_params

#: AUTO-07p, fold-of-cycles curve of the paper's tuning continued in (V, k_nl) with a user zero at
#: V = 5.483276 (the upper Hopf velocity), NTST 200 (issue 14, item 2b).
AUTO_CROSSING_K_NL = -0.0574405


@pytest.fixture(scope="module")
def linear_absorber():
    p = paper_params(k_nl=0.0)
    return p, lc.cycles_from_hopf(p, hopf.hopf_points(p)[0], V_range=(0.05, 40.0), quality="test")


@pytest.fixture(scope="module")
def right_fold_curve(linear_absorber):
    """The right fold of k_nl = 0 continued towards softer absorbers, to its Bautin end."""
    p, b = linear_absorber
    return lc.fold_curve(p, b.points("LPC")[1], k_nl_range=(-0.1, 0.03), direction=-1, quality="test")


def _normal_form_offset(hp: hopf.HopfPoint, amplitude: float) -> float:
    """V - V_Hopf of the normal-form cycle of max |psi| = ``amplitude`` (leading order)."""
    z = amplitude / (2.0 * abs(hp.q[0]))
    return -z**2 * hp.omega * hp.l1 / hp.dRe_dV


def _check_arrival(p: Params, b: lc.CycleBranch, hp: hopf.HopfPoint) -> None:
    """The engine's end of the branch agrees with the exact Hopf point ``hp``.

    The branch stops when the cycle falls below the amplitude threshold. Where its last point is
    still a small cycle, the normal form puts that cycle's V at a known offset from ``hp.V``; where
    the last step reached the equilibrium itself (amplitude zero), the exact point must lie between
    the last cycle and that step.
    """
    end = b.arrival()
    assert end is not None and b.status is StopReason.REACHED_EQUILIBRIUM
    if end.amplitude > 1e-12:
        assert end.V - hp.V == pytest.approx(_normal_form_offset(hp, end.amplitude), rel=0.1)
    else:
        assert min(end.V_bracket) <= hp.V <= max(end.V_bracket)
    assert abs(end.V - hp.V) < 1e-3 * hp.V


def test_branch_joins_the_two_hopf_points_through_two_folds(linear_absorber):
    p, b = linear_absorber
    assert b.ok
    hps = hopf.hopf_points(p)
    kinds = [s.kind for s in b.special_points]
    assert kinds == ["Hopf", "LPC", "LPC", "Hopf"]
    _check_arrival(p, b, hps[1])
    lo, hi = stability.unstable_intervals(p)[0]
    folds = b.points("LPC")
    assert all(f.located for f in folds)
    assert folds[0].V < lo and folds[1].V > hi
    # a fold is an extremum of V: beyond both points of its bracket
    assert folds[0].V <= min(folds[0].V_bracket) and folds[1].V >= max(folds[1].V_bracket)
    # stability changes exactly at the folds: unstable small cycles, stable large ones between the folds
    changes = np.flatnonzero(b.stable[1:] != b.stable[:-1])
    assert list(changes) == [f.index for f in folds]
    assert not b.stable[0] and b.stable[changes[0] + 1]


def test_every_special_point_carries_the_multipliers_of_its_cycle(linear_absorber):
    """The multipliers stored with a point are those of the engine's orbit there (not placeholders)."""
    p, b = linear_absorber
    for s in b.special_points:
        assert s.multipliers.shape == (p.n_states,)
    fold = b.points("LPC")[1]
    coll = fold.orbit.collocation(p)
    X, T, par = coll.split(fold.orbit.u)
    m = np.sort(np.abs(multipliers(monodromy_variational(coll.field, X[0], T, par))))
    stored = np.sort(np.abs(fold.multipliers))
    assert np.allclose(m[:3], stored[:3], atol=1e-6)
    # at a fold of cycles a second multiplier reaches 1 (a double root: each method splits it by
    # about the square root of its own error)
    assert np.allclose(m[3:], 1.0, atol=1e-3) and np.allclose(stored[3:], 1.0, atol=1e-3)
    origin = b.special_points[0]
    assert np.allclose(np.sort(np.abs(origin.multipliers))[-2:], 1.0, atol=1e-9)


def test_fold_agrees_with_the_fold_system_on_a_finer_mesh(linear_absorber):
    """The right fold solved by the minimally augmented system on twice as many intervals."""
    p, b = linear_absorber
    fold = b.points("LPC")[1]
    old = fold.orbit.collocation(p)
    system, par = lc.engine_parameters(p, fold.V)
    fine = Collocation(system, par, free=["V", "k_nl"], ntst=2 * old.ntst, ncol=4)
    tau, x = old.dense(fold.orbit.u, 16)
    z = fine.from_samples(tau, x, fold.period, par)
    problem = FoldCurveProblem(fine)
    problem.initialise(z)
    axis = np.zeros_like(z)
    axis[fine.coordinates["k_nl"]] = 1.0
    z, _, why = correct(problem, z, axis, Settings(max_iter=20))
    assert z is not None, why
    assert z[fine.coordinates["V"]] == pytest.approx(fold.V, abs=1e-6)
    assert z[fine.period_index] == pytest.approx(fold.period, abs=1e-7)


def _stable_point(b: lc.CycleBranch, V_target: float) -> int:
    k = int(np.argmin(np.where(b.stable, np.abs(b.V - V_target), np.inf)))
    assert b.stable[k]
    return k


def test_stable_cycle_matches_long_direct_integration(linear_absorber):
    p, b = linear_absorber
    k = _stable_point(b, 3.0)
    orbit = b.orbit(k)
    X, T, par = orbit.collocation(p).split(orbit.u)
    V = par[0]
    x0 = X[0] * 1.001  # start off the cycle: it must attract (|m| < 0.92, 100 periods)
    rhs = lambda t, x: model.vector_field(x[:, None], V, p)[:, 0]
    up = lambda t, x: x[0]
    up.direction = 1.0
    assert np.max(np.abs(nontrivial(b.multipliers[k]))) < 0.92
    sol = solve_ivp(rhs, (0, 100 * T), x0, method="DOP853", rtol=1e-9, atol=1e-11, events=up,
                    dense_output=True)
    crossings = sol.t_events[0][-4:]
    assert np.diff(crossings) == pytest.approx(np.full(3, T), rel=1e-6)
    t_last = np.linspace(crossings[-2], crossings[-1], 4001)
    assert np.max(np.abs(sol.sol(t_last)[0])) == pytest.approx(b.amplitude[k], rel=1e-5)


def test_collocation_multipliers_match_variational_equations(linear_absorber):
    p, b = linear_absorber
    k = _stable_point(b, 8.0)
    orbit = b.orbit(k)
    coll = orbit.collocation(p)
    X, T, par = coll.split(orbit.u)
    m = multipliers(monodromy_variational(coll.field, X[0], T, par))
    assert np.allclose(np.abs(m), np.abs(b.multipliers[k]), atol=1e-6)


@pytest.fixture(scope="module")
def soft_absorber():
    """The branch from the lowest Hopf point at k_nl = -0.1, which loses stability at two NS points."""
    p = paper_params(k_nl=-0.1)
    return p, lc.cycles_from_hopf(p, hopf.hopf_points(p)[0], V_range=(0.05, 40.0), quality="test")


def test_neimark_sacker_points_have_multipliers_on_the_unit_circle(soft_absorber):
    p, b = soft_absorber
    ns = b.points("NS")
    assert len(ns) == 2 and b.ok
    for s in ns:
        assert s.kind is PointKind.NS and s.located
        coll = s.orbit.collocation(p)
        X, T, par = coll.split(s.orbit.u)
        m = multipliers(monodromy_variational(coll.field, X[0], T, par))
        pair = m[np.abs(m.imag) > 1e-6]
        assert np.min(np.abs(np.abs(pair) - 1)) < 1e-5


def test_fold_curve_passes_through_the_fold_of_another_branch(linear_absorber):
    p, b = linear_absorber
    curve = lc.fold_curve(p, b.points("LPC")[1], k_nl_range=(-0.032, 0.001), quality="test")
    assert curve.ok and curve.status is StopReason.BOUNDS
    q = p.replace(k_nl=-0.031)
    other = lc.cycles_from_hopf(q, hopf.hopf_points(q)[0], V_range=(0.05, 40.0), quality="test")
    fold = [s for s in other.points("LPC") if s.V > 5.0][0]
    order = np.argsort(curve.k_nl)
    assert np.interp(-0.031, curve.k_nl[order], curve.V[order]) == pytest.approx(fold.V, abs=2e-3)


def test_crossing_of_the_fold_curve_is_located_on_the_curve(linear_absorber, right_fold_curve):
    """Where the right fold reaches the upper Hopf velocity: AUTO-07p's user zero, not an interpolation."""
    p, _ = linear_absorber
    V_H = hopf.hopf_points(p)[1].V
    c = lc.crossing(right_fold_curve, V_H)
    assert c is not None and c.located
    assert c.V == pytest.approx(V_H, rel=1e-12)
    assert c.k_nl == pytest.approx(AUTO_CROSSING_K_NL, abs=2e-7)
    i, j = c.bracket
    assert min(right_fold_curve.k_nl[i], right_fold_curve.k_nl[j]) <= c.k_nl <= max(right_fold_curve.k_nl[i],
                                                                                     right_fold_curve.k_nl[j])
    assert lc.crossing_k_nl(right_fold_curve, V_H) == c.k_nl
    assert lc.crossing(right_fold_curve, 100.0) is None and math.isnan(lc.crossing_k_nl(right_fold_curve, 100.0))


def _polyline_locus(V, k_nl) -> lc.LocusCurve:
    """A synthetic NS locus through the points ``(V, k_nl)`` (no orbits: its crossings are given)."""
    n = len(V)
    return lc.LocusCurve(kind=PointKind.NS, V=np.array(V, float), k_nl=np.array(k_nl, float), amplitude=np.zeros(n),
                         period=np.ones(n), turns=[], status=StopReason.BOUNDS, reason="", params=paper_params(),
                         orbits=np.zeros((n, 1)), mesh=np.linspace(0.0, 1.0, 2), ncol=1)


def _crossing(k_nl: float, i: int) -> lc.Crossing:
    return lc.Crossing(5.5, k_nl, math.nan, math.nan, True, (i, i + 1))


# A polyline that starts above V = 5.5, dips below, comes back above and turns in k_nl there (top at
# -0.03), dips below again and ends above. Its crossings of V = 5.5 by linear interpolation on each
# segment, worked out by hand: (5.7, -0.11)-(5.2, -0.10) at -0.106; (5.0, -0.08)-(5.6, -0.06) at
# -0.08 + 0.02 * 5/6; (5.8, -0.05)-(5.3, -0.055) at -0.053; (5.4, -0.04)-(5.9, -0.02) at -0.036.
_POLYLINE = ([6.0, 5.7, 5.2, 5.0, 5.6, 6.0, 5.8, 5.3, 5.4, 5.9, 6.1],
             [-0.12, -0.11, -0.10, -0.08, -0.06, -0.03, -0.05, -0.055, -0.04, -0.02, -0.01])
_POLYLINE_CROSSINGS = [_crossing(-0.106, 1), _crossing(-0.08 + 0.02 * 5 / 6, 3), _crossing(-0.053, 6),
                       _crossing(-0.036, 8)]


@pytest.mark.parametrize("V, k_nl, found, expected", [
    # the three pieces above: the first from the locus's start (open below), the middle one with the
    # top of the turn, the last to the locus's end (open above)
    (*_POLYLINE, _POLYLINE_CROSSINGS, [(None, -0.106), (-0.08 + 0.02 * 5 / 6, -0.03), (-0.036, None)]),
    # all above: open where the computed locus ends, closed at a turn inside it
    ([5.6, 5.9, 6.0], [-0.1, -0.09, -0.08], [], [(None, None)]),
    ([5.6, 5.9, 6.0], [-0.1, -0.05, -0.08], [], [(None, -0.05)]),
    # all below, and a locus whose one point on V is its end: nothing beyond V
    ([5.0, 5.2], [-0.1, -0.09], [], []),
    ([5.0, 5.5], [-0.1, -0.09], [_crossing(-0.09, 0)], []),
])
def test_locus_spans_beyond_a_velocity_on_a_synthetic_locus(monkeypatch, V, k_nl, found, expected):
    monkeypatch.setattr(lc, "crossings", lambda curve, V_target: found if V_target == 5.5 else [])
    spans = lc.locus_spans_beyond(_polyline_locus(V, k_nl), 5.5)
    assert len(spans) == len(expected)
    for got, want in zip(spans, expected):
        assert [g is None for g in got] == [w is None for w in want]
        assert [g for g in got if g is not None] == pytest.approx([w for w in want if w is not None], abs=1e-15)


def test_ns_locus_lies_beyond_the_upper_hopf_velocity_between_its_crossings(soft_absorber):
    """On the wheel's NS locus every point beyond V_H has its k_nl inside the one span found."""
    p, b = soft_absorber
    locus = lc.ns_curve(p, b.points("NS")[0], (-0.12, 0.0), +1, "test")
    V_H = stability.unstable_intervals(p)[0][1]
    found = lc.crossings(locus, V_H)
    assert len(found) == 2 and all(c.located for c in found)
    spans = lc.locus_spans_beyond(locus, V_H)
    assert spans == [tuple(sorted(c.k_nl for c in found))]
    beyond = locus.k_nl[locus.V > V_H]
    assert beyond.size and np.all((spans[0][0] <= beyond) & (beyond <= spans[0][1]))
    assert lc.locus_spans_beyond(locus, 100.0) == []


def test_unsafe_ranges_lie_between_folds_and_hopf_points(linear_absorber):
    """Between each fold and its Hopf point, less the thin unstable interval near V = 9."""
    p, b = linear_absorber
    (lo, hi), (thin_lo, thin_hi) = stability.unstable_intervals(p)
    folds = b.points("LPC")
    ranges = lc.unsafe_ranges(p, [b])
    expected = [(folds[0].V, lo), (hi, thin_lo), (thin_hi, folds[1].V)]
    assert np.allclose(ranges, expected, rtol=1e-12)


def test_wheel_without_absorber_has_one_stable_branch_between_its_hopf_points():
    p = Params()
    hps = hopf.hopf_points(p)
    b = lc.cycles_from_hopf(p, hps[0], V_range=(0.05, 120.0), quality="test", ds_max=2.0)
    assert b.ok and [s.kind for s in b.special_points] == ["Hopf", "Hopf"]
    _check_arrival(p, b, hps[-1])
    assert np.all(b.stable) and not b.points("LPC")
    assert b.amplitude[b.V < 5].max() > 5 * b.amplitude[b.V > 50].max()


def test_a_branch_next_to_its_fold_does_not_fall_onto_the_equilibrium():
    """Chapter 7's 1 % absorber (the v_max optimum of its book-quality grid, I_a = I_z / 100): the
    cycles of its Hopf point at V = 14.93 grow up to a fold of cycles at V = 40.66 and return to its
    lowest Hopf point. Next to the fold a step's corrector converges onto the constant orbit of the
    equilibrium at V = 40.23; that is a failed step (the corrector moved farther than the step), not
    the end of the branch."""
    wheel = Params()
    p = tuning.with_absorber(wheel, 0.08770177277009462, 0.0012231804427023985, 0.01 * wheel.I_z)
    hps = hopf.hopf_points(p)
    b = lc.cycles_from_hopf(p, hps[1], V_range=(0.05, 150.0), quality="book")
    assert [s.kind for s in b.special_points] == ["Hopf", "LPC", "Hopf"]
    assert b.special_points[1].located and b.special_points[1].V == pytest.approx(40.66, abs=0.01)
    _check_arrival(p, b, hps[0])
    assert np.all(b.amplitude > 0.5 * lc.preset("book").amplitude0)


def test_cached_branch_keeps_its_orbits_and_seeds_a_locus_without_recomputing(linear_absorber, right_fold_curve,
                                                                               monkeypatch):
    p, fresh = linear_absorber
    cached = lc.cached_branch(p, 0, (0.05, 40.0), "test")  # computed now or read back
    cached = lc.cached_branch(p, 0, (0.05, 40.0), "test")  # read back
    assert np.array_equal(cached.V, fresh.V) and np.array_equal(cached.states, fresh.states)
    assert cached.status is fresh.status
    for a, b in zip(cached.special_points, fresh.special_points, strict=True):
        assert (a.kind, a.V, a.index, a.located) == (b.kind, b.V, b.index, b.located)
        assert np.array_equal(a.multipliers, b.multipliers)
        assert (a.orbit is None) == (b.orbit is None)
        if a.orbit is not None:
            assert np.array_equal(a.orbit.u, b.orbit.u) and np.array_equal(a.orbit.mesh, b.orbit.mesh)

    def no_recompute(*args, **kwargs):
        raise AssertionError("cached_locus recomputed the branch")

    monkeypatch.setattr(lc, "cycles_from_hopf", no_recompute)
    curve = lc.cached_locus(p, "LPC", 0, 1, (-0.1, 0.03), -1, (0.05, 40.0), "test")
    assert curve.status is right_fold_curve.status and curve.kind is right_fold_curve.kind is PointKind.LPC
    assert np.allclose(curve.V, right_fold_curve.V, rtol=1e-10)
    assert np.allclose(curve.turns, right_fold_curve.turns, rtol=1e-10)
    assert np.allclose(curve.orbits, right_fold_curve.orbits, rtol=1e-8, atol=1e-10)
    again = lc.cached_locus(p, "LPC", 0, 1, (-0.1, 0.03), -1, (0.05, 40.0), "test")  # read back
    assert again is not curve and _same(again, curve)


def _same(a, b) -> bool:
    """Whether two results hold the same values of the same types, field by field (arrays exactly)."""
    if dataclasses.is_dataclass(a):
        return type(a) is type(b) and all(_same(getattr(a, f.name), getattr(b, f.name))
                                          for f in dataclasses.fields(a))
    if isinstance(a, (list, tuple)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True)
    return type(a) is type(b) and (a == b or (a != a and b != b))


def test_the_cached_form_of_a_branch_round_trips_exactly(linear_absorber):
    """Through the arrays the cache writes (an ``.npz`` without pickles) and back: every array, every
    special point with its engine record and orbit, the same values and types."""
    _, fresh = linear_absorber
    buffer = io.BytesIO()
    np.savez(buffer, **records.encode(fresh))
    buffer.seek(0)
    with np.load(buffer, allow_pickle=False) as data:
        back = records.decode({k: data[k] for k in data.files})
    assert _same(back, fresh)
    assert all(isinstance(s.record, CycleRecord) for s in back.special_points)


def test_cycles_stay_inside_a_narrow_V_range(linear_absorber):
    p, _ = linear_absorber
    hp = hopf.hopf_points(p)[0]
    V_range = (hp.V * (1 - 1e-9), hp.V * (1 + 1e-9))
    b = lc.cycles_from_hopf(p, hp, V_range=V_range, quality="test")
    assert b.V.size >= 1
    assert np.all((b.V >= V_range[0]) & (b.V <= V_range[1]))
    assert all(V_range[0] <= s.V <= V_range[1] for s in b.special_points)


@pytest.mark.parametrize("overrides, error, name", [
    (dict(ntsst=80), TypeError, "ntsst"),
    (dict(adapt_every=-1), ValueError, "adapt_every"),
    (dict(ds=-0.02), ValueError, "ds"),
    (dict(amplitude0=-1e-3), ValueError, "amplitude0"),
    (dict(amplitude0=float("nan")), ValueError, "amplitude0"),
    (dict(amplitude0=0.0), ValueError, "amplitude0"),
    (dict(max_steps=2.5), TypeError, "max_steps"),
])
def test_bad_settings_are_refused_by_name(linear_absorber, overrides, error, name):
    p, _ = linear_absorber
    hp = hopf.hopf_points(p)[0]
    with pytest.raises(error, match=name):
        lc.cycles_from_hopf(p, hp, V_range=(0.05, 40.0), quality="test", **overrides)
    with pytest.raises(error, match=name):
        lc.cached_branch(p, 0, (0.05, 40.0), "test", **overrides)


def test_bad_input_raises(linear_absorber):
    p, b = linear_absorber
    hp = hopf.hopf_points(p)[0]
    with pytest.raises(ValueError, match="V_range"):
        lc.cycles_from_hopf(p, hp, V_range=(1.0, 2.0))
    with pytest.raises(ValueError, match="quality"):
        lc.cycles_from_hopf(p, hp, quality="fast")
    with pytest.raises(ValueError, match="point"):
        lc.fold_curve(p, b.special_points[0], k_nl_range=(-0.1, 0.0))
    with pytest.raises(ValueError, match="direction"):
        lc.fold_curve(p, b.points("LPC")[0], k_nl_range=(-0.1, 0.0), direction=2)


def test_a_hopf_point_of_other_parameters_is_refused():
    p, other = paper_params(k_nl=0.0), Params()
    with pytest.raises(ValueError, match="not a Hopf point of p"):
        lc.cycles_from_hopf(p, hopf.hopf_points(other)[0], quality="test")
    softer = p.replace(k_nl=-0.1)  # the same Hopf velocities, another cubic coefficient
    with pytest.raises(ValueError, match="not a Hopf point of p"):
        lc.cycles_from_hopf(p, hopf.hopf_points(softer)[0], V_range=(0.05, 40.0), quality="test")


def test_cached_branch_of_a_parameter_set_without_hopf_points_says_so():
    stable_wheel = Params(c_psi=1.0)  # a well-damped wheel: the straight run is stable at every V
    assert hopf.hopf_points(stable_wheel) == []
    with pytest.raises(ValueError, match="0 Hopf point"):
        lc.cached_branch(stable_wheel, 0, (0.05, 40.0), "test")


def test_a_locus_curve_of_a_string_kind_or_another_point_kind_is_refused():
    ok = _polyline_locus([1.0, 2.0], [0.0, -0.1])
    for kind in ("NS", PointKind.HOPF):
        with pytest.raises(TypeError, match="kind must be PointKind.LPC or PointKind.NS"):
            dataclasses.replace(ok, kind=kind)
