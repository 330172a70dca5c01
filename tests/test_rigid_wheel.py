"""The rigid wheel on an elastic king pin: SymPy Lagrange derivation against the hand-derived linear model."""

import numpy as np
import pytest

from shimmylib import Absorber, Params
from shimmylib.engines.normal_form import lyapunov_coefficient
from shimmylib.models import rigid_wheel as rw
from shimmylib.models.paper import paper_params

P = Params()
STRUT = rw.RigidStrut.from_magic_formula(P)


def test_strut_tied_to_the_tyre():
    assert STRUT.k_y == pytest.approx(P.C_fa / P.sigma0) and STRUT.mu_Fz == 1.0
    with pytest.raises(ValueError, match="k_y"):
        rw.RigidStrut(k_y=0.0)
    with pytest.raises(TypeError, match="c_y"):
        rw.RigidStrut(k_y=1.0, c_y="x")


@pytest.mark.parametrize("strut", [STRUT, rw.RigidStrut(k_y=20.0, c_y=0.05, m_y=0.05)], ids=["paper", "damped"])
def test_lagrange_linearisation_matches_hand_derived_polynomial(strut):
    s = rw.system(absorber=False)
    for V in (0.3, 1.7, 12.0):
        J = s.jac(np.zeros(3), rw.parameters(P, strut, V))
        a = rw.characteristic_coefficients(P, strut, V)
        assert np.poly(J) == pytest.approx(a[::-1] / a[3], rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("strut", [STRUT, rw.RigidStrut(k_y=20.0, c_y=0.05, m_y=0.05)], ids=["paper", "damped"])
def test_closed_form_boundary_against_eigenvalue_scan(strut):
    s = rw.system(absorber=False)
    V = np.linspace(0.02, 30.0, 1500)
    growth = np.array([np.linalg.eigvals(s.jac(np.zeros(3), rw.parameters(P, strut, v))).real.max() for v in V])
    crossings = V[:-1][np.sign(growth[:-1]) != np.sign(growth[1:])]
    vc = rw.critical_speeds(P, strut)
    vc = vc[vc < V[-1]]
    assert crossings.size == vc.size >= 1
    assert np.all(np.abs(crossings - vc) <= V[1] - V[0])
    if strut is STRUT:  # m_y = c_y = 0: the single speed c_psi (k_psi + e^2 k_y) / (I_z e k_y)
        assert vc[0] == pytest.approx(P.c_psi * (P.k_psi + P.e**2 * STRUT.k_y) / (P.I_z * P.e * STRUT.k_y))


def test_hopf_point_through_the_normal_form_engine():
    s = rw.system(absorber=False)
    vc = rw.critical_speeds(P, STRUT)[0]
    data = lyapunov_coefficient(s, np.zeros(3), rw.parameters(P, STRUT, vc))
    a0, a1, a2, a3 = rw.characteristic_coefficients(P, STRUT, vc)
    assert float(data.omega) == pytest.approx(np.sqrt(a1 / a3), rel=1e-12)  # on the boundary: +-i sqrt(a1/a3)
    assert float(data.residual) < 1e-12
    assert np.isfinite(data.l1)


def test_absorber_system_and_contact_force():
    pa = paper_params()
    s = rw.system(absorber=True)
    assert s.n == 5
    par = rw.parameters(pa, STRUT, 2.0)
    assert np.allclose(s.f(np.zeros(5), par), 0.0)
    J = s.jac(np.zeros(5), par)
    # the absorber rows: I_a phi_ddot = k_a (psi - phi) + c_a (psi_dot - phi_dot)
    ab = pa.absorber
    assert J[4, [1, 2, 3, 4]] == pytest.approx(np.array([ab.k_a, ab.c_a, -ab.k_a, -ab.c_a]) / ab.I_a)
    # straight running needs no lateral force; a rigid quasi-static yaw psi with y = 0 needs the strut spring only
    assert rw.contact_force(np.zeros(5), par) == pytest.approx(0.0)
    x = np.array([0.01, 0.0, 0.0])
    # psi = psi_dot = 0: ydot = 0, ydd = 0, so lambda balances the strut spring, k_y y
    assert rw.contact_force(x, rw.parameters(P, STRUT, 2.0)) == pytest.approx(STRUT.k_y * 0.01, rel=1e-12)


def test_friction_load_of_a_massless_wheel_is_the_strut_force_over_the_limit():
    # m = m_y = c_y = 0: nothing to accelerate, so the y-equation reads k_y y = lambda cos(psi)
    strut = rw.RigidStrut(k_y=STRUT.k_y, mu_Fz=2.0)
    par = rw.parameters(paper_params(), strut, 3.0)
    par[rw.system(True).param_index("m")] = 0.0  # Params insists on a positive mass
    x = np.random.default_rng(1).uniform(-0.6, 0.6, (5, 9))
    expected = np.max(np.abs(strut.k_y * x[0] / np.cos(x[1]))) / strut.mu_Fz
    assert rw.friction_load(x, par, strut) == pytest.approx(expected, rel=1e-12)
