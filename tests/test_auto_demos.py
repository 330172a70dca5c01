"""AUTO-07p's own demo problems through the generic continuation engine (issue 11).

Each demo is a SymPy model (:mod:`auto_demos`) passed unchanged, as a
:class:`~shimmylib.engines.system.System`, to the same public calls the towed wheel uses: equilibrium
branches with fold, Hopf and branch point detection; cycles from a Hopf point with fold, torus and
period-doubling detection and Floquet multipliers; branch switching at a branch point of cycles and at
a period doubling; curves of folds and Hopf points of equilibria and of folds of cycles in two
parameters. The values are compared with exact ones, with the SciPy re-solutions stored beside
AUTO's output, or with AUTO's own converged values (tolerances in :class:`auto_demos.Ref`).

Tolerances for quantities of the collocation discretisation (periods and multipliers at a mesh of
``ntst`` intervals of degree 4): :data:`PERIOD_RTOL` and :data:`MULTIPLIER_RTOL`; parameter values
of located points use the reference's own tolerance, as their discretisation error is far smaller.
What the engine does not do is listed in ``/work/notes/auto_limits.md`` (the README's limits).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import auto_demos as demo
from auto_demos import REFERENCE
from shimmylib.engines.continuation import (Collocation, EquilibriumProblem, FoldCurve, FoldCurveProblem, HopfCurve,
                                            NSCurveProblem, PeriodicOrbitProblem, PointKind, Settings, StopReason,
                                            continuation,
                                            continue_orbits, correct_at, cycles_from_hopf, double_period,
                                            equilibrium_branch, nontrivial, point_at,
                                            start_from_samples, switch_direction)

#: Periods of collocated orbits (ntst 25 to 80, degree 4, mesh adapted or uniform) against shooting.
PERIOD_RTOL = 1e-8
#: Floquet multipliers from the condensed collocation blocks against shooting at SciPy's root.
MULTIPLIER_RTOL = 1e-6


def close(value: float | complex, key: str, rtol: float | None = None) -> bool:
    ref = REFERENCE[key]
    return abs(value - ref.value) <= (ref.rtol if rtol is None else rtol) * abs(ref.value)


# --------------------------------------------------------------------------- ab
AB_P2 = {"r2_2": 14.0000006, "r2_3": 15.0000007, "r2_4": 16.0000008, "r2_5": 17.0000009, "r2_6": 18.000001}


@pytest.fixture(scope="module")
def ab_equilibria():
    system = demo.ab()
    return system, {run: equilibrium_branch(system, [0.0, 0.0], [0.0, p2, 3.0], 0, (-0.01, 0.25))
                    for run, p2 in AB_P2.items()}


def test_ab_equilibrium_hopf_points_and_folds(ab_equilibria):
    _, runs = ab_equilibria
    expected = {"r2_2": ["HB"], "r2_3": ["HB"], "r2_4": ["HB"], "r2_5": ["HB1", "LP1", "LP2", "HB2"],
                "r2_6": ["HB1", "LP1", "LP2", "HB2"]}
    for run, names in expected.items():
        problem, branch = runs[run]
        assert branch.status is StopReason.BOUNDS and branch.ok
        found = [s for s in branch.special if s.u[-1] <= 0.25]
        assert [s.kind for s in found] == [PointKind.HOPF if n.startswith("HB") else PointKind.LP for n in names]
        for s, name in zip(found, names):
            assert s.located
            if s.kind == PointKind.HOPF:  # (a fold is an extremum of the parameter, outside its bracket)
                assert min(s.parameter_bracket) <= s.u[-1] <= max(s.parameter_bracket)
            assert close(s.u[-1], f"ab.{run}.{name}"), (run, name, s.u[-1])


def test_ab_fold_locus_has_the_exact_cusp_and_bogdanov_takens_points(ab_equilibria):
    system, runs = ab_equilibria
    problem, branch = runs["r2_6"]
    lp = next(s for s in branch.special if s.kind == PointKind.LP)
    x, par = problem.split(lp.u)
    ends = {}
    for sign, kind, ref in ((+1, PointKind.BT, "ab.bt"), (-1, PointKind.CUSP, "ab.cusp")):
        curve = FoldCurve(system, par, (0, 1))
        z0, t0 = curve.start(x)
        locus = continuation(curve, z0, sign * t0, Settings(ds=0.01, ds_max=0.2, max_steps=300, bounds=(10, 30)))
        assert locus.status is StopReason.BOUNDS
        point = next(s for s in locus.special if s.kind == kind)
        assert point.located
        assert close(point.u[-2], f"{ref}.p1") and close(point.u[-1], f"{ref}.p2")
        ends[sign] = curve, locus.points[-1]
    for sign, key in ((-1, "ab.x1a.p1"), (+1, "ab.x1b.p1")):  # where the curves reach p2 = 30
        curve, last = ends[sign]
        assert close(correct_at(curve, last, REFERENCE[key].at)[0][-2], key)


def test_ab_hopf_locus_ends_at_the_exact_bogdanov_takens_point(ab_equilibria):
    system, runs = ab_equilibria
    problem, branch = runs["r2_6"]
    hb = next(s for s in branch.special if s.kind == PointKind.HOPF)
    x, par = problem.split(hb.u)
    curve = HopfCurve(system, par, (0, 1))
    z0, t0 = curve.start(x)
    locus = continuation(curve, z0, t0, Settings(ds=0.01, ds_max=0.2, max_steps=200, bounds=(10, 30)))
    assert locus.status is StopReason.BOGDANOV_TAKENS and locus.ok
    bt = [s for s in locus.special if s.kind == PointKind.BT]
    assert len(bt) == 1 and bt[0].located
    assert close(bt[0].u[-2], "ab.bt.p1") and close(bt[0].u[-1], "ab.bt.p2")
    # the other way, continued in p1 (free parameters swapped) up to p1 = 0.25
    curve = HopfCurve(system, par, (1, 0))
    z0, t0 = curve.start(x)
    locus = continuation(curve, z0, t0, Settings(ds=0.01, ds_max=0.2, max_steps=200, bounds=(0.0, 0.25)))
    assert locus.status is StopReason.BOUNDS
    z = correct_at(curve, locus.points[-1], REFERENCE["ab.x2a.p2"].at)[0]
    assert close(z[-2], "ab.x2a.p2")
    assert np.all(np.array([o["kappa"] for o in locus.observations]) > 0)  # Hopf points all along


def test_ab_cycles_from_the_hopf_point(ab_equilibria):
    system, runs = ab_equilibria
    problem, branch = runs["r2_2"]
    orbits, cycles = cycles_from_hopf(system, problem, branch.special[0], (0.0, 0.25), ntst=40)
    assert cycles.status is StopReason.BOUNDS
    _, u, why = point_at(orbits, cycles, REFERENCE["ab.r3_1.T"].at)
    assert u is not None, why
    assert close(u[orbits.coll.period_index], "ab.r3_1.T", PERIOD_RTOL)


# --------------------------------------------------------------------------- plp
@pytest.fixture(scope="module")
def plp_runs():
    system = demo.plp()
    problem, branch = equilibrium_branch(system, [45.55974, 177.7987], demo.START["plp"], 3, (0.5, 7.0),
                                      ds=0.1, ds_max=3.0)
    hopf = [s for s in branch.special if s.kind == PointKind.HOPF]
    orbits, cycles = cycles_from_hopf(system, problem, hopf[0], (0.5, 7.0), ntst=40, ds=0.1, ds_max=3.0)
    return system, problem, branch, orbits, cycles


def test_plp_hopf_points(plp_runs):
    _, _, branch, _, _ = plp_runs
    assert branch.ok and [s.kind for s in branch.special] == [PointKind.HOPF, PointKind.HOPF]
    assert close(branch.special[0].u[-1], "plp.HB1") and close(branch.special[1].u[-1], "plp.HB2")


def test_plp_cycles_join_the_two_hopf_points_through_two_folds(plp_runs):
    _, _, _, orbits, cycles = plp_runs
    coll = orbits.coll
    assert cycles.status is StopReason.REACHED_EQUILIBRIUM
    assert cycles.column(orbits.mu_index)[-1] == pytest.approx(REFERENCE["plp.HB2"].value, abs=1e-4)
    folds = [s for s in cycles.special if s.kind == PointKind.LPC]
    assert len(folds) == 2 and all(s.located for s in folds)
    assert close(folds[0].u[orbits.mu_index], "plp.r2_1.LP") and close(folds[1].u[orbits.mu_index], "plp.r2_2.LP")
    for s in folds:  # a fold of cycles: a second multiplier at 1
        assert np.min(np.abs(nontrivial(s.observation["multipliers"]) - 1.0)) < 1e-4
    _, u, why = point_at(orbits, cycles, REFERENCE["plp.r2_1.T4"].at, after=folds[0].index)
    assert u is not None, why
    assert close(u[coll.period_index], "plp.r2_1.T4", PERIOD_RTOL)


def test_plp_hopf_locus(plp_runs):
    system, problem, branch, _, _ = plp_runs
    x, par = problem.split(branch.special[0].u)
    for sign, key in ((+1, "plp.r3a.rho"), (-1, "plp.r3b.rho")):
        curve = HopfCurve(system, par, (3, 0))  # continued in S0, up to S0 = 109
        z0, t0 = curve.start(x)
        locus = continuation(curve, z0, sign * t0, Settings(ds=0.1, ds_max=3.0, max_steps=100, bounds=(109, 111)))
        assert locus.status is StopReason.BOUNDS
        z = correct_at(curve, locus.points[-1], REFERENCE[key].at)[0]
        assert close(z[-2], key)


def test_plp_locus_of_folds_of_cycles(plp_runs):
    system, _, _, orbits, cycles = plp_runs
    fold = next(s for s in cycles.special if s.kind == PointKind.LPC)
    mesh = cycles.meshes[fold.index]
    for sign, key in ((+1, "plp.r5a.rho111"), (-1, "plp.r5b.rho109")):
        coll = Collocation(system, orbits.coll.split(fold.u)[2], [3, 0], ntst=mesh.size - 1, ncol=4, mesh=mesh)
        curve = FoldCurveProblem(coll)
        z0 = np.append(fold.u, 110.0)
        curve.initialise(z0)
        axis = np.zeros_like(z0)
        axis[-1] = sign
        locus = continuation(curve, z0, axis, Settings(ds=0.1, ds_max=1.0, max_steps=50, bounds=(109, 111)))
        assert locus.status is StopReason.BOUNDS
        z = correct_at(curve, locus.points[-1], REFERENCE[key].at)[0]
        assert close(z[coll.parameter_index(0)], key)


# --------------------------------------------------------------------------- fhn
def test_fhn_hopf_point_locus_and_cycle():
    system = demo.fhn()
    problem, branch = equilibrium_branch(system, [0.0, 0.0], demo.START["fhn"], 0, (-0.1, 1.0))
    assert [s.kind for s in branch.special] == [PointKind.HOPF]
    hb = branch.special[0]
    assert close(hb.u[-1], "fhn.HB")
    x, par = problem.split(hb.u)
    # the Hopf locus in (a, c): continued in c up to c = 10, and in a down to a = 0
    for free, sign, bounds, stop, key in (((0, 2), +1, (0.5, 10.0), 10.0, "fhn.r3.a"),
                                          ((2, 0), -1, (0.0, 1.0), 0.0, "fhn.r4.c")):
        curve = HopfCurve(system, par, free)
        z0, t0 = curve.start(x)
        locus = continuation(curve, z0, sign * t0, Settings(ds=0.01, ds_max=0.5, max_steps=100, bounds=bounds))
        assert locus.status is StopReason.BOUNDS
        assert close(correct_at(curve, locus.points[-1], stop)[0][-2], key)  # the other free parameter
    orbits, cycles = cycles_from_hopf(system, problem, hb, (-0.01, 1.0), ntst=40, ds=0.01, ds_max=0.2)
    assert cycles.status is StopReason.BOUNDS
    assert [s.kind for s in cycles.special] == [PointKind.LPC]  # the canard explosion turns back once
    _, u, why = point_at(orbits, cycles, REFERENCE["fhn.r2.T"].at)
    assert u is not None, why
    assert close(u[orbits.coll.period_index], "fhn.r2.T", PERIOD_RTOL)


# --------------------------------------------------------------------------- pp2
def test_pp2_branch_points_fold_and_hopf_point():
    """Three equilibrium branches meet at two branch points: the trivial one (u = 0), the prey-only one
    (u2 = 0) reached by switching at the first branch point, and the coexistence one (u1 = 1/p4)."""
    system = demo.pp2()
    par = demo.START["pp2"]
    problem, trivial = equilibrium_branch(system, [0.0, 0.0], par, 0, (-0.01, 1.0))
    assert [s.kind for s in trivial.special] == [PointKind.BP] and close(trivial.special[0].u[-1], "pp2.BP1")
    bp = trivial.special[0]
    switch = switch_direction(problem, bp, ds=0.02)  # side 1: along +u1, the largest component
    assert switch.ok and switch.u[0] > 0, switch.reason
    prey = continuation(problem, switch.u, switch.tangent, Settings(ds=0.01, ds_max=0.05, max_steps=200,
                                                                    bounds=(-0.01, 1.0)))
    assert np.allclose([u[1] for u in prey.points], 0.0, atol=1e-12)  # on u2 = 0
    assert [s.kind for s in prey.special][:2] == [PointKind.BP, PointKind.LP]
    assert close(prey.special[0].u[-1], "pp2.BP2") and close(prey.special[1].u[-1], "pp2.LP")
    _, both = equilibrium_branch(system, [1 / 3, 2.0], par, 0, (-0.01, 1.0))
    assert [s.kind for s in both.special] == [PointKind.HOPF, PointKind.BP]
    assert close(both.special[0].u[-1], "pp2.HB") and close(both.special[1].u[-1], "pp2.BP2")
    assert all(s.located for s in trivial.special + prey.special[:2] + both.special)


# --------------------------------------------------------------------------- tor
@pytest.fixture(scope="module")
def tor_runs():
    system = demo.tor()
    problem, branch = equilibrium_branch(system, [0.0, 0.0, 0.0], demo.START["tor"], 0, (-0.9, -0.4))
    hopf = next(s for s in branch.special if s.kind == PointKind.HOPF)
    # a uniform mesh: an adapted one breaks the discrete symmetry x -> -x of the symmetric cycles, and
    # the pitchfork of cycles at the branch point is then imperfect (see auto_limits.md)
    orbits, cycles = cycles_from_hopf(system, problem, hopf, (-0.9, -0.4), ntst=25, ds=0.01, ds_max=0.05,
                                           max_steps=30, adapt_every=0)
    return system, branch, orbits, cycles


def test_tor_equilibria(tor_runs):
    _, branch, _, _ = tor_runs
    assert [s.kind for s in branch.special] == [PointKind.HOPF, PointKind.BP]
    assert close(branch.special[0].u[-1], "tor.HB") and close(branch.special[1].u[-1], "tor.BP")


def test_tor_cycles_fold_and_symmetry_breaking_branch_point(tor_runs):
    _, _, orbits, cycles = tor_runs
    i, k = orbits.mu_index, orbits.coll.period_index
    lpc, bp = [s for s in cycles.special if s.kind in (PointKind.LPC, PointKind.BP)][:2]
    assert (lpc.kind, bp.kind) == (PointKind.LPC, PointKind.BP)
    assert close(lpc.u[i], "tor.r2.LP") and close(lpc.u[k], "tor.r2.LP.T", PERIOD_RTOL)
    assert close(np.max(np.abs(lpc.observation["multipliers"])), "tor.r2.LP.mu", MULTIPLIER_RTOL)
    assert bp.located and close(bp.u[i], "tor.r2.BP")


def test_tor_branch_point_of_cycles_does_not_depend_on_the_step(tor_runs):
    """Bisection on the determinant's sign, then the secant of the bordered test across the last
    bracket: another step size gives the same point to 1e-8 (it gave 2e-3 apart before)."""
    system, branch, orbits, cycles = tor_runs
    hopf = next(s for s in branch.special if s.kind == PointKind.HOPF)
    _, other = cycles_from_hopf(system, branch_problem(system), hopf, (-0.9, -0.4), ntst=25, ds=0.007,
                                ds_max=0.03, max_steps=40, adapt_every=0)
    first, second = (next(s for s in b.special if s.kind == PointKind.BP) for b in (cycles, other))
    assert first.located and second.located
    assert abs(first.u[orbits.mu_index] - second.u[orbits.mu_index]) < 1e-8
    assert abs(first.u[orbits.coll.period_index] - second.u[orbits.coll.period_index]) < 1e-8


def branch_problem(system):
    """The equilibrium problem of tor's trivial branch (continued in rn)."""
    return EquilibriumProblem(system, demo.START["tor"], 0)


@pytest.fixture(scope="module")
def tor_switched(tor_runs):
    """The asymmetric cycles, by branch switching at the symmetry-breaking branch point."""
    _, _, orbits, cycles = tor_runs
    bp = next(s for s in cycles.special if s.kind == PointKind.BP)
    switch = switch_direction(orbits, bp, ds=1e-3)
    assert switch.ok, switch.reason  # the first point lies off the symmetric branch (checked there)
    assert switch.distance > 0.5e-3
    return continue_orbits(switch.problem, switch.u, switch.tangent, Settings(ds=0.01, ds_max=0.05, max_steps=40,
                                                                              bounds=(-0.62, -0.4)))


def test_tor_switch_at_the_branch_point_to_torus_and_period_doubling(tor_runs, tor_switched):
    _, _, orbits, _ = tor_runs
    i, k = orbits.mu_index, orbits.coll.period_index
    assert tor_switched.status is StopReason.BOUNDS
    ns, pd = [s for s in tor_switched.special if s.kind in (PointKind.NS, PointKind.PD)]
    assert (ns.kind, pd.kind) == (PointKind.NS, PointKind.PD) and ns.located and pd.located
    assert close(ns.u[i], "tor.r3.TR") and close(ns.u[k], "tor.r3.TR.T", PERIOD_RTOL)
    pair = [m for m in ns.observation["multipliers"] if m.imag > 0]
    assert len(pair) == 1 and close(pair[0], "tor.r3.TR.mu", MULTIPLIER_RTOL)
    assert close(pd.u[i], "tor.r3.PD")
    other = [m for m in nontrivial(pd.observation["multipliers"]) if abs(m + 1) > 1e-3]
    assert len(other) == 1 and close(other[0].real, "tor.r3.PD.mu", MULTIPLIER_RTOL)


def test_tor_torus_curve_in_two_parameters(tor_runs, tor_switched):
    """The NS point continued in (rn, be) down to AUTO's converged end point at be = 0.45685565321."""
    system, _, orbits, _ = tor_runs
    ns = next(s for s in tor_switched.special if s.kind == PointKind.NS)
    coll = Collocation(system, orbits.coll.split(ns.u)[2], [0], ntst=25, ncol=4)
    curve = NSCurveProblem(coll, ns.u, index_nu=1)
    be = REFERENCE["tor.r5.rn"].at
    locus = continuation(curve, np.array([ns.u[orbits.mu_index], 0.5]), np.array([0.0, -1.0]),
                         Settings(ds=0.005, ds_max=0.01, max_steps=40, bounds=(be, 0.6)))
    assert locus.status is StopReason.BOUNDS
    z = correct_at(curve, locus.points[-1], be)[0]
    assert close(z[0], "tor.r5.rn") and close(curve.orbit(z)[0][coll.period_index], "tor.r5.T")


# --------------------------------------------------------------------------- lor
def _lorenz_orbit(system, par):
    """One period of the stable symmetric cycle at rho = 280, by integration (AUTO reads it from lor.dat)."""
    sol = solve_ivp(lambda t, x: system.f(x[:, None], par)[:, 0], (0.0, 8.0), [1.0, 1.0, 1.0], rtol=1e-8,
                    atol=1e-8, dense_output=True)
    t = np.linspace(6.0, 8.0, 20001)
    x = sol.sol(t)
    z = x[2] - (par[0] - 1)
    up = np.flatnonzero((z[:-1] < 0) & (z[1:] >= 0))  # two crossings per period (the orbit is symmetric)
    T = t[up[2]] - t[up[0]]
    return (t[up[0]:up[2]] - t[up[0]]) / T, x[:, up[0]:up[2]], T


def test_lor_period_doubling_cascade():
    """PD of the symmetric cycle, then a switch to the doubled branch and its own PD."""
    system = demo.lor()
    par = np.array(demo.START["lor"])
    orbits = PeriodicOrbitProblem(Collocation(system, par, [0], ntst=40, ncol=4))
    tau, x, T = _lorenz_orbit(system, par)
    u0, axis = start_from_samples(orbits, tau, x, T, par, None)
    settings = Settings(ds=0.5, ds_max=25.0, max_steps=60, bounds=(200.0, 300.0), adapt_every=3)
    first = continue_orbits(orbits, u0, -axis, settings)  # towards smaller rho
    pd1 = [s for s in first.special if s.kind == PointKind.PD]
    assert first.status is StopReason.BOUNDS and len(pd1) == 1 and pd1[0].located
    assert close(pd1[0].u[orbits.mu_index], "lor.PD1")
    assert close(pd1[0].observation["multipliers"][-1].real, "lor.PD1.mu", MULTIPLIER_RTOL)

    mesh = orbits.coll.mesh.copy()
    doubled, u1, d1 = double_period(orbits, pd1[0], 0.5)  # on the mesh the PD point was located on
    assert np.array_equal(orbits.coll.mesh, mesh)  # the branch's problem is not re-meshed
    second = continue_orbits(doubled, u1, d1, settings)
    pd2 = [s for s in second.special if s.kind == PointKind.PD]
    assert second.status is StopReason.BOUNDS and len(pd2) == 1 and pd2[0].located
    assert second.points[0][doubled.coll.period_index] == pytest.approx(2 * pd1[0].u[orbits.coll.period_index],
                                                                        rel=1e-3)
    assert close(pd2[0].u[doubled.mu_index], "lor.PD2")


# --------------------------------------------------------------------------- the reference values
def _numbers(node) -> list[float]:
    if isinstance(node, dict):
        return [v for x in node.values() for v in _numbers(x)]
    if isinstance(node, list):
        return [v for x in node for v in _numbers(x)]
    return [float(node)] if isinstance(node, (int, float)) and not isinstance(node, bool) else []


def test_reference_values_are_those_of_the_demo_file():
    """Every AUTO or SciPy value typed in auto_demos.py occurs in demos.json (where it is at hand)."""
    path = Path(__file__).resolve().parents[1] / demo.DEMOS_JSON
    if not path.exists():
        pytest.skip(f"{demo.DEMOS_JSON} is not part of this checkout")
    numbers = np.array(_numbers(json.loads(path.read_text())))
    for key, ref in REFERENCE.items():
        if ref.kind == "exact":
            continue
        parts = [ref.value.real, ref.value.imag] if isinstance(ref.value, complex) else [ref.value]
        for v in parts:
            assert np.any(np.abs(numbers - v) <= 1e-12 * abs(v)), key
    assert math.isclose(REFERENCE["fhn.r4.c"].value, 0.89442719767, rel_tol=1e-10)
