"""Compiled kernels of :class:`.condensation.CondensedLU`: condensation of every mesh interval and the
structured elimination of the condensed system, with the forward and transposed solves.

Numba functions, compiled once and cached on disk (``cache=True``; ``NUMBA_CACHE_DIR`` moves the
cache), and also built ahead of time into a native module that loads without Numba
(:mod:`.compiled`, whose :func:`~.compiled.kernels` chooses between the two; the exported kernels and
their signatures are :data:`.compiled.SIGNATURES`). Numba's cache does not follow callees into other
files, so every helper lives in this file.
All arrays are float64 (int64 for pivots), C-contiguous; shapes use ``N`` mesh intervals, ``n``
states, ``m`` collocation points per interval, ``k = (m - 1) n`` interior unknowns per interval, ``q``
scalar unknowns and ``r = n + q`` bottom rows (see :class:`.condensation.CondensedLU` for the
mathematics). A kernel returns 0 for success and 1 for an exactly singular pivot; the caller raises.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["collocation_blocks", "condense", "condense_jacobian", "eliminate", "rebordered", "solve",
           "solve_transposed", "transfer_product"]

_jit = numba.njit(cache=True, nogil=True)


@_jit
def _pivot(M, c, rows):
    """The row ``p >= c`` (below ``rows``) of the largest ``|M[p, c]|`` and that modulus."""
    p, big = c, abs(M[c, c])
    for a in range(c + 1, rows):
        if abs(M[a, c]) > big:
            p, big = a, abs(M[a, c])
    return p, big


@_jit
def _eliminate(M, columns, piv, R):
    """Gaussian elimination with partial pivoting of the first ``columns`` columns of ``M`` in place
    (the row operations act on every column of ``M`` and of ``R``, which has as many rows; row ``c``
    is swapped with ``piv[c]``, whole rows, as LAPACK's ``getrf`` does): the pivot rows hold ``U``
    and the multipliers are stored below it.

    Returns ``(status, sign)``: status 1 if a pivot is exactly zero, NaN or infinite; ``sign`` is that of the
    determinant of the eliminated columns' square part (``det M`` for a square ``M``).
    """
    rows, width = M.shape
    extra = R.shape[1]
    sign = 1.0
    for c in range(columns):
        p, big = _pivot(M, c, rows)
        piv[c] = p
        if not (big > 0.0 and math.isfinite(big)):  # zero, or a NaN or infinite pivot
            return 1, 0.0
        if p != c:
            sign = -sign
            for b in range(width):
                M[c, b], M[p, b] = M[p, b], M[c, b]
            for b in range(extra):
                R[c, b], R[p, b] = R[p, b], R[c, b]
        if M[c, c] < 0.0:
            sign = -sign
        inv = 1.0 / M[c, c]
        for a in range(c + 1, rows):
            lac = M[a, c] * inv
            M[a, c] = lac
            if lac != 0.0:
                for b in range(c + 1, width):
                    M[a, b] -= lac * M[c, b]
                for b in range(extra):
                    R[a, b] -= lac * R[c, b]
    return 0, sign


@_jit
def _eliminate_columns(M, columns, piv):
    """:func:`_eliminate` of ``M`` alone."""
    return _eliminate(M, columns, piv, np.empty((M.shape[0], 0)))


@_jit
def _lu_solve_vector(LU, piv, b):
    """Overwrite the vector ``b`` with ``M^{-1} b``."""
    size = b.shape[0]
    for c in range(size):
        p = piv[c]
        if p != c:
            b[c], b[p] = b[p], b[c]
    for i in range(size):
        acc = b[i]
        for c in range(i):
            acc -= LU[i, c] * b[c]
        b[i] = acc
    for i in range(size - 1, -1, -1):
        acc = b[i]
        for c in range(i + 1, size):
            acc -= LU[i, c] * b[c]
        b[i] = acc / LU[i, i]


@_jit
def _lu_solve_transposed_vector(LU, piv, b):
    """Overwrite the vector ``b`` with ``M^{-T} b``."""
    size = b.shape[0]
    for i in range(size):  # U^T z = b
        acc = b[i]
        for c in range(i):
            acc -= LU[c, i] * b[c]
        b[i] = acc / LU[i, i]
    for i in range(size - 1, -1, -1):  # L^T y = z
        acc = b[i]
        for c in range(i + 1, size):
            acc -= LU[c, i] * b[c]
        b[i] = acc
    for c in range(size - 1, -1, -1):  # P^T
        p = piv[c]
        if p != c:
            b[c], b[p] = b[p], b[c]


@_jit
def _condense_interval(Ki, Fi, piv):
    """LU factors, with partial pivoting, of ``K_i`` (mn, mn) in place (:func:`_eliminate`), the same
    row operations on ``Fi`` (mn, n + q), then ``Fi <- K_i^{-1} Fi``: in, ``Fi`` holds
    ``[A0_i, C_i]``; out, ``F_i``. Returns ``(status, sign of det K_i)``."""
    mn, width = Ki.shape[0], Fi.shape[1]
    status, sign = _eliminate(Ki, mn, piv, Fi)
    if status:
        return status, 0.0
    for c in range(mn - 1, -1, -1):  # back substitution in the columns of [A0_i, C_i]
        inv = 1.0 / Ki[c, c]
        for b in range(width):
            Fi[c, b] *= inv
        for a in range(c):
            uac = Ki[a, c]
            for b in range(width):
                Fi[a, b] -= uac * Fi[c, b]
    return 0, sign


@_jit
def condense(A, C, K, piv, F):
    """Condense every interval: LU factors of its block ``K_i`` and ``F_i = K_i^{-1} [A0_i, C_i]``.

    ``A`` (N, m n, (m + 1) n) collocation blocks, ``C`` (N, m n, q) their columns of the scalar
    unknowns; out: ``K`` (N, m n, m n) the factors of the columns of nodes ``1..m``, ``piv``
    (N, m n), ``F`` (N, m n, n + q). Returns ``(status, sign of prod_i det K_i)``.
    """
    N, mn, width = A.shape
    n = width - mn
    q = C.shape[2]
    sign = 1.0
    for i in range(N):
        Ki, Fi = K[i], F[i]
        for a in range(mn):
            for b in range(mn):
                Ki[a, b] = A[i, a, n + b]
            for b in range(n):
                Fi[a, b] = A[i, a, b]
            for b in range(q):
                Fi[a, n + b] = C[i, a, b]
        status, s = _condense_interval(Ki, Fi, piv[i])
        if status:
            return status, 0.0
        sign *= s
    return 0, sign


@_jit
def _block(J, T, Dh, L, i, c, j, out, r0, c0):
    """The block of Gauss point ``c`` of interval ``i`` and node ``j``, ``Dh[i, c, j] I - T J[i, c]
    L[c, j]`` (n, n), written to ``out[r0:r0 + n, c0:c0 + n]``."""
    n = J.shape[2]
    tl = T * L[c, j]
    for a in range(n):
        for b in range(n):
            out[r0 + a, c0 + b] = -tl * J[i, c, a, b]
        out[r0 + a, c0 + a] += Dh[i, c, j]


@_jit
def collocation_blocks(J, T, Dh, L):
    """The collocation blocks ``A`` (N, m n, (m + 1) n) of :func:`condense`, from the field's Jacobian.

    The block of Gauss point ``c`` of interval ``i`` and node ``j`` is ``Dh[i, c, j] I - T J[i, c]
    L[c, j]``: ``J`` (N, m, n, n) the Jacobian at the Gauss points, ``T`` the period, ``Dh``
    (N, m, m + 1) the derivatives of the Lagrange polynomials over the interval lengths, ``L``
    (m, m + 1) their values.
    """
    N, m, n = J.shape[0], J.shape[1], J.shape[2]
    A = np.empty((N, m * n, (m + 1) * n))
    for i in range(N):
        for c in range(m):
            for j in range(m + 1):
                _block(J, T, Dh, L, i, c, j, A[i], c * n, j * n)
    return A


@_jit
def condense_jacobian(J, T, Dh, L, C, K, piv, F):
    """:func:`condense` of the blocks of :func:`collocation_blocks`, each interval's written straight
    into its ``K_i`` and ``F_i`` (no array of all blocks); the same outputs, bit for bit."""
    N, m, n = J.shape[0], J.shape[1], J.shape[2]
    q = C.shape[2]
    sign = 1.0
    for i in range(N):
        Ki, Fi = K[i], F[i]
        for c in range(m):
            _block(J, T, Dh, L, i, c, 0, Fi, c * n, 0)
            for j in range(1, m + 1):
                _block(J, T, Dh, L, i, c, j, Ki, c * n, (j - 1) * n)
            for a in range(n):
                for b in range(q):
                    Fi[c * n + a, n + b] = C[i, c * n + a, b]
        status, s = _condense_interval(Ki, Fi, piv[i])
        if status:
            return status, 0.0
        sign *= s
    return 0, sign


@_jit
def rebordered(K, piv, F, C, n):
    """``F`` of :func:`condense` for other scalar columns ``C`` (N, m n, q'): the first ``n`` columns
    of ``F`` are kept and ``K_i^{-1} C_i`` computed with the factors ``K``; returns (N, m n, n + q')."""
    N, mn = K.shape[0], K.shape[1]
    q = C.shape[2]
    out = np.empty((N, mn, n + q))
    v = np.empty(mn)
    for i in range(N):
        for a in range(mn):
            for b in range(n):
                out[i, a, b] = F[i, a, b]
        for b in range(q):
            for a in range(mn):
                v[a] = C[i, a, b]
            _lu_solve_vector(K[i], piv[i], v)
            for a in range(mn):
                out[i, a, n + b] = v[a]
    return out


@_jit
def eliminate(F, B_int, B_mesh, B_y, W, ipiv, Lb, Mf, pivf):
    """Structured elimination of the condensed system, in the mesh-point values and the scalars.

    The system: transfer equations ``Fe_i x_i + x_{i+1} + G_i y = t_i`` (``Fe_i, G_i`` the last ``n``
    rows of ``F_i``), ``i = 0..N-1``, and ``r`` bottom rows ``sum_j Bc[:, j] x_j + Bcy y = b``, the
    bottom rows of the whole matrix with the interior nodes eliminated through ``F``: ``B_int``
    (r, N, k), ``B_mesh`` (r, N + 1, n) and ``B_y`` (r, q) are their entries in the interior nodes,
    the mesh points and ``y``.
    The mesh points ``x_1 .. x_{N-1}`` are eliminated in turn, each from a window of ``2 n`` rows
    (the running equation left by the previous step and transfer equation ``i``) with partial
    pivoting, and from the bottom rows; what is left is a dense system in ``(x_0, x_N, y)``.

    Out: ``W`` (N, 2 n, 3 n + q) the window
    of step ``i`` after elimination (columns ``x_i, x_0, x_{i+1}, y``; rows ``0..n-1`` the pivot rows
    with the unit lower factor below their diagonal, rows ``n..2n-1`` the multipliers and the running
    equation), ``ipiv`` (N, n), ``Lb`` (N, r, n) the bottom rows' multipliers, ``Mf`` (2 n + q, 2 n + q)
    the LU factors of the final system (columns ``x_0, x_N, y``; rows the running equation, then the
    bottom rows) and ``pivf``. Returns ``(status, sign of det)`` of the condensed matrix with columns
    ``x_0, ..., x_N, y`` and rows ``t_0, ..., t_{N-1}, b``.
    """
    N, mn, nq = F.shape
    r, q = B_y.shape
    n = nq - q
    k = mn - n
    Bc = B_mesh.copy()
    Bcy = B_y.copy()
    for a in range(r):
        for i in range(N):
            for j in range(k):
                bij = B_int[a, i, j]
                if bij != 0.0:
                    for b in range(n):
                        Bc[a, i, b] -= bij * F[i, j, b]
                    for b in range(q):
                        Bcy[a, b] -= bij * F[i, j, n + b]
    R = np.empty((n, 2 * n + q))  # running equation: columns x_i, x_0, y
    none = np.empty((2 * n, 0))  # (the windows carry no other columns)
    Bb = np.empty((r, 2 * n + q))  # bottom rows: columns x_i, x_0, y
    for a in range(n):
        for b in range(n):
            R[a, b] = 1.0 if a == b else 0.0
            R[a, n + b] = F[0, k + a, b]
        for b in range(q):
            R[a, 2 * n + b] = F[0, k + a, n + b]
    for a in range(r):
        for b in range(n):
            Bb[a, b] = Bc[a, 1, b]
            Bb[a, n + b] = Bc[a, 0, b]
        for b in range(q):
            Bb[a, 2 * n + b] = Bcy[a, b]
    sign = 1.0
    for i in range(1, N):
        Wi = W[i]
        for a in range(n):
            for b in range(2 * n):
                Wi[a, b] = R[a, b]
            for b in range(n):
                Wi[a, 2 * n + b] = 0.0
                Wi[n + a, b] = F[i, k + a, b]
                Wi[n + a, n + b] = 0.0
                Wi[n + a, 2 * n + b] = 1.0 if a == b else 0.0
            for b in range(q):
                Wi[a, 3 * n + b] = R[a, 2 * n + b]
                Wi[n + a, 3 * n + b] = F[i, k + a, n + b]
        status, s = _eliminate(Wi, n, ipiv[i], none)
        if status:
            return status, 0.0
        sign *= s
        # the bottom rows: eliminate x_i with the pivot rows; their x_{i+1} entries start from Bc
        for a in range(r):
            for c in range(n):
                lac = Bb[a, c] / Wi[c, c]
                Lb[i, a, c] = lac
                for b in range(c + 1, n):
                    Bb[a, b] -= lac * Wi[c, b]
            for b in range(n):
                acc_next, acc_0 = Bc[a, i + 1, b], Bb[a, n + b]
                for c in range(n):
                    acc_next -= Lb[i, a, c] * Wi[c, 2 * n + b]
                    acc_0 -= Lb[i, a, c] * Wi[c, n + b]
                Bb[a, b], Bb[a, n + b] = acc_next, acc_0
            for b in range(q):
                acc = Bb[a, 2 * n + b]
                for c in range(n):
                    acc -= Lb[i, a, c] * Wi[c, 3 * n + b]
                Bb[a, 2 * n + b] = acc
        for a in range(n):
            for b in range(n):
                R[a, b] = Wi[n + a, 2 * n + b]
                R[a, n + b] = Wi[n + a, n + b]
            for b in range(q):
                R[a, 2 * n + b] = Wi[n + a, 3 * n + b]
    for a in range(n):  # the final system, columns x_0, x_N, y
        for b in range(n):
            Mf[a, b], Mf[a, n + b] = R[a, n + b], R[a, b]
        for b in range(q):
            Mf[a, 2 * n + b] = R[a, 2 * n + b]
    for a in range(r):
        for b in range(n):
            Mf[n + a, b], Mf[n + a, n + b] = Bb[a, n + b], Bb[a, b]
        for b in range(q):
            Mf[n + a, 2 * n + b] = Bb[a, 2 * n + b]
    status, s = _eliminate_columns(Mf, Mf.shape[0], pivf)
    if status:
        return status, 0.0
    if (n * n * (N - 1)) % 2:  # the columns x_1..x_{N-1} were eliminated before x_0
        s = -s
    return 0, sign * s


@_jit
def _condensed_solve(W, ipiv, Lb, Mf, pivf, t_end, b, mesh, y):
    """Solve the condensed system: ``t_end`` (N, n) and ``b`` (r,) the right-hand sides of the transfer
    equations and the bottom rows; out: ``mesh`` (N + 1, n) and ``y`` (q,). ``b`` is overwritten."""
    N, n = t_end.shape
    q = y.shape[0]
    P = np.empty((N, n))
    wv = np.empty(2 * n)
    R = t_end[0].copy()
    for i in range(1, N):
        Wi = W[i]
        for a in range(n):
            wv[a], wv[n + a] = R[a], t_end[i, a]
        for c in range(n):
            p = ipiv[i, c]
            if p != c:
                wv[c], wv[p] = wv[p], wv[c]
        for c in range(n):
            for a in range(c + 1, 2 * n):
                wv[a] -= Wi[a, c] * wv[c]
        for a in range(n):
            P[i, a], R[a] = wv[a], wv[n + a]
        for a in range(b.shape[0]):
            acc = b[a]
            for c in range(n):
                acc -= Lb[i, a, c] * P[i, c]
            b[a] = acc
    f = np.empty(2 * n + q)
    f[:n], f[n:] = R, b
    _lu_solve_vector(Mf, pivf, f)
    mesh[0], mesh[N], y[:] = f[:n], f[n: 2 * n], f[2 * n:]
    for i in range(N - 1, 0, -1):
        Wi = W[i]
        for a in range(n - 1, -1, -1):
            acc = P[i, a]
            for b_ in range(n):
                acc -= Wi[a, n + b_] * mesh[0, b_] + Wi[a, 2 * n + b_] * mesh[i + 1, b_]
            for b_ in range(q):
                acc -= Wi[a, 3 * n + b_] * y[b_]
            for c in range(a + 1, n):
                acc -= Wi[a, c] * mesh[i, c]
            mesh[i, a] = acc / Wi[a, a]


@_jit
def _condensed_solve_transposed(W, ipiv, Lb, Mf, pivf, c_mesh, c_y, z_t, z_b):
    """Solve the transposed condensed system: ``c_mesh`` (N + 1, n) and ``c_y`` (q,) the right-hand
    sides of the columns; out: ``z_t`` (N, n) and ``z_b`` (r,), the unknowns of the rows.

    With ``E`` the row operations of :func:`eliminate` and ``U`` the block upper triangular result,
    ``S = E^{-1} U Q^T`` (``Q`` the column order), so ``S^{-T} = E^T U^{-T} Q^T``: a forward solve
    with ``U^T``, then the row operations' adjoints in reverse order.
    """
    N, n = z_t.shape
    q = c_y.shape[0]
    r = z_b.shape[0]
    wP = np.zeros((N, n))  # U^T stage: unknowns of the pivot rows of each step
    f = np.empty(2 * n + q)
    f[:n], f[2 * n:] = c_mesh[0], c_y
    f[n: 2 * n] = c_mesh[N]
    for i in range(1, N):
        Wi = W[i]
        v = c_mesh[i].copy()
        if i > 1:
            Wp = W[i - 1]
            for b in range(n):
                for a in range(n):
                    v[b] -= Wp[a, 2 * n + b] * wP[i - 1, a]
        for b in range(n):  # U_i^T w = v, U_i upper
            acc = v[b]
            for a in range(b):
                acc -= Wi[a, b] * wP[i, a]
            wP[i, b] = acc / Wi[b, b]
        for b in range(n):
            for a in range(n):
                f[b] -= Wi[a, n + b] * wP[i, a]
        for b in range(q):
            for a in range(n):
                f[2 * n + b] -= Wi[a, 3 * n + b] * wP[i, a]
    if N > 1:
        Wl = W[N - 1]
        for b in range(n):
            for a in range(n):
                f[n + b] -= Wl[a, 2 * n + b] * wP[N - 1, a]
    _lu_solve_transposed_vector(Mf, pivf, f)
    Rbar = f[:n].copy()
    for a in range(r):
        z_b[a] = f[n + a]
    wv = np.empty(2 * n)
    for i in range(N - 1, 0, -1):
        Wi = W[i]
        for c in range(n):
            acc = wP[i, c]
            for a in range(r):
                acc -= Lb[i, a, c] * z_b[a]
            wv[c] = acc
            wv[n + c] = Rbar[c]
        for c in range(n - 1, -1, -1):  # adjoint of the unit lower elimination
            acc = wv[c]
            for a in range(c + 1, 2 * n):
                acc -= Wi[a, c] * wv[a]
            wv[c] = acc
        for c in range(n - 1, -1, -1):  # adjoint of the row swaps
            p = ipiv[i, c]
            if p != c:
                wv[c], wv[p] = wv[p], wv[c]
        for a in range(n):
            Rbar[a], z_t[i, a] = wv[a], wv[n + a]
    z_t[0] = Rbar


@_jit
def solve(K, piv, F, B_int, W, ipiv, Lb, Mf, pivf, b, m):
    """``x`` with ``A x = b`` for the whole bordered collocation matrix; ``b`` (size,), ``m`` the
    collocation points per interval. Returns ``x`` (size,): node values node-major, then ``y``."""
    N, mn, nq = F.shape
    n = mn // m
    q = nq - n
    k = mn - n
    r = B_int.shape[0]
    nc = N * mn
    t = b[:nc].copy().reshape(N, mn)
    for i in range(N):
        _lu_solve_vector(K[i], piv[i], t[i])
    bottom = b[nc: nc + r].copy()
    for a in range(r):
        acc = bottom[a]
        for i in range(N):
            for j in range(k):
                acc -= B_int[a, i, j] * t[i, j]
        bottom[a] = acc
    t_end = np.empty((N, n))
    for i in range(N):
        for a in range(n):
            t_end[i, a] = t[i, k + a]
    mesh = np.empty((N + 1, n))
    y = np.empty(q)
    _condensed_solve(W, ipiv, Lb, Mf, pivf, t_end, bottom, mesh, y)
    x = np.empty(n * (N * m + 1) + q)
    for i in range(N):
        for a in range(n):
            x[i * mn + a] = mesh[i, a]
        for j in range(k):  # interior nodes: t_int - F_int [x_i, y]
            acc = t[i, j]
            for b_ in range(n):
                acc -= F[i, j, b_] * mesh[i, b_]
            for b_ in range(q):
                acc -= F[i, j, n + b_] * y[b_]
            x[i * mn + n + j] = acc
    for a in range(n):
        x[N * mn + a] = mesh[N, a]
    for b_ in range(q):
        x[N * mn + n + b_] = y[b_]
    return x


@_jit
def solve_transposed(K, piv, F, B_int, W, ipiv, Lb, Mf, pivf, b, m):
    """``x`` with ``A^T x = b`` for the whole bordered collocation matrix; ``b`` (size,): entries of
    the node values node-major, then of ``y``. Returns ``x`` (size,): the collocation rows, then the
    bottom rows."""
    N, mn, nq = F.shape
    n = mn // m
    q = nq - n
    k = mn - n
    r = B_int.shape[0]
    nX = n * (N * m + 1)
    c_mesh = np.empty((N + 1, n))
    c_y = b[nX: nX + q].copy()
    for i in range(N + 1):
        for a in range(n):
            c_mesh[i, a] = b[i * mn + a]
    for i in range(N):  # the interior nodes' entries through F_int
        for j in range(k):
            bij = b[i * mn + n + j]
            if bij != 0.0:
                for a in range(n):
                    c_mesh[i, a] -= bij * F[i, j, a]
                for a in range(q):
                    c_y[a] -= bij * F[i, j, n + a]
    z_t = np.empty((N, n))
    z_b = np.empty(r)
    _condensed_solve_transposed(W, ipiv, Lb, Mf, pivf, c_mesh, c_y, z_t, z_b)
    x = np.empty(N * mn + r)
    v = np.empty(mn)
    for i in range(N):
        for j in range(k):
            acc = b[i * mn + n + j]
            for a in range(r):
                acc -= z_b[a] * B_int[a, i, j]
            v[j] = acc
        for a in range(n):
            v[k + a] = z_t[i, a]
        _lu_solve_transposed_vector(K[i], piv[i], v)
        for a in range(mn):
            x[i * mn + a] = v[a]
    for a in range(r):
        x[N * mn + a] = z_b[a]
    return x


@_jit
def transfer_product(F, n):
    """The product ``M_{N-1} ... M_0`` of the intervals' transfer matrices ``M_i = -F[i, -n:, :n]``
    (``F`` as made by :func:`condense`): the monodromy matrix, (n, n)."""
    N, mn = F.shape[0], F.shape[1]
    k = mn - n
    M = np.eye(n)
    P = np.empty((n, n))
    for i in range(N):
        for a in range(n):
            for b in range(n):
                acc = 0.0
                for c in range(n):
                    acc -= F[i, k + a, c] * M[c, b]
                P[a, b] = acc
        M[:, :] = P
    return M
