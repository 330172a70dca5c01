"""The corrector of pseudo-arclength continuation: Newton's method on the bordered system, and the tangent.

Both solve with the bordered matrix ``[G_u(u); w d^T]`` of a problem (the interface of
:mod:`.arclength`): :func:`correct` and :func:`correct_with_factors` run Newton's method on
``G(u) = 0, <d, u - u_pred>_w = 0``; :func:`tangent` gives the unit tangent with the factors of the last
Newton matrix. :mod:`.arclength` steps along a branch with them and :mod:`.events` locates special
points with them; this module imports neither.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, Protocol

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import scipy.sparse.linalg as spla

from .problem import FactorsJacobian, implements

__all__ = ["NewtonSettings", "SolveFailure", "TIGHT_TOL", "TOL", "bordered_factors", "correct",
           "correct_with_factors", "permutation_parity", "tangent"]

#: Newton tolerance on the update of an ordinary continuation step (relative to ``1 + |u|_inf``), as
#: AUTO-07p's EPSU and EPSL. Newton's method converges quadratically with an exact Jacobian, so the
#: point the last update reaches solves the system to about the square of this; what is read off the
#: last Newton matrix (the tangent, Floquet multipliers, a branch point's determinant) is that of
#: the iterate one update before, accurate to about this.
TOL = 1e-7
#: The tolerance where those matrix-derived values must be accurate beyond :data:`TOL`: the trial
#: points that locate a special point (:attr:`.arclength.Settings.locate_tol`), and inner solves whose
#: results are differentiated by finite differences.
TIGHT_TOL = 1e-10


class NewtonSettings(Protocol):
    """What the corrector reads of its settings (:class:`.arclength.Settings` has both)."""

    #: Newton tolerance on the update (relative to ``1 + |u|_inf``).
    tol: float
    #: Newton iterations before the corrector gives up.
    max_iter: int


class SolveFailure(ArithmeticError):
    """Raised by a problem's ``residual`` or ``jacobian`` when an inner solve fails (e.g. the orbit at
    fixed parameters of :class:`.codim2.NSCurveProblem`); the corrector treats it as a failed step and
    never lets it escape."""


class _LU:
    """LU factors of a square matrix: SuperLU for a sparse one, LAPACK for a dense one.

    :meth:`det_sign` gives the sign of the determinant (the branch point test of :mod:`.events`).
    Raises :class:`RuntimeError` for an exactly singular matrix, like SuperLU.
    """

    def __init__(self, A):
        self.sparse = sps.issparse(A)
        if self.sparse:
            self._lu = spla.splu(A.tocsc())
            return
        if not np.all(np.isfinite(A)):
            raise RuntimeError("matrix not finite")
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", sla.LinAlgWarning)  # reported as the exception below
            lu, piv = sla.lu_factor(A, check_finite=False)
        if np.any(np.diag(lu) == 0):
            raise RuntimeError("Factor is exactly singular")
        self._lu = (lu, piv)

    def solve(self, b: np.ndarray) -> np.ndarray:
        return self._lu.solve(b) if self.sparse else sla.lu_solve(self._lu, b, check_finite=False)

    def det_sign(self) -> float:
        if self.sparse:
            d = self._lu.U.diagonal()
            return float(np.prod(np.sign(d)) * permutation_parity(self._lu.perm_r)
                         * permutation_parity(self._lu.perm_c))
        lu, piv = self._lu
        swaps = np.count_nonzero(piv != np.arange(piv.size))
        return float(np.prod(np.sign(np.diag(lu))) * (-1) ** swaps)


def permutation_parity(perm: np.ndarray) -> int:
    """+1 for an even permutation of ``0..len(perm)-1``, -1 for an odd one (cycles counted by pointer
    doubling: each index is labelled by the smallest index of its cycle)."""
    perm = np.asarray(perm, dtype=np.intp)
    label, jump = np.arange(perm.size), perm.copy()
    for _ in range(max(1, int(np.ceil(np.log2(max(perm.size, 2))))) + 1):
        label = np.minimum(label, label[jump])
        jump = jump[jump]
    cycles = np.count_nonzero(label == np.arange(perm.size))
    return 1 if (perm.size - cycles) % 2 == 0 else -1


def bordered_factors(problem, u: np.ndarray, row: np.ndarray) -> Any:
    """LU factors of the bordered matrix ``[G_u(u); row]``, shape ``(N + 1, N + 1)``.

    ``u`` has shape ``(N + 1,)`` and ``row`` shape ``(N + 1,)``. The problem's own ``factor`` is used
    if it has one; for a sparse ``G_u`` the row is appended to the CSR arrays directly. The result has
    ``solve(b)`` and ``det_sign()``; an exactly singular matrix raises :class:`RuntimeError`.
    """
    if implements(problem, FactorsJacobian):
        return problem.factor(u, row[None, :])
    J = problem.jacobian(u)
    if not sps.issparse(J):
        return _LU(np.vstack([J, row]))
    J = sps.csr_matrix(J)
    nz = np.flatnonzero(row)
    A = sps.csr_matrix((np.concatenate([J.data, row[nz]]), np.concatenate([J.indices, nz]),
                        np.append(J.indptr, J.indptr[-1] + nz.size)), shape=(J.shape[0] + 1, J.shape[1]))
    return _LU(A)


def correct(problem, u_pred: np.ndarray, direction: np.ndarray, settings: NewtonSettings
            ) -> tuple[np.ndarray | None, int, str]:
    """Newton's method on ``G(u) = 0, <direction, u - u_pred>_w = 0``.

    Converged once an update is below ``settings.tol`` (relative to ``1 + |u|_inf``, as AUTO-07p's
    EPSU): the point it reaches is returned without another evaluation of the residual (with an
    exact Jacobian its error is about the square of that update). Returns ``(u, iterations, "")`` on
    convergence and ``(None, iterations, reason)`` otherwise.
    """
    return correct_with_factors(problem, u_pred, direction, settings)[:3]


def correct_with_factors(problem, u_pred: np.ndarray, direction: np.ndarray, settings: NewtonSettings
                         ) -> tuple[np.ndarray | None, int, str, Any, float]:
    """:func:`correct`, also returning the factors of the last Newton matrix ``[G_u; w direction^T]``
    (None on failure), for :func:`tangent` to reuse, and the last update's size relative to
    ``1 + |u|_inf`` (infinite on failure): ``(u, iterations, reason, lu, update)``."""
    row = problem.weights * direction
    u = u_pred.copy()
    with np.errstate(over="ignore", invalid="ignore"):  # divergent iterates are caught below
        return _newton(problem, u, u_pred, row, settings)


def _newton(problem, u, u_pred, row, settings):
    for it in range(1, settings.max_iter + 1):
        try:
            G = np.append(problem.residual(u), row @ (u - u_pred))
        except (ValueError, SolveFailure) as err:  # the field refuses the iterate (outside its domain)
            return None, it, f"residual could not be evaluated: {err}", None, math.inf
        if not np.all(np.isfinite(G)):
            return None, it, "residual not finite", None, math.inf
        try:
            lu = bordered_factors(problem, u, row)
            du = lu.solve(-G)
        except (RuntimeError, SolveFailure) as err:  # exactly singular matrix, failed inner solve
            return None, it, f"Jacobian failed ({err})", None, math.inf
        u = u + du
        update = np.max(np.abs(du)) / (1 + np.max(np.abs(u)))
        if update <= settings.tol:  # False for a NaN update
            return u, it, "", lu, float(update)
    return None, settings.max_iter, f"Newton did not converge in {settings.max_iter} iterations", None, math.inf


def tangent(problem, u: np.ndarray, previous: np.ndarray, lu: Any = None) -> tuple[np.ndarray, Any]:
    """Unit tangent at ``u`` oriented like ``previous``; also returns the LU of the bordered matrix.

    ``lu``: factors of ``[G_u; w previous^T]`` to reuse, e.g. those of the last Newton step of the
    corrector that converged to ``u`` (the Jacobian one Newton update, below the tolerance, before
    ``u``: the tangent then carries an error of that size). None: factorised at ``u``.
    """
    if lu is None:
        lu = bordered_factors(problem, u, problem.weights * previous)
    rhs = np.zeros(u.size)
    rhs[-1] = 1.0
    t = lu.solve(rhs)
    return t / math.sqrt(problem.weights @ t**2), lu
