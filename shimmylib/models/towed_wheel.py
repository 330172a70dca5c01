"""Equations of motion (Eq. 1) as a first-order vector field, with exact derivatives.

State vector ``x`` (first axis), in this order:

* wheel alone (3 states): ``(psi, psi_dot, alpha)``, yaw angle (rad), yaw rate (rad/s) and tyre
  deformation angle alpha' (rad);
* wheel with NLTVA (5 states): ``(psi, psi_dot, alpha, phi, phi_dot)``, plus the absorber's angle and
  rate.

With ``d = psi - phi`` and the absorber torque ``T_a = c_a d_dot + k_a d + k_nl d**3`` the equations are

.. math::

    I_t \\ddot\\psi = M_z(\\alpha') - e F_y(\\alpha') - c_\\psi \\dot\\psi - k_\\psi \\psi - T_a,

    \\sigma(\\alpha') \\dot\\alpha' = V \\sin\\psi - V \\cos(\\psi) \\alpha' + (e - a)\\dot\\psi
        + \\sigma(\\alpha') \\alpha'^2 \\dot\\psi,

    I_a \\ddot\\varphi = T_a.

The field is written once, symbolically (:func:`symbolic_field`), from the same tyre functions that
the numeric code uses; :func:`system` makes it a :class:`~shimmylib.engines.system.System`, whose
generated code gives the field, its Jacobian, its derivatives with respect to any parameter and its
second and third state derivatives (cached on disk by the model's expressions, and found through
this package's source so that a process with nothing changed builds no expression and imports no
SymPy).
Every numeric function broadcasts: ``x`` has shape ``(n, ...)`` and ``V`` any shape that broadcasts
against ``x[0]``; outputs carry the broadcast shape as trailing axes.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np
from numpy.typing import ArrayLike

from ..engines.system import System, from_source
from . import SOURCES, tyre
from .parameters import ABSORBER_NAMES, WHEEL_NAMES, Params, check_params, check_velocities

if TYPE_CHECKING:
    import sympy as sp

__all__ = ["SymbolicModel", "symbolic_model", "parameter_values", "vector_field", "jacobian", "dfdparam",
           "second_derivative", "third_derivative", "numba_field", "system", "STATE_NAMES"]

STATE_NAMES: tuple[str, ...] = ("psi", "psi_dot", "alpha", "phi", "phi_dot")


@dataclass(frozen=True)
class SymbolicModel:
    """The symbolic vector field for ``n`` = 3 or 5 states.

    Attributes
    ----------
    x : tuple of sympy.Symbol
        The state symbols, named as in :data:`STATE_NAMES`.
    V : sympy.Symbol
        Towing velocity.
    params : tuple of sympy.Symbol
        Parameter symbols, named after the :class:`Params` / :class:`Absorber` fields.
    f : sympy.Matrix
        The vector field, shape ``(n, 1)``.
    """

    x: tuple
    V: sp.Symbol
    params: tuple
    f: sp.Matrix

    @property
    def n(self) -> int:
        return len(self.x)

    @property
    def param_names(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.params)

    @functools.cached_property
    def jacobian(self) -> sp.Matrix:
        return self.f.jacobian(self.x)


def symbolic_field(with_absorber: bool) -> SymbolicModel:
    """Build Eq. (1) symbolically; ``with_absorber=False`` gives the 3-state wheel of Eq. (4)."""
    import sympy as sp

    names = STATE_NAMES if with_absorber else STATE_NAMES[:3]
    x = sp.symbols(names, real=True)
    V = sp.Symbol("V", positive=True)
    pnames = WHEEL_NAMES + (ABSORBER_NAMES if with_absorber else ())
    params = sp.symbols(pnames, real=True)
    q = dict(zip(pnames, params))
    psi, psi_dot, alpha = x[:3]

    F_y = tyre.lateral_force(alpha, q, xp=tyre.SYMBOLIC)
    M_z = tyre.aligning_moment(alpha, q, xp=tyre.SYMBOLIC)
    sigma = tyre.relaxation_length(alpha, q, xp=tyre.SYMBOLIC)
    I_t = q["I_z"] + q["e"] ** 2 * q["m"]

    torque = 0
    rows = [psi_dot, None,
            (V * sp.sin(psi) - V * sp.cos(psi) * alpha + (q["e"] - q["a"]) * psi_dot) / sigma
            + alpha**2 * psi_dot]
    if with_absorber:
        phi, phi_dot = x[3:]
        d = psi - phi
        torque = q["c_a"] * (psi_dot - phi_dot) + q["k_a"] * d + q["k_nl"] * d**3
        rows += [phi_dot, torque / q["I_a"]]
    rows[1] = (M_z - q["e"] * F_y - q["c_psi"] * psi_dot - q["k_psi"] * psi - torque) / I_t
    return SymbolicModel(x=tuple(x), V=V, params=tuple(params), f=sp.Matrix(rows))


def _check_n(n: int) -> None:
    """:class:`ValueError` naming ``n`` unless it is 3 (the wheel alone) or 5 (with the absorber)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise TypeError(f"n must be the integer 3 or 5 (states of the model), got {n!r}")
    if n not in (3, 5):
        raise ValueError(f"n must be 3 or 5 (states of the model), got {n!r}")


@functools.cache
def symbolic_model(n: int) -> SymbolicModel:
    """The cached symbolic model with ``n`` = 3 or 5 states."""
    _check_n(n)
    return symbolic_field(with_absorber=(n == 5))


@functools.cache
def system(n: int) -> System:
    """The towed wheel as a :class:`~shimmylib.engines.system.System` with ``par = (V, *parameters)``.

    Parameters are in the order of ``symbolic_model(n).params`` (the :class:`Params` fields, then the
    :class:`Absorber` fields for ``n = 5``); every engine takes this object unchanged. The symbolic
    model is built only when an expression is needed (not when the generated code is on disk).
    """
    _check_n(n)
    return from_source(STATE_NAMES[:n], ("V",) + WHEEL_NAMES + (ABSORBER_NAMES if n == 5 else ()),
                       functools.partial(_system_equations, n), sources=SOURCES, label=f"towed_wheel.system({n})",
                       name=f"towed wheel ({n} states)")


def _system_equations(n: int) -> tuple:
    """States, parameters ``(V, *params)`` and field of :func:`system` ``(n)``, symbolically."""
    model = symbolic_model(n)
    return model.x, (model.V, *model.params), list(model.f)


def parameter_values(p: Params, grid: Mapping[str, ArrayLike] | None = None) -> dict[str, Any]:
    """The numeric parameters of ``p`` by name, some replaced by arrays from ``grid``.

    ``grid`` maps parameter names (``"e"``, ``"k_a"``, ...) to arrays that broadcast against each
    other and against the state; it is how charts and maps evaluate the model on parameter grids
    in one vectorised call.
    """
    values: dict[str, Any] = check_params(p).values()
    for name, value in (grid or {}).items():
        if name not in values:
            raise ValueError(f"unknown parameter {name!r} for a {p.n_states}-state model")
        arr = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"grid values of {name!r} must be finite")
        values[name] = arr
    return values


def _args(x: ArrayLike, V: ArrayLike, p: Params, grid: Mapping[str, ArrayLike] | None) -> tuple:
    check_params(p)
    x = np.asarray(x, dtype=float)
    if x.shape[0] != p.n_states:
        raise ValueError(f"state has {x.shape[0]} components, the model has {p.n_states}")
    V = check_velocities(V)
    return system(p.n_states), x, [V, *parameter_values(p, grid).values()]


def vector_field(x: ArrayLike, V: ArrayLike, p: Params,
                 grid: Mapping[str, ArrayLike] | None = None) -> np.ndarray:
    """Right-hand side ``dx/dt`` of Eq. (1); ``x`` shape ``(n, ...)`` -> shape ``(n, ...)``."""
    s, x, par = _args(x, V, p, grid)
    return s.f(x, par)


def jacobian(x: ArrayLike, V: ArrayLike, p: Params,
             grid: Mapping[str, ArrayLike] | None = None) -> np.ndarray:
    """Exact Jacobian ``df_i/dx_j``; shape ``(n, n, ...)``."""
    s, x, par = _args(x, V, p, grid)
    return s.jac(x, par)


def dfdparam(x: ArrayLike, V: ArrayLike, p: Params, name: str = "V",
             grid: Mapping[str, ArrayLike] | None = None) -> np.ndarray:
    """Exact derivative of the field with respect to ``V`` or a parameter ``name``; shape ``(n, ...)``."""
    if name != "V" and name not in p.values():
        raise ValueError(f"unknown parameter {name!r} for a {p.n_states}-state model")
    s, x, par = _args(x, V, p, grid)
    return s.dpar(x, par, name)


def second_derivative(x: ArrayLike, V: ArrayLike, p: Params,
                      grid: Mapping[str, ArrayLike] | None = None) -> np.ndarray:
    """Exact second derivatives ``d2 f_i / dx_j dx_k``; shape ``(n, n, n, ...)``."""
    s, x, par = _args(x, V, p, grid)
    return s.hess(x, par)


def third_derivative(x: ArrayLike, V: ArrayLike, p: Params,
                     grid: Mapping[str, ArrayLike] | None = None) -> np.ndarray:
    """Exact third derivatives ``d3 f_i / dx_j dx_k dx_l``; shape ``(n, n, n, n, ...)``."""
    s, x, par = _args(x, V, p, grid)
    return s.d3(x, par)


@functools.cache
def numba_field(n: int = 5) -> Callable:
    """The vector field of :func:`symbolic_model` ``(n)`` as a Numba field ``rhs(x, q, out)``.

    Parameter vector ``q = (V, *parameters)`` in the order of ``symbolic_model(n).params``
    (built by :func:`shimmylib.models.wheels.paper_model`'s ``par``).
    """
    return system(n).numba_rhs
