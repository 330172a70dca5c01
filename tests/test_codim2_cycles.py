"""Two-parameter curves of period doublings and of Neimark-Sacker points, on systems whose Floquet
multipliers are closed forms.

The unit-circle cycle ``(u, v) = (cos omega t, sin omega t)`` of ``u' = u - omega v - u r^2``,
``v' = omega u + v - v r^2`` (``omega = 1 + b``, period ``T = 2 pi / omega``) drives a linear system
in ``y`` that does not act back:

* period doubling: ``y' = [beta_bar I + delta [[u, v], [v, -u]] + omega/2 [[0, -1], [1, 0]]] y`` is
  ``z' = diag(beta_1, beta_2) z`` in the frame rotating by half the cycle's phase,
  ``y = R(omega t / 2) z`` (``beta_bar``, ``delta`` the mean and half difference of ``beta_1, beta_2``),
  so after one period ``y(T) = R(pi) exp(B T) y(0)``: the multipliers ``-exp(beta_i T)``. With
  ``beta_1 = a + b^2 - 1`` the period doublings lie on the parabola ``a = 1 - b^2``;
* torus: ``y' = [[beta, -gamma], [gamma, beta]] y`` has the multipliers ``exp((beta +- i gamma) T)``,
  a Neimark-Sacker point at ``beta = a + b^2 - 1 = 0``, the same parabola.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from shimmylib.engines.continuation import (Collocation, FoldCurveProblem, NSCurveProblem, PDCurveProblem,
                                            PeriodicOrbitProblem, PointKind, Settings, StopReason,
                                            TorusCurveProblem, continuation, continue_orbits, start_from_samples)
from shimmylib.engines.continuation.corrector import TIGHT_TOL, TOL
from shimmylib.engines.system import from_sympy

u, v, y1, y2, a, b = sp.symbols("u v y1 y2 a b")
OMEGA = 1 + b
BETA_2, GAMMA = -1, sp.Rational(3, 10)


def _oscillator():
    r2 = u**2 + v**2
    return [u - OMEGA * v - u * r2, OMEGA * u + v - v * r2]


def _pd_system():
    beta_1 = a + b**2 - 1
    mean, half = (beta_1 + BETA_2) / 2, (beta_1 - BETA_2) / 2
    return from_sympy([u, v, y1, y2], [a, b], _oscillator() + [
        (mean + half * u) * y1 + (half * v - OMEGA / 2) * y2,
        (half * v + OMEGA / 2) * y1 + (mean - half * u) * y2], name="pd_rotating_frame")


def _torus_system():
    beta = a + b**2 - 1
    return from_sympy([u, v, y1, y2], [a, b], _oscillator() + [beta * y1 - GAMMA * y2, GAMMA * y1 + beta * y2],
                      name="torus_driven_focus")


def _branch(system, kind):
    """The cycle branch in a at b = 0 from a = 0.5 up to a = 1.5, with its one located point of ``kind``."""
    coll = Collocation(system, [0.5, 0.0], ["a"], ntst=20, ncol=4)
    problem = PeriodicOrbitProblem(coll)
    tau = np.linspace(0, 1, 65)
    samples = np.stack([np.cos(2 * np.pi * tau), np.sin(2 * np.pi * tau), 0 * tau, 0 * tau])
    u0, d = start_from_samples(problem, tau, samples, 2 * np.pi, coll.par, None)
    branch = continue_orbits(problem, u0, d, Settings(ds=0.1, ds_max=0.2, bounds=(0.0, 1.5)))
    found = [s for s in branch.special if s.kind == kind]
    assert branch.status is StopReason.BOUNDS and len(found) == 1 and found[0].located
    assert found[0]["a"] == pytest.approx(1.0, abs=1e-9)
    return problem, found[0]


def _check_parabola(locus):
    a_, b_ = locus["a"], locus["b"]
    assert np.allclose(a_, 1 - b_**2, atol=1e-9)
    assert np.allclose([o.period for o in locus.records], 2 * np.pi / (1 + b_), atol=1e-9)
    return b_


@pytest.mark.parametrize("tol, off", [(TOL, 20 * TOL), (TIGHT_TOL, 1e-8)])
def test_period_doubling_curve_is_the_parabola_of_the_closed_form(tol, off):
    """From the PD point of the branch in a (a = 1, b = 0), the PD curve in (a, b) is a = 1 - b^2 with
    T = 2 pi / (1 + b), to 1e-9, both ways; one multiplier is -1 along it, to ``off``: the
    multipliers are read off the last Newton matrix, one update (below the tolerance ``tol``)
    before the point, and move with it (up to about 5 times the tolerance here)."""
    system = _pd_system()
    problem, pd = _branch(system, PointKind.PD)
    settings = Settings(ds=0.05, ds_max=0.1, bounds=(-0.3, 0.4), max_steps=60, tol=tol)
    reached = []
    for sign in (1, -1):
        curve, z0, t0 = PDCurveProblem.from_point(problem, pd, "b")
        locus = continuation(curve, z0, sign * t0, settings)
        assert locus.status is StopReason.BOUNDS
        b_ = _check_parabola(locus)
        reached.append(b_[-1])
        assert all(np.min(np.abs(o.multipliers + 1)) < off for o in locus.records)
        assert locus.special == []  # no turn in b, no spurious branch point
    assert reached[0] > 0.4 and reached[1] < -0.3


def test_a_curve_starts_on_the_mesh_of_its_point_after_the_branch_moved_its_mesh():
    """The branch's problem on another mesh after the PD point was located (as a branch that adapts its
    mesh moves on): from_point without ``mesh`` starts on the point's own mesh and the PD curve is
    still the parabola a = 1 - b^2; the branch's problem keeps its mesh."""
    system = _pd_system()
    problem, pd = _branch(system, PointKind.PD)
    moved = np.linspace(0.0, 1.0, problem.coll.ntst + 1) ** 1.5
    problem.coll.set_mesh(moved)
    curve, z0, t0 = PDCurveProblem.from_point(problem, pd, "b")
    assert np.array_equal(curve.coll.mesh, pd.mesh) and np.array_equal(problem.coll.mesh, moved)
    locus = continuation(curve, z0, t0, Settings(ds=0.05, ds_max=0.1, bounds=(-0.3, 0.3), max_steps=20))
    assert locus.status is StopReason.BOUNDS
    _check_parabola(locus)


def test_period_doubling_test_function_gradient_is_exact():
    """g_z of the bordered antiperiodic system against central differences of g (the borders fixed)."""
    problem, pd = _branch(_pd_system(), PointKind.PD)
    curve, z0, _ = PDCurveProblem.from_point(problem, pd, "b")
    z = z0.copy()
    z[curve.coordinates["a"]] += 0.01  # off the curve: g != 0
    z[: curve.coll.period_index] += 1e-3 * np.sin(np.arange(curve.coll.period_index))
    grad = curve.gradient(z)
    rng = np.random.default_rng(1)
    for _ in range(3):
        d = rng.standard_normal(z.size)
        h = 1e-6
        g = [curve._bordered(z + s * h * d)[2] for s in (1, -1)]
        assert grad @ d == pytest.approx((g[0] - g[1]) / (2 * h), rel=1e-6, abs=1e-9)


def test_torus_curve_is_the_parabola_of_the_closed_form():
    """From the NS point of the branch in a, the NS curve in (a, b), named by "b", is a = 1 - b^2 with
    the multipliers exp((a + b^2 - 1 +- i gamma) T) of modulus 1 and argument gamma T."""
    problem, ns = _branch(_torus_system(), PointKind.NS)
    curve, u0, t0 = NSCurveProblem.from_point(problem, ns, "b")
    locus = continuation(curve, u0, t0, Settings(ds=0.05, ds_max=0.1, bounds=(-0.3, 0.3), max_steps=40))
    assert locus.status is StopReason.BOUNDS and locus["b"][-1] > 0.3
    a_, b_ = locus["a"], locus["b"]
    assert np.allclose(a_, 1 - b_**2, atol=1e-8)
    T = 2 * np.pi / (1 + b_)
    assert np.allclose([o.period for o in locus.records], T, atol=1e-9)
    for o, Tk in zip(locus.records, T):
        m = o.multipliers[np.argmin(np.abs(o.multipliers - np.exp(0.3j * Tk)))]
        assert abs(m - np.exp(0.3j * Tk)) < 1e-8


def test_a_curve_start_refuses_a_point_of_another_kind_and_an_unknown_parameter():
    problem, pd = _branch(_pd_system(), PointKind.PD)
    with pytest.raises(ValueError, match="point"):
        NSCurveProblem.from_point(problem, pd, "b")
    with pytest.raises(ValueError, match="nu: 'c' is not a parameter"):
        PDCurveProblem.from_point(problem, pd, "c")
    with pytest.raises(ValueError, match="nu"):
        PDCurveProblem.from_point(problem, pd, "a")


def test_torus_curve_by_the_minimally_augmented_system_is_the_parabola():
    """TorusCurveProblem from the same NS point: a = 1 - b^2, T = 2 pi / (1 + b) and
    kappa = cos(gamma T) along the curve, both ways, with the 1:4 and 1:3 resonances where gamma T is
    pi / 2 and 2 pi / 3."""
    problem, ns = _branch(_torus_system(), PointKind.NS)
    settings = Settings(ds=0.05, ds_max=0.1, bounds=(-0.2, 0.3), max_steps=40)
    for sign, end in ((1, 0.3), (-1, -0.2)):
        curve, z0, t0 = TorusCurveProblem.from_point(problem, ns, "b")
        locus = continuation(curve, z0, sign * t0, settings)
        assert locus.status is StopReason.BOUNDS and sign * (locus["b"][-1] - end) > 0
        b_ = _check_parabola(locus)
        assert np.allclose(locus.observed("kappa"), np.cos(0.3 * 2 * np.pi / (1 + b_)), atol=1e-9)
        # the strong resonances gamma T = 2 pi / k: b = 0.6 / 0.5 - 1 = 0.2 (1:4) and 0.6 / (2/3) - 1 = -0.1 (1:3)
        resonances = [(s.kind, s["b"]) for s in locus.special if s.kind != PointKind.TURN]
        assert len(resonances) == 1 and resonances[0][0] == (PointKind.R4 if sign > 0 else PointKind.R3)
        assert resonances[0][1] == pytest.approx(0.2 if sign > 0 else -0.1, abs=1e-9)


def test_torus_defining_entries_gradients_are_exact():
    """The gradients of the two defining entries of G against central differences (borders fixed)."""
    problem, ns = _branch(_torus_system(), PointKind.NS)
    curve, z0, _ = TorusCurveProblem.from_point(problem, ns, "b")
    z = z0.copy()
    z[curve.coordinates["a"]] += 0.01
    z[-1] += 0.01  # kappa
    z[: curve.coll.period_index] += 1e-3 * np.sin(np.arange(curve.coll.period_index))
    V, W, _ = curve._bordered(z)
    d = np.random.default_rng(2).standard_normal(z.size)
    h = 1e-6
    G = [curve._bordered(z + s * h * d)[2] for s in (1, -1)]
    for i, j in curve.entries:
        assert curve._entry_gradient(z, V, W, i, j) @ d == pytest.approx((G[0][i, j] - G[1][i, j]) / (2 * h),
                                                                          rel=1e-6, abs=1e-9)


def test_curve_problems_refuse_a_collocation_with_one_free_parameter_and_bad_borders():
    system = _pd_system()
    one = Collocation(system, [1.0, 0.0], ["a"], ntst=4)
    for cls in (PDCurveProblem, TorusCurveProblem):
        with pytest.raises(ValueError, match="coll"):
            cls(one)
    u = one.join(np.zeros((one.n_nodes, 4)), 2 * np.pi, one.par)
    eye = np.eye(4)
    with pytest.raises(ValueError, match="columns"):
        one.floquet_factor(u, (eye, eye), np.zeros((3, 1)), np.zeros((1, 4 * one.n_nodes + 1)))
    with pytest.raises(ValueError, match="boundary"):
        one.floquet_factor(u, (np.eye(3), np.eye(3)), np.zeros((4 * one.n_nodes, 1)),
                           np.zeros((1, 4 * one.n_nodes + 1)))


def test_torus_curve_of_the_paper_wheel_crosses_the_upper_hopf_velocity_where_the_book_ns_locus_does():
    """The wheel with a soft absorber (k_nl = -0.1): from the first NS point of the cycles of the lowest
    Hopf point, TorusCurveProblem in (V, k_nl) meets V = V_H at the two k_nl that the book's NS locus
    (analyses.limit_cycles.ns_curve: |m|^2 - 1 with finite differences) gives there, to 1e-9."""
    from shimmylib.analyses import hopf, stability
    from shimmylib.analyses import limit_cycles as lc
    from shimmylib.engines.continuation import correct, floquet
    from shimmylib.models.paper import paper_params

    p = paper_params(k_nl=-0.1)
    point = lc.cycles_from_hopf(p, hopf.hopf_points(p)[0], V_range=(0.05, 40.0), quality="test").points("NS")[0]
    V_H = stability.unstable_intervals(p)[0][1]
    book = sorted(c.k_nl for c in lc.crossings(lc.ns_curve(p, point, (-0.12, 0.0), +1, "test"), V_H))
    coll = point.orbit.collocation(p, free=("V", "k_nl"))
    X, T, _ = coll.split(np.append(point.orbit.u, p.absorber.k_nl))
    m = floquet.nontrivial(point.multipliers)
    pair = m[m.imag > 0]
    z0 = np.append(coll.join(X, T, coll.par), pair[np.argmin(np.abs(np.abs(pair) - 1))].real)
    curve = TorusCurveProblem(coll)
    curve.initialise(z0)
    t0 = np.zeros_like(z0)
    t0[coll.coordinates["k_nl"]] = 1.0
    locus = continuation(curve, z0, t0, Settings(ds=0.05, ds_max=0.5, max_steps=200, bounds=(-0.12, 0.0)))
    assert locus.status is StopReason.BOUNDS
    iV = coll.coordinates["V"]
    d = locus["V"] - V_H
    found = []
    for i in np.flatnonzero(d[:-1] * d[1:] < 0):
        w = d[i] / (d[i] - d[i + 1])
        guess = (1 - w) * locus.points[i] + w * locus.points[i + 1]
        guess[iV] = V_H
        fixed_V = np.zeros_like(guess)
        fixed_V[iV] = 1.0
        coll.set_reference(guess[:-1])
        u, _, why = correct(curve, guess, fixed_V, Settings(max_iter=20))
        assert u is not None, why
        found.append(u[coll.coordinates["k_nl"]])
    assert sorted(found) == pytest.approx(book, abs=1e-9)


def test_fold_of_cycles_curve_from_a_point_ends_at_the_bautin_point():
    """r' = r (mu + nu r^2 - r^4), theta' = 1: folds of cycles on mu = -nu^2 / 4 (r^2 = nu / 2). From the
    LPC point of the branch in mu at nu = 1, the curve named by "nu" follows that parabola towards
    nu = 0 and ends (BAUTIN) where the cycle shrinks below min_amplitude, at the Bautin point."""
    x, y, mu, nu = sp.symbols("x y mu nu")
    r2 = x**2 + y**2
    g = mu + nu * r2 - r2**2
    system = from_sympy([x, y], [mu, nu], [g * x - y, g * y + x], name="bautin_two_parameter")
    coll = Collocation(system, [0.0, 1.0], ["mu"], ntst=20, ncol=4)
    problem = PeriodicOrbitProblem(coll)
    tau = np.linspace(0, 1, 65)
    circle = np.stack([np.cos(2 * np.pi * tau), np.sin(2 * np.pi * tau)])
    u0, d = start_from_samples(problem, tau, 0.05 * circle, 2 * np.pi, coll.par, np.zeros(2))
    branch = continue_orbits(problem, u0, d, Settings(ds=0.02, ds_max=0.1, bounds=(-1.0, 0.5)))
    lpc = next(s for s in branch.special if s.kind == PointKind.LPC)
    curve, z0, t0 = FoldCurveProblem.from_point(problem, lpc, "nu", min_amplitude=0.05)
    locus = continuation(curve, z0, -t0, Settings(ds=0.05, ds_max=0.3, bounds=(-1.0, 2.0)))
    assert locus.status is StopReason.BAUTIN
    mu_, nu_ = locus["mu"], locus["nu"]
    assert np.allclose(mu_, -nu_**2 / 4, atol=1e-9) and 0 < nu_[-1] < 2 * 0.05**2
    assert np.allclose([o.amplitude ** 2 for o in locus.records], nu_ / 2, atol=1e-9)
