"""Every paper question asked of a model defined only in SymPy here, and of the string tyre, through
the same calls (issue 21: one interface, every analysis once): stability
(:func:`~shimmylib.analyses.stability.unstable_speeds`), Hopf criticality
(:func:`~shimmylib.analyses.hopf.hopf_point`), tuning (:func:`~shimmylib.analyses.tuning.optimise_absorber`),
cycles (:mod:`shimmylib.analyses.limit_cycles`) and the LIM (:mod:`shimmylib.analyses.integrity`).

The SymPy model is a caster with the NLTVA on its yaw axis (``my wheel`` below): the tyre adds the
speed-dependent negative damping ``-e V exp(-V / sigma0)`` and a Rayleigh damping
``-beta psi_dot**3 + gamma psi_dot**5`` (softening first, so its Hopf points are subcritical and the
cycles born there turn back at folds: a bistable band outside the unstable range). Each answer is
checked by another method: the stability boundary by the Hurwitz determinant of the characteristic
polynomial (SymPy), ``l1`` by Kuznetsov's formula on SymPy's derivative tensors, the tuning against
Hurwitz on an independent grid, a stable cycle and a fold by direct simulation (SciPy), the LIM's
bounds by simulations from the points it reports.
"""


import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from shimmylib.analyses import hopf, integrity, tuning
from shimmylib.analyses import limit_cycles as lc, tyre_study as ts
from shimmylib.analyses.stability import StabilityMethod, UnstableSet, unstable_speeds
from shimmylib.engines.intervals import IntervalSet
from shimmylib.engines.basins.lim import DynIn
from shimmylib.models import wheels
from shimmylib.models.wheel_model import WheelModel
from shimmylib.models.paper import paper_params

psi, dpsi, phi, dphi = STATES = sp.symbols("psi psi_dot phi phi_dot")
V, I_z, c_psi, k_psi, e, sigma0, k_a, c_a, I_a, k_nl = PARAMS = sp.symbols(
    "V I_z c_psi k_psi e sigma0 k_a c_a I_a k_nl")
BETA, GAMMA = sp.Rational(1, 2), sp.Integer(1)  # the tyre's Rayleigh damping (numbers of this model)
torque = k_a * (psi - phi) + c_a * (dpsi - dphi) + k_nl * (psi - phi) ** 3   # the absorber's, on the wheel
tyre = (c_psi - e * V * sp.exp(-V / sigma0)) * dpsi - BETA * dpsi ** 3 + GAMMA * dpsi ** 5
FIELD = [dpsi, (-k_psi * psi - tyre - torque) / I_z, dphi, torque / I_a]
MY_WHEEL = WheelModel.from_sympy("my wheel", STATES, PARAMS, FIELD, weights=(1.0, 1 / 20, 1.0, 1 / 20),
                                 box=(1.0, 4.0, 1.0, 4.0))  # nothing else to write: parameters read by name
par = MY_WHEEL.par
P = paper_params()
V_GRID = ts.speed_grid(160)


# --------------------------------------------------------------------------- independent references
_x0 = {s: 0 for s in STATES}
_A = sp.Matrix(FIELD).jacobian(STATES).subs(_x0)
_jac = sp.lambdify(PARAMS, _A)
_B = sp.lambdify(PARAMS, [[[sp.diff(f, a, b).subs(_x0) for b in STATES] for a in STATES] for f in FIELD])
_C = sp.lambdify(PARAMS, [[[[sp.diff(f, a, b, c).subs(_x0) for c in STATES] for b in STATES] for a in STATES]
                          for f in FIELD])
_f = sp.lambdify((STATES, PARAMS), FIELD)


def hurwitz_margin(p, V):
    """The smallest Hurwitz determinant of the quartic ``det(lam I - A(V))`` (all positive: stable),
    its coefficients ``a1 .. a4`` those of the characteristic polynomial of SymPy's Jacobian."""
    a1, a2, a3, a4 = np.poly(np.array(_jac(*par(p, V)), dtype=float))[1:]
    return min(a1, a1 * a2 - a3, a1 * a2 * a3 - a3 ** 2 - a1 ** 2 * a4, a4)


def hurwitz_ranges(p):
    """The unstable speed intervals in (0.05, 20) by Brent on the Hurwitz margin from an independent grid."""
    V = np.linspace(0.05, 20.0, 800)
    m = np.array([hurwitz_margin(p, v) for v in V])
    cuts = [brentq(lambda v: hurwitz_margin(p, v), V[i], V[i + 1], xtol=1e-12)
            for i in np.flatnonzero(np.sign(m[:-1]) != np.sign(m[1:]))]
    ends = [V[0]] * bool(m[0] < 0) + cuts
    return [(ends[i], ends[i + 1]) for i in range(0, len(ends), 2)]


def hurwitz_v_max(p):
    """``v_max`` of :func:`hurwitz_ranges` (the empty set's value as the study's)."""
    return UnstableSet(IntervalSet(hurwitz_ranges(p))).v_max


def kuznetsov_l1(p, V):
    """Kuznetsov's ``l1`` (``<q, q> = <p, q> = 1``) from SymPy's exact second and third derivatives."""
    values = par(p, V)
    A = np.array(_jac(*values), dtype=float)
    B2, C3 = np.array(_B(*values), dtype=float), np.array(_C(*values), dtype=float)
    ev, vec = np.linalg.eig(A)
    k = np.argmax(ev.imag)
    omega, q = ev[k].imag, vec[:, k] / np.linalg.norm(vec[:, k])
    evT, vecT = np.linalg.eig(A.T)
    pa = vecT[:, np.argmin(np.abs(evT + 1j * omega))]
    pa = pa / np.conj(np.vdot(pa, q))  # <p, q> = conj(p) . q = 1
    B = lambda u, v: np.einsum("ijk,j,k->i", B2, u, v)
    C = lambda u, v, w: np.einsum("ijkl,j,k,l->i", C3, u, v, w)
    term = (np.vdot(pa, C(q, q, q.conj())) - 2 * np.vdot(pa, B(q, np.linalg.solve(A, B(q, q.conj()))))
            + np.vdot(pa, B(q.conj(), np.linalg.solve(2j * omega * np.eye(4) - A, B(q, q)))))
    return float(term.real / (2 * omega))


def settle(p, V, x0, t_final):
    """Direct simulation (SciPy's DOP853) of the SymPy field: ``max |psi|`` over the last 10 s."""
    values = par(p, V)
    sol = solve_ivp(lambda t, x: _f(x, values), (0.0, t_final), x0, method="DOP853", rtol=1e-10, atol=1e-12,
                    dense_output=True)
    return float(np.max(np.abs(sol.sol(np.linspace(t_final - 10.0, t_final, 2001))[0])))


@pytest.fixture(scope="module")
def ranges():
    U = unstable_speeds(MY_WHEEL, P, V_GRID)
    assert U.method is StabilityMethod.ABSCISSA  # V enters the Jacobian through exp(-V / sigma0)
    return U.intervals


@pytest.fixture(scope="module")
def branch(ranges):
    return lc.cycles_from_hopf(P, ranges[-1][1], (3.0, 8.0), "test", model=MY_WHEEL, ntst=16, max_steps=60)


# --------------------------------------------------------------------------- (a) the model written here
def test_unstable_range_ends_are_the_roots_of_the_hurwitz_determinants(ranges):
    assert len(ranges) == 1
    lo, hi = ranges[0]
    assert hurwitz_margin(P, 0.5 * (lo + hi)) < 0 < hurwitz_margin(P, 0.5 * lo) and hurwitz_margin(P, hi + 1) > 0
    for end in (lo, hi):
        ref = brentq(lambda v: hurwitz_margin(P, v), 0.9 * end, 1.1 * end, xtol=1e-13)
        assert end == pytest.approx(ref, rel=1e-8)


def test_hopf_criticality_is_kuznetsovs_l1_and_affine_in_k_nl(ranges):
    c = hopf.hopf_point(MY_WHEEL, P, ranges[0][1])
    assert c.l1 == pytest.approx(kuznetsov_l1(P, c.V), rel=1e-6)
    assert c.l1 > 0, "the softening Rayleigh damping makes the Hopf point subcritical"
    for k in (-2.0, 3.0):
        assert c.l1_at(k) == pytest.approx(kuznetsov_l1(P.replace(k_nl=k), c.V), rel=1e-6, abs=1e-12)
    assert kuznetsov_l1(P.replace(k_nl=c.k_nl_critical), c.V) == pytest.approx(0.0, abs=1e-9)


def test_tuning_beats_an_independent_hurwitz_grid_and_its_ranges_are_hurwitz():
    t = tuning.optimise_absorber(P, "v_max", n_k=6, n_c=6, gamma=(0.6, 2.0), zeta_a=ts.ZETA_BOX, model=MY_WHEEL,
                                 V_grid=V_GRID)
    assert t.unstable.method is StabilityMethod.ABSCISSA and isinstance(t.kind, tuning.OptimumKind)
    tuned = t.params(P)
    assert np.allclose(t.unstable.intervals, np.reshape(hurwitz_ranges(tuned), (-1, 2)), rtol=1e-8)
    k_a, c_a = t.box
    grid = [hurwitz_v_max(P.replace(k_a=k, c_a=c)) for k in np.geomspace(*k_a, 5) for c in np.geomspace(*c_a, 5)]
    assert t.value == t.unstable.v_max <= min(grid) * (1 + 1e-9)
    assert t.value < hurwitz_v_max(P)


def test_the_cycle_branch_turns_at_a_fold_that_simulation_sees(ranges, branch):
    """Born unstable (l1 > 0), the cycles turn stable at a located fold; the bistable band ends there.
    Simulation: inside the band a start on the stable cycle stays on it with the branch's amplitude,
    beyond the fold it decays to the straight run."""
    assert branch.outcome is lc.CycleStatus.COMPLETE and len(branch.points("LPC")) == 1
    fold = branch.points("LPC")[0].V
    assert not branch.stable[1] and branch.stable[-1] and fold > ranges[0][1]
    assert list(lc.unsafe_ranges(P, [branch], ranges)) == [pytest.approx((ranges[0][1], fold), rel=1e-9)]
    on = branch.stable & (branch.V > 4.3) & (branch.V < 4.7)
    V, amplitude = float(branch.V[on][0]), float(branch.amplitude[on][0])
    assert settle(P, V, [amplitude, 0.0, 0.0, 0.0], 300.0) == pytest.approx(amplitude, rel=2e-3)
    assert settle(P, fold + 0.15, [branch.amplitude[-1], 0.0, 0.0, 0.0], 400.0) < 1e-3
    assert settle(P, fold - 0.15, [branch.amplitude[-1], 0.0, 0.0, 0.0], 400.0) > 0.05


def test_lim_in_the_bistable_band_is_bounded_by_runs_that_simulation_confirms(branch):
    """The nearest start the LIM saw end on the stable cycle goes there in a direct simulation too,
    and the point at half the LIM on its ray returns."""
    res = integrity.local_integrity_measure(P, 4.5, DynIn(n_runs=16, t_final=200.0), seed=1, model=MY_WHEEL)
    assert 0 < res.radius == res.upper_bound < integrity.box_radius(MY_WHEEL) and not res.limited_by_box
    w = np.asarray(MY_WHEEL.weights)
    d0 = np.sqrt(np.sum(w * res.x0**2, axis=1))
    cycling = ~res.returned & (res.d_end > 0.05)  # runs that end on the stable cycle
    assert cycling.any()
    out = np.flatnonzero(cycling)[np.argmin(d0[cycling])]
    assert settle(P, 4.5, res.x0[out], 300.0) > 0.05
    inside = res.x0[out] * (0.5 * res.radius / d0[out])
    assert settle(P, 4.5, inside, 300.0) < 1e-3


# --------------------------------------------------------------------------- (b) the string tyre, same calls
STRING = wheels.string_model(10)


@pytest.fixture(scope="module")
def string_ranges():
    return unstable_speeds(STRING, P, V_GRID).intervals


def test_string_tyre_ranges_and_tuning_are_the_delay_equations(string_ranges):
    from shimmylib.analyses import delay_stability as ds
    from shimmylib.models import brush_tyre as bt

    exact = lambda p: ds.unstable_ranges(p, bt.BrushTyre.from_magic_formula(p), np.geomspace(1.0, 40.0, 60))
    assert np.allclose(string_ranges, exact(P), rtol=3e-3)
    t = tuning.optimise_absorber(P, "v_max", n_k=3, n_c=3, gamma=(0.6, 2.0), zeta_a=ts.ZETA_BOX, model=STRING,
                                 V_grid=V_GRID)
    assert t.unstable.method is StabilityMethod.ABSCISSA
    assert t.value == t.unstable.v_max < string_ranges[-1][1]
    assert np.allclose(t.unstable.intervals, exact(t.params(P)), rtol=3e-3)


def test_string_tyre_criticality_cycles_and_lim(string_ranges):
    """The Hopf point at the bottom of the upper range: its frequency is the Jacobian's crossing
    pair; l1 > 0 there and the cycles born there start unstable and turn at a located fold; the LIM
    between the ranges is positive and below the box."""
    V_h = string_ranges[1][0]
    c = hopf.hopf_point(STRING, P, V_h)
    ev = np.linalg.eigvals(STRING.system.jac(np.zeros(STRING.n), STRING.par(P, V_h)))
    assert c.omega == pytest.approx(ev[np.argmax(ev.real)].imag.__abs__(), rel=1e-8)
    assert c.residual < 1e-8
    b = lc.cycles_from_hopf(P, V_h, (V_h - 1.5, V_h + 0.5), "test", model=STRING, ntst=10, max_steps=30)
    (fold,) = [s.V for s in b.points("LPC")]
    assert (c.l1 > 0) == (not b.stable[1]) and fold < V_h
    assert list(lc.unsafe_ranges(P, [b], string_ranges)) == [pytest.approx((fold, V_h), rel=1e-9)]
    res = integrity.local_integrity_measure(P, 5.0, DynIn(n_runs=4, t_final=50.0), model=STRING)
    assert 0 < res.radius < integrity.box_radius(STRING) and res.lower_bound <= res.radius
