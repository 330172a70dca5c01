"""Linear solves with a bordered collocation matrix: condensation of every mesh interval (its interior
unknowns eliminated), then a structured elimination of the system left in the mesh-point values (as
AUTO-07p solves it).

:class:`CondensedLU` factorises the matrix of :meth:`.collocation.Collocation.factor`; the work is done
by the compiled kernels of :mod:`shimmylib.engines.continuation.kernels` (loaded on the first factorisation,
built ahead of time where :mod:`.compiled` could: :func:`.compiled.kernels`).

References
----------
E. Doedel, H. B. Keller, J.-P. Kernevez, "Numerical analysis and control of bifurcation problems (II)",
Int. J. Bifurcation and Chaos 1 (1991) 745-772 (condensation of parameters, nested elimination).
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.linalg as sla

from .corrector import permutation_parity

__all__ = ["CondensedLU", "LAPACK_SIZE"]

Array = np.ndarray

#: Interval blocks of at least this size (``ncol * n`` rows) are factorised by LAPACK, one call per
#: interval (blocked, faster for large systems); smaller ones by the compiled kernel, one call for
#: all intervals. Both give factors in LAPACK's ``getrf`` layout.
LAPACK_SIZE = 48


def _kernels():
    """The compiled kernels, chosen on first use (:func:`.compiled.kernels`: the module built ahead of
    time where there is one, which loads without Numba, else Numba's)."""
    from .compiled import kernels

    return kernels()


class CondensedLU:
    """Factors of a bordered collocation matrix, by condensation of every mesh interval.

    The matrix has the unknowns ``[X (n_nodes node values, node-major), y (q scalars)]`` and the rows
    ``[collocation (ntst blocks of ncol * n rows), bottom (r rows)]``, with ``r = n + q``. Block ``i``
    of the collocation rows involves the ``ncol + 1`` nodes of interval ``i`` (``A[i]``) and ``y``
    (``C[i]``); the bottom rows ``B`` are dense. Gaussian elimination with partial pivoting of the
    block's columns of the ``ncol - 1`` interior nodes (as AUTO-07p's condensation of parameters)
    leaves ``(ncol - 1) n`` pivot rows, which give the interior nodes from the mesh points and ``y``,
    and ``n`` condensed equations ``F_i x_i + G_i x_{i+1} + H_i y = ...`` in the interval's first and
    last node (its transfer matrix is ``M_i = -G_i^{-1} F_i``). The interior nodes are eliminated
    from the bottom rows with the pivot rows too, which leaves a system in the ``ntst + 1``
    mesh-point values and ``y``: ``ntst`` condensed equations and the bottom rows. Its mesh points
    ``x_1, ..., x_{ntst-1}`` are eliminated one after the other, each from the two condensed
    equations it appears in with partial pivoting (an almost block diagonal elimination) and from
    the bottom rows, leaving a dense system in ``x_0``, ``x_ntst`` and ``y`` (``2 n + q`` unknowns).
    Every step works on blocks of ``n`` or ``ncol * n`` rows, in compiled code.

    Parameters
    ----------
    A : array (ntst, ncol * n, (ncol + 1) * n)
        Collocation blocks (rows of the interval, columns of its nodes).
    C : array (ntst, ncol * n, q)
        The collocation rows' entries in the columns of ``y``.
    B : array (n + q, n * n_nodes + q), or None
        Bottom rows; None gives only the local elimination (:attr:`maps`), without solves.

    Raises
    ------
    ValueError
        If the shapes of ``A``, ``C`` and ``B`` do not fit together.
    RuntimeError
        If an entry is not finite or an interval's interior columns or the condensed matrix are
        exactly singular.
    """

    def __init__(self, A: Array, C: Array, B: Array | None):
        N, mn, width = A.shape
        n = width - mn
        if n <= 0 or mn % n:
            raise ValueError(f"A must have shape (ntst, ncol * n, (ncol + 1) * n), got {A.shape}")
        if not np.all(np.isfinite(A)):
            raise RuntimeError("matrix not finite")
        self._allocate(N, n, mn // n, C, B)
        A = np.ascontiguousarray(A, dtype=float)
        if mn >= LAPACK_SIZE:
            self._sign_K = _lapack_condense(A, self._C, self._K, self._piv)
            return
        self._condensed(*_kernels().condense(A, self._C, self._K, self._piv))

    @classmethod
    def from_jacobian(cls, J: Array, T: float, Dh: Array, L: Array, C: Array, B: Array | None) -> "CondensedLU":
        """The factors of the collocation matrix whose blocks ``A[i, c, :, j, :] = Dh[i, c, j] I -
        T J[i, c] L[c, j]`` are written, interval by interval, into the condensation in compiled code
        (:func:`.kernels.condense_jacobian`; blocks of :data:`LAPACK_SIZE` rows or more are assembled
        by :func:`.kernels.collocation_blocks` for LAPACK).

        ``J`` (ntst, ncol, n, n): the field's Jacobian at the Gauss points; ``T``: the period; ``Dh``
        (ntst, ncol, ncol + 1): the Lagrange polynomials' derivatives at the Gauss points over the
        interval lengths (finite); ``L`` (ncol, ncol + 1): their values; ``C`` and ``B`` as for the
        class. The blocks are finite where ``J`` and ``T`` are (:class:`RuntimeError` otherwise).
        """
        N, m, n = J.shape[:3]
        if J.shape != (N, m, n, n) or Dh.shape != (N, m, m + 1) or L.shape != (m, m + 1):
            raise ValueError(f"inconsistent shapes J {J.shape}, Dh {Dh.shape}, L {L.shape}")
        if not (np.isfinite(T) and np.all(np.isfinite(J))):
            raise RuntimeError("matrix not finite")
        args = (np.ascontiguousarray(J, dtype=float), float(T), np.ascontiguousarray(Dh, dtype=float),
                np.ascontiguousarray(L, dtype=float))
        if m * n >= LAPACK_SIZE:
            return cls(_kernels().collocation_blocks(*args), C, B)
        lu = cls.__new__(cls)
        lu._allocate(N, n, m, C, B)
        lu._condensed(*_kernels().condense_jacobian(*args, lu._C, lu._K, lu._piv))
        return lu

    def _allocate(self, N: int, n: int, m: int, C: Array, B: Array | None) -> None:
        """:meth:`_setup`, then the arrays the condensation fills: each interval's rows after the
        elimination of its interior nodes, ``K`` (columns: the interior nodes, the first and the last
        node, y; the interval innermost), and the row swaps ``piv`` (:func:`.kernels.condense`)."""
        self._setup(N, n, m, C, B)
        k = (m - 1) * n
        self._K = np.empty((m * n, k + 2 * n + self.q, N))
        self._piv = np.empty((N, k), dtype=np.int64)

    def _condensed(self, status: int, sign: float) -> None:
        """The compiled condensation's result: :class:`RuntimeError` for a singular block, else its sign."""
        if status:
            raise RuntimeError("Factor is exactly singular")
        self._sign_K = sign

    def rebordered(self, C: Array, B: Array | None) -> "CondensedLU":
        """The factors of the matrix with the same collocation blocks and other scalar columns ``C``
        and bottom rows ``B``: the intervals' eliminations are reused, only their row operations on
        ``C_i`` are new."""
        lu = CondensedLU.__new__(CondensedLU)
        lu._setup(self.N, self.n, self.m, C, B)
        lu._piv, lu._sign_K = self._piv, self._sign_K
        lu._K = _kernels().rebordered(self._K, self._piv, lu._C)
        return lu

    def _setup(self, N: int, n: int, m: int, C: Array, B: Array | None) -> None:
        """Check ``C`` and ``B`` against the sizes and keep them (``B`` split as the kernels take it)."""
        self.N, self.n, self.m, self.q = N, n, m, C.shape[2]
        q, self.r = self.q, n + self.q
        if C.shape[:2] != (N, m * n) or (B is not None and B.shape != (n + q, n * (N * m + 1) + q)):
            raise ValueError(f"inconsistent shapes: C {C.shape}, B {None if B is None else B.shape} for "
                             f"ntst {N}, ncol {m}, n {n}")
        if not (np.all(np.isfinite(C)) and (B is None or np.all(np.isfinite(B)))):
            raise RuntimeError("matrix not finite")
        self._C = np.ascontiguousarray(C, dtype=float)
        self._B = None
        if B is not None:
            k = (m - 1) * n
            Bn = B[:, : n * (N * m + 1)].reshape(self.r, N * m + 1, n)
            # the entries in the interior nodes, (r, k, N), a copy: the elimination overwrites them
            interior = Bn[:, :-1].reshape(self.r, N, m, n)[:, :, 1:].reshape(self.r, N, k)
            self._B = (np.array(interior.transpose(0, 2, 1), order="C"),
                       np.ascontiguousarray(Bn[:, ::m]), np.ascontiguousarray(B[:, n * (N * m + 1):]))
        self._elimination: tuple | None = None  # (W, ipiv, Lb, Mf, pivf), made on first use
        self._sign_S = 0.0

    @property
    def maps(self) -> Array:
        """Maps from the first node of each interval to its other nodes, ``(ntst, ncol, n, n)``; the
        last of each (``[:, -1]``) is the interval's transfer matrix."""
        return _finite(_kernels().interval_maps(self._K, self.n))

    def monodromy(self) -> Array:
        """The product of the intervals' transfer matrices, ``M_{ntst-1} ... M_0`` (n, n): the
        monodromy matrix of the linearised collocation equations."""
        return _finite(_kernels().transfer_product(self._K, self.n))

    def _eliminated(self) -> tuple:
        """Factors of the condensed system (see :func:`.kernels.eliminate`), made once."""
        if self._B is None:
            raise ValueError("this condensation has no bottom rows: it gives the local maps only")
        if self._elimination is None:
            N, n, q, r = self.N, self.n, self.q, self.r
            factors = (np.empty((N, 2 * n, 3 * n + q)), np.zeros((N, n), dtype=np.int64), np.empty((N, r, n)),
                       np.empty((2 * n + q, 2 * n + q)), np.empty(2 * n + q, dtype=np.int64))
            status, self._sign_S = _kernels().eliminate(self._K, *self._B, *factors)
            if status:
                raise RuntimeError("Factor is exactly singular")
            self._elimination = factors
        return self._elimination

    def solve(self, b: Array, trans: str = "N") -> Array:
        """Solution ``x`` of ``A x = b`` (``trans="N"``) or ``A^T x = b`` (``trans="T"``), ``b`` of shape
        ``(size,)``."""
        if trans not in ("N", "T"):
            raise ValueError(f"trans must be 'N' or 'T', got {trans!r}")
        factors = self._eliminated()
        b = np.ascontiguousarray(b, dtype=float)
        size = self.n * (self.N * self.m + 1) + self.q
        if b.shape != (size,):
            raise ValueError(f"b must have shape ({size},), got {b.shape}")
        kernel = _kernels().solve if trans == "N" else _kernels().solve_transposed
        return kernel(self._K, self._piv, self._B[0], *factors, b)

    def det_sign(self) -> float:
        """Sign of the determinant of the (uncondensed) matrix."""
        self._eliminated()
        return float(self._sign_K * self._sign_S * _condensation_parity(self.N, self.n, self.m, self.q))


def _finite(M: Array) -> Array:
    """``M``, or :class:`RuntimeError` where a transfer matrix does not exist (NaN from the kernel)."""
    if not np.all(np.isfinite(M)):
        raise RuntimeError("an interval's transfer matrix does not exist (its condensed equations are "
                           "singular in the last node)")
    return M


def _lapack_condense(A: Array, C: Array, K: Array, piv: Array) -> float:
    """:func:`.kernels.condense` by LAPACK, interval by interval (same outputs); returns the sign of
    ``prod_i det U_i`` times the swaps' parity."""
    N, mn, width = A.shape
    n = width - mn
    k = mn - n
    getrf = sla.get_lapack_funcs("getrf", (A,))
    sign = 1.0
    for i in range(N):
        lu, p, info = getrf(A[i, :, n:mn])  # the interior nodes' columns, (mn, k)
        d = np.diag(lu)
        if info > 0 or np.any(d == 0):
            raise RuntimeError("Factor is exactly singular")
        order = list(range(mn))
        for c, pc in enumerate(p.tolist()):  # the row swaps, in order, as one permutation
            order[c], order[pc] = order[pc], order[c]
        rest = np.concatenate([A[i, :, :n], A[i, :, mn:], C[i]], axis=1)[order]
        rest[:k] = sla.solve_triangular(lu[:k], rest[:k], lower=True, unit_diagonal=True, check_finite=False)
        rest[k:] -= lu[k:] @ rest[:k]
        K[:, :k, i], K[:, k:, i], piv[i] = lu, rest, p
        sign *= np.prod(np.sign(d)) * (-1.0) ** np.count_nonzero(p != np.arange(k))
    return float(sign)


@functools.cache
def _condensation_parity(N: int, n: int, m: int, q: int) -> int:
    """Sign of the row and column reorderings that take the interval-eliminated matrix of
    :class:`CondensedLU` to ``[[U, P], [0, S]]`` form (the pivot rows and the interior unknowns first,
    ``U`` block upper triangular; ``S`` with the columns ``x_0, ..., x_N, y``)."""
    k = (m - 1) * n
    block = np.arange(N)[:, None] * (m * n)
    row_order = np.concatenate([(block + np.arange(k)).ravel(), (block + k + np.arange(n)).ravel(),
                                N * m * n + np.arange(n + q)])
    nodes = np.arange(N * m + 1)
    interior, mesh = nodes[nodes % m != 0], nodes[nodes % m == 0]
    node_order = np.concatenate([interior, mesh])
    col_order = np.concatenate([(node_order[:, None] * n + np.arange(n)).ravel(), n * nodes.size + np.arange(q)])
    return permutation_parity(row_order) * permutation_parity(col_order)
