"""Hopf points of the towed wheel and their normal form (the generic engine is tested in test_normal_form.py)."""

import dataclasses

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp
from scipy.optimize import root

from shimmylib import Absorber, Params
from shimmylib.analyses import hopf, stability
from shimmylib.engines import normal_form as nf
from shimmylib.engines.system import from_sympy
from shimmylib.models import towed_wheel as model
from shimmylib.models.paper import FIG7_K_NL, paper_params

WHEEL = Params()
TUNED = paper_params(k_nl=0.0)


# --------------------------------------------------------------------------- exact derivatives at x = 0
def _fd(fun, n, h=1e-5):
    """Central differences at x = 0 along each state direction (last axis)."""
    return np.stack([(fun(h * np.eye(n)[j]) - fun(-h * np.eye(n)[j])) / (2 * h) for j in range(n)], axis=-1)


@pytest.mark.parametrize("p", [WHEEL, TUNED.replace(k_nl=-0.05)], ids=["wheel", "nltva"])
def test_second_and_third_derivatives_at_the_equilibrium_match_finite_differences(p):
    V, n = 3.1, p.n_states
    d2 = model.second_derivative(np.zeros(n), V, p)
    assert np.allclose(d2, _fd(lambda x: model.jacobian(x, V, p), n), rtol=1e-7, atol=1e-7)
    d3 = model.third_derivative(np.zeros(n), V, p)
    assert np.allclose(d3, _fd(lambda x: model.second_derivative(x, V, p), n), rtol=1e-6, atol=1e-6)
    assert np.abs(d3).max() > 1.0  # the check is not vacuous: the tyre has a large cubic term


# --------------------------------------------------------------------------- the shimmy model
@pytest.mark.parametrize("p, count", [(WHEEL, 2), (TUNED, 4)], ids=["wheel", "nltva"])
def test_hopf_points_are_the_ends_of_the_unstable_intervals(p, count):
    points = hopf.hopf_points(p)
    ends = np.ravel(stability.unstable_intervals(p))
    assert len(points) == count and np.allclose([h.V for h in points], ends, rtol=1e-11)
    for h in points:
        J = stability.equilibrium_jacobian(p, h.V)
        assert np.allclose(J @ h.q, 1j * h.omega * h.q, atol=1e-10)
        assert np.allclose(J.T @ h.p_adj, -1j * h.omega * h.p_adj, atol=1e-9)
        d = 1e-6 * h.V
        lam = [stability.eigenvalues(p, V) for V in (h.V - d, h.V + d)]
        k = np.argmin(np.abs(lam[0] - 1j * h.omega))
        assert (lam[1][k] - lam[0][k]) / (2 * d) == pytest.approx(h.dRe_dV + 1j * h.dIm_dV, rel=1e-6)
        assert h.rho == pytest.approx(hopf.RHO_NORMALISATION * h.omega * h.l1, rel=1e-14)
        assert h.criticality is (hopf.HopfCriticality.SUPERCRITICAL if h.l1 < 0 else hopf.HopfCriticality.SUBCRITICAL)
    # stability is lost at the left end of each unstable interval and regained at the right end
    assert np.all(np.sign([h.dRe_dV for h in points]) == np.tile([1, -1], count // 2))


def test_tuned_absorber_criticality_changes_where_l1_vanishes():
    critical = hopf.critical_k_nl(TUNED)
    kc = np.array([c.k_nl for c in critical])
    assert kc.shape == (4,) and np.all(kc < 0)  # subcritical at k_nl = 0 needs softening to turn soft
    assert [c.V for c in critical] == [h.V for h in hopf.hopf_points(TUNED)]
    assert [c.softening_makes_supercritical for c in critical] == [True, True, False, False]
    l1 = {k: np.array([h.l1 for h in hopf.hopf_points(TUNED.replace(k_nl=k))]) for k in (-0.3, 0.0, 0.2)}
    slope = (l1[0.2] - l1[0.0]) / 0.2
    assert np.allclose(l1[-0.3], l1[0.0] - 0.3 * slope, rtol=1e-9, atol=1e-14)  # affine in k_nl
    for i, k in enumerate(kc):
        at = hopf.hopf_points(TUNED.replace(k_nl=k))[i]
        assert abs(at.l1) < 1e-12 * abs(slope[i])
    rho_0, slope_rho = hopf.rho_in_k_nl(TUNED)
    assert np.allclose(rho_0, [h.rho for h in hopf.hopf_points(TUNED)], rtol=1e-12)
    assert np.allclose(slope_rho, hopf.RHO_NORMALISATION * np.array([h.omega for h in hopf.hopf_points(TUNED)])
                       * slope, rtol=1e-8)
    with pytest.raises(ValueError, match="absorber"):
        hopf.critical_k_nl(WHEEL)


def test_critical_k_nl_records_match_rho_in_k_nl_and_their_zero():
    """Each record's rho line is rho_in_k_nl's, and rho_0 + k_nl slope vanishes at its k_nl."""
    rho_0, slope = hopf.rho_in_k_nl(TUNED, frozen_sigma=True)
    critical = hopf.critical_k_nl(TUNED, frozen_sigma=True)
    assert [c.rho_0 for c in critical] == list(rho_0) and [c.slope for c in critical] == list(slope)
    assert all(abs(c.rho_0 + c.k_nl * c.slope) < 1e-15 for c in critical)
    assert [c.omega for c in critical] == pytest.approx([h.omega for h in hopf.hopf_points(TUNED)], rel=1e-12)


def test_rigid_absorber_direction_gives_nan_critical_k_nl(monkeypatch):
    """Where rho does not depend on k_nl the record says NaN, not a division by zero."""
    monkeypatch.setattr(hopf, "_rho_lines", lambda p, frozen: (np.array([1.0]), np.array([2.0]),
                                                               np.array([0.5]), np.array([0.0])))
    (c,) = hopf.critical_k_nl(TUNED)
    assert np.isnan(c.k_nl) and not c.softening_makes_supercritical


def test_largest_rho_is_the_least_negative_sample_and_closed_spans_bound_the_loop():
    """On the tuned wheel's (V, e) boundary the loop of the main interval is closed: above its top and
    below its bottom the count of Hopf points drops by two; the largest rho is an actual sample."""
    e = np.linspace(hopf.TRAIL_MIN, 1.7, 120)
    boundary = hopf.hopf_boundary(TUNED, e)
    ((lo, hi),) = boundary.closed_spans()
    step = e[1] - e[0]
    counts = hopf.hopf_boundary(TUNED, [lo - step, lo, hi, hi + step]).count
    assert counts[1] == counts[0] + 2 and counts[2] == counts[3] + 2
    top = boundary.largest_rho()
    assert top.rho == np.nanmax(boundary.rho) and top.value in e
    assert top.criticality is (hopf.HopfCriticality.SUBCRITICAL if top.rho > 0 else hopf.HopfCriticality.SUPERCRITICAL)
    wheel = hopf.hopf_boundary(WHEEL, hopf.boundary_trails(WHEEL, 50))
    assert wheel.closed_spans() == [] and wheel.largest_rho().criticality is hopf.HopfCriticality.SUPERCRITICAL


def test_boundary_trails_end_just_below_the_trail_stable_at_every_V():
    e = hopf.boundary_trails(WHEEL, 7)
    e_top = stability.trail_stable_for_all_V(WHEEL)
    assert e.shape == (7,) and e[0] == hopf.TRAIL_MIN and e_top * (1 - 2e-9) < e[-1] < e_top
    assert np.all(hopf.hopf_boundary(WHEEL, e[-1:]).count == 2)
    assert hopf.boundary_trails(WHEEL, 3, e_max=1.7)[-1] == 1.7
    with pytest.raises(ValueError, match="e_max"):
        hopf.boundary_trails(WHEEL, 3, e_max=hopf.TRAIL_MIN)
    with pytest.raises(ValueError, match="n_samples"):
        hopf.boundary_trails(WHEEL, 1)


def test_preset_names_a_bad_quality():
    assert hopf.preset("book").n_samples > hopf.preset("test").n_samples
    with pytest.raises(ValueError, match="quality"):
        hopf.preset("fast")
    with pytest.raises(TypeError, match="n_samples"):
        hopf.HopfPreset(n_samples=2.5)
    with pytest.raises(ValueError, match="n_samples"):
        hopf.HopfPreset(n_samples=1)


def test_predicted_cycle_lies_on_the_side_given_by_the_normal_form():
    lower, upper = hopf.hopf_points(WHEEL)
    assert np.isnan(hopf.predicted_amplitude(WHEEL, lower, lower.V * 0.99))
    assert np.isnan(hopf.predicted_amplitude(WHEEL, upper, upper.V * 1.01))
    amp = hopf.predicted_amplitude(WHEEL, lower, lower.V + np.array([1e-3, 4e-3]))
    assert amp[1] / amp[0] == pytest.approx(2.0, rel=1e-12)  # square-root law
    t, x, period = hopf.predicted_cycle(WHEEL, lower, lower.V + 4e-3, n_points=64)
    assert t.shape == (64,) and x.shape == (3, 64) and period == pytest.approx(2 * np.pi / lower.omega)
    assert np.max(np.abs(x[0])) == pytest.approx(amp[1], rel=2e-3) and np.allclose(x[:, 0], x[:, -1])
    with pytest.raises(ValueError, match="no small cycle"):
        hopf.predicted_cycle(WHEEL, upper, upper.V + 1.0)
    with pytest.raises(ValueError):
        hopf.predicted_amplitude(TUNED, lower, 1.0)  # a 3-state Hopf point with a 5-state model
    degenerate = dataclasses.replace(lower, l1=0.0, rho=0.0, criticality=hopf.HopfCriticality.DEGENERATE)
    assert np.isnan(hopf.predicted_amplitude(WHEEL, degenerate, lower.V + 1e-3))
    with pytest.raises(ValueError, match="degenerate"):
        hopf.predicted_cycle(WHEEL, degenerate, lower.V + 1e-3)


def _shooting(p, V, y0, period):
    """Periodic orbit by shooting with solve_ivp on the section psi = 0, psi_dot > 0.

    Returns max|psi| on the orbit and the moduli of the return map's multipliers.
    """
    f = lambda t, x: model.vector_field(x, V, p)
    crossing = lambda t, x: x[0]
    crossing.direction = 1.0

    def flow(y):
        sol = solve_ivp(f, (0, 1.5 * period), np.r_[0.0, y], events=crossing, dense_output=True,
                        method="DOP853", rtol=1e-11, atol=1e-13)
        k = np.flatnonzero(sol.t_events[0] > 0.5 * period)[0]
        return sol, sol.t_events[0][k], sol.y_events[0][k][1:]

    res = root(lambda y: flow(y)[2] - y, y0, method="hybr", options={"xtol": 1e-12})
    assert res.success, res.message
    sol, T, y = flow(res.x)
    h = 1e-6 * np.eye(y.size)
    DP = np.column_stack([(flow(res.x + h[j])[2] - flow(res.x - h[j])[2]) / 2e-6 for j in range(y.size)])
    return np.max(np.abs(sol.sol(np.linspace(0, T, 4000))[0])), np.abs(np.linalg.eigvals(DP))


@pytest.mark.parametrize("p", [WHEEL, TUNED.replace(k_nl=-0.05)], ids=["wheel", "nltva"])
def test_supercritical_cycle_from_time_integration_converges_to_the_normal_form(p):
    """Near the supercritical lower Hopf point the stable periodic orbit found by shooting with
    solve_ivp has the normal-form amplitude, with a relative error shrinking like |V - V_cr|."""
    hp = hopf.hopf_points(p)[0]
    assert hp.criticality is hopf.HopfCriticality.SUPERCRITICAL and hp.dRe_dV > 0  # cycles above V_cr
    errors = []
    for dV in (0.04, 0.02, 0.01):
        V = hp.V * (1 + dV)
        predicted = hopf.predicted_amplitude(p, hp, V)
        r = predicted / (2 * abs(hp.q[0]))  # the predicted point with psi = 0, psi_dot > 0
        start = 2 * r * np.real(hp.q * np.exp(-1j * (np.pi / 2 + np.angle(hp.q[0]))))
        amplitude, multipliers = _shooting(p, V, start[1:], 2 * np.pi / hp.omega)
        assert np.all(multipliers < 1)  # the cycle is stable
        errors.append(abs(amplitude / predicted - 1))
    assert errors[2] < errors[1] < errors[0] < 0.1
    assert 1.4 < errors[0] / errors[1] < 2.8 and 1.4 < errors[1] / errors[2] < 2.8  # first order in dV


# --------------------------------------------------------------------------- boundary in (V, e) and Bautin points
def test_wheel_hopf_boundary_is_eqs_8_and_9():
    e = np.linspace(0.05, 1.55, 40)
    bd = hopf.hopf_boundary(WHEEL, e)
    lower, upper = stability.wheel_boundaries_closed_form(WHEEL, {"e": e})
    assert np.all(bd.count == 2)
    assert np.allclose(bd.V, np.column_stack([lower, upper]), rtol=1e-10)
    assert len(bd.segments()) == 2 * (e.size - 1)


def test_wheel_is_supercritical_along_its_whole_boundary_even_where_l1_is_smallest():
    """No sign change of l1 for the Table 1 wheel; at the least negative point a stable cycle is
    indeed found just above V_cr by time integration (the paper reports a subcritical stretch)."""
    e = np.linspace(0.005, 1.5638, 400)
    bd = hopf.hopf_boundary(WHEEL, e)
    assert np.all(bd.l1[np.isfinite(bd.V)] < 0) and hopf.bautin_points(WHEEL, e) == []
    i = np.nanargmax(bd.l1[:, 0])
    p = WHEEL.replace(e=float(e[i]))
    hp = hopf.hopf_points(p)[0]
    V = hp.V * 1.02
    predicted = hopf.predicted_amplitude(p, hp, V)
    start = predicted / abs(hp.q[0]) * np.real(hp.q * np.exp(-1j * (np.pi / 2 + np.angle(hp.q[0]))))
    amplitude, multipliers = _shooting(p, V, start[1:], 2 * np.pi / hp.omega)
    assert np.all(multipliers < 1) and amplitude == pytest.approx(predicted, rel=0.05)


def test_bautin_points_in_the_k_nl_plane_are_the_critical_k_nl():
    """V_H does not depend on k_nl, so the (V, k_nl) Bautin points are critical_k_nl: two methods."""
    found = hopf.bautin_points(TUNED, np.linspace(-0.2, 0.1, 13), name="k_nl")
    by_V = sorted(found, key=lambda b: b.V)
    assert np.allclose([b.value for b in by_V], [c.k_nl for c in hopf.critical_k_nl(TUNED)], rtol=1e-9)
    assert np.allclose([b.V for b in by_V], [h.V for h in hopf.hopf_points(TUNED)], rtol=1e-10)


def test_bautin_points_in_the_trail_plane_are_mesh_independent_and_have_l1_zero():
    p = TUNED.replace(k_nl=FIG7_K_NL[2])  # the paper's threshold of the upper Hopf point
    coarse = hopf.bautin_points(p, np.linspace(0.2, 1.2, 120))
    fine = hopf.bautin_points(p, np.linspace(0.2, 1.2, 360))
    assert len(coarse) == len(fine) == 4
    assert np.allclose([(b.value, b.V) for b in coarse], [(b.value, b.V) for b in fine], rtol=1e-9)
    for b in fine:
        here = hopf.hopf_points(p.replace(e=b.value))
        h = min(here, key=lambda h: abs(h.V - b.V))
        assert h.V == pytest.approx(b.V, rel=1e-9) and abs(h.l1) < 1e-9


def test_boundary_curves_chain_every_segment_once():
    bd = hopf.hopf_boundary(TUNED, np.linspace(0.005, 1.7, 150))
    curves = bd.curves()
    steps = sum(len(c) - 1 for c in curves)
    assert steps == len(bd.segments())
    for c in curves:  # consecutive points of a curve are joined by a segment
        pairs = {tuple(map(tuple, s)) for s in bd.segments()} | {tuple(map(tuple, s[::-1])) for s in bd.segments()}
        assert all((tuple(a), tuple(b)) in pairs for a, b in zip(c[:-1], c[1:]))


def test_frozen_relaxation_length_variant_is_eq_1_with_constant_sigma():
    """An independent transcription of Eq. (1) with sigma = sigma0, through the generic routine."""
    from shimmylib.models import tyre

    p = TUNED.replace(k_nl=-0.03)
    ab = p.absorber
    x = sp.symbols("psi psi_dot alpha phi phi_dot")
    psi, dpsi, al, phi, dphi = x
    q = p.values()
    torque = ab.c_a * (dpsi - dphi) + ab.k_a * (psi - phi) + ab.k_nl * (psi - phi) ** 3
    M_z = tyre.aligning_moment(al, q, xp=tyre.SYMBOLIC)
    F_y = tyre.lateral_force(al, q, xp=tyre.SYMBOLIC)
    V = sp.Symbol("V")
    f = [dpsi, (M_z - p.e * F_y - p.c_psi * dpsi - p.k_psi * psi - torque) / p.I_t,
         (V * sp.sin(psi) - V * sp.cos(psi) * al + (p.e - p.a) * dpsi) / p.sigma0 + al**2 * dpsi,
         dphi, torque / ab.I_a]
    frozen_model = from_sympy(x, [V], f, name="Eq. 1 with sigma = sigma0")
    frozen = [h.l1 for h in hopf.hopf_points(p, frozen_sigma=True)]
    for h, l1 in zip(hopf.hopf_points(p), frozen):
        L = nf.lyapunov_coefficient(frozen_model, np.zeros(5), [h.V])
        assert L.l1 == pytest.approx(l1, rel=1e-9) and L.omega == pytest.approx(h.omega, rel=1e-12)
        assert abs(l1 - h.l1) > 1e-3 * abs(h.l1)  # the variant does differ
    # sigma does not touch the absorber's cubic spring: the k_nl slopes are the same
    assert np.allclose(hopf.rho_in_k_nl(TUNED, frozen_sigma=True)[1], hopf.rho_in_k_nl(TUNED)[1], rtol=1e-10)


# --------------------------------------------------------------------------- extreme inputs (issue 14, item 2)
@pytest.mark.parametrize("c_psi", [1e-6, 1e-8, 1e-10])
def test_hopf_points_far_above_V_1e7_are_eqs_8_and_9(c_psi):
    """A weakly damped wheel has its upper Hopf point near 7.2 / c_psi, where the fast eigenvalue
    -V/sigma dwarfs the critical pair; the points must still be found, at the closed-form speeds."""
    p = WHEEL.replace(c_psi=c_psi)
    points = hopf.hopf_points(p)
    upper = stability.wheel_boundaries_closed_form(p)[1]
    # Eq. 8 cancels to rounding here; Vieta on the quadratic of Eqs. 8-9 gives the lower root instead
    K = p.k_psi * p.sigma0 - p.C_fa * (p.a - p.e) * (p.Dt + p.e)
    lower = p.sigma0 * K / (p.I_t * upper)
    assert len(points) == 2 and points[1].V > 1e6
    assert np.allclose([h.V for h in points], [lower, upper], rtol=1e-9)
    for h in points:
        lam = stability.eigenvalues(p, h.V)
        assert np.min(np.abs(lam - 1j * h.omega)) < 1e-6 * h.omega


@pytest.mark.parametrize("p", [WHEEL.replace(e=WHEEL.a), TUNED.replace(e=WHEEL.a)], ids=["wheel", "nltva"])
def test_trail_equal_to_the_contact_half_length_gives_no_spurious_point_near_zero(p):
    """With e = a the Hurwitz determinant has an exact root at V = 0, which rounding must not turn into
    a tiny positive Hopf point (the fault campaign of issue 14 saw interval ends of 1e-19 there)."""
    V = [h.V for h in hopf.hopf_points(p)]
    assert min(V) > 1e-3 and np.allclose(V, np.ravel(stability.unstable_intervals(p)), rtol=1e-11)


@pytest.mark.parametrize("change, name", [({"m": 1e50}, "m"), ({"I_z": 1e50}, "I_z"), ({"k_a": 1e12}, "k_a")])
def test_parameters_beyond_double_precision_are_refused_by_name(change, name):
    p = (TUNED if name == "k_a" else WHEEL).replace(**change)
    with pytest.raises(ValueError, match=rf"double precision.*\b{name} = "):
        hopf.hopf_points(p)


@pytest.mark.parametrize("name", ["m", "I_z", "I_a"])
def test_inertias_of_1e100_are_refused_with_a_message(name):
    with pytest.raises(ValueError, match="double precision"):
        hopf.hopf_points(TUNED.replace(**{name: 1e100}))


def test_cubic_slope_formula_is_the_third_derivative_contraction():
    """The slope of rho in k_nl from the eigenvector identities equals <p, C_k(q, q, conj q)> / 8 with
    C_k the difference of the exact third-derivative tensors at k_nl = 1 and 0 (paper tuning)."""
    V = np.array([h.V for h in hopf.hopf_points(TUNED)])
    system, x0 = model.system(5), np.zeros((5, V.size))
    par = lambda k: [V, *TUNED.replace(k_nl=k).values().values()]
    A, _, D3_0 = nf.equilibrium_tensors(system, x0, par(0.0))
    C_k = nf.multilinear_forms(np.zeros((V.size, 5, 5, 5)), nf.equilibrium_tensors(system, x0, par(1.0))[2] - D3_0)[1]
    L = nf.lyapunov_coefficient(system, x0, par(0.0))
    contraction = 0.5 * np.sum(np.conj(L.p_adj) * C_k(L.q, L.q, np.conj(L.q)), axis=-1).real
    assert np.allclose(hopf.rho_in_k_nl(TUNED)[1], hopf.RHO_NORMALISATION * contraction, rtol=1e-10)


def test_critical_k_nl_of_a_very_stiff_absorber_is_finite_and_follows_the_rigid_limit():
    """As k_a grows, psi - phi on the critical mode shrinks like 1 / k_a and the cubic slope like
    1 / k_a^4 (the mode tends to the rigid wheel-plus-absorber one); the old difference of two normal
    forms lost the slope to rounding and gave NaN here."""
    k_a = np.array([1e6, 1e7, 1e8, 1e9])
    slopes = np.array([hopf.rho_in_k_nl(TUNED.replace(k_a=k))[1] for k in k_a])
    assert np.all(slopes != 0) and np.all(np.isfinite([c.k_nl for k in k_a
                                                           for c in hopf.critical_k_nl(TUNED.replace(k_a=k))]))
    scaled = slopes * k_a[:, None] ** 4
    assert np.allclose(scaled[1:], scaled[-1], rtol=1e-4) and np.allclose(scaled[0], scaled[-1], rtol=1e-3)


def _wheel(draw_absorber: bool, c_psi, k_psi, sigma0, e, a, I_z, m, k_a, c_a, I_a, k_nl) -> Params:
    p = Params(c_psi=c_psi, k_psi=k_psi, sigma0=sigma0, e=e, a=a, I_z=I_z, m=m)
    return p.replace(absorber=Absorber(k_a=k_a, c_a=c_a, I_a=I_a, k_nl=k_nl)) if draw_absorber else p


_positive = lambda lo, hi: st.floats(lo, hi, allow_nan=False, allow_infinity=False)
_log = lambda lo, hi: st.floats(np.log10(lo), np.log10(hi)).map(lambda x: float(10**x))


@settings(max_examples=60, deadline=None, derandomize=True)
@given(st.builds(_wheel, st.booleans(), c_psi=_log(1e-9, 1.0), k_psi=_log(0.1, 100.0), sigma0=_log(0.05, 5.0),
                 e=_positive(0.0, 2.0), a=_positive(0.0, 1.0), I_z=_log(0.05, 5.0), m=_log(0.1, 10.0),
                 k_a=_log(0.01, 10.0), c_a=_log(1e-4, 1.0), I_a=_log(1e-3, 0.5), k_nl=_positive(-1.0, 1.0)))
def test_hopf_points_agree_with_the_unstable_intervals_on_random_parameters(p):
    """Every finite end of an unstable interval where a_0 does not vanish is a Hopf point, and each
    Hopf point is a pair +-i omega of the Jacobian (eigenvalues, not the polynomial)."""
    V = np.array([h.V for h in hopf.hopf_points(p)])
    a0_roots = stability.real_roots(stability.boundary_polynomials(p)[0])
    ends = [x for interval in stability.unstable_intervals(p) for x in interval if 0 < x < np.inf]
    for x in ends:
        if np.any(np.isclose(x, a0_roots, rtol=1e-9)):
            continue
        assert V.size and np.min(np.abs(V - x)) <= 1e-9 * x, (x, V)
    for h in hopf.hopf_points(p):
        lam = stability.eigenvalues(p, h.V)
        assert np.min(np.abs(lam - 1j * h.omega)) <= 1e-6 * h.omega


# --------------------------------------------------------------------------- undamped absorbers (issue 22, item 1)
ISSUE_22 = Params(c_psi=0.06495414142747136, k_psi=44.23139064757621, sigma0=0.9514682329137469, e=1.2245579974160763,
                  absorber=Absorber(k_a=0.07219780890659085, c_a=0.0, I_a=0.026362920375552365, k_nl=0.02826923684647631))
# c_a = 0: both complex pairs cross the axis at one V (a double root of Delta_{n-1})
DOUBLE_HOPF = Params(I_z=1.2917794490869408, m=6.268673473466384, c_psi=0.0009158613209925657, k_psi=0.4637632434367071,
                     sigma0=0.06050784469467631, e=0.011909744834452562, a=0.16863042091046085,
                     absorber=Absorber(k_a=0.044334686308660845, c_a=0.0, I_a=0.027385778626343584, k_nl=-0.278))
# c_a = 0: two pairs cross 2.4e-4 apart in V, closer than Delta_{n-1} resolves (one root at the cluster centre)
CLUSTER = Params(I_z=1.3400487486077708, m=0.6249460415214844, c_psi=0.00231779503831297, k_psi=745.2012838134432,
                 sigma0=3.066001405684104, e=0.034861675892662716, a=0.020449782779851523,
                 absorber=Absorber(k_a=2.1704675219251386, c_a=0.0, I_a=0.0027764111722532623, k_nl=-0.584))


def _crossing(p: Params, h: hopf.HopfPoint, rtol: float) -> tuple[complex, complex]:
    """The eigenvalue nearest ``i omega`` just below and just above ``h.V`` (V (1 -+ rtol))."""
    lam = [stability.eigenvalues(p, h.V * (1 + s * rtol)) for s in (-1, 1)]
    return tuple(l[np.argmin(np.abs(l - 1j * h.omega))] for l in lam)


def test_the_issue_22_undamped_absorber_gets_all_four_hopf_points():
    """unstable_intervals certifies (0.0892, 27.745); the crossing at V = 26.8475 has a second pair 7.5e-8
    from the axis, which spoiled the polynomial's frequency (5.40816 instead of 5.40846) and made
    hopf_points refuse the set. Each point is now a pair of the Jacobian on the axis, crossing there."""
    U = stability.unstable_intervals(ISSUE_22)
    assert stability.UnstableSet.of(ISSUE_22).status == stability.Certificate.CERTIFIED and len(U) == 1
    points = hopf.hopf_points(ISSUE_22)
    V = [h.V for h in points]
    assert len(points) == 4 and np.allclose([V[0], V[-1]], U[0], rtol=1e-12)
    assert np.allclose(V, stability.real_roots(stability.boundary_polynomials(ISSUE_22)[1])[:4], rtol=1e-14)
    assert points[2].V == pytest.approx(26.8475, abs=1e-4) and points[2].omega == pytest.approx(5.408456, rel=1e-6)
    for h in points:
        lam = stability.eigenvalues(ISSUE_22, h.V)
        k = np.argmin(np.abs(lam - 1j * h.omega))
        assert abs(lam[k] - 1j * h.omega) <= 1e-11 * h.omega  # the eigenvalue itself, to rounding
        below, above = _crossing(ISSUE_22, h, 1e-5)
        assert np.sign(above.real - below.real) == np.sign(h.dRe_dV) != 0
        assert (above.real - below.real) / (2e-5 * h.V) == pytest.approx(h.dRe_dV, rel=1e-4)
        assert np.isfinite(h.l1)


@pytest.mark.parametrize("p, V", [(DOUBLE_HOPF, 502.6222240172676), (CLUSTER, 3090.155489622717)],
                         ids=["double-root", "cluster"])
def test_two_pairs_crossing_together_give_two_hopf_points(p, V):
    """Where both complex pairs cross at one boundary, each gets its Hopf point there (the second pair
    was left out, and a dense eigenvalue scan counted two unstable eigenvalues too many above it)."""
    U = stability.unstable_intervals(p)
    assert U[-1][1] == pytest.approx(V, rel=1e-12)
    at = [h for h in hopf.hopf_points(p) if h.V == U[-1][1]]
    assert len(at) == 2 and abs(at[0].omega - at[1].omega) > 0.1
    lam = stability.eigenvalues(p, V)
    for h in at:
        assert np.min(np.abs(lam - 1j * h.omega)) <= 1e-9 * np.abs(lam).max() and h.dRe_dV < 0
        below, above = _crossing(p, h, 1e-3)  # both pairs leave the right half plane across the cluster
        assert below.real > 0 > above.real


def test_a_refusal_names_parameters_of_the_linearisation_not_k_nl():
    """k_nl (and the tyre's curvature factors) do not enter the Jacobian at x = 0, so a refusal for
    unresolved eigenvalues must not blame them, however far from Table 1 they are."""
    with pytest.raises(ValueError, match=r"double precision resolves \(k_a = 1e\+12\)") as err:
        hopf.hopf_points(TUNED.replace(k_a=1e12, k_nl=1e9, Et=1e9))
    assert "k_nl" not in str(err.value) and "Et" not in str(err.value)


def _undamped(rng: np.random.Generator) -> Params:
    log = lambda lo, hi: float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
    c_a = 0.0 if rng.random() < 0.5 else log(1e-9, 1e-5)
    return Params(I_z=log(0.05, 5.0), m=log(0.1, 10.0), c_psi=log(1e-4, 1.0), k_psi=log(1e-2, 1e3),
                  sigma0=log(0.05, 5.0), e=log(0.01, 3.0), a=log(0.01, 1.0),
                  absorber=Absorber(k_a=log(1e-3, 10.0), c_a=c_a, I_a=log(1e-3, 1.0), k_nl=rng.uniform(-1, 1)))


def test_hopf_points_of_random_undamped_absorbers_account_for_a_dense_eigenvalue_scan():
    """80 sets with c_a = 0 or c_a in [1e-9, 1e-5] (issue 22: 65 % of the c_a = 0 sets were refused).
    None is refused, and the number of eigenvalues in the right half plane along a dense scan in V
    (an independent method) is the count at the first scan point plus two for each Hopf point passed
    with dRe_dV > 0, minus two for each with dRe_dV < 0; scan points where an eigenvalue is within
    1e-9 of the spectral radius from the axis, or within 1e-6 of a Hopf point, are not judged."""
    rng = np.random.default_rng(22)
    V_scan = np.geomspace(1e-3, 1e4, 1500)
    judged = 0
    for _ in range(80):
        p = _undamped(rng)
        assert not np.isfinite(stability.real_roots(stability.boundary_polynomials(p)[0])).any()  # no real crossing
        points = hopf.hopf_points(p)
        lam = stability.eigenvalues(p, V_scan)
        clear = np.all(np.abs(lam.real) > 1e-9 * np.abs(lam).max(axis=-1, keepdims=True), axis=-1)
        for h in points:
            clear &= np.abs(np.log(V_scan / h.V)) > 1e-6
        count = np.sum(lam.real > 0, axis=-1)
        first = int(np.argmax(clear))
        passed = np.array([sum(2 * np.sign(h.dRe_dV) for h in points if V_scan[first] < h.V < v) for v in V_scan])
        np.testing.assert_array_equal(count[clear], (count[first] + passed)[clear], err_msg=repr(p))
        judged += int(clear.sum())
    assert judged > 0.5 * 80 * V_scan.size  # the scan judges most of its points


def test_a_hopf_point_beside_a_near_zero_eigenvalue_is_refused_only_when_it_has_too_few_digits():
    """No steering stiffness or damping and a nearly undamped absorber: a Hopf point at V ~ 1e-12 next
    to a real eigenvalue of order V, which double precision resolves to about 1e-17 absolute. With
    c_a = 5.6e-9 it keeps five digits (the point is found, and its frequency is the eigenvalue's);
    with c_a = 1e-12 fewer than three (SPECTRUM_RTOL), and the refusal says why."""
    free = dict(I_z=1.0, m=1.0, c_psi=0.0, k_psi=0.0, sigma0=1.0, e=np.exp(-3.0), a=0.0)
    p = Params(**free, absorber=Absorber(k_a=1.0, c_a=np.exp(-19.0), I_a=1.0, k_nl=0.0))
    first = hopf.hopf_points(p)[0]
    assert first.V == pytest.approx(5.8247517e-13, rel=1e-6)
    assert np.min(np.abs(stability.eigenvalues(p, first.V) - 1j * first.omega)) <= 1e-12
    with pytest.raises(ValueError, match=r"resolves \(c_a = 1e-12\).*of the spectral radius\) has .* relative "
                                         r"residual .*more than 0.001\): its time scales are too far apart"):
        hopf.hopf_points(p.replace(c_a=1e-12))


@pytest.mark.parametrize("l1, kind", [(-1e-12, "SUPERCRITICAL"), (3.0, "SUBCRITICAL"), (0.0, "DEGENERATE"),
                                      (-0.0, "DEGENERATE")])
def test_criticality_follows_the_sign_of_l1_and_prints_its_word(l1, kind):
    c = hopf.HopfCriticality.of(l1)
    assert c is hopf.HopfCriticality[kind] and c.value == kind.lower()
