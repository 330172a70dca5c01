"""Curves of Neimark-Sacker (torus) points of cycles in two parameters, by a minimally augmented system.

At a Neimark-Sacker point the monodromy matrix ``M`` has the multipliers ``exp(+- i theta)``; with
``kappa = cos theta``, ``M^2 - 2 kappa M + I`` then has a two-dimensional kernel (the real eigenspace
of the pair). In function space: two copies ``v_1, v_2`` of a perturbation on one period, each solving
the linearised equation ``v' = T f_x(x(tau)) v``, with the boundary conditions

.. math::

    v_2(0) - v_1(1) = 0, \\qquad v_1(0) - 2 \\kappa v_1(1) + v_2(1) = 0

(``v_2`` continues ``v_1`` into the second period), form an operator ``A(z, kappa)`` singular with a
two-dimensional kernel there (:meth:`.Collocation.floquet_factor` with two copies). Bordered by two
columns ``B`` and two rows ``C``,

.. math::

    \\begin{pmatrix} A & B \\\\ C & 0 \\end{pmatrix} \\begin{pmatrix} V \\\\ G \\end{pmatrix}
    = \\begin{pmatrix} 0 \\\\ I_2 \\end{pmatrix},

the 2 x 2 matrix ``G(z, kappa)`` vanishes at the point; two of its entries, chosen once at the start
as the pair whose gradients make the curve's Jacobian best conditioned (estimated by inverse
iteration), are the defining equations next to the collocation system: unknowns
``(X, T, mu, nu, kappa)``, a curve. The gradients
``G_ij,z = -W_i^T A_z V_j`` are exact (the field's second derivatives, as for the folds and period
doublings of :mod:`.codim2`); the borders are refreshed from ``V`` and ``W`` after every step.

References
----------
E. J. Doedel, W. Govaerts, Yu. A. Kuznetsov, "Computation of periodic solution bifurcations in ODEs
using bordered systems", SIAM J. Numer. Anal. 41 (2003) 401-435.
"""

from __future__ import annotations

import itertools

import numpy as np

from . import floquet
from .codim2 import BORDER_RTOL, checked_component, pairing_gradient, two_parameter_start
from .collocation import Collocation
from .events import PointKind, SpecialPoint
from .field import second_derivatives
from .memo import LastPoint
from .periodic import PeriodicOrbitProblem
from .records import TorusCurveRecord

__all__ = ["TorusCurveProblem"]

Array = np.ndarray


def _orthonormal(columns: Array) -> Array:
    """An orthonormal basis ``(N, 2)`` of the span of two columns, continuous in them (the QR factor
    ``R`` with a positive diagonal): refreshed borders keep their orientation from step to step."""
    Q, R = np.linalg.qr(columns)
    return Q * np.sign(np.diag(R))


class TorusCurveProblem:
    """Neimark-Sacker points of cycles in the free parameters ``(mu, nu) = coll.free`` (a two-parameter
    Collocation), by the minimally augmented system of the module docstring.

    Unknowns ``z = (X, T, mu, nu, kappa)``: the collocation unknowns and ``kappa = cos theta`` of the
    critical multipliers ``exp(+- i theta)``. The continuation parameter (:attr:`parameter`, bounds
    of :class:`.arclength.Settings`) is ``nu``; ``branch[mu]``, ``branch[nu]`` read the curve; test
    functions ``TURN`` and the strong resonances ``R1``
    ... ``R4`` (``kappa = 1, -1, -1/2, 0``: the multipliers ``exp(+- 2 pi i / k)``, where the
    curve meets the 1:k resonance points). Each point's record (:class:`~.records.TorusCurveRecord`)
    has its ``multipliers``, ``amplitude``, ``period`` and ``kappa``. Where ``|kappa|`` passes 1 the critical
    multipliers become a real pair ``m, 1/m`` (a neutral saddle of cycles, through a 1:1 or 1:2
    resonance), which the system continues as AUTO does.

    Start it with :meth:`from_point` at an ``NS`` point of a branch, or with :meth:`initialise`.
    """

    def __init__(self, coll: Collocation, component: str | None = None):
        if len(coll.free) != 2:
            raise ValueError(f"coll: a torus curve needs a Collocation with two free parameters, got {coll.free}")
        self.hess, self.jac_dpar = second_derivatives(coll.field, "a torus curve")
        self.coll, self.component = coll, checked_component(coll, component)
        self.parameter, self.coordinates = coll.free[1], coll.coordinates
        self.mu_index = self.coordinates[self.parameter]
        self.weights = np.append(coll.weights, 1.0)
        self.n_null = 2 * coll.n * coll.n_nodes
        self.B = self.C = None
        self.entries: tuple[tuple[int, int], tuple[int, int]] = ((0, 0), (1, 1))
        self._last = LastPoint()  # the bordered solves' (V, W, G) at the last z

    @classmethod
    def from_point(cls, problem: PeriodicOrbitProblem, point: SpecialPoint, nu: str,
                   mesh: Array | None = None, component: str | None = None) -> tuple["TorusCurveProblem", Array, Array]:
        """``(curve, z0, t0)`` at a located ``NS`` point of a branch of ``problem``, the second free
        parameter named ``nu``; ``kappa`` from the point's multiplier pair on the unit
        circle. ``mesh`` as for :meth:`.codim2.FoldCurveProblem.from_point`; ``t0`` points along
        ``+nu``."""
        coll, z0, t0 = two_parameter_start(problem, point, PointKind.NS, nu, mesh)
        m = floquet.nontrivial(point.record.multipliers)
        pair = m[m.imag > 0]
        kappa = float(pair[np.argmin(np.abs(np.abs(pair) - 1.0))].real)
        curve = cls(coll, problem.component if component is None else component)
        z0 = np.append(z0, kappa)
        curve.initialise(z0)
        return curve, z0, np.append(t0, 0.0)

    # ------------------------------------------------------------------ the bordered operator
    def _boundary(self, kappa: float) -> tuple[Array, Array]:
        n = self.coll.n
        eye = np.eye(n)
        P0, P1 = np.zeros((2 * n, 2 * n)), np.zeros((2 * n, 2 * n))
        P0[:n, n:], P1[:n, :n] = eye, -eye  # v_2(0) - v_1(1)
        P0[n:, :n], P1[n:, :n], P1[n:, n:] = eye, -2.0 * kappa * eye, eye  # v_1(0) - 2 kappa v_1(1) + v_2(1)
        return P0, P1

    def _bordered(self, z) -> tuple[Array, Array, Array]:
        """``(V, W, G)`` at ``z``: ``V[:, j]`` (``(n_null,)``) and ``G[:, j]`` solve the bordered system
        for the ``j``-th unit right-hand side of the border rows, ``W[:, i]`` the transposed system for
        the ``i``-th (its border part dropped); kept for the last ``z``."""
        last = self._last.at(z, self.coll.par)
        if last is None:
            lu = self.coll.floquet_factor(z[:-1], self._boundary(z[-1]), self.B,
                                          np.hstack([self.C, np.zeros((2, 2))]))
            E = np.zeros((self.n_null + 2, 2))
            E[-2:] = np.eye(2)
            S = np.column_stack([lu.solve(E[:, j]) for j in range(2)])
            R = np.column_stack([lu.solve(E[:, i], trans="T") for i in range(2)])
            last = self._last.keep(z, self.coll.par, (S[:-2], R[:-2], S[-2:]))
        return last

    def _entry_gradient(self, z, V: Array, W: Array, i: int, j: int) -> Array:
        """``d G_ij / d(X, T, mu, nu, kappa) = -W_i^T A_z V_j``, exact; shape ``(n_unknowns,)``."""
        coll = self.coll
        n, M, K = coll.n, coll.n_nodes, coll.ntst * coll.ncol
        v = V[:, j].reshape(M, 2 * n)
        w = W[:, i]
        wc = w[: 2 * n * K].reshape(K, 2 * n)
        grad = np.zeros(self.weights.size)
        for copy in (slice(0, n), slice(n, 2 * n)):
            vc = coll.at_gauss(v[:, copy])[0].reshape(-1, n).T
            grad[:-1] += pairing_gradient(coll, self.hess, self.jac_dpar, z[:-1], vc, wc[:, copy].T, 0.0)
        w_second = w[2 * n * K + n: 2 * n * K + 2 * n]  # the rows v_1(0) - 2 kappa v_1(1) + v_2(1)
        grad[-1] = -2.0 * w_second @ v[-1, :n]
        return -grad

    def _choose_entries(self, z) -> None:
        """The pair of entries of ``G`` whose gradients, below the collocation Jacobian (and a random
        row making it square), give the best conditioned matrix: the smallest growth
        ``|A^{-1} r| / |r|`` of two inverse iterations from a random ``r``, by condensation."""
        V, W, _ = self._bordered(z)
        grads = {e: self._entry_gradient(z, V, W, *e) for e in itertools.product(range(2), range(2))}
        rng = np.random.default_rng(1)
        row, r = rng.standard_normal(self.weights.size), rng.standard_normal(self.weights.size)
        columns = np.zeros((self.weights.size - 3, 1))
        best = np.inf
        for pair in itertools.combinations(grads, 2):
            rows = np.vstack([grads[pair[0]], grads[pair[1]], row])
            try:
                lu = self.coll.factor(z[:-1], rows=rows, columns=columns)
                x = lu.solve(r / np.linalg.norm(r))
                growth = np.linalg.norm(lu.solve(x / np.linalg.norm(x))) * np.linalg.norm(x)
            except RuntimeError:  # exactly singular
                continue
            if growth < best:
                best, self.entries = growth, pair

    # ------------------------------------------------------------------ the continuation problem
    def initialise(self, z: Array, rounds: int = 3) -> None:
        """Borders from approximate kernels of ``A`` and ``A^T`` at (or near) a Neimark-Sacker point
        ``z = (X, T, mu, nu, kappa)`` (``rounds`` bordered solves from random borders), then the two
        defining entries of ``G``."""
        self.coll.set_reference(z[:-1])
        rng = np.random.default_rng(0)
        self.B = rng.standard_normal((self.n_null, 2))
        self.C = rng.standard_normal((2, self.n_null))
        for _ in range(rounds):
            self._refresh(z)
        self._choose_entries(z)

    def _refresh(self, z, near: bool = False) -> None:
        """New borders from the bordered solves at ``z`` (``near``: those of the last solve if it was
        made within :data:`.codim2.BORDER_RTOL` of ``z``, the corrector's last iterate)."""
        last = self._last.near(z, self.coll.par, BORDER_RTOL) if near else None
        V, W, _ = self._bordered(z) if last is None else last
        self.C, self.B = _orthonormal(V).T, _orthonormal(W)
        self._last.clear()

    def residual(self, z) -> Array:
        G = self._bordered(z)[2]
        return np.concatenate([self.coll.residual(z[:-1]), [G[e] for e in self.entries]])

    def factor(self, z, rows):
        """The Jacobian of :meth:`residual` with ``rows`` appended, factorised by condensation (the
        ``kappa`` column is zero on the collocation rows)."""
        V, W, _ = self._bordered(z)
        grads = [self._entry_gradient(z, V, W, *e) for e in self.entries]
        n_rows = self.weights.size - 3
        return self.coll.factor(z[:-1], rows=np.vstack([*grads, rows]), columns=np.zeros((n_rows, 1)))

    def accept(self, z, t) -> None:
        self.coll.set_reference(z[:-1])
        self._refresh(z, near=True)

    def observe(self, z, t) -> TorusCurveRecord:
        mu = floquet.multipliers(floquet.monodromy_collocation(self.coll, z[:-1]))
        return TorusCurveRecord(mu, self.coll.maximum(z[:-1], self.component), float(z[self.coll.period_index]),
                                float(z[-1]))

    def tests(self, record, t) -> dict[str, float]:
        """``TURN`` and the strong resonances: ``kappa - cos(2 pi / k)`` for ``R1`` ... ``R4``."""
        kappa = record.kappa
        return {PointKind.TURN: float(t[self.mu_index]), PointKind.R1: kappa - 1.0, PointKind.R2: kappa + 1.0,
                PointKind.R3: kappa + 0.5, PointKind.R4: kappa}
