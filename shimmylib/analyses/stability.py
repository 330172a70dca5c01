"""Linear stability of the trivial equilibrium x = 0 (Eqs. 5-9 and 12).

At x = 0 the Jacobian is affine in the towing velocity, ``J0(V) = A + V B`` (V appears only in the
alpha' row), so every coefficient of the characteristic polynomial

    det(lambda I - J0(V)) = a_n lambda^n + ... + a_1 lambda + a_0,   a_n = 1,

is affine in V, and the Hurwitz determinant Delta_{n-1}(V) is a polynomial in V of degree at most
n - 1. Stability can change only where a real eigenvalue crosses zero (a_0(V) = 0) or a complex pair
crosses the imaginary axis (Delta_{n-1}(V) = 0); the positive real roots of these two polynomials
are therefore the exact stability boundaries, and the Routh-Hurwitz test between consecutive roots
decides which segments are unstable. No scanning in V is involved.

Every answer is also checked: :func:`unstable_intervals` compares the Hurwitz verdict on each piece
with the eigenvalues at three points inside it and requires the growth rate to vanish at every end
where the verdict changes; the outcome is a :class:`Certificate` on the result (``CERTIFIED``,
``MARGINAL`` where a piece is neutral to rounding, ``FAILED`` where the two methods disagree), never a
silent wrong answer. Multiple and nearly multiple roots are handled on purpose by :func:`real_roots`
(a double root of Delta_{n-1} is a boundary when two complex pairs cross the axis together, which an
undamped absorber produces).

Every function of the paper wheel's :class:`Params` here accepts a ``grid`` mapping of parameter
names to broadcastable arrays, so a chart over (V, e) or a map over (k_a, c_a) is one vectorised call.

Any wheel model
---------------
:func:`unstable_speeds` is the one entry point for a :class:`~shimmylib.models.wheel_model.WheelModel`:
where the model's Jacobian at the straight run is affine in V (its structural fact
``jacobian_affine_in_V``) the boundaries are the exact Hurwitz roots above (for the paper wheel the
characteristic polynomial of :func:`characteristic_polynomial`, for another model one generated from
its SymPy field, its coefficients polynomials in V); otherwise the eigenvalue-abscissa method of
:mod:`shimmylib.analyses.abscissa` on a speed grid. Either way the answer is an :class:`UnstableSet`:
the :class:`~shimmylib.engines.intervals.IntervalSet` of unstable speeds, the
:class:`StabilityMethod` that found it and its :class:`Certificate`.
"""

from __future__ import annotations

import enum
import functools
import hashlib
import itertools
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Mapping

import numpy as np
from numpy.typing import ArrayLike

from ..engines.checks import choose
from ..engines.presets import Checked, integer, setting
from ..engines.codegen import compile_array
from ..engines.intervals import IntervalSet
from ..engines.system import System
from ..models.towed_wheel import jacobian, parameter_values, symbolic_model, system
from ..models.parameters import Params, check_params, check_speed_grid, check_velocities
from ..models.wheel_model import WheelModel, check_model
from . import abscissa

if TYPE_CHECKING:
    import sympy as sp

__all__ = ["equilibrium_jacobian", "eigenvalues", "characteristic_polynomial", "hurwitz_minors",
           "is_stable", "boundary_polynomials", "real_roots", "unstable_segments", "certify_segments",
           "unstable_range", "unstable_intervals", "UnstableSet", "StabilityMethod", "unstable_speeds", "is_paper_wheel",
           "HURWITZ_MAX_STATES", "Certificate",
           "wheel_boundaries_closed_form", "trail_stable_for_all_V", "trail_widest_unstable",
           "eigenvalue_chart", "eigenvalue_agreement", "closed_form_deviation", "ChartResolution",
           "CHART_RESOLUTION", "chart_resolution", "NEAR_REAL_RTOL", "COEFFICIENT_RANGE"]

Grid = Mapping[str, ArrayLike] | None

#: A complex root ``z`` with ``|Im z| <= NEAR_REAL_RTOL |z|`` is taken as a (nearly) multiple real root:
#: rounding splits a double root into such a pair (relative size about 1e-8), a quadruple one into
#: pairs of about 1e-4. Taking too many candidates is harmless (a piece is split in two with the same
#: verdict); missing one is not.
NEAR_REAL_RTOL = 1e-3

#: Coefficients of the characteristic polynomial must lie within ``[1 / COEFFICIENT_RANGE,
#: COEFFICIENT_RANGE]`` in magnitude (or be exactly zero): the Hurwitz determinants multiply up to
#: n - 1 of them, which must neither overflow nor underflow in double precision.
COEFFICIENT_RANGE = 1e60

_CANCEL = 64 * np.finfo(float).eps  # relative size of a determinant coefficient that is rounding only
_NOISE = 1e-9  # growth rates below this times max |lambda| are rounding (eigenvalue certification)
_END_RTOL = 1e-8  # growth rate at an interval end, relative to max |lambda|, that certifies the end
_CHARPOLY_VERSION = 2  # bump when the symbolic construction of the coefficients changes
_MODEL_CHARPOLY_VERSION = 1  # the same, for the characteristic polynomial of any model (_model_charpoly)

#: The largest model (number of states) that :func:`unstable_speeds` gives the exact Hurwitz route:
#: the symbolic characteristic polynomial and the Hurwitz determinant grow too fast beyond it (a
#: semi-discretised tyre has tens of states), and the abscissa method is used instead.
HURWITZ_MAX_STATES = 8


class Certificate(enum.IntEnum):
    """How far a computed interval set is confirmed by an independent eigenvalue check (larger is worse).

    ``CERTIFIED``: on every piece the eigenvalues at three interior points have a growth rate clear of
    rounding (``|Re lambda| > 1e-9 max |lambda|``) with the sign of the Hurwitz verdict, and the growth
    rate vanishes (to ``1e-8 max |lambda|``) at every end where the verdict changes.
    ``MARGINAL``: as above, except that on some piece the growth rate is within rounding of zero at
    every probe (a nearly neutral mode, e.g. a thin interval at a near-double root or an undamped
    system); there the Hurwitz verdict stands alone.
    ``FAILED``: the eigenvalues contradict the Hurwitz verdict, or an end is not a zero of the growth
    rate; the interval set must not be trusted.

    For the abscissa method (:class:`StabilityMethod`) the same rules check its verdict between the
    grid speeds and its solved ends.
    """

    CERTIFIED = 0
    MARGINAL = 1
    FAILED = 2


# --------------------------------------------------------------------------- Jacobian at x = 0
def equilibrium_jacobian(p: Params, V: ArrayLike, grid: Grid = None) -> np.ndarray:
    """Jacobian at the trivial equilibrium (matrix A of Eq. 5 or B of Eq. 12); shape ``(n, n, ...)``.

    Raises :class:`TypeError` or :class:`ValueError` naming V unless every V is finite and positive.
    """
    check_params(p)
    V = check_velocities(V)
    shape = np.broadcast_shapes(V.shape, *(np.shape(v) for v in (grid or {}).values()))
    return jacobian(np.zeros((p.n_states,) + shape), V, p, grid)


def eigenvalues(p: Params, V: ArrayLike, grid: Grid = None) -> np.ndarray:
    """Eigenvalues of the equilibrium Jacobian; shape ``(..., n)`` (batched LAPACK, no loops)."""
    check_params(p)
    J = equilibrium_jacobian(p, V, grid)
    return np.linalg.eigvals(np.moveaxis(J, (0, 1), (-2, -1)))


# --------------------------------------------------------------------------- characteristic polynomial
def _charpoly_affine(n: int):
    """The generated coefficients of :func:`_charpoly_for` for the wheel of ``n`` states, cached under the
    wheel's current expression key (so a model entry found stale in this process is not served)."""
    return _charpoly_for(n, system(n).key)


@functools.cache
def _charpoly_for(n: int, model_key: str):
    """Generated coefficients ``c[k][j]`` of ``V**j`` in ``a_{n-k}``, ``k = 0..n``, ``j = 0, 1``.

    Arguments: the model's parameters, then ``e - a``. The trail and the contact half-length enter the
    equilibrium Jacobian only as ``e - a``; writing the coefficients in that difference (computed
    once, exactly when ``e`` and ``a`` are close) makes every term that vanishes at ``e = a`` exactly
    zero, so that a root at V = 0 stays at 0 instead of becoming 1e-19.
    """
    def args() -> tuple:  # the model's parameters and e - a, built only if the code is generated
        import sympy as sp

        return (*symbolic_model(n).params, sp.Symbol("e_minus_a", real=True))

    def build() -> sp.Array:
        import sympy as sp

        model = symbolic_model(n)
        q = dict(zip(model.param_names, model.params))
        J0 = model.jacobian.subs({s: 0 for s in model.x}).subs(q["a"], q["e"] - args()[-1])
        flat = []
        for c in J0.charpoly(sp.Symbol("lambda")).all_coeffs():
            poly = sp.Poly(sp.expand(c), model.V)
            if poly.degree() > 1:
                raise AssertionError("the characteristic polynomial must be affine in V")
            flat += [poly.coeff_monomial(1), poly.coeff_monomial(model.V)]
        return sp.Array(flat)

    key = f"stability_charpoly_{_CHARPOLY_VERSION}_{model_key}"
    return compile_array(args, None, key=key, build=build)


def characteristic_polynomial(p: Params, grid: Grid = None) -> np.ndarray:
    """Coefficients of the characteristic polynomial as affine functions of V.

    Returns ``c`` of shape ``(n + 1, 2, ...)`` with ``a_{n-k}(V) = c[k, 0] + V c[k, 1]``; ``k = 0``
    is the leading coefficient (always 1). For the wheel alone these are Eq. (7).

    Raises
    ------
    ValueError
        If a coefficient is not finite or lies outside :data:`COEFFICIENT_RANGE` (for example masses or
        inertias of 1e100): the exact boundaries cannot be computed in double precision then.
    """
    values = parameter_values(p, grid)
    flat = _charpoly_affine(p.n_states)(*values.values(), values["e"] - values["a"])
    c = flat.reshape((p.n_states + 1, 2) + flat.shape[1:])
    size = np.abs(c[c != 0])
    if not np.all(np.isfinite(c)) or (size.size and (size.max() > COEFFICIENT_RANGE
                                                     or size.min() < 1.0 / COEFFICIENT_RANGE)):
        raise ValueError(f"the parameters give characteristic-polynomial coefficients of magnitude "
                         f"{size.min():.1e} to {size.max():.1e}, outside [1e-60, 1e60] where the exact "
                         f"stability test is valid in double precision; rescale the model (for example "
                         f"masses, inertias or stiffnesses of order 1e100)")
    return c


def _at(c: np.ndarray, V: ArrayLike) -> np.ndarray:
    """Evaluate coefficients ``c`` (shape ``(n + 1, d + 1, ...)``, polynomials in V lowest power first
    on axis 1) at V: shape ``(n + 1, ...)``, highest power of lambda first.

    ``V`` broadcasts against the grid axes of ``c`` (aligned on the right, as NumPy does).
    """
    V = np.asarray(V, dtype=float)
    grid = c.shape[2:]
    pad = (1,) * max(0, V.ndim - len(grid))
    return _horner(c.reshape(c.shape[:2] + pad + grid), V)


def _horner(c: np.ndarray, V: np.ndarray) -> np.ndarray:
    """``sum_j c[:, j] V**j`` by Horner's rule (for ``d = 1`` exactly ``c[:, 0] + V c[:, 1]``)."""
    out = c[:, -1]
    for j in range(c.shape[1] - 2, -1, -1):
        out = out * V + c[:, j]
    return out


def _hurwitz_matrix(a: list, order: int) -> list[list]:
    """The ``order x order`` leading Hurwitz matrix of ``a = [a_n, ..., a_0]`` (entries may be arrays)."""
    n = len(a) - 1
    coef = lambda k: a[n - k] if 0 <= k <= n else 0.0  # a_k
    return [[coef(n - 1 - 2 * i + j) for j in range(order)] for i in range(order)]


def hurwitz_minors(a: ArrayLike) -> np.ndarray:
    """Leading Hurwitz determinants Delta_1..Delta_n of polynomials ``a`` (shape ``(n + 1, ...)``).

    Returns shape ``(n, ...)``. A polynomial with ``a_n > 0`` is Hurwitz-stable (all roots in the open
    left half plane) if and only if all these minors are positive.
    """
    a = np.asarray(a, dtype=float)
    return np.stack([_hurwitz_det(a, order) for order in range(1, a.shape[0])])


def is_stable(p: Params, V: ArrayLike, grid: Grid = None) -> np.ndarray:
    """Routh-Hurwitz verdict: True where the trivial equilibrium is asymptotically stable.

    Raises :class:`TypeError` (None, strings, booleans) or :class:`ValueError` (NaN, infinite, zero or
    negative values) naming V.
    """
    check_params(p)
    V = check_velocities(V)
    a = _at(characteristic_polynomial(p, grid), V)
    return np.all(hurwitz_minors(a) > 0, axis=0) & (a[0] > 0)


# --------------------------------------------------------------------------- exact boundaries in V
def _poly_mul(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Product of polynomials in V stored lowest power first on axis 0."""
    out = np.zeros((u.shape[0] + v.shape[0] - 1,) + np.broadcast_shapes(u.shape[1:], v.shape[1:]))
    for i in range(u.shape[0]):
        for j in range(v.shape[0]):
            out[i + j] = out[i + j] + u[i] * v[j]
    return out


def _poly_det(M: list[list]) -> np.ndarray:
    """Determinant (Leibniz expansion) of a small matrix of polynomials in V, lowest power first."""
    m = len(M)
    total = None
    for perm in itertools.permutations(range(m)):
        sign = (-1) ** sum(1 for i in range(m) for j in range(i + 1, m) if perm[i] > perm[j])
        term = functools.reduce(_poly_mul, (M[i][perm[i]] for i in range(m)))
        total = sign * term if total is None else _pad_add(total, sign * term)
    return total


def _term_size(M: list[list]) -> np.ndarray:
    """Sum over the Leibniz terms of ``|product of entries|`` for a matrix of numbers (arrays)."""
    m = len(M)
    return sum(functools.reduce(np.multiply, (np.abs(M[i][perm[i]]) for i in range(m)))
               for perm in itertools.permutations(range(m)))


def _pad_add(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    k = max(u.shape[0], v.shape[0])
    pad = lambda w: np.concatenate([w, np.zeros((k - w.shape[0],) + w.shape[1:])]) if w.shape[0] < k else w
    return pad(u) + pad(v)


def _boundary_polynomials(c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(a_0, Delta_{n-1})`` in V of coefficients ``c`` (n + 1, d + 1, ...), lowest power first."""
    n = c.shape[0] - 1
    zero = np.zeros_like(c[0])
    H = _hurwitz_matrix([c[k] for k in range(n + 1)], n - 1)  # entries a_n .. a_0, each (d + 1, ...)
    H = [[entry if isinstance(entry, np.ndarray) else zero for entry in row] for row in H]
    delta = _poly_det(H)
    # the constant and leading coefficients are the determinants of the constant and top parts: where
    # their terms cancel to rounding they are zero (a root at V = 0, a lower degree), exactly
    for k, j in ((0, 0), (-1, -1)):
        size = _term_size([[entry[j] for entry in row] for row in H])
        delta[k] = np.where(np.abs(delta[k]) <= _CANCEL * size, 0.0, delta[k])
    return c[n], delta


def boundary_polynomials(p: Params, grid: Grid = None) -> tuple[np.ndarray, np.ndarray]:
    """``(a_0(V), Delta_{n-1}(V))`` as polynomial coefficients in V, lowest power first on axis 0.

    A constant or leading coefficient of Delta_{n-1} whose terms cancel to rounding (below ``64 eps``
    times the sum of their absolute values) is set to exactly zero, so that structural zeros (a root
    at V = 0, a lower degree) are exact.
    """
    return _boundary_polynomials(characteristic_polynomial(p, grid))


def real_roots(coef: ArrayLike, positive: bool = True) -> np.ndarray:
    """Real roots of batched polynomials, with multiple and nearly multiple roots handled on purpose.

    This is the one polynomial root finder of the stability and Hopf analyses.

    1. Exact zero coefficients are deflated (a zero constant term is a root at exactly 0, a zero
       leading term lowers the degree); the rest are companion-matrix eigenvalues (batched LAPACK).
    2. A complex root with ``|Im z| <= NEAR_REAL_RTOL |z|`` is a (nearly) multiple real root split by
       rounding: it is kept at its real part, once per conjugate pair (the centre of the cluster, which
       is far better conditioned than either root).
    3. Each candidate where the polynomial changes sign within ``1e-7`` relative is polished by Newton
       steps kept inside that bracket (bisection when a step leaves it), to double precision; an
       even-multiplicity root or a cluster is left at its centre, never moved by Newton steps.

    Parameters
    ----------
    coef : array_like, shape (d + 1, ...)
        Polynomial coefficients, lowest power first on axis 0; the other axes are a batch.
    positive : bool
        Keep only roots ``> 0`` (a root at exactly 0 is dropped).

    Returns
    -------
    ndarray, shape (..., d)
        The roots, sorted, distinct, NaN-padded at the end.

    Examples
    --------
    >>> real_roots([-2.0, 1.0, 1.0], positive=False).tolist()  # V**2 + V - 2 = (V - 1)(V + 2)
    [-2.0, 1.0]
    >>> real_roots([1.0, -2.0, 1.0]).tolist()  # (V - 1)**2: one root, at its centre
    [1.0, nan]
    """
    coef = np.asarray(coef, dtype=float)
    deg, batch = coef.shape[0] - 1, coef.shape[1:]
    flat = coef.reshape(deg + 1, -1).T  # (N, deg + 1), lowest power first
    scale = np.max(np.abs(flat), axis=1, keepdims=True)
    flat = flat / np.where(scale > 0, scale, 1.0)
    nonzero = flat != 0
    low = np.argmax(nonzero, axis=1)
    high = deg - np.argmax(nonzero[:, ::-1], axis=1)
    roots = np.full((flat.shape[0], deg), np.nan + 0j)
    for code in np.unique(low * (deg + 1) + high):
        lo_, hi_ = divmod(int(code), deg + 1)
        rows = (low == lo_) & (high == hi_) & nonzero.any(axis=1)
        m = hi_ - lo_
        if m > 0 and rows.any():
            f = flat[rows, lo_: hi_ + 1]
            comp = np.zeros((f.shape[0], m, m))
            comp[:, 0, :] = -f[:, -2::-1] / f[:, -1:]
            comp[:, np.arange(1, m), np.arange(m - 1)] = 1.0
            roots[np.ix_(rows, np.arange(m))] = np.linalg.eigvals(comp)
        if lo_ > 0 and not positive:
            roots[np.ix_(rows, np.arange(m, m + 1))] = 0.0  # the deflated root at 0 (listed once)
    near_real = np.abs(roots.imag) <= NEAR_REAL_RTOL * np.abs(roots)
    cand = np.where(near_real, roots.real, np.nan)
    if positive:
        cand = np.where(cand > 0, cand, np.nan)
    if deg > 1:  # a linear root -c_0 / c_1 is already correctly rounded
        cand = _polish(flat, _distinct(cand))
    return _distinct(cand).reshape(batch + (deg,))


def _distinct(x: np.ndarray) -> np.ndarray:
    """Sort along the last axis and replace repeated values by NaN (moved to the end)."""
    x = np.sort(x, axis=-1)
    repeat = np.concatenate([np.zeros_like(x[..., :1], bool), x[..., 1:] == x[..., :-1]], axis=-1)
    return np.sort(np.where(repeat, np.nan, x), axis=-1)


def _polish(flat: np.ndarray, x: np.ndarray, steps: int = 8) -> np.ndarray:
    """Safeguarded Newton on the polynomials ``flat`` (N, d + 1) from the candidates ``x`` (N, K).

    Only a candidate with a sign change in ``x (1 +- 1e-7)`` moves, and never out of that bracket;
    the iteration runs on those candidates only and stops when none moves.
    """
    row, col = np.nonzero(np.isfinite(x))
    coef = flat[row].T  # (d + 1, M): the polynomial of each candidate
    dcoef = np.polynomial.polynomial.polyder(coef) if coef.shape[0] > 1 else 0 * coef
    r = x[row, col]
    a, b = r - 1e-7 * np.abs(r), r + 1e-7 * np.abs(r)
    fa = _polyval(coef, a)
    keep = np.sign(fa) * np.sign(_polyval(coef, b)) < 0
    coef, dcoef, r, a, b, fa = coef[:, keep], dcoef[:, keep], r[keep], a[keep], b[keep], fa[keep]
    active = np.ones(r.shape, bool)  # each candidate stops on its own, so a batch gives the scalar answer
    for _ in range(steps):
        fx, dfx = _polyval(coef, r), _polyval(dcoef, r)
        same = np.sign(fx) == np.sign(fa)
        a, b = np.where(same, r, a), np.where(same, b, r)
        with np.errstate(divide="ignore", invalid="ignore"):
            newton = r - fx / dfx
        new = np.where(fx == 0, r, np.where((newton >= a) & (newton <= b), newton, 0.5 * (a + b)))
        new = np.where(active, new, r)
        active &= np.abs(new - r) > 4 * np.spacing(r)
        r = new
        if not active.any():
            break
    out = x.copy()
    out[row[keep], col[keep]] = r
    return out


def _polyval(coef: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Polynomials with coefficients ``coef`` (d + 1, ...), lowest power first, at ``x`` (Horner).

    ``coef[k]`` broadcasts against ``x``.
    """
    out = np.zeros(np.broadcast_shapes(coef.shape[1:], np.shape(x)))
    for k in range(coef.shape[0] - 1, -1, -1):
        out = out * x + coef[k]
    return out


def unstable_segments(p: Params, grid: Grid = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Partition of V > 0 by the exact boundaries, with the Routh-Hurwitz verdict on each piece.

    Returns ``(lo, hi, unstable)``, each of shape ``(..., K)``: piece ``j`` is ``lo[..., j] < V <
    hi[..., j]`` (``hi`` may be ``inf``), padded with NaN bounds and ``unstable = False``. The cuts
    are the distinct :func:`real_roots` of a_0(V) and Delta_{n-1}(V), so consecutive pieces share an
    end exactly. This is the vectorised form that maps over parameter grids use;
    :func:`unstable_intervals` merges and certifies it (:func:`certify_segments` certifies a grid).

    The verdict on each piece is the Lienard-Chipart form of the Hurwitz test (all coefficients and
    ``Delta_{n-1}, Delta_{n-3}, ...`` positive), which needs about half the determinants of the full
    test; :func:`is_stable` keeps the full test as an independent check.
    """
    return _segments(characteristic_polynomial(p, grid))


def _segments(c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`unstable_segments` of coefficients ``c`` (n + 1, d + 1, ...) polynomial in V."""
    a0, delta = _boundary_polynomials(c)
    roots = _distinct(np.concatenate([real_roots(a0), real_roots(delta)], axis=-1))
    batch = roots.shape[:-1]
    lo = np.concatenate([np.zeros(batch + (1,)), roots], axis=-1)  # NaN-padded at the end
    hi = np.concatenate([roots, np.full(batch + (1,), np.nan)], axis=-1)
    valid = np.isfinite(lo)
    hi = np.where(valid & np.isnan(hi), np.inf, hi)
    mid = np.where(np.isinf(hi), 2.0 * lo + 1.0, 0.5 * (lo + hi))
    mid = np.where(valid, mid, 1.0)
    stable = _lienard_chipart(c, delta, mid)
    return lo, hi, valid & ~stable


def _lienard_chipart(c: np.ndarray, delta: np.ndarray, V: np.ndarray) -> np.ndarray:
    """Hurwitz stability at V (..., K) of coefficients ``c`` (n+1, d+1, ...) polynomial in V.

    ``delta`` holds the coefficients of Delta_{n-1}(V) (lowest power first), evaluated directly.
    """
    a = _horner(c[..., None], V)  # (n + 1, ..., K), highest power first
    n = a.shape[0] - 1
    ok = np.all(a > 0, axis=0) & (_polyval(delta[..., None], V) > 0)
    for order in range(n - 3, 0, -2):
        ok &= _hurwitz_det(a, order) > 0
    return ok


def _hurwitz_det(a: np.ndarray, order: int) -> np.ndarray:
    """Leading Hurwitz determinant of the given order for polynomials ``a`` (n + 1, ...)."""
    H = np.array(np.broadcast_arrays(*itertools.chain(*_hurwitz_matrix(list(a), order))))
    return np.linalg.det(np.moveaxis(H.reshape((order, order) + a.shape[1:]), (0, 1), (-2, -1)))


def certify_segments(p: Params, segments: tuple[np.ndarray, np.ndarray, np.ndarray],
                     grid: Grid = None) -> np.ndarray:
    """:class:`Certificate` codes of partitions from :func:`unstable_segments`, by eigenvalues (vectorised).

    Each piece is probed at three interior points (a quarter, half and three quarters of the way; for
    the last piece ``lo + (lo + 1) * (0.5, 1, 3)``) and each end where the verdict changes at the end
    itself; see :class:`Certificate` for the rules.

    Returns
    -------
    ndarray of int8, shape (...)
        The worst code over the pieces of each partition (compare with ``Certificate`` members).
    """
    check_params(p)
    return _certificate(segments, lambda V: _growth(p, V, grid, 2))


def _certificate(segments: tuple[np.ndarray, np.ndarray, np.ndarray],
                 growth: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]) -> np.ndarray:
    """The rules of :func:`certify_segments` on partitions ``segments``, ``growth(V)`` giving the largest
    real part and the largest modulus of the eigenvalues at the probes ``V`` (shape ``(..., K, 4)``)."""
    lo, hi, bad = segments
    valid = np.isfinite(lo)
    last = np.isinf(hi)
    t = np.array([0.25, 0.5, 0.75])
    probes = np.where(last[..., None], lo[..., None] + (lo[..., None] + 1.0) * np.array([0.5, 1.0, 3.0]),
                      lo[..., None] + np.where(last, 0.0, hi - lo)[..., None] * t)
    change = valid[..., 1:] & (bad[..., 1:] != bad[..., :-1])
    ends = np.concatenate([np.where(change, hi[..., :-1], 1.0), np.ones_like(lo[..., :1])], axis=-1)
    V = np.concatenate([np.where(valid[..., None], probes, 1.0), ends[..., None]], axis=-1)  # one batched call
    g, size = growth(V)
    conclusive = valid[..., None] & (np.abs(g[..., :3]) > _NOISE * size[..., :3])
    contradicts = np.any(conclusive & ((g[..., :3] > 0) != bad[..., None]), axis=(-2, -1))
    neutral = np.any(valid & ~conclusive.any(axis=-1), axis=-1)
    misplaced = np.any(change & (np.abs(g[..., :-1, 3]) > _END_RTOL * size[..., :-1, 3]), axis=-1)
    return np.where(contradicts | misplaced, Certificate.FAILED,
                    np.where(neutral, Certificate.MARGINAL, Certificate.CERTIFIED)).astype(np.int8)


def _growth(p: Params, V: np.ndarray, grid: Grid, extra: int) -> tuple[np.ndarray, np.ndarray]:
    """Largest real part and largest modulus of the eigenvalues at V, whose last ``extra`` axes are new."""
    lam = eigenvalues(p, V, {k: np.asarray(v)[(...,) + (None,) * extra] for k, v in (grid or {}).items()})
    return lam.real.max(axis=-1), np.abs(lam).max(axis=-1)


def unstable_range(p: Params, grid: Grid = None) -> tuple[np.ndarray, np.ndarray]:
    """Lowest and highest unstable V, ``(inf U, sup U)``, over a parameter grid (vectorised).

    NaN where the equilibrium is stable at every V > 0; ``sup U`` may be ``inf``.
    """
    lo, hi, bad = unstable_segments(p, grid)
    v_min = np.min(np.where(bad, lo, np.inf), axis=-1)
    v_max = np.max(np.where(bad, hi, -np.inf), axis=-1)
    empty = ~np.any(bad, axis=-1)
    return np.where(empty, np.nan, v_min), np.where(empty, np.nan, v_max)


class StabilityMethod(enum.Enum):
    """How :func:`unstable_speeds` found the unstable set, its value the method in words."""

    HURWITZ = "exact Hurwitz boundaries: the positive roots of a_0(V) and Delta_{n-1}(V)"
    ABSCISSA = "sign changes of the eigenvalue abscissa on a speed grid, solved by Brent's method"


#: The measures of an unstable set that :class:`UnstableSet` gives by name (the tuning objectives).
SET_MEASURES = ("v_max", "v_min", "width", "measure")


@dataclass(frozen=True)
class UnstableSet:
    """The set U of towing velocities at which the straight run is unstable, how it was found, and
    how far the eigenvalues confirm it.

    The measures use the conventions of the tuning objectives (:mod:`shimmylib.analyses.tuning`):
    for an empty U (stable at every speed) ``v_max = 0``, ``v_min = inf`` and ``width = 0``, so an
    empty set ranks best without a special case.

    Attributes
    ----------
    intervals : IntervalSet
        The unstable speeds (non-dimensional); a piece may end at ``inf``. For the abscissa method,
        within the speeds from the grid's first up (a piece open at its bottom starts there).
    method : StabilityMethod
        The exact Hurwitz boundaries or the abscissa method.
    status : Certificate
        Whether the eigenvalues confirm the intervals (``CERTIFIED``, ``MARGINAL`` or ``FAILED``).
    """

    intervals: IntervalSet
    method: StabilityMethod = StabilityMethod.HURWITZ
    status: Certificate = Certificate.CERTIFIED

    def __post_init__(self) -> None:
        if not isinstance(self.intervals, IntervalSet):
            raise TypeError(f"intervals must be an IntervalSet, got {type(self.intervals).__name__}")
        for name, kind in (("method", StabilityMethod), ("status", Certificate)):
            if not isinstance(getattr(self, name), kind):
                raise TypeError(f"{name} must be a {kind.__name__}, got {getattr(self, name)!r}")

    @classmethod
    def of(cls, p: Params) -> UnstableSet:
        """The exact unstable set of the paper wheel ``p`` (with or without absorber), certified.

        >>> U = UnstableSet.of(Params())
        >>> [(round(lo, 3), round(hi, 2)) for lo, hi in U.intervals], U.status.name
        ([(0.225, 89.71)], 'CERTIFIED')
        """
        check_params(p)
        segments = unstable_segments(p)
        return cls(_merged(segments), StabilityMethod.HURWITZ, Certificate(int(certify_segments(p, segments))))

    @property
    def empty(self) -> bool:
        """True when the straight run is stable at every speed."""
        return not self.intervals

    @property
    def v_min(self) -> float:
        """``inf U``; ``inf`` for an empty set."""
        return self.intervals.lower

    @property
    def v_max(self) -> float:
        """``sup U``; 0 for an empty set, ``inf`` if unstable for all large V."""
        return self.intervals.upper if self.intervals else 0.0

    @property
    def width(self) -> float:
        """``v_max - v_min``; 0 for an empty set."""
        return self.v_max - self.v_min if self.intervals else 0.0

    @property
    def measure(self) -> float:
        """Total length of U."""
        return self.intervals.measure

    def objective(self, name: str) -> float:
        """The measure ``name``, one of :data:`SET_MEASURES` (:class:`ValueError` naming it otherwise)."""
        if not isinstance(name, str) or name not in SET_MEASURES:
            raise ValueError(f"unknown objective {name!r}; choose one of {sorted(SET_MEASURES)}")
        return float(getattr(self, name))

    def __str__(self) -> str:
        if self.empty:
            return "empty (stable for every V > 0)" if self.method is StabilityMethod.HURWITZ else \
                "empty (stable on the speed grid)"
        return str(self.intervals)


def _merged(segments: tuple[np.ndarray, np.ndarray, np.ndarray]) -> IntervalSet:
    """The unstable pieces of one partition from :func:`unstable_segments` as an IntervalSet."""
    lo, hi, bad = segments
    return IntervalSet(zip(lo[bad].tolist(), hi[bad].tolist()))


def unstable_intervals(p: Params) -> IntervalSet:
    """Every V > 0 interval where the trivial equilibrium of the paper wheel ``p`` is unstable.

    The ends are roots of a_0(V) or Delta_{n-1}(V), exact to floating-point precision (a multiple
    root at its cluster centre); an interval that is unstable for all larger V ends at ``inf``. An
    empty set means stable for every V > 0. :meth:`UnstableSet.of` gives the same set with its
    :class:`Certificate` (:func:`certify_segments`).

    >>> [(round(lo, 3), round(hi, 2)) for lo, hi in unstable_intervals(Params())]
    [(0.225, 89.71)]
    """
    check_params(p)
    return _merged(unstable_segments(p))


# --------------------------------------------------------------------------- any wheel model
def unstable_speeds(model: WheelModel, p: Params, V_grid: ArrayLike | None = None, *,
                    method: StabilityMethod | None = None) -> UnstableSet:
    """The speeds at which the straight run of ``model`` is unstable: the one entry point for any model.

    Parameters
    ----------
    model : WheelModel
        The wheel model.
    p : Params
        The wheel and its absorber.
    V_grid : array of increasing positive speeds, or None
        The grid of the abscissa method (:func:`shimmylib.analyses.abscissa.unstable_on_grid`);
        checked, but not used, by the Hurwitz route, which needs none.
    method : StabilityMethod or None
        None: ``HURWITZ`` where ``model.jacobian_affine_in_V`` and the model has at most
        :data:`HURWITZ_MAX_STATES` states, else ``ABSCISSA``.

    Returns
    -------
    UnstableSet
        The Hurwitz route: every unstable V > 0, exact (the paper wheel's through
        :meth:`UnstableSet.of`, another model's from its characteristic polynomial generated from
        its SymPy field). The abscissa route: the unstable speeds from ``V_grid[0]`` up, the ends to
        ``1e-10`` relative. Both certified by the eigenvalues (:class:`Certificate`).

    Raises
    ------
    TypeError
        Naming ``model``, ``p`` or ``method``.
    ValueError
        Naming ``method`` for ``HURWITZ`` on a model whose Jacobian is not known to be affine in V,
        naming ``V_grid`` where the abscissa method has none (or a bad one).
    """
    check_model(model, p)
    if V_grid is not None:
        V_grid = check_speed_grid(V_grid)
    if method is None:
        hurwitz = model.jacobian_affine_in_V and model.n <= HURWITZ_MAX_STATES
        method = StabilityMethod.HURWITZ if hurwitz else StabilityMethod.ABSCISSA
    if not isinstance(method, StabilityMethod):
        raise TypeError(f"method must be a StabilityMethod or None, got {method!r}")
    if method is StabilityMethod.HURWITZ:
        if not model.jacobian_affine_in_V:
            raise ValueError(f"method HURWITZ needs a Jacobian affine in V, which {model.name!r} does not declare "
                             f"(jacobian_affine_in_V); use ABSCISSA")
        if is_paper_wheel(model):  # its exact coefficients
            return UnstableSet.of(p)
        c = _model_charpoly(model.system, tuple(model.equilibrium))(*model.par(p, 1.0))
        c = c.reshape(model.n + 1, -1)
        segments = _segments(c)
        return UnstableSet(_merged(segments), method, Certificate(int(_certificate(segments, _model_growth(model, p)))))
    if V_grid is None:
        raise ValueError(f"V_grid must be given for the abscissa method ({model.name!r})")
    U = abscissa.unstable_on_grid(model, p, V_grid)
    start = float(V_grid[0])
    return UnstableSet(U, method, Certificate(int(_certificate(_partition(U, start), _model_growth(model, p)))))


def is_paper_wheel(model: WheelModel) -> bool:
    """Whether ``model``'s system is the paper wheel's (:func:`shimmylib.models.towed_wheel.system`, 3 or 5
    states), whose exact Hurwitz boundaries are vectorised over parameter grids (:func:`unstable_segments`)."""
    return model.n in (3, 5) and model.system is system(model.n)


def _partition(U: IntervalSet, start: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The speeds from ``start`` up cut at the ends of ``U``, as :func:`unstable_segments` gives a
    partition: ``(lo, hi, unstable)`` of shape ``(K,)``."""
    cuts = [start] + [v for v in U.ends if v > start]
    lo, hi = np.array(cuts), np.array(cuts[1:] + [math.inf])
    mid = np.where(np.isinf(hi), 2.0 * lo + 1.0, 0.5 * (lo + hi))
    return lo, hi, U.contains(mid)


def _model_growth(model: WheelModel, p: Params) -> Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """``V -> (largest real part, largest modulus)`` of the eigenvalues at the straight run of ``model``."""
    J = abscissa.jacobians(model, p)

    def growth(V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lam = np.linalg.eigvals(J(V.reshape(-1)))
        return lam.real.max(axis=-1).reshape(V.shape), np.abs(lam).max(axis=-1).reshape(V.shape)

    return growth


@functools.cache
def _model_charpoly(S: System, x_e: tuple[float, ...]) -> Callable:
    """Generated coefficients of the characteristic polynomial of ``S``'s Jacobian at ``x_e`` in V.

    The function takes ``S``'s parameter vector (its ``V`` entry unused) and returns ``c[k][j]``,
    the coefficient of ``V**j`` in ``a_{n-k}``, flat (``k = 0..n``, ``j = 0..d``, ``d`` the largest
    degree in V); cached on disk under the model's key.
    """
    def build():
        import sympy as sp

        x, theta = S.symbols
        V = theta[S.params.index("V")]
        J0 = sp.Matrix(S.exprs).jacobian(x).subs(dict(zip(x, x_e)))
        coeffs = [sp.Poly(sp.expand(c), V) for c in J0.charpoly(sp.Symbol("lambda")).all_coeffs()]
        d = max([0] + [c.degree() for c in coeffs if not c.is_zero])
        return sp.Array([c.coeff_monomial(V**j) for c in coeffs for j in range(d + 1)])

    digest = hashlib.sha256(repr(x_e).encode()).hexdigest()[:12]
    return compile_array(lambda: S.symbols[1], None, key=f"stability_model_charpoly_{_MODEL_CHARPOLY_VERSION}_"
                                                        f"{S.key}_{digest}", build=build)


# --------------------------------------------------------------------------- the wheel alone (Eqs. 8-9)
def wheel_boundaries_closed_form(p: Params, grid: Grid = None) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper stability boundaries of the wheel without absorber, Eqs. (8) and (9).

    Returns ``(V_lower, V_upper)`` broadcast over ``grid``; NaN where the discriminant is negative
    (no unstable range: stable at every V). Independent of :func:`unstable_intervals`, which the
    tests compare it with.
    """
    check_params(p)
    if p.absorber is not None:
        raise ValueError("Eqs. (8)-(9) hold for the wheel without absorber; use unstable_intervals")
    q = parameter_values(p, grid)
    I_t = q["I_z"] + q["e"] ** 2 * q["m"]
    C_fa = q["B"] * q["C"] * q["D"]
    e, a, s0, c, k, Dt = q["e"], q["a"], q["sigma0"], q["c_psi"], q["k_psi"], q["Dt"]
    b = C_fa * (Dt + e) * (a - e + s0) * I_t - c**2 * s0
    disc = b**2 - 4 * c**2 * s0 * I_t * (k * s0 - C_fa * (a - e) * (Dt + e))
    root = np.sqrt(np.where(disc >= 0, disc, np.nan))
    return (b - root) / (2 * c * I_t), (b + root) / (2 * c * I_t)


def _width(p: Params, name: str, value: float) -> float:
    return UnstableSet(unstable_intervals(p.replace(**{name: value}))).width


def trail_stable_for_all_V(p: Params, bracket: tuple[float, float] = (1.0, 3.0)) -> float:
    """Smallest mechanical trail e in ``bracket`` above which the trivial solution is stable at every V.

    Located by bisection on the unstable width, which is zero on one side and positive on the other.
    """
    check_params(p)
    lo, hi = bracket
    if _width(p, "e", hi) > 0 or _width(p, "e", lo) == 0:
        raise ValueError(f"the unstable range does not vanish inside e in {bracket}")
    for _ in range(200):  # bisection: the width is zero on one side, positive on the other
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _width(p, "e", mid) > 0 else (lo, mid)
        if hi - lo < 1e-12:
            break
    return 0.5 * (lo + hi)


def trail_widest_unstable(p: Params, bounds: tuple[float, float] = (0.05, 1.5)) -> tuple[float, float]:
    """Trail e with the widest unstable V range, and that width: ``(e*, V_high - V_low)``."""
    check_params(p)
    from scipy.optimize import minimize_scalar

    res = minimize_scalar(lambda e: -_width(p, "e", e), bounds=bounds, method="bounded",
                          options={"xatol": 1e-8})
    return float(res.x), float(-res.fun)


# --------------------------------------------------------------------------- charts
def eigenvalue_chart(p: Params, V: ArrayLike, name: str, values: ArrayLike):
    """Growth rate and Routh-Hurwitz verdict of x = 0 over a (parameter, V) grid, in one batched call.

    Parameters
    ----------
    p : Params
        The fixed parameters.
    V : array, shape (nV,)
        Towing velocities (> 0).
    name : str
        The parameter swept on the other axis (``"e"``, ``"c_a"``, ...).
    values : array, shape (m,)
        Its values.

    Returns
    -------
    xarray.Dataset
        ``growth`` (max real part of the eigenvalues, 1/s) and ``stable`` (Routh-Hurwitz), both with
        dims ``(name, "V")``. The two are independent methods; charts show the first and tests check
        it against the second. (:func:`shimmylib.analyses.tuning.stability_chart` draws the same plane from
        the exact boundaries instead.)
    """
    check_params(p)
    import xarray as xr

    V = np.asarray(V, dtype=float)
    values = np.asarray(values, dtype=float)
    grid = {name: values[:, None]}
    growth = eigenvalues(p, V[None, :], grid).real.max(axis=-1)
    stable = np.broadcast_to(is_stable(p, V[None, :], grid), growth.shape)
    return xr.Dataset({"growth": ((name, "V"), growth), "stable": ((name, "V"), stable)},
                      coords={name: values, "V": V})



def eigenvalue_agreement(chart) -> float:
    """Fraction of the cells of an :func:`eigenvalue_chart` on which its two independent verdicts agree
    (negative largest growth rate from the eigenvalues, and the Routh-Hurwitz test), in [0, 1]."""
    return float(((chart["growth"] < 0) == chart["stable"]).mean())


def closed_form_deviation(p: Params, e: ArrayLike, lower: ArrayLike, upper: ArrayLike) -> float:
    """Largest relative difference between Eqs. (8)-(9) and the boundaries ``(lower, upper)`` found as
    polynomial roots (:func:`unstable_range` over the trails ``e``), where those are defined.

    A negative closed-form lower root means unstable from V = 0+ and is compared as 0 (where the roots
    are 0 too, the difference counts absolutely). NaN when ``p`` has no yaw damping: Eqs. (8)-(9)
    divide by ``c_psi``, and the undamped range is unbounded above.
    """
    check_params(p)
    if p.c_psi == 0:
        return math.nan
    e, lower, upper = (np.asarray(x, dtype=float) for x in (e, lower, upper))
    if not e.shape == lower.shape == upper.shape:
        raise ValueError(f"e, lower and upper must have one shape, got {e.shape}, {lower.shape}, {upper.shape}")
    closed_low, closed_high = wheel_boundaries_closed_form(p, grid={"e": e})
    defined = np.isfinite(lower)
    pairs = ((np.maximum(closed_low, 0.0), lower), (closed_high, upper))
    worst = [np.abs(a[defined] - b[defined]) / np.where(b[defined] != 0, np.abs(b[defined]), 1.0)
             for a, b in pairs]
    return float(np.max(np.concatenate(worst), initial=0.0))


@dataclass(frozen=True)
class ChartResolution(Checked):
    """Grid of the stability charts of the wheel (chapter 1) for one notebook quality (every size at
    least 2).

    Attributes
    ----------
    n_param : int
        Values of the chart's parameter (the trail e) on the eigenvalue grid.
    n_V : int
        Towing velocities on the eigenvalue grid.
    n_boundary : int
        Values of the parameter at which the exact boundaries are computed.
    """

    n_param: int = setting(integer(2))
    n_V: int = setting(integer(2))
    n_boundary: int = setting(integer(2))


#: Grids of the stability charts for each notebook quality.
CHART_RESOLUTION: dict[str, ChartResolution] = {
    "test": ChartResolution(n_param=60, n_V=120, n_boundary=240),
    "book": ChartResolution(n_param=300, n_V=500, n_boundary=1200),
    "paper": ChartResolution(n_param=800, n_V=1200, n_boundary=3200)}


def chart_resolution(quality: str) -> ChartResolution:
    """The :class:`ChartResolution` of notebook ``quality`` (``"test"``, ``"book"`` or ``"paper"``).

    >>> chart_resolution("book").n_boundary
    1200
    """
    return choose(CHART_RESOLUTION, quality)
