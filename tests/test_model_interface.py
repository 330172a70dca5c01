"""The one model interface (issue 21 item 1): models.wheel_model.WheelModel and the built-in wheels.

The four built-in models give the System and parameter vector they gave before the move (built
here the old ways, from the model modules directly); a model written in SymPy in this file goes
through the same constructor; the structural facts the paper wheel declares are found again from
its expressions and checked numerically; bad input is refused naming the argument.
"""

import dataclasses
import math

import numpy as np
import pytest
import sympy as sp

from shimmylib.engines.normal_form import lyapunov_coefficient
from shimmylib.models import brush_tyre as bt
from shimmylib.models import rigid_wheel as rw
from shimmylib.models import towed_wheel, wheels
from shimmylib.models.paper import paper_params
from shimmylib.models.wheel_model import WheelModel, named_parameters

P = paper_params()
RNG = np.random.default_rng(21)
SPEEDS = (0.7, 3.0, 11.0)


def _old(name: str, N: int = 4) -> tuple:
    """``(system, par(p, V))`` as tyre_study built them before the move."""
    if name == "paper":
        S = towed_wheel.system(5)
        return S, lambda p, V: [V, *p.values().values()]
    if name == "rigid":
        return rw.system(True), lambda p, V: rw.parameters(p, rw.RigidStrut.from_magic_formula(p), V)
    tyre = bt.BrushTyre.from_magic_formula if name == "string" else bt.BrushTyre.brush
    S = bt.system(N, absorber=True, leading_edge=name == "string", scheme="upwind2")
    return S, lambda p, V: bt.parameters(p, tyre(p), V)


@pytest.mark.parametrize("name", wheels.MODELS)
def test_the_built_in_models_give_the_system_and_parameter_vector_of_before(name):
    m, (S, par) = wheels.model(name, 4), _old(name)
    assert m.system.key == S.key and m.n == S.n
    for V in SPEEDS:
        q = P.replace(k_nl=-0.07, e=0.9)
        assert np.array_equal(np.asarray(m.par(q, V), dtype=float), np.asarray(par(q, V), dtype=float))
        x = RNG.uniform(-0.3, 0.3, (m.n, 6))
        np.testing.assert_array_equal(m.system.f(x, m.par(q, V)), S.f(x, par(q, V)))
    assert np.array_equal(m.equilibrium, np.zeros(m.n))
    assert m.system.f(m.equilibrium, m.par(P, 2.0)) == pytest.approx(np.zeros(m.n), abs=1e-14)


def test_the_paper_wheel_is_chapter_6s_phase_space_and_reads_every_parameter_by_name():
    m = wheels.paper_model()
    assert m.space == wheels.SHIMMY_SPACE and m.limits == wheels.SHIMMY_LIMITS
    assert m.weights == (1.0, 1 / 20, 1.0, 1 / 26, 1 / 466) and m.box == (math.pi / 4, 1.25 * math.pi, math.pi / 4, 10.0, 10.0)
    par = m.par(P, 4.5)
    assert par[m.system.params.index("V")] == 4.5
    for name, value in P.values().items():
        assert par[m.system.params.index(name)] == value
    assert m.par(P, 4.5) == named_parameters(m.system, P, 4.5)


def test_the_finite_contact_and_rigid_models_keep_the_dynin_weights_on_wheel_and_absorber():
    w, b = wheels.SHIMMY_WEIGHTS, wheels.SHIMMY_BOX[1]
    s, r = wheels.string_model(3), wheels.rigid_model()
    assert s.weights == w[:2] + w[3:] + (1.0,) * (s.n - 4) and s.box == b[:2] + b[3:] + (1.0,) * (s.n - 4)
    assert r.weights == (1.0,) + w[:2] + w[3:] and r.box == (1.0,) + b[:2] + b[3:]
    assert not s.exact_d3 and r.load is not None and s.load is None
    assert s.space.limits == tuple(2 * np.asarray(s.box))


def test_the_paper_wheel_written_in_sympy_is_the_same_model_with_the_same_facts_found():
    """The paper wheel's own expressions through the user's constructor: the same System (key), the
    same parameter vector, and both structural facts it declares by hand found from the field."""
    S = towed_wheel.system(5)
    x, theta = S.symbols
    user = WheelModel.from_sympy("paper in SymPy", x, theta, S.exprs, weights=wheels.SHIMMY_WEIGHTS,
                                 box=wheels.SHIMMY_BOX[1], limits=wheels.SHIMMY_LIMITS)
    paper = wheels.paper_model()
    assert user.system.key == paper.system.key and user.space == paper.space
    assert user.jacobian_affine_in_V and user.l1_affine_in_k_nl
    assert paper.jacobian_affine_in_V and paper.l1_affine_in_k_nl
    for V in SPEEDS:
        assert user.par(P, V) == paper.par(P, V)


@pytest.mark.filterwarnings("ignore:critical pair off the imaginary axis")
def test_the_paper_wheels_facts_hold_numerically():
    """J(x_e) at three speeds on a line; l1 at three k_nl on a line (an independent check of the flags)."""
    m = wheels.paper_model()
    J = [m.system.jac(m.equilibrium, m.par(P, V)) for V in (1.0, 2.0, 5.0)]
    np.testing.assert_allclose(J[2], J[0] + 4.0 * (J[1] - J[0]), rtol=1e-12, atol=1e-12)
    V = 4.0  # not a Hopf point: the normal form's eigen-data do not depend on k_nl, so l1 is affine in it anywhere
    l1 = [lyapunov_coefficient(m.system, m.equilibrium, m.par(P.replace(k_nl=k), V)).l1 for k in (0.0, 0.5, 1.0)]
    assert l1[1] == pytest.approx((l1[0] + l1[2]) / 2, rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("name", wheels.MODELS)
def test_every_built_in_model_has_k_nl_in_third_order_terms_only(name):
    """The flag ``l1_affine_in_k_nl`` of each built-in model, from its tensors: the field is affine in
    k_nl, and the Jacobian and Hessian at the straight run do not depend on it (so only the third
    derivatives do, and l1 is affine in k_nl)."""
    m = wheels.model(name, 4)
    assert m.l1_affine_in_k_nl
    pars = [m.par(P.replace(k_nl=k), 3.0) for k in (0.0, 1.0, 2.0)]
    x = RNG.uniform(-0.3, 0.3, (m.n, 5))
    f = [m.system.f(x, par) for par in pars]
    np.testing.assert_allclose(f[2] - f[1], f[1] - f[0], rtol=1e-10, atol=1e-12)
    assert not np.allclose(f[1], f[0])  # k_nl does enter the field
    for tensor in (m.system.jac, m.system.hess):
        np.testing.assert_array_equal(tensor(m.equilibrium, pars[0]), tensor(m.equilibrium, pars[2]))


# a user's caster written here (as examples/my_wheel.py): the tyre's negative damping -e V exp(-V / sigma0)
psi, dpsi, phi, dphi = sp.symbols("psi psi_dot phi phi_dot")
V_, I_z, c_psi, k_psi, e, sigma0, k_a, c_a, I_a, k_nl = sp.symbols("V I_z c_psi k_psi e sigma0 k_a c_a I_a k_nl")
TORQUE = k_a * (psi - phi) + c_a * (dpsi - dphi) + k_nl * (psi - phi) ** 3
CASTER = [dpsi, (-k_psi * psi - c_psi * dpsi + e * V_ * sp.exp(-V_ / sigma0) * dpsi - TORQUE) / I_z, dphi, TORQUE / I_a]
STATES = [psi, dpsi, phi, dphi]
# parameters in an order of the user's own (not Params' order): read by name
PARAMS = [k_nl, V_, sigma0, e, I_z, c_psi, k_psi, k_a, c_a, I_a]
SPACE = dict(weights=(1.0, 0.05, 0.04, 0.002), box=(0.8, 4.0, 10.0, 10.0))


def _caster_field(x: np.ndarray, p, V: float) -> np.ndarray:
    """The caster's field in NumPy, written out again."""
    a = p.absorber
    d = x[0] - x[2]
    torque = a.k_a * d + a.c_a * (x[1] - x[3]) + a.k_nl * d ** 3
    return np.array([x[1], (-p.k_psi * x[0] - p.c_psi * x[1] + p.e * V * np.exp(-V / p.sigma0) * x[1] - torque) / p.I_z,
                     x[3], torque / a.I_a])


def test_a_users_sympy_wheel_is_a_model_with_nothing_else_to_write():
    m = WheelModel.from_sympy("caster", STATES, PARAMS, CASTER, **SPACE)
    q = P.replace(k_nl=-0.3)
    for V in SPEEDS:
        par = m.par(q, V)
        a = q.absorber
        assert par == [a.k_nl, V, q.sigma0, q.e, q.I_z, q.c_psi, q.k_psi, a.k_a, a.c_a, a.I_a]
        x = RNG.uniform(-0.5, 0.5, (4, 7))
        np.testing.assert_allclose(m.system.f(x, par), _caster_field(x, q, V), rtol=1e-13, atol=1e-13)
    assert not m.jacobian_affine_in_V and m.l1_affine_in_k_nl  # V enters through exp(-V / sigma0)
    assert m.space.limits == (1.6, 8.0, 20.0, 20.0) and dataclasses.replace(m, name="again").par is m.par


@pytest.mark.parametrize("term, affine_V, cubic", [
    (k_nl * (psi - phi) ** 3, True, True),
    (k_nl * phi ** 2 * dphi, True, True),
    (k_nl * phi ** 2, True, False),            # quadratic: k_nl reaches the second derivative
    (k_nl ** 2 * phi ** 3, True, False),       # not affine in k_nl
    (k_nl * sp.sin(phi) ** 3, True, True),     # third order through a smooth function (the rigid wheel's)
    (k_nl * sp.sin(phi), True, False),         # first order: k_nl reaches the Jacobian
    (V_ ** 2 * dpsi, False, True),             # the Jacobian quadratic in V; l1 constant in k_nl
])
def test_the_structural_facts_are_read_from_the_field(term, affine_V, cubic):
    m = WheelModel.from_sympy("facts", [psi, dpsi, phi, dphi], [V_, k_psi, k_a, k_nl],
                              [dpsi, -k_psi * psi - V_ * dpsi, dphi, -k_a * phi + term], **SPACE)
    assert (m.jacobian_affine_in_V, m.l1_affine_in_k_nl) == (affine_V, cubic)


def _model(**change) -> WheelModel:
    m = wheels.paper_model()
    return WheelModel(**({f.name: getattr(m, f.name) for f in dataclasses.fields(m)} | change))


@pytest.mark.parametrize("make, error, word", [
    (lambda: _model(name=5), TypeError, "name"),
    (lambda: _model(system="paper"), TypeError, "system"),
    (lambda: _model(par=[1.0]), TypeError, "par"),
    (lambda: _model(load=3.0), TypeError, "load"),
    (lambda: _model(weights=(1.0, 1.0)), ValueError, "weights"),
    (lambda: _model(weights=5.0), TypeError, "weights"),
    (lambda: _model(box=(1.0, 1.0, -1.0, 1.0, 1.0)), ValueError, "box"),
    (lambda: _model(box=(1.0, 1.0, math.nan, 1.0, 1.0)), ValueError, "box"),
    (lambda: _model(limits=(1.0, 1.0, 0.0, 1.0, 1.0)), ValueError, "limits"),
    (lambda: _model(x_e=(0.0,) * 4), ValueError, "x_e"),
    (lambda: _model(exact_d3=1), TypeError, "exact_d3"),
    (lambda: _model(jacobian_affine_in_V="yes"), TypeError, "jacobian_affine_in_V"),
    (lambda: WheelModel.from_sympy("no V", STATES, [p for p in PARAMS if p is not V_], CASTER, **SPACE),
     ValueError, "params"),
    (lambda: WheelModel.from_sympy("alien", STATES, PARAMS + [sp.Symbol("zeta")], CASTER, **SPACE), ValueError, "params"),
    (lambda: WheelModel.from_sympy("off", STATES, PARAMS, [CASTER[0] + k_a, *CASTER[1:]], **SPACE), ValueError, "exprs"),
    (lambda: WheelModel.from_sympy("short", STATES, PARAMS, CASTER, weights=(1.0,), box=SPACE["box"]), ValueError, "weights"),
    (lambda: wheels.model("elastic"), ValueError, "model name"),
])
def test_bad_input_is_refused_naming_it(make, error, word):
    with pytest.raises(error, match=word):
        make()


def test_an_infinite_escape_limit_is_allowed():
    assert _model(limits=(1.0, math.inf, 1.0, 1.0, 1.0)).limits[1] == math.inf
