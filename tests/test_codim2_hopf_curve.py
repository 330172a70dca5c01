"""Codimension-two points on Hopf curves of equilibria, on systems whose answers are closed forms.

Each system has the Hopf curve ``mu = nu^2`` (a rotation block ``(mu - nu^2) +- i``) and one more
ingredient whose zero is known exactly: a cubic coefficient affine in ``nu`` (a Bautin point), a real
eigenvalue ``mu - 1/4`` (zero-Hopf), a second rotation block ``(mu - 1/4) +- i sqrt(2)`` (double
Hopf); the Takens-Bogdanov normal form gives the Bogdanov-Takens point.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from shimmylib.engines.continuation import HopfCurve, PointKind, Settings, StopReason, continuation
from shimmylib.engines.system import from_sympy

x, y, w, x2, y2, mu, nu = sp.symbols("x y w x2 y2 mu nu")
SETTINGS = Settings(ds=0.05, ds_max=0.1, bounds=(-1.0, 0.8), max_steps=200)


def _curve(system):
    """The Hopf curve from the Hopf point at the origin, (mu, nu) = (0, 0), towards nu > 0."""
    curve = HopfCurve(system, [0.0, 0.0], ("mu", "nu"))
    z0, t0 = curve.start(np.zeros(system.n))
    return curve, continuation(curve, z0, t0, SETTINGS)


def _only(locus, kind):
    points = [s for s in locus.special if s.kind == kind]
    assert len(points) == 1 and points[0].located, [(s.kind, s["mu"], s["nu"]) for s in locus.special]
    return points[0]


def test_bautin_point_where_the_cubic_coefficient_vanishes():
    """z' = ((mu - nu^2) + i) z + (nu - 0.3) z |z|^2 - z |z|^4: l1 = 2 (nu - 0.3) exactly (omega = 1, the
    normalisation <q, q> = 1), so the Bautin point is (mu, nu) = (0.09, 0.3)."""
    r2, g = x**2 + y**2, mu - nu**2
    c = (nu - sp.Rational(3, 10)) * r2 - r2**2
    system = from_sympy([x, y], [mu, nu], [g * x - y + c * x, x + g * y + c * y], name="bautin_affine_l1")
    curve, locus = _curve(system)
    assert locus.status is StopReason.BOUNDS
    nus = locus["nu"]
    assert np.allclose([o.l1 for o in locus.records], 2 * (nus - 0.3), atol=1e-10)
    gh = _only(locus, PointKind.GH)
    assert [gh["mu"], gh["nu"]] == pytest.approx([0.09, 0.3], abs=1e-10)
    assert abs(gh.record.l1) < 1e-10 and gh.record.omega == pytest.approx(1.0, abs=1e-10)
    assert not [s for s in locus.special if s.kind in (PointKind.ZH, PointKind.HH, PointKind.BT)]


def test_zero_hopf_point_where_the_real_eigenvalue_crosses_zero():
    """Eigenvalues (mu - nu^2) +- i and mu - 1/4 (block triangular): ZH at (1/4, 1/2). The quadratic
    coupling gives l1 a pole there, whose sign change is not a Bautin point."""
    g = mu - nu**2
    system = from_sympy([x, y, w], [mu, nu], [g * x - y + x * w, x + g * y, (mu - sp.Rational(1, 4)) * w + x**2],
                        name="zero_hopf_triangular")
    _, locus = _curve(system)
    zh = _only(locus, PointKind.ZH)
    assert [zh["mu"], zh["nu"]] == pytest.approx([0.25, 0.5], abs=1e-10)
    assert abs(zh.record.lambda_0) < 1e-10
    assert not [s for s in locus.special if s.kind == PointKind.GH]


def _double_hopf():
    g, h = mu - nu**2, mu - sp.Rational(1, 4)
    s2 = sp.sqrt(2)
    return from_sympy([x, y, x2, y2], [mu, nu],
                      [g * x - y + x2**2, x + g * y, h * x2 - s2 * y2 + x * y, s2 * x2 + h * y2], name="double_hopf")


def test_double_hopf_point_and_switching_onto_the_other_hopf_curve():
    """Pairs (mu - nu^2) +- i and (mu - 1/4) +- i sqrt(2): HH at (1/4, 1/2) with omega_2 = sqrt(2); the
    other Hopf curve, started there with omega = omega_2, is mu = 1/4 with kappa = 2 and meets the first
    again at nu = -1/2."""
    system = _double_hopf()
    curve, locus = _curve(system)
    hh = _only(locus, PointKind.HH)
    assert [hh["mu"], hh["nu"]] == pytest.approx([0.25, 0.5], abs=1e-10)
    assert hh.record.omega_2 == pytest.approx(np.sqrt(2), abs=1e-9)
    other = HopfCurve(system, curve.split(hh.u)[2], ("mu", "nu"))
    z0, t0 = other.start(curve.split(hh.u)[0], omega=hh.record.omega_2)
    second = continuation(other, z0, -t0, SETTINGS)
    assert second.status is StopReason.BOUNDS and second["nu"][-1] < -0.9
    assert np.allclose(second["mu"], 0.25, atol=1e-10)
    assert np.allclose([o.kappa for o in second.records], 2.0, atol=1e-10)
    crossings = [s for s in second.special if s.kind == PointKind.HH and s["nu"] < 0]
    assert len(crossings) == 1 and crossings[0]["nu"] == pytest.approx(-0.5, abs=1e-10)
    assert crossings[0].record.omega_2 == pytest.approx(1.0, abs=1e-9)


def test_bogdanov_takens_point_of_the_takens_bogdanov_normal_form():
    """x' = y, y' = b1 + b2 x + x^2 - x y: the Hopf curve b1 = 0, b2 < 0 (omega^2 = -b2) reaches the BT
    point at the origin, located there with omega -> 0; no other codimension-two point on the way."""
    b1, b2 = sp.symbols("b1 b2")
    system = from_sympy([x, y], [b1, b2], [y, b1 + b2 * x + x**2 - x * y], name="takens_bogdanov")
    curve = HopfCurve(system, [0.0, -1.0], ("b1", "b2"))
    z0, t0 = curve.start([0.0, 0.0])
    locus = continuation(curve, z0, t0, Settings(ds=0.05, ds_max=0.2, bounds=(-2.0, 1.0)))
    assert locus.status is StopReason.BOGDANOV_TAKENS
    bt = _only(locus, PointKind.BT)
    assert np.allclose([bt["b1"], bt["b2"]], 0.0, atol=1e-10) and abs(bt.record.kappa) < 1e-10
    assert [s.kind for s in locus.special] == [PointKind.BT]


def test_bautin_point_on_the_hopf_curve_of_auto_demo_ab():
    """AUTO's ab demo (A -> B reactor, p3 = 3): the Hopf curve from the Hopf point of the p1 branch at
    p2 = 14, continued towards smaller p2, has one generalised Hopf point; it is the solution of the
    three defining equations solved directly (normal_form.locate_bautin, Powell's method from a point
    of the curve two steps before it)."""
    from shimmylib.compendium import auto_demos as demo
    from shimmylib.engines.continuation import equilibrium_branch
    from shimmylib.engines.normal_form import BautinStatus, locate_bautin

    system = demo.ab()
    problem, branch = equilibrium_branch(system, [0.0, 0.0], [0.0, 14.0, 3.0], "p1", (-0.01, 0.25))
    hb = next(s for s in branch.special if s.kind == PointKind.HOPF)
    x0, par = problem.split(hb.u)
    curve = HopfCurve(system, par, ("p1", "p2"))
    z0, t0 = curve.start(x0)
    locus = continuation(curve, z0, -t0, Settings(ds=0.01, ds_max=0.2, max_steps=40))  # p2 from 14 down to 11
    gh = _only(locus, PointKind.GH)
    near = locus.points[gh.index - 1]
    xs, _, p_near = curve.split(near)
    direct = locate_bautin(system, xs, p_near, ("p1", "p2"))
    assert direct.status is BautinStatus.LOCATED
    assert [gh["p1"], gh["p2"]] == pytest.approx([direct["p1"], direct["p2"]], rel=1e-9)
    assert curve.split(gh.u)[0] == pytest.approx(direct.x, abs=1e-9)
    assert gh.record.omega == pytest.approx(direct.omega, rel=1e-9)


def test_bautin_points_of_the_paper_wheel_on_its_hopf_curve_in_the_trail_plane():
    """The tuned wheel at the paper's k_nl threshold (FIG7_K_NL[2]): the Hopf curve in (V, e) from the
    lowest Hopf point, both ways within 0.2 < e < 1.2, meets two Bautin points, those that
    analyses.hopf.bautin_points finds by sampling e and solving l1 = 0 on the Hopf boundary."""
    from shimmylib.analyses import hopf
    from shimmylib.analyses.limit_cycles import engine_parameters
    from shimmylib.models.paper import FIG7_K_NL, paper_params

    p = paper_params(k_nl=FIG7_K_NL[2])
    reference = [(b.V, b.value) for b in hopf.bautin_points(p, np.linspace(0.2, 1.2, 120))]
    lowest = min(hopf.hopf_points(p), key=lambda h: h.V)
    system, par = engine_parameters(p, lowest.V)
    curve = HopfCurve(system, par, ("V", "e"))
    z0, t0 = curve.start(np.zeros(system.n))
    found = []
    for sign in (1, -1):
        locus = continuation(curve, z0, sign * t0, Settings(ds=0.02, ds_max=0.05, bounds=(0.2, 1.2), max_steps=400))
        assert locus.status is StopReason.BOUNDS
        found.append(_only(locus, PointKind.GH))
    for gh in found:
        V, e = gh["V"], gh["e"]
        assert min(abs(V - r[0]) + abs(e - r[1]) for r in reference) < 1e-8
        assert abs(gh.record.l1) < 1e-12


def test_a_hopf_curve_start_refuses_a_frequency_that_is_not_positive():
    system = _double_hopf()
    curve = HopfCurve(system, [0.25, 0.5], ("mu", "nu"))
    for omega in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="omega"):
            curve.start(np.zeros(4), omega=omega)
