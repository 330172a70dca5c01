"""The towed rigid wheel with an elastic king pin (strut), with the NLTVA.

Physics
-------
The wheel has no tyre deformation: it touches the ground at one point, the wheel centre's
projection at the trail ``e`` behind the king pin, and rolls there without lateral slip
(a nonholonomic constraint) as long as the lateral contact force stays below the friction limit
``mu F_z``. The lateral flexibility sits in the strut: the king pin, towed at speed ``V`` along the
``X`` axis, can move sideways by ``y`` against a spring ``k_y`` and a damper ``c_y`` (effective strut
mass ``m_y``). This is the single-contact-point model of the shimmy literature (Stepan, "Chaotic motion
of wheels", *Veh. Syst. Dyn.* 20 (1991) 341-351; Takacs, Stepan & Hogan, "Isolated large amplitude
periodic motions of towed rigid wheels", *Nonlinear Dyn.* 52 (2008) 27-34; Takacs, PhD dissertation
"Dynamics of towed wheels: nonlinear theory and experiments", BME Budapest 2010, ch. 3), here with the
paper's yaw spring and damper ``k_psi, c_psi`` and its absorber.

Kinematics: the contact point is ``(V t - e cos psi, y - e sin psi)``; no lateral slip means

.. math::  \\dot y \\cos\\psi - V \\sin\\psi - e \\dot\\psi = 0 .

Lagrange's equations with the multiplier ``lambda`` (the lateral contact force, along the wheel
axle) for ``(y, psi[, phi])``, with kinetic energy ``m_y ydot**2 / 2 + m |v_C|**2 / 2 + I_z psidot**2 / 2
[+ I_a phidot**2 / 2]`` (centre of mass at the wheel centre, so ``I_t = I_z + e**2 m`` as in the paper),
are built in SymPy; the combination ``e (y-equation) + cos(psi) (psi-equation)`` eliminates
``lambda``, and the constraint gives ``ydot``. State ``(y, psi, psi_dot[, phi, phi_dot])``, parameters
``(V, I_z, m, c_psi, k_psi, e, k_y, c_y, m_y[, k_a, c_a, I_a, k_nl])``.

Linear stability (no absorber), derived by hand: with ``ydot = V psi + e psidot`` the characteristic
polynomial is

.. math::

    (I_z + e^2 m_y) s^3 + (c_\\psi + e^2 c_y + e m_y V) s^2 + (k_\\psi + e^2 k_y + e c_y V) s + e k_y V,

(the mass ``m`` drops out), and the Routh-Hurwitz condition ``a_2 a_1 > a_3 a_0`` is the quadratic
``H(V) = (c_psi + e**2 c_y + e m_y V)(k_psi + e**2 k_y + e c_y V) - (I_z + e**2 m_y) e k_y V > 0``;
:func:`critical_speeds` returns its positive roots (for ``m_y = c_y = 0`` the single speed
``c_psi (k_psi + e**2 k_y) / (I_z e k_y)``, above which the wheel shimmies).

Tie to the paper's wheel (:meth:`RigidStrut.from_magic_formula`): the strut's lateral stiffness is the
tyre's, ``k_y = C_fa / sigma0`` (Pacejka, *Tyre and Vehicle Dynamics*: relaxation length = cornering
stiffness / lateral stiffness), no strut damping or mass (the paper gives none), ``mu F_z = |D|``.
The friction limit is not in the smooth equations: :func:`contact_force` gives ``lambda`` along a
solution so that a caller can check ``|lambda| <= mu F_z`` (where it fails, the wheel slides and this
model no longer applies).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..engines.codegen import compile_array
from ..engines.system import System, from_source
from . import SOURCES
from .parameters import Params, check_params, check_real, check_tyre_forces, check_velocities

__all__ = ["RigidStrut", "system", "parameters", "contact_force", "friction_load", "critical_speeds",
           "characteristic_coefficients"]


@dataclass(frozen=True)
class RigidStrut:
    """Lateral flexibility of the king pin and the contact's friction limit (non-dimensional).

    Attributes
    ----------
    k_y, c_y, m_y : float
        Lateral stiffness, damping and effective mass of the strut at the king pin.
    mu_Fz : float
        Friction limit of the lateral contact force.
    """

    k_y: float
    c_y: float = 0.0
    m_y: float = 0.0
    mu_Fz: float = 1.0

    def __post_init__(self) -> None:
        for name in ("k_y", "c_y", "m_y", "mu_Fz"):
            value = check_real("RigidStrut", name, getattr(self, name))
            positive = name in ("k_y", "mu_Fz")
            if value < 0 or (value == 0 and positive):
                kind = "positive" if positive else "non-negative"
                raise ValueError(f"RigidStrut.{name} must be {kind}, got {value!r}")
            object.__setattr__(self, name, value)

    @classmethod
    def from_magic_formula(cls, p: Params) -> "RigidStrut":
        """``k_y = C_fa / sigma0`` (the tyre's lateral stiffness), no strut damping or mass, ``mu F_z = |D|``
        (errors of :func:`~shimmylib.models.parameters.check_tyre_forces` for ``p``)."""
        check_tyre_forces(p)
        return cls(k_y=p.C_fa / p.sigma0, c_y=0.0, m_y=0.0, mu_Fz=abs(p.D))


def _check(p: Params, strut: RigidStrut) -> None:
    """:class:`TypeError` naming ``p`` or ``strut`` unless they are a Params and a RigidStrut."""
    check_params(p)
    if not isinstance(strut, RigidStrut):
        raise TypeError(f"strut must be a RigidStrut, got {type(strut).__name__}")


def parameters(p: Params, strut: RigidStrut, V: ArrayLike) -> list:
    """The parameter sequence of :func:`system` (the tyre fields of ``p`` are not used) at the speed
    (or array of speeds) ``V``, each finite and positive."""
    _check(p, strut)
    check_velocities(V)
    out = [V, p.I_z, p.m, p.c_psi, p.k_psi, p.e, strut.k_y, strut.c_y, strut.m_y]
    if p.absorber is not None:
        ab = p.absorber
        out += [ab.k_a, ab.c_a, ab.I_a, ab.k_nl]
    return out


def _names(absorber: bool) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """State and parameter names of :func:`system`."""
    states = ("y", "psi", "psi_dot") + (("phi", "phi_dot") if absorber else ())
    params = ("V", "I_z", "m", "c_psi", "k_psi", "e", "k_y", "c_y", "m_y") + (("k_a", "c_a", "I_a", "k_nl")
                                                                            if absorber else ())
    return states, params


@functools.cache
def _equations(absorber: bool):
    """States, parameters, the field and the contact force, symbolically."""
    import sympy as sp

    names, pnames = _names(absorber)
    x = sp.symbols(names, real=True)
    par = sp.symbols(pnames, real=True)
    P = dict(zip(pnames, par))
    V, e = P["V"], P["e"]
    y, psi, w = x[:3]
    # generalised coordinates, velocities and accelerations as plain symbols
    q = [y, psi] + ([x[3]] if absorber else [])
    qd = list(sp.symbols("yd psid phid", real=True)[:len(q)])
    qdd = list(sp.symbols("ydd psidd phidd", real=True)[:len(q)])
    vC = (V + e * sp.sin(psi) * qd[1], qd[0] - e * sp.cos(psi) * qd[1])
    T = P["m_y"] * qd[0] ** 2 / 2 + P["m"] * (vC[0] ** 2 + vC[1] ** 2) / 2 + P["I_z"] * qd[1] ** 2 / 2
    U = P["k_y"] * y**2 / 2 + P["k_psi"] * psi**2 / 2
    R = P["c_y"] * qd[0] ** 2 / 2 + P["c_psi"] * qd[1] ** 2 / 2
    if absorber:
        d, dd = psi - q[2], qd[1] - qd[2]
        T += P["I_a"] * qd[2] ** 2 / 2
        U += P["k_a"] * d**2 / 2 + P["k_nl"] * d**4 / 4
        R += P["c_a"] * dd**2 / 2
    eqs = []  # d/dt dT/dqd - dT/dq + dU/dq + dR/dqd  (= Lambda^T lambda)
    for i in range(len(q)):
        p_i = T.diff(qd[i])
        ddt = sum(p_i.diff(q[j]) * qd[j] + p_i.diff(qd[j]) * qdd[j] for j in range(len(q)))
        eqs.append(ddt - T.diff(q[i]) + U.diff(q[i]) + R.diff(qd[i]))
    # constraint ydot = (e psidot + V sin psi) / cos psi and its time derivative
    yd = (e * w + V * sp.sin(psi)) / sp.cos(psi)
    w_dot = sp.Symbol("w_dot")
    ydd = sp.diff(yd, psi) * w + sp.diff(yd, w) * w_dot
    sub = {qd[0]: yd, qd[1]: w, qdd[0]: ydd, qdd[1]: w_dot}
    if absorber:
        sub.update({qd[2]: x[4]})
    reduced = (e * eqs[0] + sp.cos(psi) * eqs[1]).subs(sub)
    a_coef = reduced.diff(w_dot)
    w_dot_expr = -(reduced.subs(w_dot, 0)) / a_coef
    lam = eqs[0].subs(sub).subs(w_dot, w_dot_expr) / sp.cos(psi)
    rows = [yd, w, w_dot_expr]
    if absorber:
        phi_dd = sp.solve(eqs[2].subs(sub), qdd[2])[0]
        rows += [x[4], phi_dd]
    return x, par, rows, lam


def system(absorber: bool = True) -> System:
    """The rigid wheel as a :class:`System` (states and parameters as in the module docstring); its
    expressions are built only when needed (not when the generated code is on disk). ``absorber``
    must be a bool."""
    if not isinstance(absorber, (bool, np.bool_)):
        raise TypeError(f"absorber must be a bool, got {absorber!r}")
    return _system(bool(absorber))


@functools.cache
def _system(absorber: bool) -> System:
    """:func:`system`, built once per process."""
    return from_source(*_names(absorber), functools.partial(_field, absorber), sources=SOURCES,
                       label=f"rigid_wheel.system({absorber})",
                       name=f"rigid towed wheel{' with NLTVA' if absorber else ''}")


def _field(absorber: bool) -> tuple:
    """States, parameters and field of :func:`system`, symbolically."""
    return _equations(absorber)[:3]


@functools.cache
def _force(absorber: bool):
    x, par, _, lam = _equations(absorber)
    return compile_array((*x, *par), [lam])


def contact_force(x: ArrayLike, par: list) -> np.ndarray:
    """Lateral contact force ``lambda`` (along the axle) that keeps the wheel rolling; shape ``x[0]``.

    ``x`` has shape ``(n, ...)`` with ``n`` = 3 or 5 (with the absorber), ``par`` as :func:`parameters`.
    Where ``|lambda| > mu F_z`` the no-slip assumption fails.
    """
    try:
        x = np.asarray(x, dtype=float)
        par = [np.asarray(v, dtype=float) for v in par]
    except (TypeError, ValueError):
        raise TypeError(f"x and par must be real numbers (arrays), got x = {x!r}, par = {par!r}") from None
    if x.ndim == 0 or x.shape[0] not in (3, 5):
        raise ValueError(f"x must have 3 or 5 rows, got shape {x.shape}")
    k = len(_names(x.shape[0] == 5)[1])
    if len(par) != k:
        raise ValueError(f"par must hold {k} values (as parameters() gives them) for x of {x.shape[0]} rows, "
                         f"got {len(par)}")
    return _force(x.shape[0] == 5)(*x, *par)[0]


def friction_load(x: ArrayLike, par: list, strut: RigidStrut) -> float:
    """Largest ``|lambda| / (mu F_z)`` over the states ``x`` (shape ``(n, m)``, ``par`` as :func:`parameters`).

    Above 1 the contact force that keeps the wheel rolling exceeds the friction limit somewhere on
    ``x``: the wheel would slide there, and this model does not describe it.
    """
    if not isinstance(strut, RigidStrut):
        raise TypeError(f"strut must be a RigidStrut, got {type(strut).__name__}")
    return float(np.max(np.abs(contact_force(x, par)))) / strut.mu_Fz


def characteristic_coefficients(p: Params, strut: RigidStrut, V: ArrayLike) -> np.ndarray:
    """Hand-derived cubic ``(a_0, a_1, a_2, a_3)`` of the wheel without absorber; shape ``(4, ...)``
    (``V`` a finite positive speed or an array of them)."""
    _check(p, strut)
    e, V = p.e, check_velocities(V)
    one = np.ones_like(V)
    return np.array([e * strut.k_y * V, p.k_psi + e**2 * strut.k_y + e * strut.c_y * V,
                     p.c_psi + e**2 * strut.c_y + e * strut.m_y * V, (p.I_z + e**2 * strut.m_y) * one])


def critical_speeds(p: Params, strut: RigidStrut) -> np.ndarray:
    """Positive roots of the Hurwitz quadratic ``H(V)`` (no absorber), increasing; the wheel is stable
    where ``H > 0``. For ``m_y = c_y = 0``: ``[c_psi (k_psi + e**2 k_y) / (I_z e k_y)]``."""
    _check(p, strut)
    e, ky, cy, my = p.e, strut.k_y, strut.c_y, strut.m_y
    c0, k0, J = p.c_psi + e**2 * cy, p.k_psi + e**2 * ky, p.I_z + e**2 * my
    # H(V) = h2 V^2 + h1 V + h0
    h2, h1, h0 = e * my * e * cy, c0 * e * cy + e * my * k0 - J * e * ky, c0 * k0
    r = np.roots([h2, h1, h0]) if h2 != 0 else np.array([-h0 / h1]) if h1 != 0 else np.array([])
    r = np.real(r[np.abs(np.imag(r)) < 1e-12 * (1 + np.abs(r))])
    return np.sort(r[r > 0])
