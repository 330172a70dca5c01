"""LIM estimators on systems whose basins are known exactly, and the wheel's integrity study."""

import math

import numpy as np
import pytest
import sympy as sp

from shimmylib.analyses import integrity
from shimmylib.analyses.stability import is_stable
from shimmylib.engines.basins import batched
from shimmylib.engines.basins.lim import (DynIn, PhaseSpace, Problem, RayBisection, box_radius, lyapunov_certificate,
                                         min_over_seeds, stop_rules)
from shimmylib.engines.system import from_sympy
from shimmylib.models import towed_wheel, wheels
from shimmylib.models.paper import TUNING_V_MAX, paper_params

X = sp.symbols("x0:3")
M = sp.symbols("m0:3")
#: x' = -x (1 - sum m_i x_i^2): the basin of 0 is the ellipsoid sum m_i x_i^2 < 1 (all space if m = 0)
ELLIPSOID = from_sympy(X, M, [-x * (1 - sum(m * y**2 for m, y in zip(M, X))) for x in X], name="ellipsoid")
W = np.array([1.0, 0.25, 4.0])
SPACE = PhaseSpace(weights=tuple(W), lower=(-3.0,) * 3, upper=(3.0,) * 3)
DYNIN = DynIn(n_runs=60, t_final=60.0)
RAYS = RayBisection(n_directions=128, n_bisect=12, t_final=60.0)


def ellipsoid(m):
    return Problem(system=ELLIPSOID, par=m, x_e=np.zeros(3), space=SPACE)


def exact_lim(m):
    """Largest weighted ball inside sum m_i x_i^2 < 1: 1 / sqrt(max_i m_i / w_i)."""
    return 1.0 / math.sqrt(np.max(np.asarray(m) / W))


@pytest.mark.parametrize("m", [W, [1.0, 0.5, 3.0]], ids=["ball", "ellipsoid"])
def test_both_estimators_bound_the_exact_basin_radius_from_above_and_find_it(m):
    R = exact_lim(m)
    dynin = DYNIN.estimate([ellipsoid(m)] * 2, seed=[0, 1])
    rays = RAYS.estimate(ellipsoid(m))
    # DynIn's restarts find the thin side of an anisotropic basin slowly: 60 runs leave it ~25 % high
    slack = 1.05 if m is W else 1.3
    for res in dynin:
        assert R * (1 - 1e-6) <= res.upper_bound <= slack * R and res.radius == res.upper_bound
        assert not res.limited_by_box and np.all(np.diff(res.history) <= 0)
        # every non-returning run started outside the exact basin: the bound is a proof
        assert np.all(np.sum(np.asarray(m) * res.x0[~res.returned] ** 2, axis=1) >= 1 - 1e-9)
    assert R * (1 - 1e-6) <= rays.upper_bound <= 1.01 * R
    assert 0 < rays.lower_bound <= R


def test_globally_stable_linear_system_has_no_upper_bound_and_reports_the_box_radius():
    box = 3.0 * math.sqrt(W.min())
    for est in (DYNIN.replace(n_runs=10), RAYS.replace(n_directions=16)):
        res = est.estimate(ellipsoid([0, 0, 0]))
        assert res.upper_bound == math.inf and res.returned.all()
        assert res.radius == pytest.approx(box) and res.limited_by_box and "box" in res.reason


def test_certificate_is_the_exact_region_of_the_sampled_bound():
    # J - A = r^2 I + 2 x x^T W has P-norm 3 r^2 and mu = 2, so r_cert = sqrt(safety / 3)
    for safety in (0.5, 1.0):
        cert = lyapunov_certificate(ellipsoid(W), safety)
        assert cert.mu == pytest.approx(2.0)
        assert cert.radius == pytest.approx(math.sqrt(safety / 3), rel=2e-3)


def test_results_are_deterministic_in_the_seed():
    est = DYNIN.replace(n_runs=12)
    a, b, c = (est.estimate(ellipsoid(W), seed=k) for k in (3, 3, 4))
    assert np.array_equal(a.x0, b.x0) and a.radius == b.radius and not np.array_equal(a.x0, c.x0)


def test_bad_input_is_refused_with_the_argument_named():
    with pytest.raises(TypeError, match="seed"):
        DYNIN.estimate(ellipsoid(W), seed="abc")
    with pytest.raises(TypeError, match="seed"):
        DYNIN.estimate(ellipsoid(W), seed=1.5)
    with pytest.raises(ValueError, match="n_runs"):
        DynIn(n_runs=0)
    with pytest.raises(ValueError, match="t_final"):
        RayBisection(t_final=math.inf)
    with pytest.raises(ValueError, match="entries"):
        PhaseSpace(weights=(1.0, 1.0), lower=(-1.0,), upper=(1.0,))
    with pytest.raises(ValueError, match="par must hold 3"):
        Problem(system=ELLIPSOID, par=[1.0], x_e=np.zeros(3), space=SPACE)
    with pytest.raises(ValueError, match="not an equilibrium"):
        Problem(system=ELLIPSOID, par=W, x_e=[0.5, 0, 0], space=SPACE)


def test_unstable_and_too_stiff_equilibria_are_refused():
    y, lam = sp.symbols("y lam")
    linear = from_sympy([y], [lam], [lam * y], name="linear")
    space = PhaseSpace(weights=(1.0,), lower=(-1.0,), upper=(1.0,))
    with pytest.raises(ValueError, match="not linearly asymptotically stable"):
        DYNIN.estimate(Problem(system=linear, par=[0.5], x_e=[0.0], space=space))
    # t_final * |lambda| = 60 * 1e9 steps of an explicit method is beyond any step budget
    with pytest.raises(ValueError, match="too stiff"):
        DYNIN.estimate(Problem(system=linear, par=[-1e9], x_e=[0.0], space=space))


def test_min_over_seeds_keeps_the_smallest_upper_bound_and_reports_the_spread():
    results = DYNIN.replace(n_runs=8).estimate([ellipsoid([1.0, 0.5, 3.0])] * 3, seed=[0, 1, 2])
    best, spread = min_over_seeds(results)
    radii = [r.radius for r in results]
    assert best.radius == min(radii) and spread == pytest.approx(max(radii) / min(radii) - 1)


# --------------------------------------------------------------------------- a thin finger (issue 14, 2c)
Y = sp.symbols("y0:5")
A_FAR, B_FINGER, K_FINGER = 0.3, 3.7, 3.0
S = A_FAR * sum(v**2 for v in Y) + B_FINGER * Y[0] ** 2 * sp.exp(-K_FINGER * sum(v**2 for v in Y[1:]))
#: x' = -x (1 - s(x)): every run moves along its own ray and stops at the first r with s(r u) = 1. The basin
#: is far (r = 1 / sqrt(0.3)) except in a thin finger around the y0 axis that reaches in to
#: r = 1 / sqrt(A_FAR + B_FINGER) = 0.5, the exact LIM; on the sphere of radius 1.1 (where DynIn restarts
#: while its estimate sits at the box radius 1) the finger covers about 7 % of the directions.
FINGER = from_sympy(Y, [], [-v * (1 - S) for v in Y], name="finger")
FINGER_LIM = 1 / math.sqrt(A_FAR + B_FINGER)


def test_single_dynin_series_have_a_heavy_upper_tail_that_the_minimum_over_seeds_removes():
    problem = Problem(system=FINGER, par=[], x_e=np.zeros(5),
                      space=PhaseSpace(weights=(1.0,) * 5, lower=(-1.0,) * 5, upper=(1.0,) * 5))
    est = DynIn(n_runs=30, t_final=40.0)
    radii = np.array([r.radius for r in est.estimate([problem] * 12, seed=list(range(12)))])
    box = box_radius(problem.space)
    assert np.all(radii >= FINGER_LIM * (1 - 1e-6))  # every series is an upper bound
    # the cause: a series that draws no point of the finger from the restart sphere stays at the box
    # radius, twice the LIM, while the others come down towards it
    stuck = radii >= box * (1 - 1e-12)
    assert stuck.sum() >= 2 and np.median(radii[~stuck]) < 1.6 * FINGER_LIM
    groups = radii.reshape(4, 3)  # the map's rule: the smallest of three seeds per cell
    assert np.all(groups.min(axis=1) < 0.9 * box)


# --------------------------------------------------------------------------- the wheel
P = paper_params()


def test_the_wheel_problem_is_the_model_system_at_the_paper_parameters():
    problem = integrity.shimmy_problem(P.replace(k_nl=-0.05), 7.0)
    assert problem.system is towed_wheel.system(5) and problem.space == wheels.SHIMMY_SPACE
    assert problem.par[0] == 7.0 and tuple(problem.par[-4:]) == (*TUNING_V_MAX, P.absorber.I_a, -0.05)
    assert integrity.box_radius() == box_radius(wheels.SHIMMY_SPACE) == pytest.approx(10 / np.sqrt(466), rel=1e-12)
    # every model's box radius is its nearest face in the weighted norm
    for m in (wheels.rigid_model(), wheels.string_model(4)):
        assert integrity.box_radius(m) == pytest.approx(min(math.sqrt(w) * b for w, b in zip(m.weights, m.box)),
                                                        rel=1e-15)


def test_unstable_velocity_bad_seed_and_huge_velocity_are_refused_consistently():
    """The wheel's stability is the estimators' own test (the Jacobian's eigenvalues), and it agrees
    with the Routh-Hurwitz verdict at a stable and an unstable speed; errors name V."""
    assert not bool(is_stable(P, 3.0)) and bool(is_stable(P, 0.5))
    assert not integrity.shimmy_problem(P, 3.0).linearly_stable and integrity.shimmy_problem(P, 0.5).linearly_stable
    with pytest.raises(ValueError, match="V = 3: the equilibrium is not linearly asymptotically stable"):
        integrity.local_integrity_measure(P, 3.0)
    with pytest.raises(TypeError, match="seed"):
        integrity.local_integrity_measure(P, 0.5, seed="abc")
    with pytest.raises(TypeError, match="model"):
        integrity.local_integrity_measure(P, 0.5, model="paper")
    # is_stable calls V = 1e300 stable; the LIM must not call it unstable but refuse it as too stiff
    assert bool(is_stable(P, 1e300))
    with pytest.raises(ValueError, match="too stiff") as info:
        integrity.local_integrity_measure(P, 1e300)
    assert "not linearly" not in str(info.value) and "1e+300" in str(info.value)


def test_static_equilibria_sit_where_the_absorber_torque_vanishes():
    p = P.replace(k_nl=-0.1)
    x, dist = integrity.static_equilibria(p, 6.0)
    d = math.sqrt(TUNING_V_MAX[0] / 0.1)
    np.testing.assert_allclose(np.abs(x[:, 3]), d, rtol=1e-10)
    np.testing.assert_allclose(x[:, [0, 1, 2, 4]], 0.0, atol=1e-10)
    np.testing.assert_allclose(dist, d / math.sqrt(26), rtol=1e-10)
    assert integrity.static_equilibria(P, 6.0)[0].shape == (0, 5)


def test_static_equilibria_of_every_model_solve_its_field_with_the_wheel_at_rest():
    """For the rigid wheel and the string tyre too: f(x) = 0 there, the absorber at
    phi = +-sqrt(-k_a / k_nl) and the wheel's steer angle at zero; none without softening."""
    q = P.replace(k_nl=-0.1)
    for m in (wheels.rigid_model(), wheels.string_model(4)):
        x, d = integrity.static_equilibria(q, 3.0, m)
        phi, psi = (x[:, m.system.states.index(name)] for name in ("phi", "psi"))
        np.testing.assert_allclose(np.sort(phi), [-math.sqrt(10 * TUNING_V_MAX[0]), math.sqrt(10 * TUNING_V_MAX[0])],
                                   rtol=1e-10)
        np.testing.assert_allclose(psi, 0.0, atol=1e-10)
        np.testing.assert_allclose(m.system.f(x.T, m.par(q, 3.0)), 0.0, atol=1e-10)
        np.testing.assert_allclose(d, np.sqrt(np.sum(np.asarray(m.weights) * x**2, axis=1)), rtol=1e-14)
    assert integrity.static_equilibria(P, 3.0, wheels.rigid_model())[1].size == 0


def test_shimmy_grid_takes_the_smallest_seed_is_cached_and_masks_unstable_points(tmp_path, monkeypatch):
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path))
    est = DynIn(n_runs=3, t_final=5.0)
    args = (P, [-0.05, 0.0], [0.5, 3.0], est)
    first = integrity.lim_grid(*args, seeds=(0, 1), workers=1, progress=False)
    again = integrity.lim_grid(*args, seeds=(0, 1), workers=1, progress=False)
    assert isinstance(again, integrity.LIMGrid)  # read back from the cache as the type it is
    assert np.isnan(first.radius[:, 1]).all() and not first.stable[:, 1].any()
    box = box_radius(wheels.SHIMMY_SPACE)
    assert np.all((first.radius[:, 0] > 0) & (first.radius[:, 0] <= box + 1e-12))
    np.testing.assert_array_equal(first.radius, np.min(first.radius_seeds, axis=2))
    # each seed's value is the estimate of one series with that cell's seed
    one = est.estimate(integrity.shimmy_problem(P.replace(k_nl=-0.05), 0.5), seed=integrity.grid_seed(1, 0, 0, 2))
    assert first.radius_seeds[0, 0, 1] == one.radius
    np.testing.assert_array_equal(first.per_seed, again.per_seed)
    np.testing.assert_array_equal(first.stable, again.stable)
    assert len(list((tmp_path / "lim_grid").glob("*.npz"))) == 1
    for bad in ({"workers": 0}, {"workers": True}, {"workers": 1.5}, {"workers": 10**6}, {"chunk": 1.5}):
        with pytest.raises((TypeError, ValueError), match=next(iter(bad))):
            integrity.lim_grid(*args, progress=False, **bad)
    for bad in ([], [-1], [1.5], [True]):  # a fractional seed is refused, not truncated
        with pytest.raises((TypeError, ValueError), match="seeds"):
            integrity.lim_grid(P, [0.0], [0.5], seeds=bad, workers=1, progress=False)


def test_a_grid_of_another_model_is_its_single_estimates_and_skips_unstable_speeds(tmp_path, monkeypatch):
    """The rigid wheel's map: each cell is the estimator's on the cell's problem with the grid seed;
    above its onset (about 4.75 at this tuning) the straight run is unstable and the cell NaN."""
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path))
    m, q = wheels.rigid_model(), P.replace(k_a=1.1109118836887812, c_a=0.03582273461382491)
    est = DynIn(n_runs=3, t_final=50.0)
    g = integrity.lim_grid(q, [-0.1, 0.0], [2.0, 6.0], est, workers=1, progress=False, model=m)
    assert np.isnan(g.radius[:, 1]).all() and not g.stable[:, 1].any() and g.stable[:, 0].all()
    one = integrity.local_integrity_measure(q.replace(k_nl=0.0), 2.0, est, seed=integrity.grid_seed(0, 1, 0, 2),
                                            model=m)
    assert g.radius[1, 0] == one.radius and g.runs == est.n_runs and not g.slow_returning


def test_stop_rules_put_the_convergence_cube_on_three_dynin_cells():
    rules = stop_rules(integrity.shimmy_problem(P, 0.5), DynIn())
    width = np.subtract(wheels.SHIMMY_BOX[1], wheels.SHIMMY_BOX[0])
    np.testing.assert_allclose(rules.cell_half, 1.5 * width / 1001, rtol=1e-14)
    np.testing.assert_allclose(rules.upper, np.minimum(wheels.SHIMMY_BOX[1], wheels.SHIMMY_LIMITS))
    assert isinstance(batched.Outcome(int(batched.ESCAPED)), batched.Outcome)


def test_the_slow_transient_grid_reuses_exactly_the_series_without_slow_runs(tmp_path, monkeypatch):
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path))
    est = DynIn(n_runs=6, t_final=300.0)
    args = (P, [-0.15, 0.0], [0.6, 7.0])
    plain = integrity.lim_grid(*args, est, seeds=(0, 1), workers=1, progress=False)
    slow_est = est.replace(slow_as_converging=True)
    direct = integrity.lim_grid(*args, slow_est, seeds=(0, 1), workers=1, progress=False)
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path / "alone"))
    alone = integrity.lim_grid(*args, slow_est, seeds=(0, 1), workers=1, progress=False)
    assert (plain.per_seed[4] > 0).any() and (plain.per_seed[4] == 0).any()  # both branches taken
    # every (cell, seed) of the reusing grid equals the slow estimator run on it directly
    cells = [(i, j, s) for i in range(2) for j in range(2) for s in range(2) if plain.stable[i, j]]
    seeded = [(args[1][i], args[2][j], integrity.grid_seed((0, 1)[s], i, j, 2)) for i, j, s in cells]
    full = integrity._grid_task((wheels.paper_model(), P, seeded, slow_est, 0))
    for (i, j, s), values in zip(cells, full):
        np.testing.assert_array_equal(direct.per_seed[:, i, j, s], values)
    np.testing.assert_array_equal(alone.per_seed, direct.per_seed)  # same with a cold cache


def test_where_the_two_rules_for_slow_transients_differ_the_runs_still_decaying_return():
    """The LIM the book states counts runs still decaying at t_final as returning
    (:func:`integrity.lim_estimator`); DynIn counts them as escapes. Above the unstable range at
    k_nl = -0.13 (V = 10.4) DynIn's rule puts the LIM at a fiftieth of the book's. The run that sets
    DynIn's estimate, integrated ten times longer by another integrator (DOP853), returns to the
    straight run: DynIn's rule is wrong there."""
    from shimmylib.analyses import integrity_study, simulate
    p, V = P.replace(k_nl=-0.13), 10.4
    est = DynIn(n_runs=16, t_final=300.0)
    dynin = integrity.local_integrity_measure(p, V, est)
    book = integrity.local_integrity_measure(p, V, est.replace(slow_as_converging=True))
    assert dynin.n_slow > 0 and book.radius > 10 * dynin.radius
    failed = np.flatnonzero(~dynin.returned)
    closest = failed[np.argmin(dynin.d_min[failed])]
    assert dynin.status[closest] == batched.UNDECIDED and dynin.d_min[closest] == dynin.upper_bound
    run = simulate.simulate(p, V, dynin.x0[closest], 10 * est.t_final)
    assert run.success and integrity_study.weighted_distance(run.x[:, -1]) < 0.01 * dynin.upper_bound


def test_the_linear_regime_stop_leaves_every_wheel_series_unchanged():
    """DynIn with and without the PREDICTED stop on cells from both panels, near and far from the Hopf
    points, and for both rules on slow transients: the same runs return, so the series and the LIMs are
    identical; the stop shortens returning runs only."""
    cells = [(0.0, 0.5), (-0.1, 0.72), (0.05, 6.0), (-0.05, 9.8), (-0.15, 14.0)]
    stops = [True, True, True, False, True]  # at V = 9.8 (next to the Hopf point) the runs converge first
    for slow in (False, True):
        full = DynIn(n_runs=30, linear_stop=False, slow_as_converging=slow)
        problems = [integrity.shimmy_problem(P.replace(k_nl=k), V) for k, V in cells]
        seeds = list(range(len(cells)))
        for a, b, stop in zip(full.estimate(problems, seeds), full.replace(linear_stop=True).estimate(problems, seeds),
                              stops):
            assert a.radius == b.radius and np.array_equal(a.x0, b.x0) and np.array_equal(a.returned, b.returned)
            np.testing.assert_array_equal(a.d_min[~a.returned], b.d_min[~b.returned])
            predicted = b.status == batched.PREDICTED
            assert predicted.any() or not stop  # every cell away from the Hopf point is shortened
            assert b.n_predicted == predicted.sum() and a.n_predicted == 0
            assert (f"{b.n_predicted} run(s) stopped in the linear regime" in b.reason) is bool(b.n_predicted)
            assert np.all(a.status[predicted] == batched.CONVERGED)
            assert np.all(b.t_end[predicted] < a.t_end[predicted])


def test_a_softening_so_small_that_the_field_overflows_at_its_equilibria_is_no_static_equilibrium():
    """k_nl = -3.7e-94 puts the equilibria at phi ~ 1e47, where the field overflows: no equilibrium is
    returned with an infinite residual (found by the fuzz campaign), the documented error is raised."""
    q = paper_params().replace(c_psi=1.0, k_psi=1.0).replace(k_a=math.e, c_a=1.0, I_a=1.0, k_nl=-3.6603189970259563e-94)
    with pytest.raises(RuntimeError, match="no static equilibrium"):
        integrity.static_equilibria(q, 1.0)
