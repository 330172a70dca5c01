"""Parameters and states by name in every engine call, and results read by the same names.

Small systems with closed-form answers: the fold x' = a - x^2 (x = +-sqrt(a)), the cusp normal form
x' = a + b x - x^3 (folds on 27 a^2 = 4 b^3), the Hopf normal form in (u, v) with a parameter it
does not use, and the Bautin normal form of :mod:`tests.test_normal_form`'s kind.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp

from shimmylib.engines import normal_form as nf
from shimmylib.engines.continuation import (Collocation, EquilibriumProblem, FoldCurve, HopfCurve, NSCurveProblem,
                                            PeriodicOrbitProblem, PointKind, Settings, StopReason, SwitchStatus,
                                            UserEvent, VectorField, continuation, cycles_from_hopf, equilibrium_branch,
                                            switch_direction)
from shimmylib.engines.system import from_sympy

x, u, v, a, b, mu, eps = sp.symbols("x u v a b mu eps")
FOLD = from_sympy([x], [eps, a], [a - x**2], name="fold_second_parameter")
CUSP = from_sympy([x], [a, b], [a + b * x - x**3], name="cusp_named")
HOPF = from_sympy([u, v], [eps, mu], [mu * u - v - u * (u**2 + v**2), u + mu * v - v * (u**2 + v**2)],
                  name="hopf_second_parameter")


def test_an_equilibrium_branch_in_a_named_parameter_is_read_by_that_name():
    """The parameter is the second one (``a``): the branch x = sqrt(a) read as ``branch["a"]``, the
    fold at a = 0 as ``point["a"]``, whatever its position in ``par``."""
    problem, branch = equilibrium_branch(FOLD, [1.0], [7.0, 1.0], "a", (-0.5, 2.0), ds=0.1, ds_max=0.2,
                                         direction=-1.0)
    assert problem.parameter == "a" and problem.coordinates == {"a": 1} and branch.parameter == "a"
    states = np.array([problem.split(p)[0][0] for p in branch.points])
    assert np.allclose(states**2, branch["a"], atol=1e-12)
    lp = [s for s in branch.special if s.kind == PointKind.LP]
    assert len(lp) == 1 and abs(lp[0]["a"]) < 1e-10
    assert all(problem.split(p)[1][0] == 7.0 for p in branch.points)  # eps is held
    with pytest.raises(ValueError, match="'eps' is not a free parameter"):
        branch["eps"]
    with pytest.raises(ValueError, match="'x' is not a free parameter"):
        lp[0]["x"]


@pytest.mark.parametrize("free, error, match", [
    (1, TypeError, "free must be a parameter name"), ("c", ValueError, "free: 'c' is not a parameter"),
    (None, TypeError, "free must be a parameter name")])
def test_a_position_or_an_unknown_name_is_refused_naming_the_argument(free, error, match):
    with pytest.raises(error, match=match):
        EquilibriumProblem(FOLD, [0.0, 1.0], free)
    with pytest.raises(error, match=match):
        equilibrium_branch(FOLD, [1.0], [0.0, 1.0], free, (-1.0, 1.0))
    with pytest.raises(error, match=match):
        Collocation(HOPF, [0.0, 0.1], ["mu", free], ntst=4)


def test_two_parameter_curves_refuse_positions_and_repeated_names():
    for bad in ((0, 1), ("a", "a"), "ab", ("a",)):
        with pytest.raises((TypeError, ValueError), match="free"):
            FoldCurve(CUSP, [0.0, 1.0], bad)
        with pytest.raises((TypeError, ValueError), match="free"):
            HopfCurve(HOPF, [0.0, 0.0], bad)
    with pytest.raises(ValueError, match="free"):
        Collocation(HOPF, [0.0, 0.1], ["mu", "mu"], ntst=4)
    with pytest.raises(ValueError, match="free"):
        Collocation(HOPF, [0.0, 0.1], "mu", ntst=4)


@pytest.mark.parametrize("free", [("a", "b"), ("b", "a")])
def test_a_fold_curve_is_bounded_in_and_read_by_the_second_name(free):
    """Folds of the cusp normal form, 27 a^2 = 4 b^3: the bounds apply to ``free[1]`` (the curve's
    ``parameter``), whose value leaves them at the last point only, and the curve is read by name in
    either order of ``free``."""
    first, second = free
    curve = FoldCurve(CUSP, [2 / np.sqrt(27), 1.0], free)  # the fold at x = -1/sqrt(3), (a, b) = (2/sqrt(27), 1)
    z0, t0 = curve.start([-1 / np.sqrt(3)])
    bounds = (0.2, 0.5) if second == "a" else (0.5, 1.3)
    locus = continuation(curve, z0, t0, Settings(ds=0.02, ds_max=0.05, bounds=bounds, max_steps=200))
    assert locus.status is StopReason.BOUNDS and curve.parameter == locus.parameter == second
    bounded = locus[second]
    assert np.all((bounded[:-1] >= bounds[0]) & (bounded[:-1] <= bounds[1]))
    assert not bounds[0] <= bounded[-1] <= bounds[1]
    assert np.allclose(27 * locus["a"] ** 2, 4 * locus["b"] ** 3, atol=1e-10)
    assert curve.coordinates == {first: curve.size - 2, second: curve.size - 1}


def test_a_user_event_at_a_named_free_parameter_that_is_not_the_bounded_one():
    """On the fold curve bounded in b, followed towards smaller b, a user point where a = 0.3: there
    b = (27 * 0.09 / 4)^(1/3)."""
    curve = FoldCurve(CUSP, [2 / np.sqrt(27), 1.0], ("a", "b"))
    z0, t0 = curve.start([-1 / np.sqrt(3)])
    at = UserEvent("a=0.3", "a", 0.3)
    locus = continuation(curve, z0, -t0, Settings(ds=0.02, ds_max=0.05, bounds=(0.5, 1.5), events=(at,)))
    marks = [s for s in locus.special if s.kind == PointKind.USER]
    assert len(marks) == 1 and marks[0].located and marks[0]["a"] == pytest.approx(0.3, abs=1e-12)
    assert marks[0]["b"] == pytest.approx((27 * 0.09 / 4) ** (1 / 3), abs=1e-10)
    with pytest.raises(ValueError, match="quantity: 'c' is neither a free parameter"):
        continuation(curve, z0, t0, Settings(max_steps=2, events=(UserEvent("c", "c", 0.0),)))


def test_cycles_report_the_amplitude_of_a_named_state_and_refuse_a_position():
    """Hopf normal form in mu (the second parameter): cycles u^2 + v^2 = mu, the amplitude of ``v``
    is sqrt(mu), ``branch["mu"]`` and ``branch.observed("period")`` (2 pi) read the branch."""
    problem, eq = equilibrium_branch(HOPF, [0.0, 0.0], [3.0, -0.2], "mu", (-0.5, 0.5))
    hopf = next(s for s in eq.special if s.kind == PointKind.HOPF)
    assert abs(hopf["mu"]) < 1e-10
    orbits, cycles = cycles_from_hopf(HOPF, problem, hopf, (-0.5, 0.3), ntst=20, max_steps=20, component="v")
    assert orbits.parameter == cycles.parameter == "mu" and cycles.ok
    amplitude = cycles.observed("amplitude")
    assert amplitude.size > 5 and np.allclose(amplitude**2, cycles["mu"], rtol=1e-8, atol=1e-12)
    assert np.allclose(cycles.observed("period"), 2 * np.pi, atol=1e-9)
    assert orbits.coll.maximum(cycles.points[-1], "u") == pytest.approx(np.sqrt(cycles["mu"][-1]), rel=1e-8)
    with pytest.raises(ValueError, match="name: 'kappa' is not a field of this branch's records"):
        cycles.observed("kappa")
    with pytest.raises(TypeError, match="component must be a state name"):
        PeriodicOrbitProblem(orbits.coll, component=1)
    with pytest.raises(ValueError, match="component: 'w' is not a state"):
        orbits.coll.maximum(cycles.points[-1], "w")
    with pytest.raises(TypeError, match="nu must be a parameter name"):
        NSCurveProblem(Collocation(HOPF, [3.0, 0.1], ["mu"], ntst=4), cycles.points[0], 0)
    with pytest.raises(ValueError, match="nu must differ"):
        NSCurveProblem(Collocation(HOPF, [3.0, 0.1], ["mu"], ntst=4), cycles.points[0], "mu")


def test_a_hand_written_field_names_its_parameters_and_states():
    field = VectorField(1, lambda x_, p: p[0] - x_**2, lambda x_, p: -2 * x_[None],
                        lambda x_, p, name: np.ones_like(x_),
                        params=("a",), states=("x",))
    assert EquilibriumProblem(field, [1.0], "a").coordinates == {"a": 1}
    with pytest.raises(ValueError, match="params"):
        VectorField(1, field.f, field.jac, field.dpar, params=("a", "a"))
    with pytest.raises(ValueError, match="states"):
        VectorField(1, field.f, field.jac, field.dpar, states=("x", "y"))
    with pytest.raises(ValueError, match="free: 'a' is not a parameter"):  # no names: nothing to choose from
        EquilibriumProblem(VectorField(1, field.f, field.jac, field.dpar), [1.0], "a")


def test_a_bautin_point_is_read_by_parameter_name():
    """r' = r (beta1 + beta2 r^2 - r^4): the Bautin point at beta1 = beta2 = 0, found by name with the
    unused parameter first in ``par``."""
    y, beta1, beta2, c = sp.symbols("y beta1 beta2 c")
    r2 = x**2 + y**2
    g = beta1 + beta2 * r2 - r2**2
    system = from_sympy([x, y], [c, beta1, beta2], [g * x - y, g * y + x], name="bautin_named")
    found = nf.locate_bautin(system, [0.0, 0.0], [5.0, 0.01, 0.02], ("beta1", "beta2"))
    assert found.status is nf.BautinStatus.LOCATED
    assert abs(found["beta1"]) < 1e-9 and abs(found["beta2"]) < 1e-9 and found["c"] == 5.0
    with pytest.raises(ValueError, match="name: 'mu' is not a parameter"):
        found["mu"]
    L = nf.lyapunov_coefficient(system, [0.0, 0.0], [5.0, 0.0, -1.0])
    assert nf.eigenvalue_derivative(system, [0.0, 0.0], [5.0, 0.0, -1.0], "beta1", L).real == pytest.approx(1.0)
    with pytest.raises(TypeError, match="k must be a parameter name"):
        nf.eigenvalue_derivative(system, [0.0, 0.0], [5.0, 0.0, -1.0], 1, L)


def test_a_branch_switch_is_read_by_parameter_name():
    """x' = a x - x^2 with a second parameter first in ``par``: from x = 0 at the branch point a = 0
    onto x = a, whose first point has x = switch["a"]; a regular point gives no point to read."""
    trans = from_sympy([x], [eps, a], [a * x - x**2], name="transcritical_named")
    problem, trivial = equilibrium_branch(trans, [0.0], [2.0, -1.0], "a", (-1.5, 1.0), ds=0.13, ds_max=0.2)
    bp = next(s for s in trivial.special if s.kind == PointKind.BP)
    switch = switch_direction(problem, bp, ds=0.05)
    assert switch.ok and switch["a"] == pytest.approx(problem.split(switch.u)[0][0], abs=1e-10)
    assert abs(switch["a"]) > 0.01
    regular = dataclasses.replace(bp, u=trivial.points[0], tangent=trivial.tangents[0])
    failed = switch_direction(problem, regular)
    assert failed.status is SwitchStatus.NOT_SIMPLE
    with pytest.raises(ValueError, match="no first point"):
        failed["a"]
