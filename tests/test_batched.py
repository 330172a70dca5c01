"""The batched Dormand-Prince integrator against exact solutions and the project's model."""

import dataclasses
import math

import numpy as np
import pytest
import sympy as sp

from shimmylib.engines.basins.batched import (CERTIFIED, CONVERGED, ESCAPED, PREDICTED, STATUS_NAMES, UNDECIDED,
                                              LinearRegime, Outcome, StopRules, integrate)
from shimmylib.engines.codegen import compile_field
from shimmylib.models import towed_wheel as model
from shimmylib.models import wheels
from shimmylib.models.paper import paper_params

X = sp.symbols("x0:3")
M = sp.symbols("m0:3")
#: x' = -x (1 - sum m_i x_i^2): linear for m = 0; along a ray r' = -r + r^3 (for unit m-norm)
FIELD = compile_field([-x * (1 - sum(m * y**2 for m, y in zip(M, X))) for x in X], X, M)


def ray_radius(r0, t):
    """Exact solution of r' = -r + r^3: 1 / r^2 = 1 + (1 / r0^2 - 1) exp(2 t)."""
    return 1.0 / np.sqrt(1.0 + (1.0 / r0**2 - 1.0) * np.exp(2.0 * t))


def test_generated_shimmy_field_equals_model_vector_field():
    rng = np.random.default_rng(1)
    out = np.empty(5)
    for k_nl, V in ((0.0, 0.5), (-0.07, 6.0), (0.03, 12.0)):
        p = paper_params(k_nl=k_nl)
        for x in rng.normal(scale=0.4, size=(5, 5)):
            model.numba_field(5)(x, np.array(wheels.paper_model().par(p, V), dtype=float), out)
            np.testing.assert_allclose(out, model.vector_field(x, V, p), rtol=1e-13, atol=1e-13)


def test_linear_decay_matches_exp_and_error_shrinks_with_tolerance():
    x0 = np.array([[1.0, -2.0, 0.5]])
    rules = StopRules.make(3, lower=-10, upper=10)
    exact = x0 * math.exp(-5.0)
    errors = []
    for tol in (1e-5, 1e-8):
        res = integrate(FIELD, x0, np.zeros(3), 5.0, rules, rtol=tol, atol=tol)
        assert res.status[0] == UNDECIDED and res.t_end[0] == pytest.approx(5.0, abs=1e-12)
        errors.append(np.abs(res.x_end - exact).max())
    assert errors[0] < 1e-5 and errors[1] < errors[0] / 100


def test_escape_time_of_the_unstable_ray_is_exact_to_one_step():
    r0, bound, h = 1.5, 2.0, 1e-3
    res = integrate(FIELD, [[r0, 0, 0]], [1.0, 1.0, 1.0], 10.0, StopRules.make(3, lower=-bound, upper=bound),
                    h_max=h, rtol=1e-10, atol=1e-10)
    t_exact = 0.5 * math.log((1 / bound**2 - 1) / (1 / r0**2 - 1))
    assert res.status[0] == ESCAPED
    assert t_exact <= res.t_end[0] <= t_exact + h
    assert res.d_min[0] == pytest.approx(r0) and np.array_equal(res.x_closest[0], [r0, 0, 0])


def test_entering_the_cell_box_and_the_lyapunov_set_stop_runs_at_the_exact_time():
    r0, h = 0.9, 1e-3
    rules = StopRules.make(3, lower=-5, upper=5, cell_half=0.1)
    res = integrate(FIELD, [[r0, 0, 0], [0, r0, 0]], [1.0, 1.0, 1.0], 50.0, rules, h_max=h,
                    P=np.eye(3), level=[0.0, 0.3**2], rtol=1e-10, atol=1e-10)
    t_cell = 0.5 * math.log((1 / 0.1**2 - 1) / (1 / r0**2 - 1))
    t_lyap = 0.5 * math.log((1 / 0.3**2 - 1) / (1 / r0**2 - 1))
    assert list(res.status) == [CONVERGED, CERTIFIED]
    assert t_cell <= res.t_end[0] <= t_cell + h and t_lyap <= res.t_end[1] <= t_lyap + h
    assert res.d_min[0] == pytest.approx(ray_radius(r0, res.t_end[0]), rel=1e-6)


def test_bad_input_is_refused():
    rules = StopRules.make(3, lower=-1, upper=1)
    with pytest.raises(ValueError, match="t_final"):
        integrate(FIELD, [[0.1, 0, 0]], np.zeros(3), -1.0, rules)
    with pytest.raises(ValueError, match="parameter vectors"):
        integrate(FIELD, [[0.1, 0, 0]] * 2, np.zeros((3, 3)), 1.0, rules)
    with pytest.raises(ValueError, match="inside the escape box"):
        StopRules.make(3, lower=0.5, upper=1)
    with pytest.raises(ValueError, match="neither states nor parameters"):
        compile_field([X[0] * M[0]], X[:1])


def test_late_ratio_tells_a_slow_decay_from_a_run_that_stays_away():
    T, h = 2.0, 1e-3
    rules = StopRules.make(3, lower=-5, upper=5)  # no convergence box: both runs stay undecided
    res = integrate(FIELD, [[0.5, 0, 0], [1.0, 0, 0]], [[0, 0, 0], [1, 1, 1]], T, rules, h_max=h,
                    rtol=1e-10, atol=1e-10)
    assert list(res.status) == [UNDECIDED, UNDECIDED]
    # x' = -x: |x|^2 falls by exp(-2 * T / 4) between the quarters; x = (1, 0, 0) is an equilibrium
    assert res.late_ratio[0] == pytest.approx(math.exp(-T / 2), rel=3 * h)
    assert res.late_ratio[1] == pytest.approx(1.0, abs=1e-9)


def test_outcomes_are_an_enum_with_the_printed_names():
    assert [int(o) for o in Outcome] == list(range(len(STATUS_NAMES)))
    assert STATUS_NAMES[ESCAPED] == "escaped" and Outcome(CONVERGED) is Outcome.CONVERGED


def test_one_compiled_integrator_serves_every_field():
    """Every field has the kernel's function signature, so one compiled (disk-cached) kernel runs them all."""
    rules = StopRules.make(3, lower=-10, upper=10)
    other = compile_field([-2 * x for x in X], X, M)
    a = integrate(FIELD, [[1.0, 0.0, 0.0]], np.zeros(3), 1.0, rules, rtol=1e-10, atol=1e-10)
    b = integrate(other, [[1.0, 0.0, 0.0]], np.zeros(3), 1.0, rules, rtol=1e-10, atol=1e-10)
    assert a.x_end[0, 0] == pytest.approx(math.exp(-1.0), rel=1e-8)
    assert b.x_end[0, 0] == pytest.approx(math.exp(-2.0), rel=1e-8)


@pytest.mark.parametrize("t_final, predicted", [(20.0, True), (8.0, True), (6.5, False)])
def test_linear_regime_stop_of_an_exact_decay_fires_only_before_the_exact_entry_time(t_final, predicted):
    """x' = -x from x = (1, 0, 0) enters the box |x_i| <= 1e-3 at t = ln 1000 = 6.91 exactly."""
    rules = StopRules.make(3, lower=-5, upper=5, cell_half=1e-3)
    linear = LinearRegime.make(-np.eye(3), np.ones(3), t_final)
    res = integrate(FIELD, [[1.0, 0, 0]], np.zeros(3), t_final, rules, linear=linear, rtol=1e-8, atol=1e-10)
    full = integrate(FIELD, [[1.0, 0, 0]], np.zeros(3), t_final, rules, rtol=1e-8, atol=1e-10)
    assert full.status[0] == (CONVERGED if t_final > math.log(1000) else UNDECIDED)
    assert bool(res.status[0] == PREDICTED) is predicted and res.converged[0] == full.converged[0]
    if predicted:  # stopped before entering the box, at most one check interval after a bound allows it
        assert res.t_end[0] < full.t_end[0] and res.n_steps[0] < full.n_steps[0]


@pytest.mark.parametrize("margin", [-0.5, 0.5])
def test_linear_regime_stop_waits_out_the_slow_nonlinear_decay_near_the_basin_boundary(margin):
    """r' = -r + r^3 from r0 = 0.999 crawls at first: the linear rate would predict entry far too early."""
    r0, c = 0.999, 1e-3
    t_entry = 0.5 * math.log((1 / c**2 - 1) / (1 / r0**2 - 1))  # exact time of |x_0| = c
    rules = StopRules.make(3, lower=-5, upper=5, cell_half=c)
    t_final = t_entry + margin
    linear = LinearRegime.make(-np.eye(3), np.ones(3), t_final)
    res = integrate(FIELD, [[r0, 0, 0]], [1.0, 1.0, 1.0], t_final, rules, linear=linear, rtol=1e-10, atol=1e-12)
    if margin < 0:
        assert res.status[0] == UNDECIDED and res.t_end[0] == pytest.approx(t_final)
    else:  # not stopped while r > 1/2 (t < 3.7 s), where the cubic term is at least a quarter of the linear one
        t_half = 0.5 * math.log((1 / 0.5**2 - 1) / (1 / r0**2 - 1))
        assert res.status[0] in (CONVERGED, PREDICTED) and res.t_end[0] > t_half


def test_a_defective_linearisation_runs_without_the_linear_regime_stop():
    """A Jordan block (one eigenvector for the double eigenvalue -1) gets no stop, and no error; a
    diagonalisable Jacobian in the same batch keeps its stop."""
    jordan = np.array([[-1.0, 1.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    linear = LinearRegime.make(np.stack([jordan, -np.eye(3)]), np.ones(3), 20.0)
    assert linear.interval[0] == 0.0 and linear.interval[1] > 0.0
    field = compile_field([-X[0] + X[1], -X[1], -X[2]], X, M)  # x' = jordan x
    rules = StopRules.make(3, lower=-5, upper=5, cell_half=1e-3)
    x0 = [[0.5, 0.5, 0.5]]
    full = integrate(field, x0, np.zeros(3), 20.0, rules, rtol=1e-8, atol=1e-10)
    res = integrate(field, x0, np.zeros(3), 20.0, rules, linear=linear.take([0]), rtol=1e-8, atol=1e-10)
    assert full.status[0] == CONVERGED
    for name in ("status", "t_end", "x_end", "n_steps"):
        np.testing.assert_array_equal(getattr(res, name), getattr(full, name))
    assert integrate(FIELD, [[1.0, 0, 0]], np.zeros(3), 20.0, rules, linear=linear.take([1]),
                     rtol=1e-8, atol=1e-10).status[0] == PREDICTED


def test_linear_regime_stop_on_the_wheel_only_shortens_runs_that_enter_the_cube():
    """Runs of the paper's wheel from a DynIn-like spread of radii, with and without the stop."""
    from shimmylib.analyses.integrity import shimmy_problem
    from shimmylib.engines.basins.lim import DynIn, lyapunov_matrix, stop_rules

    rng = np.random.default_rng(5)
    for k_nl, V in ((0.0, 0.5), (-0.05, 7.0)):
        problem = shimmy_problem(paper_params(k_nl=k_nl), V)
        rules = stop_rules(problem, DynIn())
        w = np.asarray(problem.space.weights)
        z = rng.standard_normal((24, 5)) / np.sqrt(w)
        x0 = z / np.sqrt(np.sum(w * z**2, axis=1, keepdims=True)) * rng.uniform(0.01, 0.4, (24, 1))
        P = lyapunov_matrix(problem)[1]
        linear = LinearRegime.make(problem.jacobian(), w, 2000.0)
        full = integrate(problem.system.numba_rhs, x0, problem.par, 2000.0, rules, P=P)
        fast = integrate(problem.system.numba_rhs, x0, problem.par, 2000.0, rules, P=P, linear=linear)
        predicted = fast.status == PREDICTED
        assert predicted.sum() >= 4
        assert np.all(full.status[predicted] == CONVERGED) and np.all(fast.t_end[predicted] < full.t_end[predicted])
        # every other run is the same run, to the last bit
        for name in ("status", "t_end", "d_min", "x_closest", "x_end", "n_steps", "late_ratio"):
            np.testing.assert_array_equal(getattr(fast, name)[~predicted], getattr(full, name)[~predicted])


def test_linear_regime_refuses_unstable_or_misshapen_linearisations():
    with pytest.raises(ValueError, match="A must be the Jacobians of linearly asymptotically stable"):
        LinearRegime.make(np.diag([-1.0, 0.0, -2.0]), np.ones(3), 10.0)
    with pytest.raises(ValueError, match="A must have shape"):
        LinearRegime.make(-np.ones((3, 2)), np.ones(3), 10.0)
    with pytest.raises(ValueError, match="weights must have shape"):
        LinearRegime.make(-np.eye(3), np.ones(2), 10.0)
    regime = LinearRegime.make(np.stack([-np.eye(3), -2 * np.eye(3)]), np.ones(3), 10.0)
    with pytest.raises(ValueError, match="LinearRegime.jacobian must have shape"):
        dataclasses.replace(regime, jacobian=regime.jacobian[:, :2])
    second = regime.take([1])
    assert second.rates.shape == (1, 3) and np.all(second.rates == -2.0) and second.drift == regime.drift
