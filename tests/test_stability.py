"""Linear stability: exact Hurwitz boundaries against eigenvalues, Eqs. 7-9 and the paper's interval."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from shimmylib import Absorber, Params
from shimmylib.analyses import stability
from shimmylib.analyses.stability import Certificate, UnstableSet
from shimmylib.engines.intervals import IntervalSet
from shimmylib.models.paper import TUNING_V_MIN, paper_params

WHEEL = Params()
TUNED = paper_params()
#: Issue 14, item 1: an undamped absorber whose two complex pairs cross the axis at the same V (a
#: double root of Delta_4); the old root finder returned [(0, 3.6e-7)] although V = 1 is unstable.
DOUBLE_CROSSING = Params(c_psi=0.0003699161390179889, k_psi=0.07542434585283696, sigma0=0.08061417146598328,
                         e=0.13871159081489337, absorber=Absorber(k_a=0.06454640096125677, c_a=0.0,
                                                                  I_a=0.37619887941609564, k_nl=-0.38328287508855463))


def _scan(p, V):
    """Unstable flags from a dense eigenvalue scan: the naive, independent method."""
    return stability.eigenvalues(p, V).real.max(axis=-1) > 0


def _flags_from_intervals(intervals, V):
    return np.any([(V > lo) & (V < hi) for lo, hi in intervals], axis=0) if intervals else np.zeros_like(V, bool)


def test_characteristic_polynomial_is_equation_7():
    p, V = WHEEL, 7.0
    a = stability.characteristic_polynomial(p)
    a3, a2, a1, a0 = a[:, 0] + V * a[:, 1]
    It, s0, C, c, k = p.I_t, p.sigma0, p.C_fa, p.c_psi, p.k_psi
    assert a3 == pytest.approx(1.0)
    assert a2 == pytest.approx(c / It + V / s0)
    assert a1 == pytest.approx((C * (p.Dt + p.e) * (p.e - p.a) + c * V + k * s0) / (It * s0))
    assert a0 == pytest.approx((C * (p.Dt + p.e) + k) * V / (It * s0))


def test_equilibrium_jacobian_is_matrix_B_of_equation_12():
    p, V = TUNED, 3.0
    ab, It, s0 = p.absorber, p.I_t, p.sigma0
    B = np.array([
        [0, 1, 0, 0, 0],
        [-(p.k_psi + ab.k_a) / It, -(p.c_psi + ab.c_a) / It, -p.C_fa * (p.e + p.t_p0) / It, ab.k_a / It, ab.c_a / It],
        [V / s0, (p.e - p.a) / s0, -V / s0, 0, 0],
        [0, 0, 0, 0, 1],
        [ab.k_a / ab.I_a, ab.c_a / ab.I_a, 0, -ab.k_a / ab.I_a, -ab.c_a / ab.I_a]])
    assert np.allclose(stability.equilibrium_jacobian(p, V), B, rtol=1e-12)


@pytest.mark.parametrize("coeffs,stable", [([1, 3, 3, 1], True), ([1, 1, 1, 2], False),
                                           ([1, 2, 3, 4, 5, 6], False), ([1, 5, 10, 10, 5, 1], True)])
def test_hurwitz_minors_on_known_polynomials(coeffs, stable):
    minors = stability.hurwitz_minors(np.array(coeffs, float))
    assert bool(np.all(minors > 0)) is stable
    assert bool(np.all(np.roots(coeffs).real < 0)) is stable


@settings(max_examples=60, deadline=None)
@given(k_a=st.floats(0.05, 2.0), c_a=st.floats(1e-3, 0.2), I_a=st.floats(0.005, 0.2),
       e=st.floats(0.1, 2.0), V=st.floats(0.05, 120.0))
def test_routh_hurwitz_agrees_with_eigenvalues_on_random_parameters(k_a, c_a, I_a, e, V):
    p = Params(e=e, absorber=Absorber(k_a=k_a, c_a=c_a, I_a=I_a))
    growth = stability.eigenvalues(p, V).real.max()
    if abs(growth) > 1e-9:  # away from the boundary the verdicts must coincide
        assert bool(stability.is_stable(p, V)) is bool(growth < 0)


def test_wheel_interval_at_e1_is_the_papers():
    (lo, hi), = stability.unstable_intervals(WHEEL)
    assert lo == pytest.approx(0.225, abs=5e-4)
    assert hi == pytest.approx(89.71, abs=5e-3)


def test_closed_form_equations_8_9_equal_the_hurwitz_roots():
    e = np.linspace(0.05, 1.55, 31)
    lo, hi = stability.wheel_boundaries_closed_form(WHEEL, grid={"e": e})
    for i, ei in enumerate(e):
        (a, b), = stability.unstable_intervals(WHEEL.replace(e=float(ei)))
        assert (a, b) == pytest.approx((lo[i], hi[i]), rel=1e-10)


@pytest.mark.parametrize("p", [WHEEL, TUNED, paper_params(tuning=TUNING_V_MIN),
                               TUNED.replace(e=0.6), WHEEL.replace(c_psi=0.0)],
                         ids=["wheel", "tuned", "vmin-tuned", "tuned-e0.6", "undamped"])
def test_unstable_intervals_agree_with_a_dense_eigenvalue_scan(p):
    V = np.linspace(1e-3, 150.0, 150001)
    intervals = stability.unstable_intervals(p)
    disagree = _scan(p, V) != _flags_from_intervals(intervals, V)
    assert disagree.sum() <= 2 * len(intervals)  # only the grid points straddling a boundary
    for lo, hi in intervals:  # and the ends really are boundaries: the growth rate vanishes there
        for end in (lo, hi):
            if 0 < end < np.inf:
                assert abs(stability.eigenvalues(p, end).real.max()) < 1e-8


def test_tuned_absorber_has_a_thin_second_unstable_interval():
    """At the paper's printed tuning the exact set is two intervals; the second is thin, near V = 9."""
    (a, b), (c, d) = stability.unstable_intervals(TUNED)
    assert (a, b) == pytest.approx((0.7467, 5.4833), abs=1e-3)
    assert 8.8 < c < d < 9.1


def test_vectorised_segments_equal_the_scalar_intervals():
    k_a = np.array([0.30, 0.40, TUNED.absorber.k_a, 0.45])
    lo, hi, bad = stability.unstable_segments(TUNED, grid={"k_a": k_a})
    for i, k in enumerate(k_a):
        ends = np.ravel([lo[i][bad[i]], hi[i][bad[i]]], order="F")
        exact = np.ravel(stability.unstable_intervals(TUNED.replace(k_a=float(k))))
        assert np.all(np.isin(exact, ends))  # merged intervals keep their outer ends exactly


def test_trail_thresholds_of_the_wheel():
    e_all = stability.trail_stable_for_all_V(WHEEL)
    assert e_all == pytest.approx(1.6, abs=0.05)  # the paper: stable at every V above e ~ 1.6
    assert not _scan(WHEEL.replace(e=e_all + 1e-3), np.linspace(1e-3, 200, 20001)).any()
    assert _scan(WHEEL.replace(e=e_all - 1e-3), np.linspace(1e-3, 200, 20001)).any()
    e_star, width = stability.trail_widest_unstable(WHEEL)
    assert e_star == pytest.approx(0.7, abs=0.02)  # the paper: widest unstable range at e ~ 0.7
    for de in (-0.05, 0.05):
        (lo, hi), = stability.unstable_intervals(WHEEL.replace(e=e_star + de))
        assert hi - lo < width


def test_is_stable_broadcasts_an_array_of_velocities():
    V = np.array([0.1, 1.0, 50.0, 100.0])
    assert list(stability.is_stable(WHEEL, V)) == [True, False, False, True]
    grid = stability.is_stable(WHEEL, V[None, :], grid={"e": np.array([[1.0], [2.0]])})
    assert grid.shape == (2, 4) and grid[1].all()


def test_stable_everywhere_gives_an_empty_set():
    assert stability.unstable_intervals(WHEEL.replace(e=2.0)) == IntervalSet()
    U = UnstableSet.of(WHEEL.replace(e=2.0))
    assert U.empty and (U.v_min, U.v_max, U.width, U.measure) == (np.inf, 0.0, 0.0, 0.0)
    assert str(U) == "empty (stable for every V > 0)"


# --------------------------------------------------------------------------- issue 14: certified intervals
def _growth(p, V):
    lam = stability.eigenvalues(p, V)
    return lam.real.max(axis=-1), np.abs(lam).max(axis=-1)


def test_double_crossing_of_an_undamped_absorber_is_a_boundary():
    U = UnstableSet.of(DOUBLE_CROSSING)
    (lo, hi), = U.intervals
    assert lo == 0.0 and 3130.0 < hi < 3131.5
    assert U.status is not Certificate.FAILED
    V = np.geomspace(1e-6, 1e5, 4001)
    g, size = _growth(DOUBLE_CROSSING, V)
    decided = np.abs(g) > 1e-9 * size
    assert np.array_equal((g > 0)[decided], ((V > lo) & (V < hi))[decided])
    assert g[np.searchsorted(V, 1.0)] > 0.9  # the check: real part 0.937 at V = 1
    two_pairs = stability.eigenvalues(DOUBLE_CROSSING, hi)
    assert np.sum(np.abs(two_pairs.real) < 1e-9 * np.abs(two_pairs).max()) == 4  # both pairs on the axis


def _zero_or(hi):
    """0 exactly, or a value in [1e-6, hi] (no subnormal values, which stability refuses by design)."""
    return st.one_of(st.just(0.0), st.floats(1e-6, hi))


@st.composite
def random_params(draw):
    """Random wheels, half with an absorber, a third of those undamped (c_a = 0)."""
    wheel = dict(c_psi=draw(_zero_or(0.5)), k_psi=draw(_zero_or(50.0)),
                 sigma0=draw(st.floats(0.05, 3.0)), e=draw(_zero_or(2.0)), a=draw(_zero_or(1.0)),
                 I_z=draw(st.floats(0.1, 2.0)), m=draw(st.floats(0.1, 3.0)))
    if draw(st.booleans()):
        c_a = draw(st.sampled_from([0.0, None, None]))
        wheel["absorber"] = Absorber(k_a=draw(st.floats(0.01, 3.0)),
                                     c_a=draw(st.floats(1e-4, 0.3)) if c_a is None else c_a,
                                     I_a=draw(st.floats(0.005, 0.5)))
    return Params(**wheel)


@settings(max_examples=40, deadline=None)
@given(p=random_params())
def test_intervals_agree_with_a_dense_eigenvalue_scan_on_random_parameters(p):
    U = UnstableSet.of(p)
    assert U.status is not Certificate.FAILED
    ends = [x for x in U.intervals.ends if x > 0]
    V = np.geomspace(1e-4, 10.0 * max(ends + [1e3]), 3001)
    g, size = _growth(p, V)
    decided = np.abs(g) > 1e-9 * size  # the scan cannot decide a neutral mode either
    for end in ends:
        decided &= np.abs(V / end - 1.0) > 1e-3  # nor the scan points straddling an end
    assert np.array_equal((g > 0)[decided], _flags_from_intervals(U.intervals, V)[decided])
    for end in ends:  # every end is a boundary: the growth rate vanishes there
        g_end, size_end = _growth(p, end)
        assert abs(g_end) <= 1e-8 * size_end


def test_certification_reports_a_wrong_verdict():
    lo, hi, bad = stability.unstable_segments(TUNED)
    assert stability.certify_segments(TUNED, (lo, hi, bad)) == Certificate.CERTIFIED
    assert stability.certify_segments(TUNED, (lo, hi, np.isfinite(lo) & ~bad)) == Certificate.FAILED
    assert UnstableSet.of(TUNED).status is Certificate.CERTIFIED


@pytest.mark.parametrize("p", [WHEEL.replace(e=0.4, k_psi=0.0), TUNED.replace(e=0.4, k_psi=0.0)],
                         ids=["wheel", "tuned"])
def test_a_root_at_V_0_stays_exactly_at_0_when_e_equals_a(p):
    (lo, _), = stability.unstable_intervals(p)
    assert lo == 0.0
    assert stability.eigenvalues(p, 1e-9).real.max() > 0  # unstable from V = 0+


def test_real_roots_of_known_polynomials():
    P = np.polynomial.polynomial
    r = stability.real_roots(P.polyfromroots([-3.0, 0.5, 2.0, 1e3]))
    np.testing.assert_allclose(r[:3], [0.5, 2.0, 1e3], rtol=1e-14)
    assert np.isnan(r[3])
    np.testing.assert_allclose(stability.real_roots(P.polyfromroots([0.0, 2.0]), positive=False)[:2], [0, 2])
    assert stability.real_roots(P.polyfromroots([0.0, 0.0, 2.0])).tolist()[0] == 2.0
    double = P.polyfromroots([3130.64, 3130.64, -1.0])  # rounding splits it; Newton must not move it
    assert abs(np.nanmin(stability.real_roots(double)) - 3130.64) < 1e-6 * 3130.64
    far = P.polyfromroots([5.0, 5.0]) + [1.0, 0.0, 0.0]  # (V - 5)^2 + 1: complex, no real root
    assert np.isnan(stability.real_roots(far)).all()
    batch = np.stack([P.polyfromroots([1.0, 2.0, 3.0]), P.polyfromroots([4.0, -5.0, 6.0])], axis=-1)
    np.testing.assert_allclose(stability.real_roots(batch)[:, :2], [[1, 2], [4, 6]], rtol=1e-13)


@pytest.mark.parametrize("name", ["m", "I_z", "I_a"])
def test_masses_and_inertias_out_of_double_range_are_refused(name):
    with pytest.raises(ValueError, match="rescale"):
        stability.unstable_intervals(TUNED.replace(**{name: 1e100}))
    with pytest.raises(ValueError, match="rescale"):
        stability.is_stable(TUNED.replace(**{name: 1e100}), 1.0)


@pytest.mark.parametrize("V,error", [(np.nan, ValueError), (np.inf, ValueError), (-np.inf, ValueError),
                                     (0.0, ValueError), (-1.0, ValueError), (None, TypeError),
                                     ("fast", TypeError), (True, TypeError), (np.array([1.0, np.nan]), ValueError)])
def test_is_stable_refuses_bad_velocities_naming_V(V, error):
    with pytest.raises(error, match="V"):
        stability.is_stable(TUNED, V)
    with pytest.raises(error, match="V"):
        stability.eigenvalues(TUNED, V)


# --------------------------------------------------------------------------- helpers of chapter 1
def test_chart_resolution_is_validated_and_names_a_bad_quality():
    assert stability.chart_resolution("test").n_boundary == 4 * stability.chart_resolution("test").n_param
    with pytest.raises(ValueError, match="quality"):
        stability.chart_resolution("draft")
    with pytest.raises(ValueError, match="n_V"):
        stability.ChartResolution(n_param=10, n_V=1, n_boundary=10)


def test_eigenvalue_agreement_counts_the_cells_where_both_verdicts_agree():
    import xarray as xr

    chart = xr.Dataset({"growth": (("e", "V"), [[-1.0, 1.0], [-1.0, 1.0]]),
                        "stable": (("e", "V"), [[True, False], [False, False]])})
    assert stability.eigenvalue_agreement(chart) == 0.75
    real = stability.eigenvalue_chart(Params(), np.geomspace(0.1, 100.0, 40), "e", np.linspace(0.2, 1.8, 9))
    assert stability.eigenvalue_agreement(real) == 1.0


def test_closed_form_deviation_is_rounding_for_the_wheel_and_sees_a_wrong_boundary():
    p = Params()
    e = np.linspace(0.0, 2.0, 41)
    lower, upper = stability.unstable_range(p, grid={"e": e})
    assert stability.closed_form_deviation(p, e, lower, upper) < 1e-10
    assert stability.closed_form_deviation(p, e, lower, upper * (1 + 1e-6)) == pytest.approx(1e-6, rel=1e-3)
    assert np.isnan(stability.closed_form_deviation(p.replace(c_psi=0.0), e, lower, upper))
    with pytest.raises(ValueError, match="one shape"):
        stability.closed_form_deviation(p, e[:3], lower, upper)
