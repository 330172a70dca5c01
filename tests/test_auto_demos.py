"""AUTO-07p's own demo problems through the generic continuation engine (issue 11).

Each demo is a SymPy model (:mod:`shimmylib.compendium.auto_demos`) passed unchanged, as a
:class:`~shimmylib.engines.system.System`, to the same public calls the towed wheel uses; the runs
themselves are :mod:`shimmylib.compendium.auto_demo_runs`, shared with the book's demo chapter:
equilibrium branches with fold, Hopf and branch point detection; cycles from a Hopf point with fold,
torus and period-doubling detection and Floquet multipliers; branch switching at a branch point of
equilibria, at a branch point of cycles and at a period doubling; curves of folds and Hopf points of
equilibria, of folds of cycles and of torus points in two parameters.

Here each branch's structure is checked (statuses, the kinds and order of its special points, that
they are located), and every value with a reference is compared with it
(:func:`~shimmylib.compendium.auto_demo_runs.compare`: exact values, the SciPy re-solutions stored
beside AUTO's output, or AUTO's own converged values, with the tolerances of
:class:`~shimmylib.compendium.auto_demos.Ref`; periods and multipliers of the collocation
discretisation within ``PERIOD_RTOL`` and ``MULTIPLIER_RTOL``).
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from shimmylib.compendium import auto_demo_runs as runs
from shimmylib.compendium import auto_demos as demo
from shimmylib.compendium.auto_demos import REFERENCE
from shimmylib.engines.continuation import (EquilibriumProblem, PointKind, Settings, StopReason, TorusCurveProblem,
                                            continuation, correct_at, cycles_from_hopf, double_period, nontrivial)


@pytest.fixture(scope="module")
def demos() -> dict[str, runs.DemoRun]:
    """Every demo, run once for the module."""
    return {name: runs.run(name) for name in runs.DEMOS}


def kinds(branch) -> list[PointKind]:
    return [s.kind for s in branch.special]


@pytest.mark.parametrize("name", runs.DEMOS)
def test_every_value_agrees_with_its_reference(demos, name):
    run = demos[name]
    rows = runs.compare(run)
    assert rows and all(r.demo == run.name for r in rows)
    bad = [(r.quantity, r.ours, r.reference.value, r.relative_difference) for r in rows if not r.agrees]
    assert not bad


def test_every_reference_value_is_compared(demos):
    """The chapter's table covers REFERENCE whole (each key once), so no reference goes unchecked."""
    keys = [r.key for run in demos.values() for r in runs.compare(run)]
    assert sorted(keys) == sorted(REFERENCE) and len(set(keys)) == len(keys)


def test_a_wrong_value_is_seen():
    row = runs.Row("ab", "cusp p2", "ab.cusp.p2", 16.0 * (1 + 1e-8), REFERENCE["ab.cusp.p2"].rtol)
    assert not row.agrees and row.relative_difference == pytest.approx(1e-8)


def test_ab_structure(demos):
    b = demos["ab"].branches
    expected = {"r2_2": ["HB"], "r2_3": ["HB"], "r2_4": ["HB"], "r2_5": ["HB", "LP", "LP", "HB"],
                "r2_6": ["HB", "LP", "LP", "HB"]}
    for name, names in expected.items():
        _, branch = b["equilibria"][name]
        assert branch.status is StopReason.BOUNDS and branch.ok
        found = [s for s in branch.special if s["p1"] <= 0.25]
        assert [s.kind for s in found] == [PointKind.HOPF if n == "HB" else PointKind.LP for n in names]
        assert all(s.located for s in found)
        for s in found:  # a fold is an extremum of the parameter, outside its bracket
            if s.kind == PointKind.HOPF:
                assert min(s.parameter_bracket) <= s["p1"] <= max(s.parameter_bracket)
    for sign, kind in ((+1, PointKind.BT), (-1, PointKind.CUSP)):
        _, locus = b["folds"][sign]
        assert locus.status is StopReason.BOUNDS and runs.special(locus, kind)[0].located
    _, to_bt = b["hopf"][("p1", "p2")]
    assert to_bt.status is StopReason.BOGDANOV_TAKENS and to_bt.ok
    assert len(runs.special(to_bt, PointKind.BT)) == 1 and runs.special(to_bt, PointKind.BT)[0].located
    _, in_p1 = b["hopf"][("p2", "p1")]
    assert in_p1.status is StopReason.BOUNDS
    assert np.all(np.array([o.kappa for o in in_p1.records]) > 0)  # Hopf points all along
    assert b["cycles"][1].status is StopReason.BOUNDS


def test_pp2_structure(demos):
    """Three equilibrium branches meet at two branch points: the trivial one (u = 0), the prey-only one
    (u2 = 0) reached by switching at the first branch point, and the coexistence one (u1 = 1/p4)."""
    b = demos["pp2"].branches
    assert kinds(b["trivial"]) == [PointKind.BP]
    assert b["switch"].ok and b["switch"].u[0] > 0, b["switch"].reason
    assert np.allclose([u[1] for u in b["prey"].points], 0.0, atol=1e-12)  # on u2 = 0
    assert kinds(b["prey"])[:2] == [PointKind.BP, PointKind.LP]
    assert kinds(b["both"]) == [PointKind.HOPF, PointKind.BP]
    assert all(s.located for s in b["trivial"].special + b["prey"].special[:2] + b["both"].special)


def test_plp_structure(demos):
    b = demos["plp"].branches
    assert b["equilibria"].ok and kinds(b["equilibria"]) == [PointKind.HOPF, PointKind.HOPF]
    orbits, cycles = b["cycles"]
    assert cycles.status is StopReason.REACHED_EQUILIBRIUM  # the cycles join the two Hopf points
    assert cycles["rho"][-1] == pytest.approx(REFERENCE["plp.HB2"].value, abs=1e-4)
    folds = runs.special(cycles, PointKind.LPC)
    assert len(folds) == 2 and all(s.located for s in folds)
    for s in folds:  # a fold of cycles: a second multiplier at 1
        assert np.min(np.abs(nontrivial(s.record.multipliers) - 1.0)) < 1e-4
    assert all(locus.status is StopReason.BOUNDS for _, locus in b["hopf"].values())
    assert all(locus.status is StopReason.BOUNDS for _, _, locus in b["fold_of_cycles"].values())


def test_fhn_structure(demos):
    b = demos["fhn"].branches
    assert kinds(b["equilibria"]) == [PointKind.HOPF]
    assert all(locus.status is StopReason.BOUNDS for _, locus in b["hopf"].values())
    assert b["cycles"][1].status is StopReason.BOUNDS
    assert kinds(b["cycles"][1]) == [PointKind.LPC]  # the canard explosion turns back once


def test_tor_structure(demos):
    b = demos["tor"].branches
    assert kinds(b["equilibria"]) == [PointKind.HOPF, PointKind.BP]
    lpc, bp = [s for s in b["cycles"][1].special if s.kind in (PointKind.LPC, PointKind.BP)][:2]
    assert (lpc.kind, bp.kind) == (PointKind.LPC, PointKind.BP) and bp.located
    assert b["switch"].ok, b["switch"].reason  # the first point lies off the symmetric branch (checked there)
    assert b["switch"].distance > 0.5e-3
    assert b["switched"].status is StopReason.BOUNDS
    ns, pd = [s for s in b["switched"].special if s.kind in (PointKind.NS, PointKind.PD)]
    assert (ns.kind, pd.kind) == (PointKind.NS, PointKind.PD) and ns.located and pd.located
    assert len([m for m in ns.record.multipliers if m.imag > 0]) == 1
    assert len([m for m in nontrivial(pd.record.multipliers) if abs(m + 1) > 1e-3]) == 1
    assert b["torus"][2].status is StopReason.BOUNDS


def test_tor_branch_point_of_cycles_does_not_depend_on_the_step(demos):
    """Bisection on the determinant's sign, then the secant of the bordered test across the last
    bracket: another step size gives the same point to 1e-8 (it gave 2e-3 apart before)."""
    b = demos["tor"].branches
    orbits, cycles = b["cycles"]
    hopf = runs.special(b["equilibria"], PointKind.HOPF)[0]
    system = demo.tor()
    _, other = cycles_from_hopf(system, EquilibriumProblem(system, demo.START["tor"], "rn"), hopf, (-0.9, -0.4),
                                ntst=25, ds=0.007, ds_max=0.03, max_steps=40, adapt_every=0)
    first, second = (runs.special(branch, PointKind.BP)[0] for branch in (cycles, other))
    assert first.located and second.located
    assert abs(first["rn"] - second["rn"]) < 1e-8
    assert abs(first.u[orbits.coll.period_index] - second.u[orbits.coll.period_index]) < 1e-8


def test_lor_structure(demos):
    """PD of the symmetric cycle, a switch to the doubled branch (twice the period), its own PD, and the
    branch doubled again with its PD; the first branch's problem is not re-meshed by the switch."""
    cascade = demos["lor"].branches["cascade"]
    assert len(cascade) == 3
    for (orbits, branch), (doubled, next_branch) in zip(cascade, cascade[1:]):
        pd = runs.special(branch, PointKind.PD)
        assert branch.status is StopReason.BOUNDS and len(pd) >= 1 and pd[0].located
        assert next_branch.points[0][doubled.coll.period_index] == pytest.approx(
            2 * pd[0].u[orbits.coll.period_index], rel=1e-3)
    orbits, first = cascade[0]
    pd1 = runs.special(first, PointKind.PD)
    mesh = orbits.coll.mesh.copy()
    double_period(orbits, pd1[0], 0.5)
    assert np.array_equal(orbits.coll.mesh, mesh)


def test_tor_torus_curve_by_the_minimally_augmented_system(demos):
    """The same end point as the chapter's NS curve with TorusCurveProblem (exact gradients), started
    from the NS point by name."""
    b = demos["tor"].branches
    orbits = b["cycles"][0]
    ns = runs.special(b["switched"], PointKind.NS)[0]
    curve, z0, t0 = TorusCurveProblem.from_point(orbits, ns, "be")
    be = REFERENCE["tor.r5.rn"].at
    locus = continuation(curve, z0, -t0, Settings(ds=0.01, ds_max=0.05, max_steps=60, bounds=(be, 0.6)))
    assert locus.status is StopReason.BOUNDS
    z = correct_at(curve, locus.points[-1], be)[0]
    for key, value in (("tor.r5.rn", z[curve.coordinates["rn"]]), ("tor.r5.T", z[curve.coll.period_index])):
        assert abs(value - REFERENCE[key].value) <= REFERENCE[key].rtol * abs(REFERENCE[key].value), key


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


def test_the_row_closest_to_its_tolerance_is_the_largest_fraction_not_the_largest_difference():
    key = next(iter(REFERENCE))
    value = REFERENCE[key].value
    loose = runs.Row("demo", "loose", key, value * (1 + 5e-6), rtol=1e-4)  # 5 % of its tolerance
    tight = runs.Row("demo", "tight", key, value * (1 + 1e-9), rtol=1e-8)  # 10 %
    assert runs.closest_to_tolerance([loose, tight]) is tight
    assert tight.tolerance_used == pytest.approx(0.1, rel=1e-5)
