"""The continuation engine as a toolkit (issue 23): branch switching from the branching equation, no
spurious folds, the whole-orbit stop of cycles from a Hopf point, user events, a branch read at a
parameter value and a restart from a stored point. Each test is on a small model with a closed form.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from shimmylib.engines.continuation import (EquilibriumProblem, FoldCurve, PointKind, Settings, StopReason,
                                            SwitchStatus, UserEvent, continuation, cycles_from_hopf,
                                            equilibrium_branch, point_at, restart, switch_direction)
from shimmylib.engines.continuation import events, switching
from shimmylib.engines.system import from_sympy

x, y, z, a = sp.symbols("x y z a")


# --------------------------------------------------------------------------- branch switching (item 1)
@pytest.fixture(scope="module")
def three_lines():
    """x' = a x (x - 1), y' = -y + x z, z' = -z: the equilibria x = y = z = 0 (any a), the line a = 0
    (any x, y = z = 0), and x = 1, y = z = 0 (any a); branch points at (0, 0, 0, 0) and (1, 0, 0, 0)."""
    system = from_sympy([x, y, z], [a], [a * x * (x - 1), -y + x * z, -z], name="three_lines")
    problem, trivial = equilibrium_branch(system, [0.0, 0.0, 0.0], [-0.5], "a", (-1.0, 1.0), ds=0.1, ds_max=0.2)
    return problem, trivial


def test_switching_onto_a_line_of_constant_parameter_and_off_it_again(three_lines):
    problem, trivial = three_lines
    bp = [s for s in trivial.special if s.kind == PointKind.BP]
    assert len(bp) == 1 and bp[0].located and abs(bp[0]["a"]) < 1e-10
    onto = switch_direction(problem, bp[0], ds=0.05)
    assert onto.status is SwitchStatus.OK, onto.reason
    assert np.allclose(np.abs(onto.direction), [1.0, 0.0, 0.0, 0.0], atol=1e-8)  # along x, a = 0
    line = continuation(problem, onto.u, onto.tangent, Settings(ds=0.05, ds_max=0.2, max_steps=12))
    assert np.allclose(line["a"], 0.0, atol=1e-12)  # on a = 0 ...
    assert max(abs(u[0]) for u in line.points) > 1.0  # ... and moving along x, past x = 1
    bp1 = [s for s in line.special if s.kind == PointKind.BP]
    assert len(bp1) == 1 and bp1[0].located and np.allclose(bp1[0].u, [1.0, 0.0, 0.0, 0.0], atol=1e-10)
    assert [s for s in line.special if s.kind == PointKind.LP] == []  # item 3: no fold on a = 0
    off = switch_direction(problem, bp1[0], ds=0.05)
    assert off.status is SwitchStatus.OK, off.reason
    assert np.allclose(off.direction, [0.0, 0.0, 0.0, 1.0], atol=1e-8)  # the crossing branch, a growing
    other = continuation(problem, off.u, off.tangent, Settings(ds=0.05, ds_max=0.2, bounds=(-1.0, 1.0)))
    assert other.status is StopReason.BOUNDS
    assert np.allclose([u[:3] for u in other.points], [1.0, 0.0, 0.0], atol=1e-12)  # x = 1, y = z = 0
    assert other["a"][-1] > 1.0
    back = switch_direction(problem, bp1[0], side=-1, ds=0.05)  # the other half: a decreasing
    assert back.ok and back["a"] < 0 and np.allclose(back.u[:3], [1.0, 0.0, 0.0], atol=1e-12)


def test_switching_without_the_coupling_finds_the_crossing_branch_too():
    """x' = a x (x - 1), y' = -y: at (1, 0, 0) the crossing branch is x = 1 with a free (the issue's
    second case, where the inverse iteration returned (0.19, 0, 0.98))."""
    system = from_sympy([x, y], [a], [a * x * (x - 1), -y], name="two_lines")
    problem = EquilibriumProblem(system, [0.0], "a")
    line = continuation(problem, problem.point([0.5, 0.0]), np.array([1.0, 0.0, 0.0]),
                        Settings(ds=0.05, ds_max=0.1, max_steps=20))
    bp = next(s for s in line.special if s.kind == PointKind.BP)
    switch = switch_direction(problem, bp, ds=0.05)
    assert switch.ok, switch.reason
    assert np.allclose(switch.direction, [0.0, 0.0, 1.0], atol=1e-8)
    assert np.allclose(switch.u, [1.0, 0.0, 0.05], atol=1e-12)


def test_switching_reports_a_regular_point_and_a_step_back_onto_the_old_branch(three_lines, monkeypatch):
    problem, trivial = three_lines
    regular = events.SpecialPoint(PointKind.BP, 0, trivial.points[0], trivial.tangents[0], {}, 0.0)
    assert switch_direction(problem, regular).status is SwitchStatus.NOT_SIMPLE
    bp = next(s for s in trivial.special if s.kind == PointKind.BP)
    roots = switching._crossing_directions
    statuses = set()
    for k in (0, 1):  # each root of the branching equation alone: one of them is the old branch
        monkeypatch.setattr(switching, "_crossing_directions", lambda C, k=k: (roots(C)[k],) * 2)
        statuses.add(switch_direction(problem, bp, ds=0.05).status)
    assert statuses == {SwitchStatus.OK, SwitchStatus.SAME_BRANCH}
    monkeypatch.setattr(switching, "_crossing_directions", lambda C: None)  # no simple crossing
    assert switch_direction(problem, bp).status is SwitchStatus.NOT_SIMPLE
    with pytest.raises(ValueError, match="side"):
        switch_direction(problem, bp, side=0)
    with pytest.raises(TypeError, match="point"):
        switch_direction(problem, bp.u)


# --------------------------------------------------------------------------- folds (item 3)
def test_no_fold_on_a_branch_of_constant_parameter_and_real_folds_still_found():
    """x' = a x (x - 1), y' = -y on the line a = 0, started (as after an inexact switch) at a = -1.5e-12
    slightly off the parameter axis: the tangent's a component is round-off (1e-27) and flips sign at
    random; without the significance test this branch reports 75 folds."""
    system = from_sympy([x, y], [a], [a * x * (x - 1), -y], name="constant_a_line")
    problem = EquilibriumProblem(system, [-1.455e-12], "a")
    line = continuation(problem, problem.point([-2.0, 0.0]), np.array([1.0, 0.0, 1e-3]),
                        Settings(ds=0.05, ds_max=0.1, max_steps=100))
    assert np.allclose(line["a"], 0.0, atol=1e-20) and line.points[-1][0] > 3.0
    assert [s.kind for s in line.special if s.kind == PointKind.LP] == []
    assert np.allclose(sorted(s.u[0] for s in line.special if s.kind == PointKind.BP), [0.0, 1.0], atol=1e-9)
    fold = from_sympy([x], [a], [a - x**2], name="fold_parabola")
    _, br = equilibrium_branch(fold, [1.0], [1.0], "a", (-0.5, 2.0), ds=0.1, ds_max=0.2, direction=-1.0)
    lp = [s for s in br.special if s.kind == PointKind.LP]
    assert len(lp) == 1 and lp[0].located and abs(lp[0]["a"]) < 1e-10


def test_fold_test_sign_changes_need_significance():
    assert events.sign_changes({"LP": 3e-17}, {"LP": -2e-17}) == []
    assert events.sign_changes({"LPC": 1e-9}, {"LPC": -6e-9}) == ["LPC"]  # fhn's canard fold
    assert events.sign_changes({"LP": 3e-3}, {"LP": -2e-17}) == ["LP"]
    assert events.sign_changes({"NS": 3e-17}, {"NS": -2e-17}) == ["NS"]  # only the tangent tests


# --------------------------------------------------------------------------- cycles from a Hopf point (item 2)
def _weakly_seen_hopf():
    """A supercritical Hopf normal form in (p, q) (cycles p^2 + q^2 = mu, period 2 pi) driving a state
    s' = -s + eps p that carries about eps / sqrt(2) of the critical eigenvector."""
    s, p, q, mu = sp.symbols("s p q mu")
    eps = sp.Rational(1, 100)
    r2 = p**2 + q**2
    return from_sympy([s, p, q], [mu], [-s + eps * p, mu * p - q - r2 * p, p + mu * q - r2 * q], name="weak_hopf")


def test_cycles_from_hopf_do_not_stop_on_a_weakly_seen_state():
    system = _weakly_seen_hopf()
    problem, eq = equilibrium_branch(system, [0.0, 0.0, 0.0], [-0.2], "mu", (-0.5, 0.5))
    hopf = next(s for s in eq.special if s.kind == PointKind.HOPF)
    orbits, cycles = cycles_from_hopf(system, problem, hopf, (-0.5, 0.3), ds=0.02, ds_max=0.05, component="s")
    assert cycles.status is StopReason.BOUNDS and len(cycles.points) > 5
    mu = cycles["mu"]
    s_amp = np.array([o.amplitude for o in cycles.records])  # s = eps r cos(t - pi/4) / sqrt(2)
    assert np.allclose(s_amp[1:], 0.01 * np.sqrt(mu[1:] / 2), rtol=1e-6)
    _, radius = cycles_from_hopf(system, problem, hopf, (-0.5, 0.1), ds=0.02, ds_max=0.05,
                                 component=lambda x: float(np.max(np.hypot(x[1], x[2]))))
    assert np.allclose([o.amplitude ** 2 for o in radius.records][1:],
                       radius["mu"][1:], rtol=1e-8)
    with pytest.raises(ValueError, match="component"):
        cycles_from_hopf(system, problem, hopf, (-0.5, 0.3), component="w")


# --------------------------------------------------------------------------- user events (item 8)
def _bautin_type(c: float):
    """x' = x g - y w, y' = y g + x w, g = mu + r^2 - r^4, w = 1 + c x: circles r^2 = (1 +- sqrt(1 + 4 mu))/2,
    period 2 pi / sqrt(1 - c^2 r^2)."""
    mu = sp.Symbol("mu")
    r2 = x**2 + y**2
    g, w = mu + r2 - r2**2, 1 + c * x
    return from_sympy([x, y], [mu], [x * g - y * w, y * g + x * w], name=f"bautin_type_{c:g}")


@pytest.fixture(scope="module")
def bautin_hopf():
    system = _bautin_type(0.5)
    problem, eq = equilibrium_branch(system, [0.0, 0.0], [-0.2], "mu", (-0.5, 0.5))
    return system, problem, next(s for s in eq.special if s.kind == PointKind.HOPF)


def test_a_cycle_branch_stops_at_a_given_period(bautin_hopf):
    system, problem, hopf = bautin_hopf
    r2 = 0.3  # on the inner (unstable) cycles, before the fold at r^2 = 1/2
    period = 2 * np.pi / np.sqrt(1 - 0.25 * r2)
    stop = UserEvent("T", "period", period, stop=True)
    orbits, br = cycles_from_hopf(system, problem, hopf, (-1.0, 0.5), ds=0.02, ds_max=0.05, events=(stop,))
    assert br.status is StopReason.USER_EVENT and br.ok
    event = [s for s in br.special if s.kind == PointKind.USER]
    assert len(event) == 1 and event[0].label == "T" and event[0].located
    assert np.array_equal(br.points[-1], event[0].u)  # the event point ends the branch
    assert event[0].u[orbits.coll.period_index] == pytest.approx(period, abs=1e-10)
    assert event[0]["mu"] == pytest.approx(r2**2 - r2, abs=1e-8)  # mu = r^4 - r^2
    assert event[0].record.amplitude ** 2 == pytest.approx(r2, abs=1e-8)
    assert not any(s.kind == PointKind.LPC for s in br.special)  # stopped before the fold


def test_user_points_at_a_parameter_value_on_cycles_equilibria_and_a_fold_curve(bautin_hopf):
    system, problem, hopf = bautin_hopf
    at = UserEvent("mu=-0.1", "parameter", -0.1)
    orbits, br = cycles_from_hopf(system, problem, hopf, (-1.0, 0.5), ds=0.02, ds_max=0.05, events=[at])
    assert br.status is StopReason.BOUNDS
    marks = [s for s in br.special if s.kind == PointKind.USER]
    assert [s.label for s in marks] == ["mu=-0.1", "mu=-0.1"] and all(s.located for s in marks)
    assert np.allclose([s["mu"] for s in marks], -0.1, atol=1e-12)
    radii2 = sorted(s.record.amplitude ** 2 for s in marks)
    assert np.allclose(radii2, [(1 - np.sqrt(0.6)) / 2, (1 + np.sqrt(0.6)) / 2], atol=1e-8)

    fold = from_sympy([x], [a], [a - x**2], name="fold_parabola")
    eq_problem = EquilibriumProblem(fold, [2.0], "a")
    half = UserEvent("x^2", lambda u, obs: u[0] ** 2, 0.81)  # a function of the point
    eq = continuation(eq_problem, eq_problem.point([np.sqrt(2.0)]), np.array([-1.0, -1.0]),
                      Settings(ds=0.1, ds_max=0.2, bounds=(-0.5, 2.5), events=(half,)))
    points = [s for s in eq.special if s.kind == PointKind.USER]
    assert len(points) == 2 and np.allclose(sorted(s.u[0] for s in points), [-0.9, 0.9], atol=1e-12)
    assert np.allclose([s["a"] for s in points], 0.81, atol=1e-12)

    b = sp.Symbol("b")
    cusp = from_sympy([x], [a, b], [a + b * x - x**3], name="cusp_nf")
    curve = FoldCurve(cusp, [2 / np.sqrt(27), 1.0], ("a", "b"))
    z0, t0 = curve.start([-1 / np.sqrt(3)])
    locus = continuation(curve, z0, t0, Settings(ds=0.02, ds_max=0.1, bounds=(-0.5, 2.0), max_steps=100,
                                                 events=(UserEvent("b", "parameter", 1.44, stop=True),)))
    assert locus.status is StopReason.USER_EVENT
    assert locus["b"][-1] == pytest.approx(1.44, abs=1e-12)
    assert 27 * locus["a"][-1] ** 2 == pytest.approx(4 * 1.44**3, abs=1e-10)  # on 27 a^2 = 4 b^3


def test_user_events_are_validated():
    with pytest.raises(TypeError, match="name"):
        UserEvent("", "period", 1.0)
    with pytest.raises(ValueError, match="value"):
        UserEvent("T", "period", float("nan"))
    with pytest.raises(TypeError, match="quantity"):
        UserEvent("T", 3, 1.0)
    with pytest.raises(TypeError, match="stop"):
        UserEvent("T", "period", 1.0, stop=1)
    with pytest.raises(TypeError, match="events"):
        Settings(events=("period",))
    with pytest.raises(ValueError, match="distinct"):
        Settings(events=(UserEvent("T", "period", 1.0), UserEvent("T", "period", 2.0)))
    fold = from_sympy([x], [a], [a - x**2], name="fold_parabola")
    problem = EquilibriumProblem(fold, [1.0], "a")
    with pytest.raises(ValueError, match="quantity"):
        continuation(problem, problem.point([1.0]), np.array([0.0, 1.0]),
                     Settings(events=(UserEvent("T", "period", 1.0),)))


# --------------------------------------------------------------------------- reading and restarting (item 9)
def test_a_branch_read_at_a_parameter_value_and_restarted_from_a_stored_point(bautin_hopf):
    system, problem, hopf = bautin_hopf
    settings = Settings(ds=0.02, ds_max=0.05, bounds=(-1.0, 0.5), adapt_every=3)
    orbits, br = cycles_from_hopf(system, problem, hopf, (-1.0, 0.5), ds=0.02, ds_max=0.05)
    lpc = next(s for s in br.special if s.kind == PointKind.LPC)
    mesh = orbits.coll.mesh.copy()
    on_mesh, u, why = point_at(orbits, br, 0.3)  # the outer cycle at mu = 0.3
    assert u is not None, why
    assert np.array_equal(orbits.coll.mesh, mesh)  # the branch's problem is not re-meshed
    assert on_mesh.coll.maximum(u) ** 2 == pytest.approx((1 + np.sqrt(2.2)) / 2, abs=1e-9)
    _, inner, _ = point_at(orbits, br, -0.1)
    _, outer, _ = point_at(orbits, br, -0.1, after=lpc.index + 1)
    assert [orbits.coll.maximum(v) ** 2 for v in (inner, outer)] == pytest.approx(
        [(1 - np.sqrt(0.6)) / 2, (1 + np.sqrt(0.6)) / 2], abs=1e-9)
    with pytest.raises(ValueError, match="value"):
        point_at(orbits, br, 0.9)

    k = lpc.index - 3  # before the fold: the restart must find it again, and end like the branch
    again_problem, again = restart(orbits, br, k, settings)
    assert np.allclose(again.points[0], br.points[k], rtol=0, atol=1e-10)  # (one Newton step at a solution)
    assert again.status is br.status
    fold = [s for s in again.special if s.kind == PointKind.LPC]
    assert len(fold) == 1 and fold[0]["mu"] == pytest.approx(lpc["mu"], abs=1e-9)
    _, back = restart(orbits, br, k, Settings(ds=0.02, ds_max=0.05, bounds=(-1.0, 0.5), max_steps=3), reverse=True)
    assert back["mu"][-1] > br["mu"][k]  # towards the Hopf point at mu = 0


# --------------------------------------------------------------------------- branch points of cycles (item 4)
def _pitchfork_of_cycles():
    """x' = x (1 - r^2) - y, y' = y (1 - r^2) + x, w' = w (mu - w^2): the unit circle with w = 0 for
    every mu (multiplier exp(2 pi mu) of w), and with w = +-sqrt(mu) for mu > 0: a pitchfork of cycles at
    mu = 0 (period 2 pi on both branches)."""
    w, mu = sp.symbols("w mu")
    r2 = x**2 + y**2
    return from_sympy([x, y, w], [mu], [x * (1 - r2) - y, y * (1 - r2) + x, w * (mu - w**2)], name="pitchfork_cycles")


def _symmetric_cycles(system, ds: float):
    from shimmylib.engines.continuation import Collocation, PeriodicOrbitProblem, continue_orbits, start_from_samples

    orbits = PeriodicOrbitProblem(Collocation(system, [-0.3], ["mu"], ntst=20, ncol=4))
    tau = np.linspace(0.0, 1.0, 64)
    xs = np.stack([np.cos(2 * np.pi * tau), np.sin(2 * np.pi * tau), np.zeros_like(tau)])
    u0, axis = start_from_samples(orbits, tau, xs, 2 * np.pi, np.array([-0.3]), None)
    return orbits, continue_orbits(orbits, u0, axis, Settings(ds=ds, ds_max=ds, bounds=(-0.3, 0.3)))


def test_pitchfork_of_cycles_located_independently_of_the_step_and_switched():
    system = _pitchfork_of_cycles()
    found = []
    for ds in (0.05, 0.037):
        orbits, cycles = _symmetric_cycles(system, ds)
        bp = [s for s in cycles.special if s.kind == PointKind.BP]
        assert len(bp) == 1 and bp[0].located
        found.append(bp[0])
    assert abs(found[0]["mu"]) < 1e-9 and abs(found[1]["mu"]) < 1e-9
    switch = switch_direction(orbits, found[0], ds=0.02)
    assert switch.status is SwitchStatus.OK, switch.reason
    k = orbits.coll.period_index
    assert np.allclose(switch.direction[:k].reshape(-1, 3)[:, :2], 0.0, atol=1e-8)  # along w only
    new = continuation(switch.problem, switch.u, switch.tangent, Settings(ds=0.02, ds_max=0.05, bounds=(-0.3, 0.3)))
    assert new.status is StopReason.BOUNDS
    for u in new.points:
        X = u[:k].reshape(-1, 3)
        assert np.allclose(X[:, 2] ** 2, u[orbits.coordinates["mu"]], atol=1e-9) and X[0, 2] > 0  # w = +sqrt(mu)
        assert np.allclose(X[:, 0] ** 2 + X[:, 1] ** 2, 1.0, atol=1e-9)
        assert u[k] == pytest.approx(2 * np.pi, abs=1e-9)
