"""The general continuation engine on systems with exact answers.

The main test system is the Bautin-type normal form in Cartesian coordinates,

    r' = r (mu + r^2 - r^4),    theta' = 1 + c r cos(theta),

i.e. ``x' = x g - y w``, ``y' = y g + x w`` with ``g = mu + r^2 - r^4`` and ``w = 1 + c x``. Its cycles
are the circles ``r^2 = (1 +- sqrt(1 + 4 mu)) / 2`` (a fold of cycles at ``mu = -1/4``, ``r^2 = 1/2``,
a subcritical Hopf point at ``mu = 0``), with period ``2 pi / sqrt(1 - c^2 r^2)`` and nontrivial
Floquet multiplier ``exp(T * 2 r^2 (1 - 2 r^2))`` (the radial equation does not depend on theta).
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from shimmylib.engines.continuation.corrector import TIGHT_TOL, TOL
from shimmylib.engines.continuation import (Collocation, ConvergenceWarning, EquilibriumProblem, Field, FoldCurve,
                                            FoldCurveProblem, HopfCurve, PeriodicOrbitProblem, PointKind, Settings,
                                            StopReason, VectorField, continuation, continue_orbits, correct, correct_at,
                                            monodromy_collocation, multipliers, nontrivial, start_from_samples,
                                            switch_direction)
from shimmylib.engines.dynamics import monodromy_variational
from shimmylib.engines.system import from_sympy


def normal_form(c: float = 0.0) -> VectorField:
    def f(x, par):
        X, Y = x
        r2 = X * X + Y * Y
        g, w = par[0] + r2 - r2 * r2, 1 + c * X
        return np.stack([X * g - Y * w, Y * g + X * w])

    def jac(x, par):
        X, Y = x
        r2 = X * X + Y * Y
        g, gp, w = par[0] + r2 - r2 * r2, 2 * (1 - 2 * r2), 1 + c * X
        return np.array([[g + X * X * gp - c * Y, X * Y * gp - w],
                         [X * Y * gp + w + c * X, g + Y * Y * gp]])

    return VectorField(2, f, jac, lambda x, par, name: np.stack([x[0], x[1]]), params=("mu",), states=("x", "y"))


def exact_radii(mu: float) -> list[float]:
    s = np.sqrt(1 + 4 * mu)
    return [np.sqrt((1 + s) / 2)] + ([np.sqrt((1 - s) / 2)] if mu < 0 else [])


def exact_multiplier(r: float, c: float = 0.0) -> float:
    T = 2 * np.pi / np.sqrt(1 - c**2 * r**2)
    return float(np.exp(T * 2 * r**2 * (1 - 2 * r**2)))


def circle(r: float, K: int = 64):
    tau = np.linspace(0, 1, K)
    return tau, r * np.stack([np.cos(2 * np.pi * tau), np.sin(2 * np.pi * tau)])


def nf_cycles(tol: float = TOL):
    """The normal form's branch of cycles from its Hopf point, Newton tolerance ``tol``."""
    coll = Collocation(normal_form(), [0.0], ["mu"], ntst=20, ncol=4)
    problem = PeriodicOrbitProblem(coll)
    tau, x = circle(0.05)
    u0, d = start_from_samples(problem, tau, x, 2 * np.pi, np.array([0.0]), np.zeros(2))
    return continue_orbits(problem, u0, d, Settings(ds=0.02, ds_max=0.1, bounds=(-1.0, 0.5), tol=tol)), coll


@pytest.fixture(scope="module")
def nf_branch():
    return nf_cycles()


def test_branch_from_hopf_point_follows_the_exact_cycles(nf_branch):
    branch, coll = nf_branch
    assert branch.status is StopReason.BOUNDS and branch.ok
    mu = branch["mu"]
    r = np.array([o.amplitude for o in branch.records])
    err = [min(abs(rk - e) for e in exact_radii(m)) for m, rk in zip(mu, r)]
    assert max(err) < 1e-9
    assert np.allclose(branch.observed("period"), 2 * np.pi, rtol=0, atol=1e-9)


def test_fold_of_cycles_at_minus_one_quarter(nf_branch):
    branch, coll = nf_branch
    folds = [s for s in branch.special if s.kind == "LPC"]
    assert len(folds) == 1 and folds[0].kind is PointKind.LPC and folds[0].located
    assert folds[0].bracket == (folds[0].index, folds[0].index + 1)
    assert folds[0]["mu"] == pytest.approx(-0.25, abs=1e-8)
    assert folds[0].record.amplitude ** 2 == pytest.approx(0.5, abs=1e-8)


def test_the_trial_points_that_locate_a_special_point_are_corrected_to_locate_tol(monkeypatch):
    """The steps of a branch are corrected to ``tol``, the trial points of the bracketing to the tighter
    ``locate_tol`` (what is read off their Newton matrices, such as multipliers, is accurate to it)."""
    from shimmylib.engines.continuation import events

    real, tols = events.correct_with_factors, []

    def recorded(problem, u_pred, direction, settings):
        tols.append(settings.tol)
        return real(problem, u_pred, direction, settings)

    monkeypatch.setattr(events, "correct_with_factors", recorded)
    fold = VectorField(1, lambda x, p: p[0] - x**2, lambda x, p: -2 * x[None], lambda x, p, name: np.ones_like(x),
                       params=("mu",))
    br = continuation(EquilibriumProblem(fold, [1.0], "mu"), np.array([1.0, 1.0]), np.array([-1.0, -1.0]),
                      Settings(ds=0.1, ds_max=0.2, bounds=(-0.5, 2.0), max_steps=100, tol=1e-6, locate_tol=1e-11))
    assert [s.kind for s in br.special] == [PointKind.LP] and tols and set(tols) == {1e-11}


@pytest.mark.parametrize("tol, rel", [(TIGHT_TOL, 1e-8), (TOL, 100 * TOL)])
def test_floquet_multipliers_and_stability_match_the_radial_equation(tol, rel):
    """The multipliers are read off the last Newton matrix, one update (below ``tol``, relative)
    before the point: at the tight tolerance they carry the discretisation error alone, at the
    default one also that update times their sensitivity (the exponent ``T lambda`` is about 6
    times ``lambda``, which moves with the orbit's radius: a factor below 100)."""
    branch, _ = nf_cycles(tol)
    for obs in branch.records[::3]:
        m = nontrivial(obs.multipliers)
        exact = exact_multiplier(obs.amplitude)
        assert m[0].real == pytest.approx(exact, rel=rel)
        assert obs.stable == (exact < 1)
    assert {o.stable for o in branch.records} == {True, False}


def test_collocation_and_variational_monodromy_agree():
    """An orbit with strongly varying speed (c = 0.8): both routes give the same multipliers."""
    c = 0.8
    field = normal_form(c)
    coll = Collocation(field, [0.0], ["mu"], ntst=40, ncol=4)
    problem = PeriodicOrbitProblem(coll)
    tau, x = circle(1.0)
    T = 2 * np.pi / np.sqrt(1 - c**2)
    u, _, _ = _orbit_at_fixed_parameter(problem, tau, x, T)
    X, T_num, par = coll.split(u)
    m_coll = multipliers(monodromy_collocation(coll, u))
    m_var = multipliers(monodromy_variational(field, X[0], T_num, par))
    assert np.allclose(m_coll, m_var, atol=1e-7)
    assert np.sort(np.abs(m_coll))[0] == pytest.approx(exact_multiplier(1.0, c), rel=1e-5)


def test_an_adapted_branch_stores_every_point_with_the_mesh_it_solves():
    """Mesh adaptation moves the point and its tangent onto the new mesh by interpolation, without a
    correction (the next step corrects): every stored point still solves the collocation and
    periodicity equations of the mesh stored with it, the meshes do move (the orbit's speed varies,
    c = 0.8), and the branch follows the exact cycles."""
    c = 0.8
    coll = Collocation(normal_form(c), [0.0], ["mu"], ntst=20, ncol=4)
    problem = PeriodicOrbitProblem(coll)
    tau, x = circle(0.05)
    u0, d = start_from_samples(problem, tau, x, 2 * np.pi, np.array([0.0]), np.zeros(2))
    branch = continue_orbits(problem, u0, d, Settings(ds=0.02, ds_max=0.1, bounds=(-1.0, 0.5), adapt_every=2))
    assert branch.status is StopReason.BOUNDS
    assert len({tuple(m) for m in branch.meshes}) > len(branch.points) // 3
    for u, mesh in zip(branch.points, branch.meshes):
        assert np.max(np.abs(problem.on_mesh(mesh).residual(u)[:-1])) < 1e-9  # the phase row aside
    r = branch.observed("amplitude")
    mu = branch["mu"]
    assert max(min(abs(rk - e) for e in exact_radii(m)) for m, rk in zip(mu, r)) < 1e-6
    assert np.allclose(branch.observed("period"), 2 * np.pi / np.sqrt(1 - c**2 * r**2), rtol=1e-6)


def _orbit_at_fixed_parameter(problem, tau, x, T):
    """Correct a guess with the parameter held fixed (the direction is the parameter axis)."""
    coll = problem.coll
    guess = coll.from_samples(tau, x, T, coll.par)
    coll.set_reference(guess)
    direction = np.zeros_like(guess)
    direction[coll.coordinates["mu"]] = 1.0
    return correct(problem, guess, direction, Settings(max_iter=30))


def _period_error(ntst: int, ncol: int, c: float, adapt: bool = False) -> float:
    coll = Collocation(normal_form(c), [0.0], ["mu"], ntst=ntst, ncol=ncol)
    problem = PeriodicOrbitProblem(coll)
    tau, x = circle(1.0, 400)
    exact = 2 * np.pi / np.sqrt(1 - c**2)
    u, _, why = _orbit_at_fixed_parameter(problem, tau, x, exact)
    assert u is not None, why
    for _ in range(3 if adapt else 0):
        u = coll.remesh(u, coll.adapted_mesh(u))
        coll.set_reference(u)
        direction = np.zeros_like(u)
        direction[coll.coordinates["mu"]] = 1.0
        u, _, why = correct(problem, u, direction, Settings(max_iter=30))
        assert u is not None, why
    return abs(u[coll.period_index] - exact)


@pytest.mark.parametrize("ncol", [2, 3])
def test_period_converges_with_order_2_ncol_under_mesh_refinement(ncol):
    """Superconvergence: the period error decreases like h^(2 ncol) (fitted slope within 0.6)."""
    ntst = np.array([12, 16, 24, 32])
    err = np.array([_period_error(n, ncol, c=0.6) for n in ntst])
    slope = np.polyfit(np.log(1.0 / ntst), np.log(err), 1)[0]
    assert slope == pytest.approx(2 * ncol, abs=0.6)


def test_mesh_adaptation_reduces_the_error_of_a_nonuniform_orbit():
    c = 0.95
    uniform, adapted = _period_error(16, 3, c), _period_error(16, 3, c, adapt=True)
    assert adapted < 0.2 * uniform


def test_a_corrector_that_leaves_the_branch_is_a_failed_step(monkeypatch):
    """A corrector that lands farther from its prediction than the step (another solution on the same
    hyperplane: a cycle branch next to its fold can converge onto the equilibrium's constant orbit)
    does not give the next point: the step is halved and tried again."""
    from shimmylib.engines.continuation import arclength

    line = VectorField(1, lambda x, p: x - p[0], lambda x, p: np.ones((1, 1) + x.shape[1:]),
                       lambda x, p, name: -np.ones_like(x), params=("a",))
    real, tries = arclength.correct_with_factors, []

    def elsewhere_once(problem, u_pred, direction, settings):
        out = real(problem, u_pred, direction, settings)
        tries.append(u_pred)
        if len(tries) == 2:  # the second step's first try: a solution far along the hyperplane
            far = out[0] + 10.0 * np.array([1.0, -1.0]) / np.sqrt(2)
            return (far, *out[1:])
        return out

    monkeypatch.setattr(arclength, "correct_with_factors", elsewhere_once)
    ds = 0.1
    br = continuation(EquilibriumProblem(line, [0.0], "a"), np.zeros(2), np.ones(2) / np.sqrt(2),
                      Settings(ds=ds, ds_max=ds, max_steps=3))
    steps = np.linalg.norm(np.diff(np.array(br.points), axis=0), axis=1)
    assert np.allclose([u[0] - u[1] for u in br.points], 0.0, atol=1e-12)  # every point on x = a
    assert steps[:2] == pytest.approx([ds, ds / 2])
    assert [np.linalg.norm(tries[k] - br.points[1]) for k in (1, 2)] == pytest.approx([ds, ds / 2])


def test_equilibrium_fold_and_branch_point_are_located():
    """x' = mu - x^2 folds at mu = 0; x' = mu x - x^2 has a branch point at mu = 0."""
    fold = VectorField(1, lambda x, p: p[0] - x**2, lambda x, p: -2 * x[None], lambda x, p, name: np.ones_like(x),
                       params=("mu",))
    problem = EquilibriumProblem(fold, [1.0], "mu")
    br = continuation(problem, np.array([1.0, 1.0]), np.array([-1.0, -1.0]),
                      Settings(ds=0.1, ds_max=0.2, bounds=(-0.5, 2.0), max_steps=100))
    lp = [s for s in br.special if s.kind == "LP"]
    assert len(lp) == 1 and abs(lp[0]["mu"]) < 1e-10 and abs(lp[0].u[0]) < 1e-5
    trans = VectorField(1, lambda x, p: p[0] * x - x**2, lambda x, p: (p[0] - 2 * x)[None],
                        lambda x, p, name: x.copy(), params=("mu",))
    problem = EquilibriumProblem(trans, [-1.0], "mu")
    br = continuation(problem, np.array([0.0, -1.0]), np.array([0.0, 1.0]),
                      Settings(ds=0.13, ds_max=0.2, bounds=(-1.5, 1.0), max_steps=100))
    bp = [s for s in br.special if s.kind == "BP"]
    assert len(bp) == 1 and abs(bp[0]["mu"]) < 1e-9


def test_hopf_point_of_the_equilibrium_is_located():
    problem = EquilibriumProblem(normal_form(), [-0.3], "mu")
    br = continuation(problem, np.array([0.0, 0.0, -0.3]), np.array([0.0, 0.0, 1.0]),
                      Settings(ds=0.07, ds_max=0.1, bounds=(-0.5, 0.4), max_steps=50))
    hopf = [s for s in br.special if s.kind == "Hopf"]
    assert len(hopf) == 1 and abs(hopf[0]["mu"]) < 1e-10


def test_failure_is_loud():
    """A corrector that cannot converge ends the branch with a reason and a warning."""
    coll = Collocation(normal_form(), [0.0], ["mu"], ntst=10, ncol=3)
    problem = PeriodicOrbitProblem(coll)
    tau, x = circle(0.3)
    u0, d = start_from_samples(problem, tau, x, 2 * np.pi, np.array([-0.08]), np.zeros(2))
    with pytest.warns(ConvergenceWarning, match="STEP_TOO_SMALL"):
        br = continue_orbits(problem, u0, d, Settings(ds=0.5, ds_min=0.4, ds_max=0.5, max_iter=1))
    assert br.status is StopReason.STEP_TOO_SMALL and not br.ok and len(br.points) == 1


def test_unresolved_mesh_is_loud():
    """An error estimate above the mesh tolerance ends the branch as a failure."""
    coll = Collocation(normal_form(0.9), [0.0], ["mu"], ntst=6, ncol=2)
    problem = PeriodicOrbitProblem(coll, mesh_tol=1e-6)
    tau, x = circle(1.0, 200)
    u0, _, why = _orbit_at_fixed_parameter(problem, tau, x, 2 * np.pi / np.sqrt(1 - 0.81))
    assert u0 is not None, why
    axis = np.zeros_like(u0)
    axis[coll.coordinates["mu"]] = 1.0
    with pytest.warns(ConvergenceWarning, match="MESH_FAILURE"):
        br = continue_orbits(problem, u0, axis, Settings(ds=0.01, ds_max=0.01, max_steps=5))
    assert br.status is StopReason.MESH_FAILURE and not br.ok


def test_bad_input_raises():
    with pytest.raises(ValueError, match="free: 'nu' is not a parameter"):
        Collocation(normal_form(), [0.0], ["nu"], ntst=10)
    with pytest.raises(TypeError, match="free must be a parameter name"):
        Collocation(normal_form(), [0.0], [0], ntst=10)
    coll = Collocation(normal_form(), [0.0], ["mu"], ntst=10)
    with pytest.raises(ValueError):
        coll.set_mesh(np.linspace(0, 1, 5))


@pytest.mark.parametrize("bad, error, name", [
    (dict(ds=1.0, ds_max=0.5), ValueError, "ds must lie"), (dict(ds=-0.1), ValueError, "ds must lie"),
    (dict(ds_min=0.0), ValueError, "ds_min"), (dict(ds_min=0.5, ds_max=0.1, ds=0.3), ValueError, "ds_min"),
    (dict(max_steps=10.5), TypeError, "max_steps"), (dict(max_steps=0), ValueError, "max_steps"),
    (dict(max_iter=True), TypeError, "max_iter"), (dict(adapt_every=-1), ValueError, "adapt_every"),
    (dict(tol=0.0), ValueError, "tol"), (dict(ds=float("nan")), TypeError, "ds"),
    (dict(locate_tol=-1e-10), ValueError, "locate_tol"), (dict(locate_tol="tight"), TypeError, "locate_tol"),
    (dict(bounds=(1.0, 0.0)), ValueError, "bounds"), (dict(bounds=(0.0, float("nan"))), ValueError, "bounds"),
    (dict(min_cos=1.5), ValueError, "min_cos"), (dict(progress=1), TypeError, "progress")])
def test_settings_are_validated(bad, error, name):
    with pytest.raises(error, match=name):
        Settings(**bad)


def test_bad_starting_data_raises_and_non_convergence_is_a_status():
    problem = EquilibriumProblem(normal_form(), [-0.3], "mu")
    with pytest.raises(ValueError, match="u0"):
        continuation(problem, np.array([0.0, np.nan, -0.3]), np.array([0.0, 0.0, 1.0]))
    with pytest.raises(ValueError, match="u0"):
        continuation(problem, np.zeros(2), np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match="x"):
        problem.point([0.0, 0.0, 0.0])
    with pytest.warns(ConvergenceWarning, match="CORRECTOR_FAILURE"):  # far from any equilibrium, 1 iteration
        br = continuation(problem, np.array([3.0, 2.0, -0.3]), np.array([0.0, 0.0, 1.0]), Settings(max_iter=1))
    assert br.status is StopReason.CORRECTOR_FAILURE and not br.ok and br.points == []


def _normal_form_system():
    x, y, mu = sp.symbols("x y mu")
    r2 = x**2 + y**2
    return from_sympy([x, y], [mu], [x * (mu + r2 - r2**2) - y, y * (mu + r2 - r2**2) + x], name="bautin_nf")


def test_a_system_from_sympy_is_taken_unchanged():
    """The same exact fold of cycles with a System built by from_sympy (no adapter) as with VectorField."""
    system = _normal_form_system()
    assert isinstance(system, Field) and isinstance(normal_form(), Field)
    coll = Collocation(system, [0.0], ["mu"], ntst=20, ncol=4)
    problem = PeriodicOrbitProblem(coll)
    tau, x = circle(0.05)
    u0, d = start_from_samples(problem, tau, x, 2 * np.pi, np.array([0.0]), np.zeros(2))
    branch = continue_orbits(problem, u0, d, Settings(ds=0.02, ds_max=0.1, bounds=(-1.0, 0.5)))
    folds = [s for s in branch.special if s.kind == PointKind.LPC]
    assert branch.status is StopReason.BOUNDS and len(folds) == 1
    assert folds[0]["mu"] == pytest.approx(-0.25, abs=1e-8)
    # a point at a chosen parameter value: the outer cycle r^2 = (1 + sqrt(1 + 4 mu)) / 2 at mu = 0.3
    u = correct_at(problem, branch.points[-1], 0.3)[0]
    assert coll.maximum(u) ** 2 == pytest.approx((1 + np.sqrt(2.2)) / 2, abs=1e-9)


def test_fold_curve_of_the_cusp_normal_form():
    """x' = a + b x - x^3: folds on 27 a^2 = 4 b^3, a cusp at a = b = 0."""
    x, a, b = sp.symbols("x a b")
    system = from_sympy([x], [a, b], [a + b * x - x**3])
    curve = FoldCurve(system, [2 / np.sqrt(27), 1.0], ("a", "b"))  # the fold at x = -1/sqrt(3), b = 1
    z0, t0 = curve.start([-1 / np.sqrt(3)])
    locus = continuation(curve, z0, -t0, Settings(ds=0.02, ds_max=0.1, bounds=(-0.5, 1.5), max_steps=200))
    assert locus.status is StopReason.BOUNDS
    pa, pb = locus["a"], locus["b"]
    assert np.allclose(27 * pa**2, 4 * pb**3, atol=1e-10)
    cusp = [s for s in locus.special if s.kind == PointKind.CUSP]
    assert len(cusp) == 1 and cusp[0].located
    assert np.allclose([cusp[0].u[0], cusp[0]["a"], cusp[0]["b"]], 0.0, atol=1e-9)  # x, a, b


def test_hopf_curve_ends_at_the_bogdanov_takens_point():
    """x' = y, y' = b1 + b2 x + x^2 - x y: Hopf points on b1 = 0, b2 < 0 (omega^2 = -b2), BT at the origin."""
    x, y, b1, b2 = sp.symbols("x y b1 b2")
    system = from_sympy([x, y], [b1, b2], [y, b1 + b2 * x + x**2 - x * y])
    curve = HopfCurve(system, [0.0, -1.0], ("b1", "b2"))
    z0, t0 = curve.start([0.0, 0.0])
    locus = continuation(curve, z0, t0, Settings(ds=0.05, ds_max=0.2, bounds=(-2.0, 1.0)))
    assert locus.status is StopReason.BOGDANOV_TAKENS and locus.ok
    assert np.allclose(locus["b1"], 0.0, atol=1e-12)
    assert np.allclose(locus.observed("kappa"), -locus["b2"], atol=1e-10)
    bt = [s for s in locus.special if s.kind == PointKind.BT]
    assert len(bt) == 1 and bt[0].located and abs(bt[0]["b2"]) < 1e-10


def test_branch_switching_at_a_transcritical_point():
    """x' = mu x - x^2: from the branch x = 0 onto the branch x = mu at the branch point."""
    field = VectorField(1, lambda x, p: p[0] * x - x**2, lambda x, p: (p[0] - 2 * x)[None], lambda x, p, name: x.copy(),
                        params=("mu",))
    problem = EquilibriumProblem(field, [-1.0], "mu")
    br = continuation(problem, np.array([0.0, -1.0]), np.array([0.0, 1.0]),
                      Settings(ds=0.13, ds_max=0.2, bounds=(-1.5, 1.0), max_steps=100))
    bp = next(s for s in br.special if s.kind == PointKind.BP)
    switch = switch_direction(problem, bp, ds=0.05)
    assert switch.ok, switch.reason
    other = continuation(problem, switch.u, switch.tangent, Settings(ds=0.1, ds_max=0.2, bounds=(-1.5, 1.0)))
    assert other.status is StopReason.BOUNDS
    assert np.allclose([u[0] for u in other.points] - other["mu"], 0.0, atol=1e-10)
    assert max(abs(other["mu"])) > 0.9


def torus_system(beta: float = 0.3) -> VectorField:
    """A unit-circle cycle (x, y) times a Hopf oscillator (p, q) that it does not feel.

    ``x' = x (1 - r^2) - y``, ``y' = y (1 - r^2) + x``, ``(p + i q)' = (mu + i beta)(p + i q) - |p + i q|^2
    (p + i q)``: the cycle ``r = 1, p = q = 0`` (period 2 pi) has the multipliers ``exp(2 pi (mu +- i beta))``
    and a Neimark-Sacker point at ``mu = 0``.
    """
    def f(s, par):
        x, y, p, q = s
        r2, w2, mu = x * x + y * y, p * p + q * q, par[0]
        return np.stack([x * (1 - r2) - y, y * (1 - r2) + x,
                         mu * p - beta * q - w2 * p, beta * p + mu * q - w2 * q])

    def jac(s, par):
        x, y, p, q = s
        r2, w2, mu, z = x * x + y * y, p * p + q * q, par[0], np.zeros_like(x)
        return np.array([[1 - r2 - 2 * x * x, -2 * x * y - 1, z, z],
                         [-2 * x * y + 1, 1 - r2 - 2 * y * y, z, z],
                         [z, z, mu - w2 - 2 * p * p, -beta - 2 * p * q],
                         [z, z, beta - 2 * p * q, mu - w2 - 2 * q * q]])

    return VectorField(4, f, jac, lambda s, par, name: np.stack([np.zeros_like(s[0]), np.zeros_like(s[0]), s[2], s[3]]),
                       params=("mu",))


def _branch_of_unit_cycle(field: VectorField):
    """Continue the unit-circle cycle of a 4-state exact test system in mu from -0.2 to 0.25."""
    coll = Collocation(field, [-0.2], ["mu"], ntst=12, ncol=4)
    problem = PeriodicOrbitProblem(coll)
    tau, xy = circle(1.0)
    u0, _, why = _orbit_at_fixed_parameter(problem, tau, np.vstack([xy, np.zeros_like(xy)]), 2 * np.pi)
    assert u0 is not None, why
    axis = np.zeros_like(u0)
    axis[coll.coordinates["mu"]] = 1.0
    return coll, continuation(problem, u0, axis, Settings(ds=0.05, ds_max=0.1, bounds=(-0.3, 0.25)))


def test_neimark_sacker_point_of_an_exact_torus_bifurcation():
    coll, br = _branch_of_unit_cycle(torus_system())
    ns = [s for s in br.special if s.kind == "NS"]
    assert len(ns) == 1 and ns[0]["mu"] == pytest.approx(0.0, abs=1e-9)
    for u, obs in zip(br.points, br.records):
        mu = u[coll.coordinates["mu"]]
        pair = np.sort_complex(obs.multipliers[np.abs(obs.multipliers.imag) > 1e-6])
        assert np.allclose(pair, np.exp(2 * np.pi * (mu + np.array([-0.3j, 0.3j]))), atol=1e-9)
        assert obs.stable == (mu < 0)


def flip_system() -> VectorField:
    """A unit-circle cycle (x, y) carrying a plane (p, q) that turns by half a revolution per period.

    ``(p, q)' = J (p, q) / 2 + M (p, q)`` with ``M = (mu - 1)/2 I + (mu + 1)/2 [[x, y], [y, -x]]``: in
    the frame turning with angle ``theta / 2`` the plane obeys ``diag(mu, -1)``, so the cycle has the
    multipliers ``-exp(2 pi mu)`` and ``-exp(-2 pi)``: a period doubling at ``mu = 0``.
    """
    def f(s, par):
        x, y, p, q = s
        r2, a, b = x * x + y * y, (par[0] - 1) / 2, (par[0] + 1) / 2
        return np.stack([x * (1 - r2) - y, y * (1 - r2) + x,
                         -q / 2 + a * p + b * (x * p + y * q), p / 2 + a * q + b * (y * p - x * q)])

    def jac(s, par):
        x, y, p, q = s
        r2, a, b = x * x + y * y, (par[0] - 1) / 2, (par[0] + 1) / 2
        return np.array([[1 - r2 - 2 * x * x, -2 * x * y - 1, 0 * x, 0 * x],
                         [-2 * x * y + 1, 1 - r2 - 2 * y * y, 0 * x, 0 * x],
                         [b * p, b * q, a + b * x, -0.5 + b * y],
                         [-b * q, b * p, 0.5 + b * y, a - b * x]])

    def dpar(s, par, name):
        x, y, p, q = s
        return np.stack([0 * x, 0 * x, (p + x * p + y * q) / 2, (q + y * p - x * q) / 2])

    return VectorField(4, f, jac, dpar, params=("mu",))


def test_period_doubling_of_an_exact_flip_is_located():
    coll, br = _branch_of_unit_cycle(flip_system())
    pd = [s for s in br.special if s.kind == "PD"]
    assert len(pd) == 1 and pd[0]["mu"] == pytest.approx(0.0, abs=1e-9)
    for mu, obs in zip(br["mu"], br.records):
        flip = obs.multipliers[np.argmin(np.abs(obs.multipliers + np.exp(2 * np.pi * mu)))]
        assert flip == pytest.approx(-np.exp(2 * np.pi * mu), rel=1e-8)


def with_a_slaved_state(field: VectorField) -> VectorField:
    """``field`` (2 states) and a third state ``z' = -z + x y`` (odd ``n`` for the permutation parity)."""
    def f(x, par):
        return np.concatenate([field.f(x[:2], par), [-x[2] + x[0] * x[1]]])

    def jac(x, par):
        J = np.zeros((3, 3) + np.shape(x[0]))
        J[:2, :2] = field.jac(x[:2], par)
        J[2] = [x[1], x[0], -np.ones_like(x[0])]
        return J

    def dpar(x, par, name):
        return np.concatenate([field.dpar(x[:2], par, name), [np.zeros_like(x[0])]])

    return VectorField(3, f, jac, dpar, params=field.params)


@pytest.mark.parametrize("parameters, n_columns, n, ntst", [(True, 0, 2, 12), (False, 0, 2, 12), (False, 1, 2, 12),
                                                            (True, 2, 2, 12), (True, 0, 3, 12), (False, 1, 3, 12),
                                                            (True, 2, 3, 11)])
def test_condensed_solves_match_the_assembled_matrix(parameters, n_columns, n, ntst):
    """The condensed factorisation solves ``A x = b`` and ``A^T x = b`` with the bordered Jacobian
    assembled independently (sparse COO, dense solve) and gives the sign of its determinant (odd and
    even ``n`` and ``ntst``: the sign of the elimination's column permutation depends on both)."""
    c = 0.8
    field = normal_form(c) if n == 2 else with_a_slaved_state(normal_form(c))
    coll = Collocation(field, [0.1], ["mu"], ntst=ntst, ncol=4)
    rng = np.random.default_rng(3)
    tau, x = circle(1.0)
    x = x if n == 2 else np.vstack([x, 0.5 * x[0] * x[1]])
    u = coll.from_samples(tau, x * (1 + 0.1 * np.cos(6 * np.pi * tau)), 7.0, np.array([0.1]))
    coll.set_reference(u + 0.01 * rng.standard_normal(u.size))
    J = coll.jacobian(u).toarray()
    if not parameters:
        J = J[:, : coll.period_index + 1]
    columns = rng.standard_normal((J.shape[0], n_columns))
    rows = rng.standard_normal((J.shape[1] + n_columns - J.shape[0], J.shape[1] + n_columns))
    M = np.vstack([np.hstack([J, columns]), rows])
    lu = coll.factor(u, rows=rows, columns=columns, parameters=parameters)
    b = rng.standard_normal(M.shape[0])
    np.testing.assert_allclose(lu.solve(b), np.linalg.solve(M, b), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(lu.solve(b, trans="T"), np.linalg.solve(M.T, b), rtol=1e-10, atol=1e-10)
    assert lu.det_sign() == np.linalg.slogdet(M)[0]
    if rows.shape[0]:
        flipped = rows.copy()
        flipped[-1] *= -1
        assert coll.factor(u, rows=flipped, columns=columns, parameters=parameters).det_sign() == -lu.det_sign()
    # at the same u the intervals' factors are reused with other borders (CondensedLU.rebordered)
    other_rows, other_columns = rng.standard_normal(rows.shape), rng.standard_normal(columns.shape)
    other = coll.factor(u, rows=other_rows, columns=other_columns, parameters=parameters)
    assert other._piv is lu._piv  # the eliminations reused: only the border columns are transformed anew
    M_other = np.vstack([np.hstack([J, other_columns]), other_rows])
    np.testing.assert_allclose(other.solve(b), np.linalg.solve(M_other, b), rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(other.solve(b, trans="T"), np.linalg.solve(M_other.T, b), rtol=1e-10, atol=1e-10)
    assert other.det_sign() == np.linalg.slogdet(M_other)[0]
    with pytest.raises(ValueError, match="rows"):
        coll.factor(u, rows=rows[:, :-1], columns=columns, parameters=parameters)


@pytest.mark.parametrize("bad", [0.0, np.nan, np.inf])
def test_a_zero_or_non_finite_pivot_is_a_singular_status(bad):
    from shimmylib.engines.continuation import kernels

    M = np.array([[bad, 1.0], [0.0, 1.0]])
    assert kernels._eliminate_columns(M, 2, np.zeros(2, dtype=np.int64)) == (1, 0.0)
    assert kernels._eliminate_columns(np.array([[2.0, 1.0], [1.0, 1.0]]), 2, np.zeros(2, dtype=np.int64)) == (0, 1.0)


def test_condensed_maps_are_the_linearised_collocation_equations():
    """The local maps of the condensation solve the linearised collocation equations of each interval
    with the period and parameter fixed: applied to any first node they zero the collocation rows."""
    coll = Collocation(normal_form(0.5), [0.0], ["mu"], ntst=8, ncol=3)
    tau, x = circle(1.0)
    u = coll.from_samples(tau, x, 7.0, np.array([0.0]))
    A = coll.blocks(u)[0]  # (ntst, ncol, n, ncol + 1, n)
    maps = coll.condensed(u).maps  # (ntst, ncol, n, n)
    x0 = np.random.default_rng(1).standard_normal((coll.ntst, coll.n))
    nodes = np.concatenate([x0[:, None], np.einsum("icab,ib->ica", maps, x0)], axis=1)  # (ntst, ncol + 1, n)
    rows = np.einsum("icajb,ijb->ica", A, nodes)
    assert np.max(np.abs(rows)) < 1e-10 * np.max(np.abs(A))


def test_permutation_parity_counts_inversions():
    from shimmylib.engines.continuation.corrector import permutation_parity

    rng = np.random.default_rng(0)
    for size in (1, 2, 3, 10, 37):
        for _ in range(5):
            perm = rng.permutation(size)
            inversions = sum(int(perm[i] > perm[j]) for i in range(size) for j in range(i + 1, size))
            assert permutation_parity(perm) == (-1) ** inversions


def test_hopf_test_function_has_the_products_sign_without_overflow():
    from shimmylib.engines.continuation.events import hopf_test

    rng = np.random.default_rng(3)
    for n in (2, 3, 5, 8):
        lam = rng.normal(size=n) + 0j
        lam[:2] = complex(rng.normal(), 2.0), 0j
        lam[1] = lam[0].conjugate()
        i, j = np.triu_indices(n, 1)
        assert np.sign(hopf_test(lam)) == np.sign(np.real(np.prod(lam[i] + lam[j])))
    lam = -np.linspace(50.0, 100.0, 60) + 0j  # 1770 factors of about -150: the plain product overflows
    assert np.isfinite(hopf_test(lam)) and np.sign(hopf_test(lam)) == (-1) ** (60 * 59 // 2)
    assert hopf_test(np.array([1j, -1j, -3.0])) == 0.0


def test_hopf_point_is_found_among_many_fast_decaying_states():
    """A Hopf normal form plus 28 decoupled states decaying at 40-100/s: the plain eigenvalue-pair
    product (378 factors) leaves the float range; the Hopf point must still be found at mu = 0."""
    mu, x, y = sp.symbols("mu x y")
    z = sp.symbols("z0:28")
    rates = np.linspace(40.0, 100.0, 28)
    exprs = [mu * x - y - x * (x**2 + y**2), x + mu * y - y * (x**2 + y**2)]
    exprs += [-float(r) * zi for r, zi in zip(rates, z)]
    system = from_sympy([x, y, *z], [mu], exprs, name="hopf_plus_fast")
    problem = EquilibriumProblem(system, [-0.3], "mu")
    u0 = np.concatenate([np.zeros(30), [-0.3]])
    t0 = np.zeros(31)
    t0[-1] = 1.0
    br = continuation(problem, u0, t0, Settings(ds=0.07, ds_max=0.1, bounds=(-0.5, 0.4), max_steps=50))
    hopf = [s for s in br.special if s.kind == "Hopf"]
    assert len(hopf) == 1 and abs(hopf[0]["mu"]) < 1e-8


def test_fold_of_cycles_gradient_is_the_derivative_of_the_test_function():
    """The row ``g_z`` of the fold curve's Newton matrix (exact, from second derivatives) matches
    central differences of the test function ``g`` (the last residual, defined off the curve too)
    along random directions."""
    x, y, mu, c = sp.symbols("x y mu c")
    r2 = x**2 + y**2
    g, w = mu + r2 - r2**2, 1 + c * x
    system = from_sympy([x, y], [mu, c], [x * g - y * w, y * g + x * w])
    coll = Collocation(system, [-0.25, 0.3], ["mu", "c"], ntst=10, ncol=3)
    tau, xs = circle(np.sqrt(0.5))
    z = coll.from_samples(tau, xs * (1 + 0.1 * np.cos(2 * np.pi * tau)), 2 * np.pi, np.array([-0.25, 0.3]))
    problem = FoldCurveProblem(coll)
    problem.initialise(z)
    grad = problem.gradient(z)
    rng = np.random.default_rng(5)
    for _ in range(3):
        d = rng.standard_normal(z.size)
        h = 1e-6
        fd = (problem.residual(z + h * d)[-1] - problem.residual(z - h * d)[-1]) / (2 * h)
        assert grad @ d == pytest.approx(fd, rel=1e-6, abs=1e-9)


def test_lapack_and_kernel_condensations_agree(monkeypatch):
    """The two factorisations of the intervals' blocks (LAPACK for large blocks, the compiled kernel
    for small ones) give the same solves, plain and transposed, and the same determinant sign."""
    from shimmylib.engines.continuation import condensation

    coll = Collocation(normal_form(0.8), [0.1], ["mu"], ntst=12, ncol=4)
    tau, x = circle(1.0)
    u = coll.from_samples(tau, x * (1 + 0.1 * np.cos(6 * np.pi * tau)), 7.0, np.array([0.1]))
    coll.set_reference(u)
    rows = np.random.default_rng(4).standard_normal((1, coll.n_unknowns))
    b = np.random.default_rng(5).standard_normal(coll.n_unknowns)
    calls = []

    def counted(*args):
        calls.append(args[0].shape)
        return lapack_condense(*args)

    lapack_condense = condensation._lapack_condense
    monkeypatch.setattr(condensation, "_lapack_condense", counted)
    kernel = coll.factor(u, rows=rows)
    assert not calls  # blocks of 4 * 2 rows: the compiled kernel
    monkeypatch.setattr(condensation, "LAPACK_SIZE", 1)
    coll.set_mesh(coll.mesh)  # forget the last factors
    lapack = coll.factor(u, rows=rows)
    assert calls == [(12, 8, 10)]  # LAPACK factorised the 12 intervals' blocks
    for trans in ("N", "T"):
        np.testing.assert_allclose(lapack.solve(b, trans), kernel.solve(b, trans), rtol=1e-12, atol=1e-12)
    assert lapack.det_sign() == kernel.det_sign()
    np.testing.assert_allclose(lapack.maps, kernel.maps, rtol=1e-12, atol=1e-12)


def test_the_periodic_spline_is_scipys():
    """The start's interpolation (Collocation.from_samples) is SciPy's periodic cubic spline, on
    uneven knots and beyond one period too; too few knots or a decreasing one are refused."""
    from scipy.interpolate import CubicSpline

    from shimmylib.engines.continuation.collocation import _periodic_spline

    rng = np.random.default_rng(3)
    for K in (3, 7, 64):
        tau = np.concatenate([[0.0], np.sort(rng.uniform(0.0, 1.0, K - 1)), [1.0]])
        y = rng.standard_normal((3, K + 1))
        y[:, -1] = y[:, 0]
        t = np.linspace(-0.3, 1.4, 301)
        np.testing.assert_allclose(_periodic_spline(tau, y, t), CubicSpline(tau, y, axis=1, bc_type="periodic")(t),
                                   rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="tau"):
        _periodic_spline(np.array([0.0, 1.0]), np.zeros((1, 2)), np.zeros(1))
    with pytest.raises(ValueError, match="tau"):
        _periodic_spline(np.array([0.0, 0.6, 0.5, 1.0]), np.zeros((1, 4)), np.zeros(1))


def test_linearisation_refuses_more_parameter_columns_than_free_parameters():
    coll = Collocation(normal_form(0.8), [0.1], ["mu"], ntst=4, ncol=3)
    tau, x = circle(1.0)
    u = coll.from_samples(tau, x, 2 * np.pi, np.array([0.1]))
    assert coll.linearisation(u, 1)[3].shape == (1, 4, 3, 2)
    for bad in (2, -1, 0.5):
        with pytest.raises(ValueError, match="n_par"):
            coll.linearisation(u, bad)
