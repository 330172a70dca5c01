"""Cycle branches of any wheel model: the one implementation (limit_cycles) on the built-in models.

The paper's wheel through a Hopf speed and an explicit model, the rigid wheel's validity limit, the
rule that turns branches into unsafe (bistable) ranges, and chapters 4 and 8 giving the paper's
wheel the same ranges.
"""

import dataclasses
import math
import warnings

import numpy as np
import pytest

from shimmylib.analyses import continuation_study as study
from shimmylib.analyses import hopf, limit_cycles as lc, stability, tyre_study as ts
from shimmylib.analyses.stability import unstable_speeds
from shimmylib.engines.continuation import ConvergenceWarning, CycleRecord, PointKind, StopReason
from shimmylib.engines.intervals import IntervalSet
from shimmylib.models import wheels
from shimmylib.models.paper import paper_params

P = paper_params()
V_GRID = ts.speed_grid(300)


def synthetic(V, stable, ends=(), load=None):
    """A branch over speeds ``V`` with its Hopf point of origin and the special points ``ends``
    ``(kind, index, V)``; only what the unsafe-range rule reads is filled in."""
    n = V.size
    cycle = lambda amplitude: CycleRecord(np.ones(2), amplitude, 1.0, amplitude, False, amplitude)
    points = [lc.CyclePoint(PointKind.HOPF, float(V[0]), cycle(0.0))]
    points += [lc.CyclePoint(PointKind(kind), v, cycle(0.1), i) for kind, i, v in ends]
    return lc.CycleBranch(V=V, period=np.ones(n), amplitude=np.ones(n), stable=np.asarray(stable), multipliers=np.ones((n, 2)),
                          special_points=points, status=StopReason.BOUNDS, reason="", k_nl=0.0,
                          states=np.zeros((n, 1)), meshes=np.zeros((n, 2)), load=load)


def test_unsafe_ranges_cut_the_unstable_speeds_out_of_the_stable_cycles_within_the_validity_limit():
    V = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    br = synthetic(V, [True, True, False, True, True, True])
    U = IntervalSet([(0.5, 1.5), (4.5, 4.8)])
    assert lc.unsafe_ranges(P, [br], U) == IntervalSet([(1.5, 2.0), (4.0, 4.5), (4.8, 6.0)])
    # cycles beyond the model's validity limit (load > 1) do not count, stable or not
    cut = dataclasses.replace(br, load=np.array([0.1, 0.2, 0.3, 0.5, 0.9, 2.0]))
    assert lc.unsafe_ranges(P, [cut], U) == IntervalSet([(1.5, 2.0), (4.0, 4.5), (4.8, 5.0)])
    assert cut.first_invalid == 5 and br.first_invalid is None and br.valid.all()


def test_unsafe_ranges_end_at_the_located_folds_and_torus_points():
    """A stable stretch extends to the special points beside it (the fold between points 1 and 2 at
    V = 2.4, the torus point between 4 and 5 at 5.7), not to its last stable point."""
    V = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0])
    stable = [False, True, False, True, True, False]
    br = synthetic(V, stable, [("LPC", 1, 2.4), ("NS", 4, 5.7)])
    assert lc.unsafe_ranges(P, [br], IntervalSet()) == IntervalSet([(2.0, 2.4), (4.0, 5.7)])
    assert lc.unsafe_ranges(P, [br], IntervalSet([(5.0, 5.5)])) == IntervalSet([(2.0, 2.4), (4.0, 5.0), (5.5, 5.7)])
    # a lone stable point with no special point beside it has no length
    assert lc.unsafe_ranges(P, [synthetic(V, stable)], IntervalSet()) == IntervalSet([(4.0, 5.0)])


def test_a_branch_from_a_hopf_speed_of_the_paper_model_is_the_branch_from_its_hopf_point():
    """The speed alone (an end of the model's unstable speeds, stability.unstable_speeds) and the model passed
    explicitly give the branch of the exact Hopf point: the normal form is the engine's on the
    model's System, so the first cycle, the folds and the arrival agree."""
    q = P.replace(k_nl=0.0)
    hp = hopf.hopf_points(q)[1]
    V_h = unstable_speeds(wheels.paper_model(), q, V_GRID).intervals.ends[1]
    assert V_h == pytest.approx(hp.V, rel=1e-9)
    ref = lc.cycles_from_hopf(q, hp, (0.3, 20.0), "test")
    ours = lc.cycles_from_hopf(q, V_h, (0.3, 20.0), "test", model=wheels.paper_model(),
                               others=[h.V for h in hopf.hopf_points(q)])
    assert ours.outcome is lc.CycleStatus.COMPLETE and ours.load is None
    assert ours.period[0] == pytest.approx(2 * math.pi / hp.omega, rel=1e-3) and ours.amplitude[0] < 1e-2
    assert ours.V.size == ref.V.size
    np.testing.assert_allclose(ours.V, ref.V, rtol=1e-6)
    np.testing.assert_allclose([s.V for s in ours.points("LPC")], [s.V for s in ref.points("LPC")], rtol=1e-8)
    assert ours.arrival().V == pytest.approx(ref.arrival().V, rel=1e-8)


def test_a_model_without_exact_third_derivatives_starts_on_its_normal_form_cycle():
    """The string tyre (differences of the exact Hessian, no third-derivative tensor) starts its
    branch from the normal form of hopf.hopf_point, not from the linear cycle (l1 = 0)."""
    m = wheels.string_model(4)
    V_h = unstable_speeds(m, P, V_GRID).intervals.ends[0]
    start, hp = lc._hopf_start(m, P, V_h), hopf.hopf_point(m, P, V_h)
    assert not m.exact_d3 and hp.l1 != 0 and start.l1 == hp.l1
    assert start.omega == hp.omega and start.dRe_dV == pytest.approx(hp.dRe_dV, rel=1e-12)


def test_hopf_branches_start_each_connected_branch_once():
    """The branch from the lowest Hopf point returns at the second, and the thin interval's at the
    fourth: two branches for four Hopf points."""
    q = P.replace(k_nl=0.0)
    speeds = [h.V for h in hopf.hopf_points(q)]
    branches = lc.hopf_branches(q, speeds, lc.BRANCH_V_RANGE, "test")
    assert [b.hopf_V for b in branches] == [speeds[0], speeds[2]]
    assert [b.arrival().V for b in branches] == [pytest.approx(speeds[1], abs=1e-3), pytest.approx(speeds[3], abs=1e-3)]


def test_a_speed_that_is_no_hopf_point_is_refused_naming_it():
    with pytest.raises(ValueError, match="hopf_point: V = 3 is not a Hopf point"):
        lc.cycles_from_hopf(P, 3.0, (0.3, 20.0), "test", model=wheels.paper_model())
    with pytest.raises(TypeError, match="hopf_point"):
        lc.cycles_from_hopf(P, "5.48", (0.3, 20.0), "test")
    with pytest.raises(TypeError, match="model"):
        lc.cycles_from_hopf(P, hopf.hopf_points(P)[0], (0.3, 20.0), "test", model="paper")


def test_rigid_cycle_branch_ends_beyond_the_friction_limit():
    m = wheels.rigid_model()
    q = P.replace(k_a=1.1109, c_a=0.035827, k_nl=-0.1)  # the chapter's best v_min tuning, softened
    U = unstable_speeds(m, q, V_GRID).intervals
    (hopf_V, _), = U
    settings = dict(ntst=16, max_steps=60, ds_max=0.5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the engine's warning is for branches that failed, not this one
        br = lc.cycles_from_hopf(q, hopf_V, (0.1, 10.0), "test", model=m, **settings)
    assert br.status is StopReason.MESH_FAILURE and br.outcome is lc.CycleStatus.BEYOND_VALIDITY
    # the first cycle (max |psi| = amplitude0) is well within the limit, the last far beyond it: the
    # wheel would slide long before the mesh fails
    assert br.load[0] < 0.1 and br.load[-1] > 10
    i = br.first_invalid
    assert br.valid[:i].all() and 0.02 < br.amplitude[i] < 0.1
    # subcritical (k_nl below k_nl* = -0.057): the branch turns back to lower speeds, unstable
    assert not br.stable[1:].any() and br.V[-1] < hopf_V
    assert lc.unsafe_ranges(q, [br], U) == IntervalSet()
    # the same branch without the friction limit is a numerical failure, and says so
    with pytest.warns(ConvergenceWarning, match="MESH_FAILURE"):
        bare = lc.cycles_from_hopf(q, hopf_V, (0.1, 10.0), "test", model=dataclasses.replace(m, load=None), **settings)
    assert bare.outcome is lc.CycleStatus.FAILED and bare.load is None and bare.valid.all()


def test_the_paper_wheels_bistable_ranges_are_the_same_in_chapters_4_and_8():
    """Chapter 4's call (continuation_study.unsafe_sweep: the branch from the lowest of
    hopf.hopf_points, the exact Hurwitz intervals, chapter 4's V range) and chapter 8's
    (tyre_study.cycle_study of the paper model at the paper's tuning: the Hopf speeds of its
    stability.unstable_speeds, every connected branch, its own window) at the same quality give the same
    ranges, each stretch ending at its located fold (0.6794, not the nearest branch point) or at a
    Hopf point; the thin unstable interval splits the right one."""
    p = ts.nonlinear_tunings(P, {})["paper"]
    ch4 = study.unsafe_sweep(p, [0.0], {}, {}, lc.BRANCH_V_RANGE, "test")[0.0]
    ch8 = ts.cycle_study("paper", p, ts.SETUPS["paper"].bounds, "test", k_nl=[0.0])
    assert ch8.bistable[:, 0].tolist() == [0.0] * len(ch4) == [0.0] * 3
    np.testing.assert_allclose(ch8.bistable[:, 1:], ch4, rtol=1e-8)
    V_H = [h.V for h in hopf.hopf_points(p)]
    assert ch4[0][0] == pytest.approx(0.67945, rel=1e-4) and ch4[0][1] == pytest.approx(V_H[0], rel=1e-9)
    assert [ch4[1][0], ch4[1][1], ch4[2][0]] == pytest.approx(V_H[1:], rel=1e-9)
    np.testing.assert_allclose(ch8.unstable, np.array(stability.unstable_intervals(p)), rtol=1e-9)
