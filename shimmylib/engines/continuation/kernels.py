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

__all__ = ["collocation_blocks", "condense", "condense_jacobian", "eliminate", "interval_maps", "rebordered",
           "solve", "solve_transposed", "transfer_product"]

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
def _forward(K, piv, v):
    """Overwrite ``v`` (m n, N), a column per interval, with the intervals' row operations (their
    row swaps, then the multipliers stored below the diagonal of the first ``k`` columns of ``K``
    (m n, width, N); ``k`` the number of columns of ``piv`` (N, k)), all intervals in step."""
    mn, N = v.shape
    k = piv.shape[1]
    for i in range(N):
        for c in range(k):
            p = piv[i, c]
            if p != c:
                v[c, i], v[p, i] = v[p, i], v[c, i]
    for c in range(k):
        vc = v[c]
        for a in range(c + 1, mn):
            va, Kac = v[a], K[a, c]
            for i in range(N):
                va[i] -= Kac[i] * vc[i]


@_jit
def _forward_transposed(K, piv, v):
    """The adjoint of :func:`_forward`: ``v`` (m n, N) overwritten with the transposed row
    operations."""
    mn, N = v.shape
    k = piv.shape[1]
    for c in range(k - 1, -1, -1):
        vc = v[c]
        for a in range(c + 1, mn):
            va, Kac = v[a], K[a, c]
            for i in range(N):
                vc[i] -= Kac[i] * va[i]
    for i in range(N):
        for c in range(k - 1, -1, -1):
            p = piv[i, c]
            if p != c:
                v[c, i], v[p, i] = v[p, i], v[c, i]


@_jit
def _eliminate_intervals(K, k, piv):
    """Gaussian elimination with partial pivoting of the first ``k`` columns of every interval's
    rows in place, all intervals in step: ``K`` (m n, width, N) holds the intervals' rows with the
    interval innermost, so that each row operation is one loop over the intervals (the arithmetic
    of :func:`_eliminate`, interval by interval); the row swaps go to ``piv`` (N, k). Returns
    ``(status, sign)``: status 1 if a pivot is exactly zero or not finite; the sign that of the
    product of the intervals' ``det U_i`` times the swaps' parity."""
    rows, width, N = K.shape
    inv, lac = np.empty(N), np.empty(N)
    sign = 1.0
    for c in range(k):
        for i in range(N):
            p, big = c, abs(K[c, c, i])
            for a in range(c + 1, rows):
                t = abs(K[a, c, i])
                if t > big:
                    p, big = a, t
            piv[i, c] = p
            if not (big > 0.0 and math.isfinite(big)):  # zero, or a NaN or infinite pivot
                return 1, 0.0
            if p != c:
                sign = -sign
                for b in range(width):
                    K[c, b, i], K[p, b, i] = K[p, b, i], K[c, b, i]
            if K[c, c, i] < 0.0:
                sign = -sign
            inv[i] = 1.0 / K[c, c, i]
        Kc = K[c]
        for a in range(c + 1, rows):
            Ka = K[a]
            for i in range(N):
                lac[i] = Ka[c, i] * inv[i]
                Ka[c, i] = lac[i]
            for b in range(c + 1, width):
                Kab, Kcb = Ka[b], Kc[b]
                for i in range(N):
                    Kab[i] -= lac[i] * Kcb[i]
    return 0, sign


@_jit
def condense(A, C, K, piv):
    """Condense every interval: eliminate its interior unknowns from its collocation rows.

    ``A`` (N, m n, (m + 1) n) collocation blocks, ``C`` (N, m n, q) their columns of the scalar
    unknowns; out: ``K`` (m n, k + 2 n + q, N), interval ``i``'s rows ``K[:, :, i]`` after Gaussian
    elimination with partial pivoting of the columns of its interior nodes (columns: interior
    nodes, first node, last node, scalars; rows ``0..k-1`` the pivot rows, upper triangular in the
    interior columns, with the multipliers below the diagonal; rows ``k..mn-1`` the interval's
    condensed equations in its first and last node and the scalars), ``piv`` (N, k) the row swaps.
    Returns ``(status, sign)``, the sign that of ``prod_i det U_i`` times the swaps' parity.
    """
    N, mn, width = A.shape
    n = width - mn
    q = C.shape[2]
    k = mn - n
    for a in range(mn):
        for i in range(N):
            for b in range(k):
                K[a, b, i] = A[i, a, n + b]
            for b in range(n):
                K[a, k + b, i] = A[i, a, b]
                K[a, k + n + b, i] = A[i, a, mn + b]
            for b in range(q):
                K[a, k + 2 * n + b, i] = C[i, a, b]
    return _eliminate_intervals(K, k, piv)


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
def condense_jacobian(J, T, Dh, L, C, K, piv):
    """:func:`condense` of the blocks of :func:`collocation_blocks`, written straight into the
    elimination's rows (no array of all blocks); the same outputs, bit for bit."""
    N, m, n = J.shape[0], J.shape[1], J.shape[2]
    q = C.shape[2]
    k = (m - 1) * n
    for c in range(m):
        for j in range(m + 1):  # node j's columns: interior nodes first, then the first and last node
            c0 = k if j == 0 else k + n if j == m else (j - 1) * n
            tl = T * L[c, j]
            for a in range(n):
                for b in range(n):
                    row = K[c * n + a, c0 + b]
                    for i in range(N):  # as _block
                        v = -tl * J[i, c, a, b]
                        if a == b:
                            v += Dh[i, c, j]
                        row[i] = v
        for a in range(n):
            for b in range(q):
                row = K[c * n + a, k + 2 * n + b]
                for i in range(N):
                    row[i] = C[i, c * n + a, b]
    return _eliminate_intervals(K, k, piv)


@_jit
def rebordered(K, piv, C):
    """``K`` of :func:`condense` for other scalar columns ``C`` (N, m n, q'): the columns of the
    nodes are kept and the intervals' row operations applied to ``C``; returns
    (m n, k + 2 n + q', N)."""
    mn, N = K.shape[0], K.shape[2]
    k = piv.shape[1]
    kn = k + 2 * (mn - k)
    q = C.shape[2]
    out = np.empty((mn, kn + q, N))
    out[:, :kn] = K[:, :kn]
    v = np.empty((mn, N))
    for b in range(q):
        for a in range(mn):
            for i in range(N):
                v[a, i] = C[i, a, b]
        _forward(K, piv, v)
        out[:, kn + b] = v
    return out


@_jit
def _bottom_interior(K, B_int, Bc, Bcy):
    """Eliminate the bottom rows' entries in the interior nodes with the intervals' pivot rows:
    ``B_int`` (r, k, N) is overwritten with the multipliers, ``Bc`` (r, N + 1, n) and ``Bcy``
    (r, q), the entries in the mesh points and the scalars, are updated."""
    r, k, N = B_int.shape
    n, q = Bc.shape[2], Bcy.shape[1]
    first, last = np.empty((n, N)), np.empty((n, N))
    for a in range(r):
        v = B_int[a]
        if not np.any(v != 0.0):
            continue
        for c in range(k):  # v <- v U^{-1}, interval by interval
            vc, Kc = v[c], K[c]
            for i in range(N):
                vc[i] /= Kc[c, i]
            for b in range(c + 1, k):
                vb, Kcb = v[b], Kc[b]
                for i in range(N):
                    vb[i] -= vc[i] * Kcb[i]
        first[:, :], last[:, :] = 0.0, 0.0
        for c in range(k):
            vc, Kc = v[c], K[c]
            for b in range(n):
                f, g, Kf, Kg = first[b], last[b], Kc[k + b], Kc[k + n + b]
                for i in range(N):
                    f[i] += vc[i] * Kf[i]
                    g[i] += vc[i] * Kg[i]
            for b in range(q):
                Ky = Kc[k + 2 * n + b]
                acc = 0.0
                for i in range(N):
                    acc += vc[i] * Ky[i]
                Bcy[a, b] -= acc
        for i in range(N):
            for b in range(n):
                Bc[a, i, b] -= first[b, i]
                Bc[a, i + 1, b] -= last[b, i]


@_jit
def eliminate(K, B_int, B_mesh, B_y, W, ipiv, Lb, Mf, pivf):
    """Structured elimination of the condensed system, in the mesh-point values and the scalars.

    The system: the intervals' condensed equations ``Fe_i x_i + Ge_i x_{i+1} + He_i y = t_i`` (the
    last ``n`` rows of interval ``i`` in ``K`` of :func:`condense`), ``i = 0..N-1``, and ``r`` bottom rows
    ``sum_j Bc[:, j] x_j + Bcy y = b``, the bottom rows of the whole matrix with their entries in
    the interior nodes eliminated by the intervals' pivot rows: ``B_int`` (r, k, N), ``B_mesh``
    (r, N + 1, n) and ``B_y`` (r, q) are their entries in the interior nodes, the mesh points and
    ``y``; ``B_int`` is overwritten with the multipliers of that elimination (:func:`solve` takes
    them).
    The mesh points ``x_1 .. x_{N-1}`` are eliminated in turn, each from a window of ``2 n`` rows
    (the running equation left by the previous step and condensed equation ``i``) with partial
    pivoting, and from the bottom rows; what is left is a dense system in ``(x_0, x_N, y)``.

    Out: ``W`` (N, 2 n, 3 n + q) the window
    of step ``i`` after elimination (columns ``x_i, x_0, x_{i+1}, y``; rows ``0..n-1`` the pivot rows
    with the unit lower factor below their diagonal, rows ``n..2n-1`` the multipliers and the running
    equation), ``ipiv`` (N, n), ``Lb`` (N, r, n) the bottom rows' multipliers, ``Mf`` (2 n + q, 2 n + q)
    the LU factors of the final system (columns ``x_0, x_N, y``; rows the running equation, then the
    bottom rows) and ``pivf``. Returns ``(status, sign of det)`` of the condensed matrix with columns
    ``x_0, ..., x_N, y`` and rows ``t_0, ..., t_{N-1}, b``.
    """
    mn, N = K.shape[0], K.shape[2]
    r, q = B_y.shape
    n = B_mesh.shape[2]
    k = mn - n
    Bc = B_mesh.copy()
    Bcy = B_y.copy()
    _bottom_interior(K, B_int, Bc, Bcy)
    R = np.empty((n, 2 * n + q))  # running equation: columns x_i, x_0, y
    none = np.empty((2 * n, 0))  # (the windows carry no other columns)
    Bb = np.empty((r, 2 * n + q))  # bottom rows: columns x_i, x_0, y
    for a in range(n):
        for b in range(n):
            R[a, b] = K[k + a, k + n + b, 0]
            R[a, n + b] = K[k + a, k + b, 0]
        for b in range(q):
            R[a, 2 * n + b] = K[k + a, k + 2 * n + b, 0]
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
                Wi[n + a, b] = K[k + a, k + b, i]
                Wi[n + a, n + b] = 0.0
                Wi[n + a, 2 * n + b] = K[k + a, k + n + b, i]
            for b in range(q):
                Wi[a, 3 * n + b] = R[a, 2 * n + b]
                Wi[n + a, 3 * n + b] = K[k + a, k + 2 * n + b, i]
        status, s = _eliminate(Wi, n, ipiv[i], none)
        if status:
            return status, 0.0
        sign *= s
        # the bottom rows: eliminate x_i with the pivot rows; their x_{i+1} entries start from Bc
        for a in range(r):
            nonzero = False
            for c in range(n):
                lac = Bb[a, c] / Wi[c, c]
                Lb[i, a, c] = lac
                if lac != 0.0:
                    nonzero = True
                    for b in range(c + 1, n):
                        Bb[a, b] -= lac * Wi[c, b]
            if not nonzero:  # a row without x_i (a boundary row): only its x_{i+1} entries move in
                for b in range(n):
                    Bb[a, b] = Bc[a, i + 1, b]
                continue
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
def solve(K, piv, Lint, W, ipiv, Lb, Mf, pivf, b):
    """``x`` with ``A x = b`` for the whole bordered collocation matrix; ``b`` (size,); ``Lint`` the
    bottom rows' multipliers of :func:`eliminate`. Returns ``x`` (size,): node values node-major,
    then ``y``."""
    mn, width, N = K.shape
    r, k = Lint.shape[0], Lint.shape[1]
    n = mn - k
    q = width - k - 2 * n
    t = np.empty((mn, N))
    for i in range(N):
        for a in range(mn):
            t[a, i] = b[i * mn + a]
    _forward(K, piv, t)
    bottom = b[N * mn: N * mn + r].copy()
    for a in range(r):
        acc = bottom[a]
        for c in range(k):
            La, tc = Lint[a, c], t[c]
            for i in range(N):
                acc -= La[i] * tc[i]
        bottom[a] = acc
    t_end = np.empty((N, n))
    for i in range(N):
        for a in range(n):
            t_end[i, a] = t[k + a, i]
    mesh = np.empty((N + 1, n))
    y = np.empty(q)
    _condensed_solve(W, ipiv, Lb, Mf, pivf, t_end, bottom, mesh, y)
    first, last = np.empty((n, N)), np.empty((n, N))  # the mesh points, by interval
    for i in range(N):
        for a in range(n):
            first[a, i], last[a, i] = mesh[i, a], mesh[i + 1, a]
    for c in range(k - 1, -1, -1):  # interior nodes: back substitution in the pivot rows
        tc, Kc = t[c], K[c]
        for a in range(n):
            Kf, Kg, f, g = Kc[k + a], Kc[k + n + a], first[a], last[a]
            for i in range(N):
                tc[i] -= Kf[i] * f[i] + Kg[i] * g[i]
        for a in range(q):
            Ky, ya = Kc[k + 2 * n + a], y[a]
            for i in range(N):
                tc[i] -= Ky[i] * ya
        for a in range(c + 1, k):
            Ka, ta = Kc[a], t[a]
            for i in range(N):
                tc[i] -= Ka[i] * ta[i]
        Kcc = Kc[c]
        for i in range(N):
            tc[i] /= Kcc[i]
    x = np.empty(N * mn + n + q)
    for i in range(N):
        for a in range(n):
            x[i * mn + a] = mesh[i, a]
        for c in range(k):
            x[i * mn + n + c] = t[c, i]
    for a in range(n):
        x[N * mn + a] = mesh[N, a]
    for a in range(q):
        x[N * mn + n + a] = y[a]
    return x


@_jit
def solve_transposed(K, piv, Lint, W, ipiv, Lb, Mf, pivf, b):
    """``x`` with ``A^T x = b`` for the whole bordered collocation matrix; ``b`` (size,): entries of
    the node values node-major, then of ``y``. Returns ``x`` (size,): the collocation rows, then the
    bottom rows."""
    mn, width, N = K.shape
    r, k = Lint.shape[0], Lint.shape[1]
    n = mn - k
    q = width - k - 2 * n
    s = np.empty((mn, N))  # rows 0..k-1: the pivot rows' unknowns, U_i^T s_i = the interior entries
    for i in range(N):
        for c in range(k):
            s[c, i] = b[i * mn + n + c]
    for c in range(k):
        sc = s[c]
        for a in range(c):
            Kac, sa = K[a, c], s[a]
            for i in range(N):
                sc[i] -= Kac[i] * sa[i]
        Kcc = K[c, c]
        for i in range(N):
            sc[i] /= Kcc[i]
    first, last = np.zeros((n, N)), np.zeros((n, N))
    c_y = b[N * mn + n: N * mn + n + q].copy()
    for c in range(k):
        sc, Kc = s[c], K[c]
        for a in range(n):
            f, g, Kf, Kg = first[a], last[a], Kc[k + a], Kc[k + n + a]
            for i in range(N):
                f[i] += Kf[i] * sc[i]
                g[i] += Kg[i] * sc[i]
        for a in range(q):
            Ky = Kc[k + 2 * n + a]
            acc = 0.0
            for i in range(N):
                acc += Ky[i] * sc[i]
            c_y[a] -= acc
    c_mesh = np.empty((N + 1, n))
    for i in range(N + 1):
        for a in range(n):
            c_mesh[i, a] = b[i * mn + a]
    for i in range(N):
        for a in range(n):
            c_mesh[i, a] -= first[a, i]
            c_mesh[i + 1, a] -= last[a, i]
    z_t = np.empty((N, n))
    z_b = np.empty(r)
    _condensed_solve_transposed(W, ipiv, Lb, Mf, pivf, c_mesh, c_y, z_t, z_b)
    for c in range(k):
        sc = s[c]
        for a in range(r):
            La, za = Lint[a, c], z_b[a]
            for i in range(N):
                sc[i] -= za * La[i]
    for i in range(N):
        for a in range(n):
            s[k + a, i] = z_t[i, a]
    _forward_transposed(K, piv, s)
    x = np.empty(N * mn + r)
    for i in range(N):
        for a in range(mn):
            x[i * mn + a] = s[a, i]
    for a in range(r):
        x[N * mn + a] = z_b[a]
    return x


@_jit
def _transfer(K, i, n, G, M):
    """The transfer matrix ``M_i = -G_i^{-1} F_i`` (n, n) into ``M`` of interval ``i`` of ``K`` (of
    :func:`condense`), its condensed equations ``F_i x_i + G_i x_{i+1} + ... = 0``; ``G`` (n, n)
    is scratch. Returns 1 (``M`` not written) if ``G_i`` is exactly singular."""
    k = K.shape[0] - n
    for a in range(n):
        for b in range(n):
            G[a, b] = K[k + a, k + n + b, i]
            M[a, b] = -K[k + a, k + b, i]
    status, _ = _eliminate(G, n, np.empty(n, dtype=np.int64), M)
    if status:
        return status
    for c in range(n - 1, -1, -1):  # back substitution
        inv = 1.0 / G[c, c]
        for b in range(n):
            M[c, b] *= inv
        for a in range(c):
            gac = G[a, c]
            for b in range(n):
                M[a, b] -= gac * M[c, b]
    return 0


@_jit
def transfer_product(K, n):
    """The product ``M_{N-1} ... M_0`` of the intervals' transfer matrices (``K`` as made by
    :func:`condense`; see :func:`_transfer`): the monodromy matrix, (n, n); NaN where a transfer
    matrix does not exist (a ``G_i`` exactly singular)."""
    N = K.shape[2]
    M = np.eye(n)
    P = np.empty((n, n))
    Mi, G = np.empty((n, n)), np.empty((n, n))
    for i in range(N):
        if _transfer(K, i, n, G, Mi):
            return np.full((n, n), np.nan)
        for a in range(n):
            for b in range(n):
                acc = 0.0
                for c in range(n):
                    acc += Mi[a, c] * M[c, b]
                P[a, b] = acc
        M[:, :] = P
    return M


@_jit
def interval_maps(K, n):
    """The maps from the first node of each interval to its other nodes, (N, m, n, n) (``K`` as made
    by :func:`condense`): the last node's is the transfer matrix ``M_i`` (:func:`_transfer`), the
    interior nodes' ``-U_i^{-1} (P0_i + P1_i M_i)`` from the pivot rows (``P0_i``, ``P1_i`` their
    entries in the first and last node); NaN where a ``G_i`` is exactly singular."""
    mn, N = K.shape[0], K.shape[2]
    k = mn - n
    m = mn // n
    out = np.empty((N, m, n, n))
    Mi, G = np.empty((n, n)), np.empty((n, n))
    Z = np.empty((k, n))
    for i in range(N):
        if _transfer(K, i, n, G, Mi):
            out[i] = np.nan
            continue
        for c in range(k - 1, -1, -1):
            for b in range(n):
                acc = -K[c, k + b, i]
                for a in range(n):
                    acc -= K[c, k + n + a, i] * Mi[a, b]
                for a in range(c + 1, k):
                    acc -= K[c, a, i] * Z[a, b]
                Z[c, b] = acc / K[c, c, i]
        for j in range(m - 1):
            for a in range(n):
                for b in range(n):
                    out[i, j, a, b] = Z[j * n + a, b]
        out[i, m - 1] = Mi
    return out
