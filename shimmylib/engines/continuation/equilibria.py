"""Equilibria of ``dx/dt = f(x, par)``: one-parameter branches, fold and Hopf curves in two parameters.

:class:`EquilibriumProblem` -- unknowns ``u = (x, par[free])`` (``free`` a parameter's name); each
point's record is its spectrum (:class:`~.records.EquilibriumRecord`); test
functions ``LP`` (the parameter component of the unit tangent) and ``Hopf``
(``prod_{i<j} (lambda_i + lambda_j)``, which vanishes where a complex pair crosses the imaginary axis
and at neutral saddles, which :meth:`~EquilibriumProblem.classify` discards); the branch point test
``BP`` comes from :mod:`.events`. A located Hopf point carries its first Lyapunov coefficient
(:attr:`.events.SpecialPoint.normal_form`) where the field has third derivatives.

:class:`FoldCurve` -- the standard augmented system of a fold (saddle-node) of equilibria in two free
parameters ``(a, b)``,

.. math::

    f(x, p) = 0, \\qquad f_x(x, p)\\, v = 0, \\qquad \\langle c, v \\rangle = 1,

unknowns ``z = (x, v, p_a, p_b)``. Test functions: ``BT`` (``<w, v>``, with ``w`` the left null vector
of ``f_x``: zero where the zero eigenvalue becomes double, a Bogdanov-Takens point) and ``CUSP``
(``<w, f_xx(v, v)>``, the quadratic normal-form coefficient: zero at a cusp).

:class:`HopfCurve` -- Hopf points (and, through a Bogdanov-Takens point, neutral saddles) as the
solutions of

.. math::

    f(x, p) = 0, \\qquad (f_x^2 + \\kappa I)\\, v = 0, \\qquad \\langle c_1, v \\rangle = 1, \\quad
    \\langle c_2, v \\rangle = 0,

unknowns ``z = (x, v, kappa, p_a, p_b)``: at a Hopf point ``kappa = omega^2 > 0`` and ``v`` lies in
the real two-dimensional eigenspace of ``+- i omega``. The system stays regular through ``kappa = 0``
(a Bogdanov-Takens point, test function ``BT``); the curve ends there with
:attr:`~.arclength.StopReason.BOGDANOV_TAKENS` unless ``through_bt`` is set. Generalised Hopf
(``GH``, ``l1 = 0``, when the field has third derivatives), zero-Hopf (``ZH``) and double Hopf
(``HH``) points are detected and located with the test functions of :mod:`.hopf_curve_events`; at a
double Hopf point :meth:`HopfCurve.start` with ``omega=`` the second frequency switches onto the
other Hopf curve.

Parameters are chosen by name (``free="mu"``, ``free=("a", "b")``) and read back by name: a
branch's or a special point's ``[name]`` (``branch["b"]``, ``point["a"]``, through the problem's
:attr:`coordinates`); ``parameter`` names the one the bounds of :class:`.arclength.Settings` apply to.

All Jacobians are exact: they use the field's second derivatives ``hess`` and ``jac_dpar``. Branch
points of the curves themselves are not reported.

References
----------
W. Govaerts, *Numerical Methods for Bifurcations of Dynamical Equilibria*, SIAM (2000), ch. 4 and 6;
Yu. A. Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., Springer (2004), ch. 10.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from ..normal_form import LyapunovData
from . import hopf_curve_events
from .arclength import StopReason
from .events import PointKind, hopf_test
from .field import Field, parameter_position, second_derivatives
from .records import EquilibriumRecord, FoldRecord, HopfCurveRecord

__all__ = ["EquilibriumProblem", "FoldCurve", "HopfCurve"]

Array = np.ndarray


def _full_par(par: Sequence[float], name: str = "par") -> Array:
    par = np.asarray(par, dtype=float).copy()
    if par.ndim != 1 or not np.all(np.isfinite(par)):
        raise ValueError(f"{name} must be a finite 1-D parameter vector, got {par!r}")
    return par


def _state(field: Field, x: Sequence[float]) -> Array:
    x = np.asarray(x, dtype=float)
    if x.shape != (field.n,) or not np.all(np.isfinite(x)):
        raise ValueError(f"x must be a finite state of shape ({field.n},), got {x!r}")
    return x


class EquilibriumProblem:
    """Equilibria ``f(x, par) = 0`` of a :class:`.field.Field` with one free parameter ``par[free]``.

    Parameters
    ----------
    field : Field
        The system (e.g. a :class:`~shimmylib.engines.system.System`).
    par : sequence of float
        The full parameter vector, in the order of ``field.params``; the free parameter's entry is
        its starting value.
    free : str
        Name of the continuation parameter (one of ``field.params``).
    normal_form : bool
        Give each located Hopf point its normal form (:meth:`normal_form`) where the field has
        second and third derivatives (``hess``, ``d3``); False for a large System whose symbolic
        ``d3`` would take long to generate.

    Attributes
    ----------
    parameter : str
        ``free``: the parameter the bounds of :class:`.arclength.Settings` apply to.
    coordinates : dict
        ``{free: n}``, the position of the free parameter in ``u`` (``branch[free]`` reads it).
    """

    def __init__(self, field: Field, par: Sequence[float], free: str, normal_form: bool = True):
        self.field, self.par = field, _full_par(par)
        self.with_normal_form = bool(normal_form)
        self._free = parameter_position(field, free)
        self.free = self.parameter = free
        self.n = field.n
        self.mu_index = self.n
        self.coordinates = {free: self.n}
        self.weights = np.ones(self.n + 1)

    def point(self, x: Sequence[float]) -> Array:
        """The unknown vector ``(x, par[free])`` of state ``x`` at the parameters ``par``."""
        return np.append(_state(self.field, x), self.par[self._free])

    def split(self, u: Array) -> tuple[Array, Array]:
        """``(x of shape (n,), full parameter vector)`` from an unknown vector."""
        par = self.par.copy()
        par[self._free] = u[-1]
        return u[:-1], par

    def residual(self, u):
        x, par = self.split(u)
        return self.field.f(x[:, None], par)[:, 0]

    def jacobian(self, u):
        x, par = self.split(u)
        return np.column_stack([self.field.jac(x[:, None], par)[:, :, 0],
                                self.field.dpar(x[:, None], par, self.free)[:, 0]])

    def accept(self, u, t):
        return None

    def observe(self, u, t) -> EquilibriumRecord:
        x, par = self.split(u)
        return EquilibriumRecord(np.linalg.eigvals(self.field.jac(x[:, None], par)[:, :, 0]))

    def tests(self, record, t):
        return {PointKind.LP: float(t[-1]), PointKind.HOPF: hopf_test(record.eigenvalues)}

    def classify(self, kind, u, t, record):
        if kind != PointKind.HOPF:
            return kind
        lam = record.eigenvalues
        k = int(np.argmin(np.abs(lam.real)))
        return PointKind.HOPF if abs(lam[k].imag) > 1e-8 else None

    def normal_form(self, kind, u, record) -> LyapunovData | None:
        """The first Lyapunov coefficient and the critical eigenvectors of a located Hopf point
        (:func:`.hopf_curve_events.normal_form`, the field's exact second and third derivatives);
        None for another kind, for a field without ``hess`` or ``d3``, or with ``normal_form`` off."""
        hess, d3 = getattr(self.field, "hess", None), hopf_curve_events.third_derivatives(self.field)
        if kind != PointKind.HOPF or not self.with_normal_form or not callable(hess) or d3 is None:
            return None
        x, par = self.split(u)
        xc = x[:, None]
        return hopf_curve_events.normal_form(self.field.jac(xc, par)[:, :, 0], hess(xc, par)[..., 0],
                                             d3(xc, par)[..., 0])


class _TwoParameterCurve:
    """Shared layout of the equilibrium curves: ``z = (x, extra unknowns, p_a, p_b)``."""

    n_extra: int

    def __init__(self, field: Field, par: Sequence[float], free: tuple[str, str], what: str):
        self.field, self.par = field, _full_par(par)
        if not isinstance(free, (tuple, list)) or len(free) != 2 or free[0] == free[1]:
            raise ValueError(f"free must name two distinct parameters, got {free!r}")
        free = tuple(free)
        self._free = [parameter_position(field, k) for k in free]
        self.free = free
        self.hess, self.jac_dpar = second_derivatives(field, what)
        self.n = field.n
        self.size = self.n + self.n_extra + 2
        self.mu_index = self.size - 1  # bounds of Settings apply to par[free[1]]
        self.parameter = free[1]
        self.coordinates = {free[0]: self.size - 2, free[1]: self.size - 1}
        self.weights = np.ones(self.size)

    def split(self, z: Array) -> tuple[Array, Array, Array]:
        """``(x, extra unknowns, full parameter vector)`` from an unknown vector."""
        par = self.par.copy()
        par[self._free] = z[-2:]
        return z[: self.n], z[self.n: self.n + self.n_extra], par

    def _derivatives(self, x: Array, par: Array):
        xc = x[:, None]
        J = self.field.jac(xc, par)[:, :, 0]
        H = self.hess(xc, par)[..., 0]
        fp = np.column_stack([self.field.dpar(xc, par, k)[:, 0] for k in self.free])
        Jp = [self.jac_dpar(xc, par, k)[:, :, 0] for k in self.free]
        return J, H, fp, Jp

    def accept(self, z, t) -> None:
        return None

    def classify(self, kind, z, t, record):
        """Branch points of the curve itself are not reported (only its codimension-two points)."""
        return None if kind == PointKind.BP else kind


class FoldCurve(_TwoParameterCurve):
    """Folds of equilibria in the two parameters named ``free = (a, b)``.

    Unknowns ``z = (x, v, p_a, p_b)``; :class:`.arclength.Settings` bounds apply to ``p_b``
    (:attr:`parameter` is ``b``); read both by name, ``branch[a]``, ``branch[b]``. Build the
    starting point with :meth:`start`.
    """

    def __init__(self, field: Field, par: Sequence[float], free: tuple[str, str]):
        self.n_extra = field.n
        super().__init__(field, par, free, "a fold curve")
        self.c = self.w_border = None

    def start(self, x: Sequence[float], par: Sequence[float] | None = None) -> tuple[Array, Array]:
        """``(z0, t0)`` at (or near) a fold ``x`` with parameters ``par`` (default: this curve's).

        ``v`` is the right singular vector of the smallest singular value of ``f_x``; ``t0`` points
        along ``+p_b`` (pass ``-t0`` to :func:`.arclength.continuation` for the other direction).
        """
        x = _state(self.field, x)
        if par is not None:
            self.par = _full_par(par)
        J = self.field.jac(x[:, None], self.par)[:, :, 0]
        U, _, Vt = np.linalg.svd(J)
        v, w = Vt[-1], U[:, -1]
        self.c, self.w_border = v.copy(), w.copy()
        z0 = np.concatenate([x, v, self.par[self._free]])
        t0 = np.zeros_like(z0)
        t0[-1] = 1.0
        return z0, t0

    def residual(self, z):
        x, v, par = self.split(z)
        xc = x[:, None]
        J = self.field.jac(xc, par)[:, :, 0]
        return np.concatenate([self.field.f(xc, par)[:, 0], J @ v, [self.c @ v - 1.0]])

    def jacobian(self, z):
        x, v, par = self.split(z)
        n = self.n
        J, H, fp, Jp = self._derivatives(x, par)
        A = np.zeros((2 * n + 1, self.size))
        A[:n, :n], A[:n, 2 * n:] = J, fp
        A[n:2 * n, :n] = np.einsum("abc,b->ac", H, v)
        A[n:2 * n, n:2 * n] = J
        A[n:2 * n, 2 * n:] = np.column_stack([Jk @ v for Jk in Jp])
        A[2 * n, n:2 * n] = self.c
        return A

    def _left_null(self, J: Array, v: Array) -> Array:
        """``w`` with ``w^T J = 0``, continued from the previous one (``<w_border, w> = 1``)."""
        n = self.n
        M = np.zeros((n + 1, n + 1))
        M[:n, :n], M[:n, n], M[n, :n] = J.T, v, self.w_border
        rhs = np.zeros(n + 1)
        rhs[-1] = 1.0
        w = np.linalg.solve(M, rhs)[:n]
        return w / np.linalg.norm(w)

    def accept(self, z, t) -> None:
        x, v, par = self.split(z)
        J = self.field.jac(x[:, None], par)[:, :, 0]
        self.w_border = self._left_null(J, v)
        self.c = v / (v @ v)  # keeps <c, v> = 1 at the accepted point

    def observe(self, z, t) -> FoldRecord:
        x, v, par = self.split(z)
        J = self.field.jac(x[:, None], par)[:, :, 0]
        H = self.hess(x[:, None], par)[..., 0]
        w = self._left_null(J, v)
        vn = v / np.linalg.norm(v)
        return FoldRecord(np.linalg.eigvals(J), float(w @ vn), float(w @ np.einsum("abc,b,c->a", H, vn, vn)))

    def tests(self, record, t) -> dict:
        return {PointKind.BT: record.bt, PointKind.CUSP: record.cusp}


class HopfCurve(_TwoParameterCurve):
    """Hopf points of equilibria in the two parameters named ``free = (a, b)``, continued through
    ``kappa = omega^2``.

    Unknowns ``z = (x, v, kappa, p_a, p_b)``; :class:`.arclength.Settings` bounds apply to ``p_b``
    (:attr:`parameter` is ``b``; ``branch[a]``, ``branch[b]`` read them, ``branch.observed("kappa")``
    the squared frequency).
    Build the starting point with :meth:`start`. ``through_bt``: continue past a Bogdanov-Takens point
    onto the neutral-saddle curve (``kappa < 0``) instead of ending there. Every point's record
    (:class:`~.records.HopfCurveRecord`) holds ``eigenvalues``, ``kappa``, ``omega``, ``l1`` (nan if
    the field has no ``d3``), and the remaining spectrum's ``omega_2`` and ``lambda_0``
    (:func:`.hopf_curve_events.hopf_curve_record`); the special points ``GH``, ``ZH``, ``HH`` and
    ``BT`` carry theirs.
    """

    def __init__(self, field: Field, par: Sequence[float], free: tuple[str, str], through_bt: bool = False):
        self.n_extra = field.n + 1
        super().__init__(field, par, free, "a Hopf curve")
        self.through_bt = bool(through_bt)
        self.d3 = hopf_curve_events.third_derivatives(field)
        self.c1 = self.c2 = None

    def start(self, x: Sequence[float], par: Sequence[float] | None = None, omega: float | None = None
              ) -> tuple[Array, Array]:
        """``(z0, t0)`` at (or near) a Hopf point ``x`` (parameters ``par``, default this curve's).

        ``v`` is the real part of the eigenvector of the eigenvalue pair nearest the imaginary axis
        (nearest ``i omega`` if ``omega`` is given: at a double Hopf point, ``omega_2`` of the ``HH``
        point starts the other Hopf curve), ``kappa`` its ``(Im lambda)^2``; ``t0`` points along
        ``+p_b``.
        """
        x = _state(self.field, x)
        if par is not None:
            self.par = _full_par(par)
        if omega is not None and not (np.isfinite(omega) and omega > 0):
            raise ValueError(f"omega must be a positive frequency, got {omega!r}")
        J = self.field.jac(x[:, None], self.par)[:, :, 0]
        lam, vec = np.linalg.eig(J)
        pair = np.flatnonzero(lam.imag > 0)
        if pair.size == 0:
            raise ValueError(f"x: no complex eigenvalue pair at this equilibrium (eigenvalues {lam})")
        score = np.abs(lam[pair].real) if omega is None else np.abs(lam[pair] - 1j * omega)
        k = int(pair[np.argmin(score)])
        q = vec[:, k] / vec[np.argmax(np.abs(vec[:, k])), k]  # largest component real
        vr, vi = q.real, q.imag
        self.c1 = vr / (vr @ vr)
        self.c2 = vi - (vi @ vr) / (vr @ vr) * vr
        self.c2 /= np.linalg.norm(self.c2)
        z0 = np.concatenate([x, vr, [lam[k].imag ** 2], self.par[self._free]])
        t0 = np.zeros_like(z0)
        t0[-1] = 1.0
        return z0, t0

    def split_kappa(self, z: Array) -> tuple[Array, Array, float, Array]:
        """``(x, v, kappa, full parameter vector)``."""
        x, extra, par = self.split(z)
        return x, extra[:-1], float(extra[-1]), par

    def residual(self, z):
        x, v, kappa, par = self.split_kappa(z)
        xc = x[:, None]
        J = self.field.jac(xc, par)[:, :, 0]
        return np.concatenate([self.field.f(xc, par)[:, 0], J @ (J @ v) + kappa * v,
                               [self.c1 @ v - 1.0, self.c2 @ v]])

    def jacobian(self, z):
        x, v, kappa, par = self.split_kappa(z)
        n = self.n
        J, H, fp, Jp = self._derivatives(x, par)
        Jv = J @ v
        A = np.zeros((2 * n + 2, self.size))
        A[:n, :n], A[:n, 2 * n + 1:] = J, fp
        # d/dx_c of J J v = H[:, :, c] (J v) + J H[:, :, c] v
        A[n:2 * n, :n] = np.einsum("abc,b->ac", H, Jv) + J @ np.einsum("bdc,d->bc", H, v)
        A[n:2 * n, n:2 * n] = J @ J + kappa * np.eye(n)
        A[n:2 * n, 2 * n] = v
        A[n:2 * n, 2 * n + 1:] = np.column_stack([Jk @ Jv + J @ (Jk @ v) for Jk in Jp])
        A[2 * n, n:2 * n], A[2 * n + 1, n:2 * n] = self.c1, self.c2
        return A

    def accept(self, z, t) -> None:
        v = self.split_kappa(z)[1]
        self.c1 = v / (v @ v)  # keeps <c1, v> = 1; <c2, v> = 0 holds with c2 unchanged

    def observe(self, z, t) -> HopfCurveRecord:
        x, v, kappa, par = self.split_kappa(z)
        xc = x[:, None]
        return hopf_curve_events.hopf_curve_record(
            self.field.jac(xc, par)[:, :, 0], kappa, self.hess(xc, par)[..., 0],
            None if self.d3 is None else self.d3(xc, par)[..., 0])

    def tests(self, record, t) -> dict:
        return hopf_curve_events.hopf_curve_tests(record)

    def classify(self, kind, z, t, record):
        """Branch points of the curve are not reported; GH, ZH and HH zeros are checked
        (:func:`.hopf_curve_events.classify`)."""
        return None if kind == PointKind.BP else hopf_curve_events.classify(kind, record)

    def stop(self, z, record):
        if record.kappa <= 0 and not self.through_bt:
            return StopReason.BOGDANOV_TAKENS, "kappa = omega^2 reached zero: a Bogdanov-Takens point"
        return None
