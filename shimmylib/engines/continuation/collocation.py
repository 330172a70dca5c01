"""Periodic orbits by orthogonal collocation, with a sparse exact Jacobian and mesh adaptation.

A periodic orbit of ``dx/dt = f(x, par)`` with period ``T`` is sought as ``x(tau)``, ``tau = t / T``
in ``[0, 1]``, so that ``x' = T f(x, par)``. The unit interval is split into ``ntst`` mesh intervals;
on each one ``x`` is the polynomial of degree ``ncol`` through ``ncol + 1`` equally spaced nodes (the
last node of an interval is the first of the next). The unknown vector is

    u = [X (the (ntst * ncol + 1) node values, node-major, each of length n), T, free parameters].

The equations are (with ``m = ncol`` Gauss-Legendre points per interval)

* collocation: ``x'(tau_c) - T f(x(tau_c), par) = 0`` at every Gauss point (``n * ntst * m`` rows);
* periodicity: ``x(0) - x(1) = 0`` (``n`` rows); for a *rotation*, an orbit periodic modulo ``2 pi``
  in angle states (a pendulum's whirling motion), ``x(1) - x(0) = rho`` with ``rho_i = 2 pi k_i`` for
  those states (``rotations``), 0 for the others;
* integral phase condition: ``int_0^1 <x(tau) - x_ref(tau), x_ref'(tau)> dtau = 0`` (one row), which
  fixes the time shift against a reference orbit (the previous point of a branch); without rotations
  ``int <x_ref, x_ref'> = 0`` and the condition reads ``int <x, x_ref'> = 0``.

The rotation only shifts the periodicity rows' right-hand side: the Jacobian, the linearised
equations and hence the Floquet multipliers (:mod:`.floquet`) are those of the periodic problem.

With one free parameter this is one equation short of square, which pseudo-arclength continuation
supplies. The Jacobian blocks come from the field's exact Jacobian evaluated at all collocation points
in one broadcast call. Linear solves with the Jacobian (bordered by the rows and columns a continuation
problem adds) go through :class:`CondensedLU`: the unknowns inside each mesh interval are eliminated
locally, leaving a system in the mesh-point values and the scalar unknowns that is solved by a
structured (almost block diagonal) elimination, in compiled code (:mod:`.condensation`); the same
local maps give the monodromy matrix (:mod:`.floquet`). The error at the mesh points decreases like
``h ** (2 m)`` (superconvergence) and elsewhere like ``h ** (m + 1)``.

References
----------
E. Doedel, H. B. Keller, J.-P. Kernevez, "Numerical analysis and control of bifurcation problems (II)",
Int. J. Bifurcation and Chaos 1 (1991) 745-772 (collocation, phase condition, mesh adaptation).
"""

from __future__ import annotations

import functools
import math
import numbers
from collections.abc import Mapping, Sequence

import numpy as np
import scipy.sparse as sps

from .condensation import CondensedLU
from .field import Field, VectorField, parameter_position, state_position
from .memo import LastPoint

__all__ = ["VectorField", "Collocation", "CondensedLU", "lagrange_matrices"]

Array = np.ndarray


@functools.cache
def lagrange_matrices(ncol: int) -> tuple[Array, Array, Array, Array]:
    """Gauss points and Lagrange matrices of the degree-``ncol`` basis on ``[0, 1]``.

    Returns ``(g, w, L, D)``: the ``ncol`` Gauss-Legendre points ``g`` and weights ``w`` on
    ``[0, 1]``, and ``L[c, j] = l_j(g_c)``, ``D[c, j] = l_j'(g_c)`` for the Lagrange polynomials
    ``l_j`` of the equally spaced nodes ``j / ncol``, ``j = 0..ncol``.
    """
    if ncol < 1:
        raise ValueError(f"ncol must be at least 1, got {ncol}")
    x, w = np.polynomial.legendre.leggauss(ncol)
    g, w = (x + 1) / 2, w / 2
    return g, w, _basis(ncol, g, 0), _basis(ncol, g, 1)


@functools.cache
def _monomial_coefficients(ncol: int) -> Array:
    """``C`` with ``l_j(s) = sum_k C[k, j] s^k`` for the equally spaced nodes ``j / ncol``."""
    z = np.arange(ncol + 1) / ncol
    return np.linalg.inv(np.vander(z, ncol + 1, increasing=True))


def _basis(ncol: int, s: Array, derivative: int) -> Array:
    """``l_j^{(derivative)}(s)`` for the equally spaced nodes; shape ``(len(s), ncol + 1)``."""
    C = _monomial_coefficients(ncol)
    powers = np.arange(ncol + 1)
    coef = np.ones(ncol + 1)
    for _ in range(derivative):
        coef = coef * np.maximum(powers - _, 0)
    expo = np.maximum(powers - derivative, 0)
    S = coef * np.asarray(s, dtype=float)[:, None] ** expo
    return S @ C


def _derivative_zeros(coef: Array) -> Array:
    """The real zeros of the derivatives of the polynomials ``sum_j coef[i, j] s^j``, ``NaN`` where a
    zero is complex (or missing: an exactly vanishing leading coefficient lowers the degree); shape
    ``(k, degree - 1)`` for ``coef`` of shape ``(k, degree + 1)``.

    The eigenvalues of the derivatives' companion matrices, in one call for all polynomials of full
    degree (what :func:`numpy.roots` computes for one, without its per-call cost); a zero with an
    imaginary part above 1e-12 counts as complex.
    """
    k, m = coef.shape[0], coef.shape[1] - 1
    zeros = np.full((k, max(m - 1, 0)), np.nan)
    if m < 2:
        return zeros
    d = coef[:, 1:] * np.arange(1, m + 1)  # the derivatives' coefficients, (k, m)
    full = d[:, -1] != 0
    companion = np.zeros((int(full.sum()), m - 1, m - 1))
    companion[:, 1:, :-1] = np.eye(m - 2)
    companion[:, 0] = -d[full, -2::-1] / d[full, -1:]
    z = np.linalg.eigvals(companion)
    zeros[full] = np.where(np.abs(z.imag) < 1e-12, z.real, np.nan)
    for i in np.flatnonzero(~full):  # a lower degree
        zeros[i, : m - 2] = _derivative_zeros(coef[i: i + 1, :-1])[0]
    return zeros


def _periodic_spline(tau: Array, y: Array, t: Array) -> Array:
    """The periodic cubic spline through the samples ``y`` (``(n, K + 1)``, ``y[:, K] = y[:, 0]``) at
    the increasing knots ``tau`` (``(K + 1,)``), evaluated at ``t`` (any reals: the period is
    ``tau[K] - tau[0]``); shape ``(n, len(t))``.

    The spline with continuous first and second derivatives, also across the period (SciPy's
    ``CubicSpline(..., bc_type="periodic")``, without importing ``scipy.interpolate``, which costs a
    fresh process 0.4 s): its second derivatives ``m`` at the knots solve the cyclic tridiagonal
    system ``h_{i-1} m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_i m_{i+1} = 6 (d_i - d_{i-1})``, ``h`` the
    knot spacings and ``d`` the slopes of the chords.
    """
    tau, y, t = np.asarray(tau, dtype=float), np.asarray(y, dtype=float), np.asarray(t, dtype=float)
    K = tau.size - 1
    if K < 2 or y.shape[-1] != K + 1 or np.any(np.diff(tau) <= 0):
        raise ValueError(f"tau must increase, with at least 3 knots and one per sample, got {tau.size} knots "
                         f"for samples of shape {y.shape}")
    h = np.diff(tau)
    d = np.diff(y, axis=-1) / h  # (n, K)
    A = np.zeros((K, K))
    i = np.arange(K)
    A[i, i] = 2.0 * (np.roll(h, 1) + h)
    A[i, (i + 1) % K] += h
    A[i, (i - 1) % K] += np.roll(h, 1)
    m = np.linalg.solve(A, 6.0 * (d - np.roll(d, 1, axis=-1)).T).T  # (n, K)
    m = np.concatenate([m, m[:, :1]], axis=-1)
    t = tau[0] + np.mod(t - tau[0], tau[K] - tau[0])
    k = np.clip(np.searchsorted(tau, t, side="right") - 1, 0, K - 1)
    s, hk = t - tau[k], h[k]
    slope = d[:, k] - hk * (2.0 * m[:, k] + m[:, k + 1]) / 6.0
    return y[:, k] + s * (slope + s * (m[:, k] / 2.0 + s * (m[:, k + 1] - m[:, k]) / (6.0 * hk)))


def _rotation_vector(field: Field, rotations: Mapping[str, float] | None) -> Array:
    """``x(1) - x(0)`` per state, shape ``(n,)``, from ``{state name: rho}``."""
    rho = np.zeros(field.n)
    if rotations is None:
        return rho
    if not isinstance(rotations, Mapping):
        raise TypeError(f"rotations must be a mapping {{state name: 2 pi k}}, got {rotations!r}")
    for state, value in rotations.items():
        k = state_position(field, state, "rotations")
        if not (isinstance(value, numbers.Real) and not isinstance(value, bool) and np.isfinite(value)
                and value != 0):
            raise ValueError(f"rotations: the increase of state {state!r} must be finite and nonzero, got {value!r}")
        rho[k] = float(value)
    return rho


class Collocation:
    """The collocation system of a periodic orbit on a given mesh.

    Parameters
    ----------
    field : Field
        The vector field (a :class:`~shimmylib.engines.system.System`, or any :class:`.field.Field`).
    par : sequence of float
        Values of every parameter of ``field`` (in the order of ``field.params``); the ones named in
        ``free`` are unknowns and their values here are only defaults.
    free : sequence of str
        Names of the free parameters (1 for a branch, 2 for a codimension-two curve), in the order
        they take in ``u``; :attr:`coordinates` gives their positions there.
    ntst, ncol : int
        Number of mesh intervals and collocation points per interval (degree of the polynomials).
    mesh : array, optional
        Mesh points ``0 = tau_0 < ... < tau_ntst = 1``; uniform by default.
    rotations : mapping, optional
        ``{state name: rho}``: the orbit is a rotation in these states, ``x_state(1) - x_state(0) = rho``
        (e.g. ``{"phi": 2 * np.pi}`` for one turn of an angle per period).
    """

    def __init__(self, field: Field, par: Sequence[float], free: Sequence[str], ntst: int,
                 ncol: int = 4, mesh: Array | None = None, rotations: Mapping[str, float] | None = None):
        if ntst < 2:
            raise ValueError(f"ntst must be at least 2, got {ntst}")
        self.field = field
        self.par = np.asarray(par, dtype=float).copy()
        if isinstance(free, str) or not isinstance(free, Sequence) or len(set(free)) != len(free):
            raise ValueError(f"free must be a sequence of distinct parameter names, got {free!r}")
        self.free = tuple(free)
        #: the positions of the free parameters in ``par``, in the order of ``free`` (resolved once, to
        #: read and write ``par``; the field is asked for derivatives by name)
        self.free_positions = [parameter_position(field, k) for k in self.free]
        self.n, self.ntst, self.ncol = field.n, int(ntst), int(ncol)
        self.rotation = _rotation_vector(field, rotations)  # x(1) - x(0), (n,)
        self._phase_offset = 0.0  # int <x_ref, x_ref'>, nonzero only for a rotation
        self.gauss, self.gw, self.L, self.D = lagrange_matrices(self.ncol)
        self._LD = np.vstack([self.L, self.D])  # values and derivatives at the Gauss points
        #: the nodes of every interval, (ntst, ncol + 1), and node by interval, (ncol + 1, ntst)
        self._node_index = np.arange(self.ntst)[:, None] * self.ncol + np.arange(self.ncol + 1)
        self._nodes_by_position = np.ascontiguousarray(self._node_index.T)
        self._border_rows: dict[tuple[int, int], Array] = {}  # see _periodicity_rows
        self.set_mesh(np.linspace(0.0, 1.0, ntst + 1) if mesh is None else mesh)
        self.reference: Array | None = None  # x_ref' at the collocation points, (ntst, ncol, n)

    # ------------------------------------------------------------------ layout
    @property
    def n_nodes(self) -> int:
        return self.ntst * self.ncol + 1

    @property
    def n_unknowns(self) -> int:
        return self.n * self.n_nodes + 1 + len(self.free)

    @property
    def period_index(self) -> int:
        return self.n * self.n_nodes

    @property
    def coordinates(self) -> dict[str, int]:
        """``{name: position in u}`` of the free parameters (``u[coordinates["mu"]]`` is ``mu``)."""
        return {name: self.period_index + 1 + k for k, name in enumerate(self.free)}

    def set_mesh(self, mesh: Array) -> None:
        mesh = np.asarray(mesh, dtype=float)
        if mesh.shape != (self.ntst + 1,) or mesh[0] != 0.0 or mesh[-1] != 1.0 or np.any(np.diff(mesh) <= 0):
            raise ValueError("mesh must be increasing from 0 to 1 with ntst + 1 points")
        self.mesh = mesh
        self.h = np.diff(mesh)
        self.times = (mesh[:-1, None] + self.h[:, None] * np.arange(self.ncol) / self.ncol).ravel()
        self.times = np.append(self.times, 1.0)  # node times, (n_nodes,)
        self.weights = np.concatenate([np.full(self.n * self.n_nodes, 1.0 / self.n_nodes),
                                       np.ones(1 + len(self.free))])
        self._Dh = np.ascontiguousarray(self.D[None] / self.h[:, None, None])  # (ntst, ncol, ncol + 1)
        #: at the last (u, par): the factors, the field at the Gauss points, the linearisation, the
        #: orbit at the Gauss points and its dense samples
        self._factors, self._f, self._linearisation = LastPoint(), LastPoint(), LastPoint()
        self._gauss, self._dense, self._jac = LastPoint(), LastPoint(), LastPoint()
        self._last_phase_row: tuple[Array, Array, Array] | None = None  # (reference, mesh, row)

    def split(self, u: Array) -> tuple[Array, float, Array]:
        """``(X of shape (n_nodes, n), T, full parameter vector)`` from an unknown vector."""
        X = u[: self.period_index].reshape(self.n_nodes, self.n)
        par = self.par.copy()
        par[self.free_positions] = u[self.period_index + 1:]
        return X, float(u[self.period_index]), par

    def join(self, X: Array, T: float, par: Array) -> Array:
        par = np.asarray(par, dtype=float)
        return np.concatenate([np.asarray(X, dtype=float).ravel(), [T], par[self.free_positions]])

    def _interval_nodes(self, X: Array) -> Array:
        """Node values grouped by interval: ``(ntst, ncol + 1, n)``."""
        return X[self._node_index]

    def _on_intervals(self, M: Array, X: Array) -> Array:
        """``M`` (shape ``(k, ncol + 1)``) applied to the nodes of every interval, as one matrix
        product over all intervals: ``(ntst, k, n)`` (a transposed view)."""
        Y = M @ X[self._nodes_by_position].reshape(self.ncol + 1, -1)
        return Y.reshape(M.shape[0], self.ntst, self.n).transpose(1, 0, 2)

    def at_gauss(self, X: Array) -> tuple[Array, Array]:
        """Values and tau-derivatives at the collocation points, each ``(ntst, ncol, n)``."""
        Y = self._on_intervals(self._LD, X)
        return Y[:, : self.ncol], Y[:, self.ncol:] / self.h[:, None, None]

    def gauss_values(self, u: Array) -> tuple[Array, Array]:
        """:meth:`at_gauss` of the orbit in ``u``, kept for the last ``u`` (the residual, the Jacobian
        and the observation of a point share it); the arrays are shared, not to be changed."""
        kept = self._gauss.at(u, self.par)
        return kept if kept is not None else self._gauss.keep(u, self.par, self.at_gauss(self.split(u)[0]))

    # ------------------------------------------------------------------ equations
    @property
    def rotations(self) -> dict[str, float]:
        """``{state name: x(1) - x(0)}`` of the rotating states (empty for a periodic orbit)."""
        return {self.field.states[i]: float(self.rotation[i]) for i in np.flatnonzero(self.rotation)}

    def set_reference(self, u: Array) -> None:
        """Use the orbit in ``u`` as phase reference (its tau-derivative at the Gauss points)."""
        xc, self.reference = self.gauss_values(u)
        if np.any(self.rotation):
            self._phase_offset = float(np.sum((self.h[:, None] * self.gw)[:, :, None] * xc * self.reference))

    def set_reference_derivative(self, dX: Array) -> None:
        """Phase reference given directly as a profile whose derivative is used (e.g. a tangent)."""
        self.reference = self.at_gauss(np.asarray(dX).reshape(self.n_nodes, self.n))[1]
        self._phase_offset = 0.0

    def residual(self, u: Array) -> Array:
        """The ``n_unknowns - len(free)`` equations: collocation, periodicity, phase."""
        X, T, par = self.split(u)
        xc, dxc = self.gauss_values(u)
        fc = self._f_at(u, xc, par)
        phase = np.sum((self.h[:, None] * self.gw)[:, :, None] * xc * self._ref()) - self._phase_offset
        return np.concatenate([(dxc - T * fc).ravel(), X[0] - X[-1] + self.rotation, [phase]])

    def _f_at(self, u: Array, xc: Array, par: Array) -> Array:
        """The field at the collocation points ``xc`` (``(ntst, ncol, n)``) of ``u``, kept for the
        last ``u``: a Newton step evaluates the residual and the Jacobian blocks at the same point. A
        field with ``f_jac`` (a :class:`~shimmylib.engines.system.System`) gives its Jacobian there
        in the same call, kept for :meth:`linearisation`."""
        fc = self._f.at(u, self.par)
        if fc is None:
            flat = xc.reshape(-1, self.n).T
            f_jac = getattr(self.field, "f_jac", None)
            if callable(f_jac):
                f, J = f_jac(flat, par)
                self._jac.keep(u, self.par, self._by_point(J))
            else:
                f = self.field.f(flat, par)
            fc = self._f.keep(u, self.par, f.T.reshape(xc.shape))
        return fc

    def _by_point(self, J: Array) -> Array:
        """A Jacobian at the collocation points, ``(n, n, ntst * ncol)``, as ``(ntst, ncol, n, n)``."""
        return np.moveaxis(J, -1, 0).reshape(self.ntst, self.ncol, self.n, self.n)

    def _ref(self) -> Array:
        if self.reference is None:
            raise ValueError("no phase reference: call set_reference first")
        return self.reference

    def linearisation(self, u: Array, n_par: int) -> tuple[Array, float, Array, Array]:
        """One batched evaluation of the field's derivatives at the collocation points of ``u``.

        Kept for the last ``u`` (and parameters), so that the blocks, the Newton matrix and the
        fold curve's gradient at one point share it. Returns the Jacobian ``J`` (ntst, ncol, n, n),
        the period ``T``, the period column ``-f`` (ntst, ncol, n) and the columns of the first
        ``n_par`` free parameters ``-T df/dpar`` (n_par, ntst, ncol, n) of the collocation rows.

        Raises
        ------
        ValueError
            If ``n_par`` is not an integer from 0 to ``len(free)``.
        """
        if not (isinstance(n_par, (int, np.integer)) and 0 <= n_par <= len(self.free)):
            raise ValueError(f"n_par must be an integer from 0 to {len(self.free)} (the free parameters), "
                             f"got {n_par!r}")
        last = self._linearisation.at(u, self.par)
        if last is not None and last[3].shape[0] >= n_par:
            J, T, dT, dp = last
            return J, T, dT, dp[:n_par]
        _, T, par = self.split(u)
        xc = self.gauss_values(u)[0]
        flat = xc.reshape(-1, self.n).T
        if last is None:
            dT, dp = -self._f_at(u, xc, par), np.zeros((0,) + xc.shape)
            J = self._jac.at(u, self.par)
            if J is None:
                J = self._by_point(self.field.jac(flat, par))
        else:  # the same point, more parameter columns
            J, _, dT, dp = last
        dp = np.concatenate([dp] + [-T * self.field.dpar(flat, par, k).T.reshape((1,) + xc.shape)
                                    for k in self.free[dp.shape[0]:n_par]])
        return self._linearisation.keep(u, self.par, (J, T, dT, dp))

    def blocks(self, u: Array) -> tuple[Array, Array, Array]:
        """Per-interval derivative blocks of the collocation rows.

        Returns ``A`` of shape ``(ntst, ncol, n, ncol + 1, n)`` (derivative of the residual at Gauss
        point ``c`` of interval ``i``, component ``a``, with respect to node ``j`` of the interval,
        component ``b``: ``D[c, j] / h_i delta_ab - T J_ic[a, b] L[c, j]``), the period column
        ``(ntst, ncol, n)`` and the free-parameter columns ``(len(free), ntst, ncol, n)``. (The
        factorisations assemble the same blocks in compiled code; :meth:`jacobian` uses these.)
        """
        J, T, dT, dp = self.linearisation(u, len(self.free))
        eye = np.eye(self.n)
        A = (self._Dh[:, :, None, :, None] * eye[None, None, :, None, :]
             - T * (J[:, :, :, None, :] * self.L[None, :, None, :, None]))
        return A, dT, dp

    @functools.cached_property
    def _pattern(self) -> tuple[Array, Array]:
        """Row and column indices of the collocation blocks (the sparsity pattern), cached."""
        n, m, N = self.n, self.ncol, self.ntst
        i, c, a, j, b = np.meshgrid(np.arange(N), np.arange(m), np.arange(n), np.arange(m + 1),
                                    np.arange(n), indexing="ij")
        rows = (i * m + c) * n + a
        cols = (i * m + j) * n + b
        return rows.ravel(), cols.ravel()

    def jacobian(self, u: Array) -> sps.csr_matrix:
        """Sparse Jacobian of :meth:`residual`, shape ``(n_unknowns - len(free), n_unknowns)``."""
        A, dT, dp = self.blocks(u)
        n, M = self.n, self.n_nodes
        n_col = n * self.ntst * self.ncol
        rows, cols = self._pattern
        rc = np.arange(n_col)
        r_list = [rows, rc, *(rc for _ in self.free)]
        c_list = [cols, np.full(n_col, self.period_index),
                  *(np.full(n_col, self.period_index + 1 + k) for k in range(len(self.free)))]
        d_list = [A.ravel(), dT.ravel(), *(d.ravel() for d in dp)]
        # periodicity rows
        k = np.arange(n)
        r_list += [n_col + k, n_col + k]
        c_list += [k, (M - 1) * n + k]
        d_list += [np.ones(n), -np.ones(n)]
        phase = self._phase_row()
        nz = np.flatnonzero(phase)
        r_list.append(np.full(nz.size, n_col + n))
        c_list.append(nz)
        d_list.append(phase[nz])
        shape = (n_col + n + 1, self.n_unknowns)
        return sps.csr_matrix((np.concatenate(d_list), (np.concatenate(r_list), np.concatenate(c_list))),
                              shape=shape)

    def _periodicity_rows(self, k: int, q: int) -> Array:
        """The border rows of :meth:`factor` with only their constant entries, kept per ``(k, q)``
        (not to be changed): ``x(0) - x(1)`` in the first ``n`` rows, zero in the phase row and ``k``
        more rows, over the ``n n_nodes`` node columns and ``q`` more; ``(n + 1 + k, n n_nodes + q)``."""
        B = self._border_rows.get((k, q))
        if B is None:
            n, M = self.n, self.n_nodes
            B = np.zeros((n + 1 + k, n * M + q))
            B[:n, :n] = np.eye(n)
            B[:n, n * (M - 1): n * M] = -np.eye(n)
            self._border_rows[(k, q)] = B
        return B

    def _phase_row(self) -> Array:
        """Derivative of the phase condition with respect to the node values, ``(n * n_nodes,)``:
        ``d/dX`` of ``sum_i h_i sum_c w_c <x(tau_ic), ref_ic>``; kept for the reference and mesh it
        was made for (every Newton matrix of a step shares it)."""
        ref, mesh = self._ref(), self.mesh
        last = self._last_phase_row
        if last is None or last[0] is not ref or last[1] is not mesh:
            self._last_phase_row = (ref, mesh, self._make_phase_row())
        return self._last_phase_row[2]

    def _make_phase_row(self) -> Array:
        """:meth:`_phase_row`, computed."""
        coef = self.h[:, None, None] * (self.L.T @ (self.gw[:, None] * self._ref()))  # (ntst, ncol + 1, n)
        m, n = self.ncol, self.n
        row = np.zeros((self.n_nodes, n))
        row[:-1].reshape(self.ntst, m, n)[:] = coef[:, :m]
        row[m::m] += coef[:, m]
        return row.ravel()

    def factor(self, u: Array, rows: Array | None = None, columns: Array | None = None,
               parameters: bool = True) -> "CondensedLU":
        """Factors of the Jacobian of :meth:`residual` at ``u``, bordered to a square matrix.

        The matrix has the columns of the node values and the period, then (if ``parameters``) those
        of the free parameters, then ``columns``; its rows are the residual's (collocation,
        periodicity, phase), then ``rows``.

        Parameters
        ----------
        u : array (n_unknowns,)
        rows : array (k_r, n_columns), optional
            Extra rows over every column of the matrix (e.g. the arclength condition).
        columns : array (n_unknowns - len(free), k_c), optional
            Extra columns over the residual's rows (their entries in ``rows`` are part of ``rows``).
        parameters : bool
            Whether the free parameters' columns are included.

        Raises
        ------
        ValueError
            If the bordered matrix is not square or an argument has the wrong shape.
        RuntimeError
            If the matrix is not finite or an interval's block is exactly singular (like SuperLU).
        """
        n, M, N, m = self.n, self.n_nodes, self.ntst, self.ncol
        n_rows = n * N * m + n + 1
        columns = np.zeros((n_rows, 0)) if columns is None else np.asarray(columns, dtype=float)
        if columns.ndim != 2 or columns.shape[0] != n_rows:
            raise ValueError(f"columns must have shape ({n_rows}, k), got {columns.shape}")
        n_par = len(self.free) if parameters else 0
        q = 1 + n_par + columns.shape[1]
        rows = np.zeros((0, n * M + q)) if rows is None else np.atleast_2d(np.asarray(rows, dtype=float))
        if rows.shape != (q - 1, n * M + q):
            raise ValueError(f"rows must have shape ({q - 1}, {n * M + q}) to make the matrix square, "
                             f"got {rows.shape}")
        J, T, dT, dp = self.linearisation(u, n_par)
        C = np.empty((N, m * n, q))
        C[:, :, 0] = dT.reshape(N, m * n)
        C[:, :, 1: 1 + n_par] = dp.reshape(n_par, N, m * n).transpose(1, 2, 0)
        C[:, :, 1 + n_par:] = columns[: n * N * m].reshape(N, m * n, -1)
        B = self._periodicity_rows(rows.shape[0], q).copy()
        B[n, : n * M] = self._phase_row()
        B[: n + 1, n * M + 1 + n_par:] = columns[n * N * m:]
        B[n + 1:] = rows
        last = self._factors.at(u, self.par)
        if last is not None:
            lu = last.rebordered(C, B)  # same blocks, other borders (a fold curve's two systems)
        else:
            lu = CondensedLU.from_jacobian(J, T, self._Dh, self.L, C, B)
        return self._factors.keep(u, self.par, lu)

    def floquet_factor(self, u: Array, boundary: tuple[Array, Array], columns: Array, rows: Array
                       ) -> "CondensedLU":
        """Factors of the linearised collocation operator at ``u`` acting on ``c`` copies of a
        perturbation, with the boundary rows ``P_0 v(0) + P_1 v(1)``, bordered by ``k`` columns and rows.

        The matrix acts on ``(V, y)``, ``V`` the node values of ``v = (v_1, ..., v_c)`` (each of
        ``n`` components, node-major: ``c n`` values per node) and ``y`` (``k`` scalars); its rows are
        ``v_i'(tau) - T f_x(x(tau)) v_i(tau)`` at the collocation points, then the ``c n`` boundary
        rows, then ``rows``. ``c = 1``, ``P_0 = P_1 = I``: ``v(0) + v(1) = 0``, singular exactly where the
        (collocation) monodromy matrix has the multiplier -1 (a period doubling).

        Parameters
        ----------
        u : array (n_unknowns,)
        boundary : (P_0, P_1), arrays (c n, c n)
        columns : array (c n n_nodes, k)
            The border columns over the collocation and boundary rows.
        rows : array (k, c n n_nodes + k)
            The border rows.
        """
        n, M, N, m = self.n, self.n_nodes, self.ntst, self.ncol
        P0, P1 = (np.asarray(P, dtype=float) for P in boundary)
        cn = P0.shape[0]
        if cn % n or P0.shape != (cn, cn) or P1.shape != (cn, cn):
            raise ValueError(f"boundary must be two square matrices of a multiple of {n} rows, "
                             f"got {P0.shape} and {P1.shape}")
        columns, rows = np.asarray(columns, dtype=float), np.atleast_2d(np.asarray(rows, dtype=float))
        k = columns.shape[1] if columns.ndim == 2 else -1
        if columns.shape != (cn * M, k) or rows.shape != (k, cn * M + k):
            raise ValueError(f"columns must have shape ({cn * M}, k) and rows (k, {cn * M} + k), "
                             f"got {columns.shape} and {rows.shape}")
        C = columns[: cn * N * m].reshape(N, m * cn, k)
        B = np.zeros((cn + k, cn * M + k))
        B[:cn, :cn], B[:cn, cn * (M - 1): cn * M] = P0, P1
        B[:cn, cn * M:] = columns[cn * N * m:]
        B[cn:] = rows
        last = self._factors.at(u, self.par) if cn == n else None
        if last is not None:
            return last.rebordered(C, B)  # the same collocation blocks
        J, T, _, _ = self.linearisation(u, 0)
        if cn == n:  # its blocks serve factor()
            return self._factors.keep(u, self.par, CondensedLU.from_jacobian(J, T, self._Dh, self.L, C, B))
        copies = np.zeros(J.shape[:2] + (cn, cn))
        for i in range(0, cn, n):
            copies[:, :, i:i + n, i:i + n] = J
        return CondensedLU.from_jacobian(copies, T, self._Dh, self.L, C, B)

    def condensed(self, u: Array, rtol: float = 1e-6) -> "CondensedLU":
        """The condensation at ``u``, for its local maps: the last :meth:`factor` if it was made at
        these parameters and mesh and at ``u`` to within ``rtol`` (relative to ``1 + |u|_inf``: the
        last Newton matrix of a corrector that converged to ``u``, one update below its tolerance
        away, :data:`.corrector.TOL` by default), otherwise a fresh one."""
        lu = self._factors.near(u, self.par, rtol)
        if lu is not None:
            return lu
        J, T, dT, _ = self.linearisation(u, 0)
        return CondensedLU.from_jacobian(J, T, self._Dh, self.L, dT.reshape(self.ntst, -1, 1), None)

    # ------------------------------------------------------------------ evaluation
    def evaluate(self, u: Array, tau: Array) -> Array:
        """The orbit at times ``tau`` in ``[0, 1]``; shape ``(n, len(tau))``."""
        X = self.split(u)[0]
        return self._evaluate(X, self.mesh, np.asarray(tau, dtype=float))

    def _evaluate(self, X: Array, mesh: Array, tau: Array) -> Array:
        i = np.clip(np.searchsorted(mesh, tau, side="right") - 1, 0, len(mesh) - 2)
        s = (tau - mesh[i]) / (mesh[i + 1] - mesh[i])
        B = _basis(self.ncol, s, 0)  # (K, ncol + 1)
        nodes = i[:, None] * self.ncol + np.arange(self.ncol + 1)
        return np.einsum("kj,kjn->nk", B, X[nodes])

    def dense(self, u: Array, per_interval: int = 8) -> tuple[Array, Array]:
        """``(tau, x)`` sampled ``per_interval`` times per mesh interval, ``x`` of shape ``(n, K)``; kept
        for the last ``u`` (the arrays are shared, not to be changed)."""
        kept = self._dense.at(u, self.par)
        if kept is not None and kept[0] == per_interval:
            return kept[1]
        return self._dense.keep(u, self.par, (per_interval, self._sampled(u, per_interval)))[1]

    def _sampled(self, u: Array, per_interval: int) -> tuple[Array, Array]:
        """:meth:`dense`, computed."""
        s = np.arange(per_interval) / per_interval
        tau = np.append((self.mesh[:-1, None] + self.h[:, None] * s).ravel(), 1.0)
        X = self.split(u)[0]
        x = self._on_intervals(_basis(self.ncol, s, 0), X).reshape(-1, self.n)  # the same s in every interval
        return tau, np.concatenate([x, X[-1:]]).T

    def maximum(self, u: Array, component: str | None = None, absolute: bool = True) -> float:
        """Maximum over the orbit of the state named ``component`` (default: the first state), of
        its modulus if ``absolute``, to round-off.

        The dense samples bracket the maximum; it is then found exactly on the local polynomials of
        the bracket (at a real zero of their derivative or at an end of the bracket).
        """
        component = 0 if component is None else state_position(self.field, component)
        tau, x = self.dense(u)
        y = np.abs(x[component]) if absolute else x[component]
        k = int(np.argmax(y))
        lo, hi = tau[max(k - 1, 0)], tau[min(k + 1, len(tau) - 1)]
        sign = np.sign(x[component, k]) if absolute else 1.0
        first = max(int(np.searchsorted(self.mesh, lo, side="right")) - 1, 0)
        last = min(int(np.searchsorted(self.mesh, hi, side="left")), self.ntst)
        i = np.arange(first, last)  # the one or two intervals of the bracket
        nodes = self.split(u)[0][self._node_index[i], component]  # (k, ncol + 1)
        coef = sign * nodes @ _monomial_coefficients(self.ncol).T  # increasing powers of s, (k, ncol + 1)
        a = np.maximum((lo - self.mesh[i]) / self.h[i], 0.0)
        b = np.minimum((hi - self.mesh[i]) / self.h[i], 1.0)
        s = np.concatenate([a[:, None], b[:, None], _derivative_zeros(coef)], axis=1)  # (k, ncol + 1)
        s = np.where((s >= a[:, None]) & (s <= b[:, None]), s, a[:, None])  # the zeros outside: a
        values = (s[:, :, None] ** np.arange(self.ncol + 1) * coef[:, None]).sum(axis=2)
        return float(max(y[k], values.max()))

    # ------------------------------------------------------------------ initial data and meshes
    def from_samples(self, tau: Array, x: Array, T: float, par: Array) -> Array:
        """Unknown vector interpolating a sampled orbit ``x`` (``(n, K)`` at ``tau`` in ``[0, 1]``).

        The samples are interpolated periodically (cubic splines) onto the nodes of this mesh; the
        rotating states' samples are continuous (not wrapped), their ramp ``rho tau`` is taken out for
        the interpolation and put back.
        """
        tau, x = np.asarray(tau, dtype=float), np.asarray(x, dtype=float)
        if x.shape != (self.n, tau.size):
            raise ValueError(f"samples must have shape (n, len(tau)) = ({self.n}, {tau.size})")
        x = x - self.rotation[:, None] * tau
        if tau[-1] < 1.0:
            tau, x = np.append(tau, 1.0), np.concatenate([x, x[:, :1]], axis=1)
        x[:, -1] = x[:, 0]
        X = _periodic_spline(tau, x, self.times).T + self.rotation * self.times[:, None]
        return self.join(X, T, par)

    def monitor(self, u: Array) -> Array:
        """Error density per mesh interval, from the ``(ncol + 1)``-th derivative of the orbit.

        The ``ncol``-th derivative is constant on each interval; its jumps between neighbouring
        intervals (periodically) estimate the next derivative, whose ``1 / (ncol + 1)`` power is the
        density that equidistributing the error calls for. Shape ``(ntst,)``.
        """
        X = self.split(u)[0]
        m, h = self.ncol, self.h
        # m-th derivative of the local polynomial in tau: m! * leading coefficient / h^m
        lead = _monomial_coefficients(m)[m:]  # leading coefficient weights, (1, m + 1)
        dm = math.factorial(m) * self._on_intervals(lead, X)[:, 0] / (h**m)[:, None]  # (ntst, n)
        before = np.arange(self.ntst) - 1  # the previous interval, periodically (index -1: the last)
        diff = np.roll(dm, -1, axis=0) - dm
        jump = np.sqrt(np.einsum("in,in->i", diff, diff)) / (0.5 * (h + np.roll(h, -1)))  # at right mesh point of i
        dens = 0.5 * (jump + jump[before])
        return (dens + 1e-12 * dens.max() + 1e-300) ** (1.0 / (m + 1))

    def adapted_mesh(self, u: Array) -> Array:
        """A mesh with the same ``ntst`` that equidistributes :meth:`monitor` (piecewise constant)."""
        dens = self.monitor(u)
        cum = np.concatenate([[0.0], np.cumsum(dens * self.h)])
        targets = np.linspace(0.0, cum[-1], self.ntst + 1)
        mesh = np.interp(targets, cum, self.mesh)
        mesh[0], mesh[-1] = 0.0, 1.0
        return mesh

    def remesh(self, u: Array, mesh: Array) -> Array:
        """Move to ``mesh``: returns ``u`` re-interpolated from the old piecewise polynomials."""
        X, T, par = self.split(u)
        old = self.mesh
        self.set_mesh(mesh)
        return self.join(self.interpolate(X, old), T, par)

    def interpolate(self, X: Array, mesh: Array) -> Array:
        """Node values on the current mesh of the piecewise polynomial with node values ``X``
        (shape ``(n_nodes, n)``) on ``mesh``; shape ``(n_nodes, n)``."""
        return self._evaluate(np.asarray(X), np.asarray(mesh), self.times).T
