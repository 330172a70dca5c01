"""The finite-contact tyre: exact delay equation, spectral generator, semi-discretised System."""

import numpy as np
import pytest

from shimmylib import Absorber, Params
from shimmylib.analyses import delay_stability as ds
from shimmylib.engines.delay import RootStatus, central_derivative, chebyshev, clenshaw_curtis, polish_roots
from shimmylib.models import brush_tyre as bt
from shimmylib.models.paper import paper_params

P = Params()
STRING = bt.BrushTyre.from_magic_formula(P)
BRUSH = bt.BrushTyre.brush(P)
WITH_ABSORBER = paper_params()


def newton_step(s, V, p, tyre):
    """|D / D'| at s: how far s is from a root of the exact characteristic function."""
    D, dD = central_derivative(lambda z: bt.characteristic_function(z, V, p, tyre))(s)
    return np.abs(D / dD)


# ----------------------------------------------------------------------------- engine pieces
def test_chebyshev_differentiates_and_integrates_polynomials_exactly():
    x, D = chebyshev(9, (0.0, 0.8))
    w = clenshaw_curtis(9, (0.0, 0.8))
    u = x**7 - 3 * x**2
    assert np.allclose(D @ u, 7 * x**6 - 6 * x, atol=1e-10)
    assert w @ u == pytest.approx(0.8**8 / 8 - 0.8**3, rel=1e-13)
    assert w @ np.cos(5 * x) == pytest.approx(np.sin(4.0) / 5, abs=1e-5)  # not a polynomial: close only


def test_polish_roots_reports_failure_as_status():
    f = central_derivative(lambda s: np.exp(s))  # no zeros at all
    _, _, status = polish_roots(f, [0.5 + 1j])
    assert status == [RootStatus.NOT_CONVERGED]
    roots, _, status = polish_roots(central_derivative(lambda s: s**2 + 4), [0.1 + 1.5j])
    assert status == [RootStatus.CONVERGED] and roots[0] == pytest.approx(2j, abs=1e-12)


# ----------------------------------------------------------------------------- the tyre
def test_tie_to_magic_formula():
    for tyre in (STRING, BRUSH):
        assert tyre.cornering_stiffness == pytest.approx(P.C_fa, rel=1e-14)
        assert tyre.a == P.a and tyre.mu_Fz == abs(P.D)
    assert STRING.sigma == P.sigma0
    assert BRUSH.pneumatic_trail == pytest.approx(P.a / 3)  # Pacejka's brush: a / 3


@pytest.mark.parametrize("tyre", [STRING, BRUSH], ids=["string", "brush"])
def test_steady_torque_is_cornering_stiffness_times_lever(tyre):
    """D(0) / V = k_psi + C_fa (e + t): the closed-form solution against the steady properties."""
    V = 3.0
    assert bt.characteristic_function(0.0, V, P, tyre).real == pytest.approx(
        V * (P.k_psi + tyre.cornering_stiffness * (P.e + tyre.pneumatic_trail)), rel=1e-12)


@pytest.mark.parametrize("tyre", [STRING, BRUSH], ids=["string", "brush"])
@pytest.mark.parametrize("V", [0.5, 2.0, 20.0])
def test_spectral_generator_matches_exact_characteristic_function(tyre, V):
    """Chebyshev collocation of the PDE (one derivation) and the closed-form D (another) agree."""
    for p in (P, WITH_ABSORBER):
        r = ds.characteristic_roots(p, tyre, V, count=3)
        assert r.ok
        assert np.all(np.abs(r.roots - r.estimate) < 1e-8 * (1 + np.abs(r.roots)))
        assert np.all(r.discretisation_error < 1e-6 * (1 + np.abs(r.roots)))
        assert np.all(newton_step(r.roots, V, p, tyre) < 1e-10 * (1 + np.abs(r.roots)))


def test_vanishing_patch_is_the_paper_linear_model():
    """a -> 0 on the string: the straight-tangent model of Eq. (5) with a = 0 and D_t = 0 is exact."""
    tiny = bt.BrushTyre(a=1e-7, sigma=P.sigma0, k=P.C_fa / (2 * P.sigma0**2), mu_Fz=1.0)
    V, C, s0, It = 2.5, P.C_fa, P.sigma0, P.I_t
    A = np.array([[0, 1, 0], [-P.k_psi / It, -P.c_psi / It, -C * P.e / It], [V / s0, P.e / s0, -V / s0]])
    ev = np.linalg.eigvals(A)
    ev = ev[ev.imag >= 0]
    r = ds.characteristic_roots(P, tiny, V, m=16, count=2)
    assert np.sort_complex(r.roots) == pytest.approx(np.sort_complex(ev), abs=1e-5)


def test_hopf_points_solve_the_exact_equation():
    V = np.geomspace(1.0, 150.0, 14)
    pts = ds.hopf_points(P, STRING, V)
    assert [h.gaining for h in pts] == [True, False]
    for h in pts:
        assert h.status is RootStatus.CONVERGED
        assert newton_step(1j * h.omega, h.V, P, STRING) < 1e-10
        below = ds.abscissa(P, STRING, [h.V * (1 - 1e-4)])[0]
        above = ds.abscissa(P, STRING, [h.V * (1 + 1e-4)])[0]
        assert (below < 0 < above) == h.gaining and below * above < 0


# ----------------------------------------------------------------------------- semi-discretisation
@pytest.mark.parametrize("scheme", bt.SCHEMES)
@pytest.mark.parametrize("tyre", [STRING, BRUSH], ids=["string", "brush"])
def test_system_jacobian_is_the_semidiscrete_matrix(tyre, scheme):
    N = 6
    s = bt.system(N, absorber=True, leading_edge=tyre.leading_edge, scheme=scheme)
    assert s.n == 4 + N + tyre.leading_edge  # 5 + N for the string with absorber
    par = bt.parameters(WITH_ABSORBER, tyre, 3.0)
    assert np.allclose(s.jac(np.zeros(s.n), par), bt.semidiscrete_matrix(N, 3.0, WITH_ABSORBER, tyre, scheme),
                       rtol=1e-13, atol=1e-12)
    assert np.allclose(s.f(np.zeros(s.n), par), 0.0)


@pytest.mark.parametrize("scheme, order", [("upwind1", 1), ("upwind2", 2)])
def test_transport_stencil_differentiates_polynomials_to_its_order(scheme, order):
    """h * derivative of x**order is exact at every node; of x**(order + 1) it is not."""
    N = 8
    h = 0.8 / N
    x = h * np.arange(N + 1)
    S = bt.transport_stencil(N, scheme)
    assert np.allclose(S @ x**order / h, order * x[1:] ** (order - 1), atol=1e-12)
    assert not np.allclose(S @ x ** (order + 1) / h, (order + 1) * x[1:] ** order, atol=1e-6)
    with pytest.raises(ValueError, match="scheme"):
        bt.transport_stencil(N, "centred")


def test_second_order_upwind_converges_at_second_order_with_the_absorber():
    conv = ds.convergence(WITH_ABSORBER, STRING, [10, 20, 40, 80], np.geomspace(1.0, 40.0, 40), scheme="upwind2")
    assert conv.exact.shape == (4,)  # (2.80, 4.32) and (6.06, 17.13)
    assert np.all(np.diff(conv.error, axis=0) < 0)
    assert np.all((1.7 < conv.order) & (conv.order < 2.3)), conv.order
    assert np.all(conv.error[1] / conv.exact < 1e-3)  # N = 20: within 0.1 % of the exact delay equation


def test_upwind_hopf_speed_converges_at_first_order():
    conv = ds.convergence(P, STRING, [16, 32, 64, 128], np.geomspace(1.0, 3.0, 5))
    assert conv.exact.shape == (1,)
    err = conv.error[:, 0]
    assert np.all(np.diff(err) < 0)
    assert 0.85 < conv.order[0] < 1.15
    assert err[-2] / err[-1] == pytest.approx(2.0, abs=0.15)  # Richardson ratio of a first-order scheme


def test_friction_limit_saturates_the_brush_force():
    """Steady slip on the pure brush (psi fixed): linear at small slip, about mu F_z when sliding."""
    N, n = 40, 15
    s = bt.system(N, absorber=False, leading_edge=False, sharpness=n)
    h = 2 * BRUSH.a / N
    qmax = 3 * BRUSH.mu_Fz / (4 * BRUSH.a * BRUSH.k) * np.array([float(v) for v in bt.pressure_average(N)])
    V = 2.0
    for alpha, expected, tol in ((1e-4, BRUSH.cornering_stiffness * 1e-4, 1e-3), (0.5, BRUSH.mu_Fz, 0.06)):
        q = np.zeros(N + 1)
        for j in range(1, N + 1):  # steady upwind recurrence, solved node by node (bisection)
            g = lambda u: -np.cos(alpha) * (u - q[j - 1]) / h + np.sin(alpha) - (u / qmax[j - 1]) ** n  # noqa: E731
            lo, hi = q[j - 1] - 1.0, q[j - 1] + 1.0
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if g(mid) > 0 else (lo, mid)
            q[j] = 0.5 * (lo + hi)
        x = np.concatenate([[alpha, 0.0], q[1:]])
        rates = s.f(x, bt.parameters(P, BRUSH, V))[2:]
        assert np.max(np.abs(rates)) < 1e-9  # the System's q rows vanish at this steady state
        force = BRUSH.k * h * (q[1:-1].sum() + q[-1] / 2)
        assert force == pytest.approx(expected, rel=tol)


def test_brush_low_speed_lobe_with_close_root_pairs():
    """Two root pairs cross close together near V = 0.17: each crossing is solved inside its bracket."""
    pts = ds.hopf_points(P, BRUSH, [0.15632579, 0.1660716, 0.17642499])
    assert [h.gaining for h in pts] == [True, False]
    for h, (lo, hi) in zip(pts, [(0.15632579, 0.1660716), (0.1660716, 0.17642499)]):
        assert h.status is RootStatus.CONVERGED and lo <= h.V <= hi
        assert newton_step(1j * h.omega, h.V, P, BRUSH) < 1e-10
