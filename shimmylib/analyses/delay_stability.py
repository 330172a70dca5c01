"""Linear stability of the wheel on the finite-contact tyre, from the exact delay equation.

The characteristic roots come from the spectral generator of :mod:`shimmylib.models.brush_tyre`
(Chebyshev, two sizes: an error estimate) polished by Newton's method on the exact characteristic
function (:func:`shimmylib.engines.delay.rightmost_roots`). Stability boundaries in ``V`` are where
the rightmost pair crosses the imaginary axis: bracketed on a grid of speeds, then solved exactly as
``D(i omega; V) = 0`` for ``(omega, V)`` (:func:`hopf_points`). :func:`convergence` compares the
Hopf speeds of the upwind semi-discretisation (``N`` cells) with these exact ones and fits the
observed order.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy.linalg import eig
from scipy.optimize import root

from ..engines import checks
from ..engines.delay import RootStatus, Roots, central_derivative, rightmost_roots
from ..engines.intervals import IntervalSet
from ..models import brush_tyre as bt
from ..models.parameters import Params, check_params, check_speed_grid, check_velocities, check_velocity

__all__ = ["ABSCISSA_RTOL", "chebyshev_size", "characteristic_roots", "abscissa", "HopfPoint", "hopf_points", "unstable_ranges",
           "stability_chart", "semidiscrete_hopf", "Convergence", "convergence"]


def chebyshev_size(V: float, tyre: bt.BrushTyre, omega: float = 8.0, lo: int = 32, hi: int = 160) -> int:
    """Chebyshev degree resolving ``exp(-i omega xi / V)`` along the patch, ``lo + 2 omega L / V``
    capped at ``hi`` (about 6 points per wavelength at the cap for ``V = 0.05``, Table 1).

    ``V`` and ``omega`` (rad/s) finite and positive; ``lo <= hi`` integers in ``[4, MAX_N]``
    (:data:`shimmylib.models.brush_tyre.MAX_N`).
    """
    V = check_velocity(V)
    bt.check_tyre(tyre)
    omega = checks.positive("omega", omega)
    lo = checks.integer("lo", lo, 4, bt.MAX_N)
    hi = checks.integer("hi", hi, lo, bt.MAX_N)
    return int(min(hi, lo + math.ceil(2 * omega * 2 * tyre.a / V)))


def characteristic_roots(p: Params, tyre: bt.BrushTyre, V: float, m: int | None = None, count: int = 4) -> Roots:
    """The ``count`` rightmost characteristic roots (``Im >= 0``) of the linear wheel at speed ``V``.

    ``m``: the Chebyshev degree (an integer in ``[4, MAX_N]``; default :func:`chebyshev_size`);
    ``count``: a positive integer.
    """
    check_params(p)
    V = check_velocity(V)
    m = chebyshev_size(V, tyre) if m is None else checks.integer("m", m, 4, bt.MAX_N)
    count = checks.integer("count", count, 1)
    char = central_derivative(lambda s: bt.characteristic_function(s, V, p, tyre))
    return rightmost_roots(lambda size: bt.generator(size, V, p, tyre), char, m=m, count=count)


def abscissa(p: Params, tyre: bt.BrushTyre, V: ArrayLike) -> np.ndarray:
    """Largest real part of the characteristic roots at each speed of ``V``; shape of ``V``."""
    check_params(p)
    V = check_velocities(V)
    return np.reshape([characteristic_roots(p, tyre, float(v)).abscissa for v in V.ravel()], V.shape)


@dataclass(frozen=True)
class HopfPoint:
    """A crossing of a root pair ``+-i omega`` through the imaginary axis at speed ``V``.

    ``gaining`` is True where the wheel loses stability as ``V`` grows; ``residual`` is ``|D(i omega; V)|``
    relative to ``|D'|``; ``status`` says whether the exact solve converged.
    """

    V: float
    omega: float
    gaining: bool
    residual: float
    status: RootStatus


def _exact_hopf(p: Params, tyre: bt.BrushTyre, V0: float, omega0: float) -> tuple[float, float, float, bool]:
    """Solve ``D(i omega; V) = 0`` for ``(omega, V)`` from a guess (scaled to the size of ``D'``)."""
    scale = abs(central_derivative(lambda s: bt.characteristic_function(s, V0, p, tyre))(1j * omega0)[1])

    def F(z: np.ndarray) -> list[float]:
        if not z[1] > 0:  # a trial step to a speed V <= 0, where D is not defined: a large residual sends it back
            return [1e10, 1e10]
        D = bt.characteristic_function(1j * z[0], z[1], p, tyre) / scale
        return [float(D.real), float(D.imag)]

    sol = root(F, [omega0, V0], method="hybr", options={"xtol": 1e-13})
    omega, V = map(float, sol.x)
    residual = float(np.hypot(*F(sol.x)))
    return omega, V, residual, bool(sol.success) and V > 0 and residual < 1e-9


#: An abscissa within this of zero, relative to ``1 + |s|`` of the rightmost root, is rounding: its
#: sign is not a verdict (a root at ``s = 0``, as for a wheel without a yaw spring, is neutral).
ABSCISSA_RTOL = 1e-10


def _sign(r: Roots) -> float:
    """The sign of the abscissa of ``r``, 0 where it is within rounding of zero (:data:`ABSCISSA_RTOL`)."""
    return 0.0 if abs(r.abscissa) <= ABSCISSA_RTOL * (1.0 + abs(r.roots[0])) else float(np.sign(r.abscissa))


def hopf_points(p: Params, tyre: bt.BrushTyre, V_grid: ArrayLike) -> list[HopfPoint]:
    """The Hopf speeds of the wheel on ``tyre`` inside the range of ``V_grid`` (increasing speeds).

    The abscissa changes sign between grid speeds (a crossing the grid does not resolve, two
    crossings between neighbours, is missed: refine the grid; speeds where the abscissa is zero to
    rounding, :data:`ABSCISSA_RTOL`, take no side); each bracket is then solved exactly.
    """
    check_params(p)
    V = check_speed_grid(V_grid)
    rts = [characteristic_roots(p, tyre, float(v)) for v in V]
    sided = [i for i, r in enumerate(rts) if _sign(r) != 0]
    out = []
    for i, j in zip(sided[:-1], sided[1:]):
        if _sign(rts[i]) != _sign(rts[j]):
            out.append(_bracketed_hopf(p, tyre, (V[i], V[j]), (rts[i].abscissa, rts[j].abscissa), (rts[i], rts[j])))
    return out


def _bracketed_hopf(p: Params, tyre: bt.BrushTyre, V: tuple[float, float], g: tuple[float, float],
                    rts: tuple[Roots, Roots], rounds: int = 3) -> HopfPoint:
    """The crossing in ``[V0, V1]`` (abscissa ``g`` of opposite signs): Newton on ``D(i omega; V)``
    from the interpolated speed and the rightmost root of either end; if it lands outside the bracket
    (another pair's crossing near by), halve the bracket on the abscissa four times and retry."""
    (lo, hi), (g_lo, g_hi), (r_lo, r_hi) = V, g, rts
    gaining = bool(g_lo < 0)
    for _ in range(rounds):
        V0 = lo + g_lo / (g_lo - g_hi) * (hi - lo)
        for r in ((r_hi, r_lo) if gaining else (r_lo, r_hi)):  # the unstable end's pair first
            omega, Vh, residual, ok = _exact_hopf(p, tyre, V0, abs(r.roots[0].imag))
            if ok and lo <= Vh <= hi:
                return HopfPoint(V=Vh, omega=abs(omega), gaining=gaining, residual=residual,
                                 status=RootStatus.CONVERGED)
        for _ in range(4):
            mid = 0.5 * (lo + hi)
            r_mid = characteristic_roots(p, tyre, mid)
            if np.sign(r_mid.abscissa) == np.sign(g_lo):
                lo, g_lo, r_lo = mid, r_mid.abscissa, r_mid
            else:
                hi, g_hi, r_hi = mid, r_mid.abscissa, r_mid
    return HopfPoint(V=float(V0), omega=float(abs(r_hi.roots[0].imag)), gaining=gaining, residual=residual,
                     status=RootStatus.NOT_CONVERGED)


def unstable_ranges(p: Params, tyre: bt.BrushTyre, V_grid: ArrayLike) -> IntervalSet:
    """Speed intervals where the straight running is unstable, as the abscissa method of
    :func:`shimmylib.analyses.abscissa.unstable_on_grid` gives them: an interval open at the bottom of
    the grid starts at its first speed, one still open at the top ends at ``inf`` (unbounded as far as
    the grid can tell)."""
    check_params(p)
    V = check_speed_grid(V_grid)
    points = hopf_points(p, tyre, V)
    unstable_start = not points[0].gaining if points else _sign(characteristic_roots(p, tyre, float(V[0]))) > 0
    cuts = [float(V[0])] + [h.V for h in points] + [math.inf]
    return IntervalSet((cuts[i], cuts[i + 1]) for i in range(len(cuts) - 1) if (i % 2 == 0) == unstable_start)


def stability_chart(p: Params, tyre: bt.BrushTyre, e_values: ArrayLike, V_grid: ArrayLike
                    ) -> list[list[HopfPoint]]:
    """Hopf speeds for each trail ``e`` of ``e_values`` (1-D, finite; the boundary curves of the (V, e) chart)."""
    check_params(p)
    e_values = np.atleast_1d(np.asarray(e_values, dtype=object))
    if e_values.ndim != 1:
        raise ValueError(f"e_values must be a 1-D array of trails, got shape {e_values.shape}")
    es = [checks.real("e_values", e) for e in e_values]
    return [hopf_points(p.replace(e=e), tyre, V_grid) for e in es]


# --------------------------------------------------------------------------- semi-discretisation
def semidiscrete_hopf(matrix: Callable[[float], np.ndarray], guesses: Sequence[tuple[float, float]], *,
                      tol: float = 1e-10, max_steps: int = 20) -> np.ndarray:
    """Speeds where an eigenvalue of ``matrix(V)`` crosses the imaginary axis, one per guess.

    Newton's method on ``Re lambda(V)``, with ``lambda`` the eigenvalue nearest the previous one
    (starting from the one nearest ``i omega0``) and ``d lambda / dV = <w, A_V v> / <w, v>`` from the
    left and right eigenvectors (``A_V`` by a central difference, exact for a matrix affine in ``V``).

    Parameters
    ----------
    matrix : callable
        ``matrix(V) -> A``, square.
    guesses : sequence of (V0, omega0)
        Start speed and frequency of each crossing.

    Returns
    -------
    ndarray, shape (len(guesses),)
        The crossing speeds; NaN where Newton did not reach a step below ``tol max(V, 1)`` (rounding
        in ``Re lambda`` grows with the norm of ``A``, about ``V N / L`` for the upwind scheme) or
        ended farther than ``V0 / 2`` from its start or at a speed ``V <= 0`` (no crossing near the guess).
    """
    if not callable(matrix):
        raise TypeError(f"matrix must be a callable V -> A, got {type(matrix).__name__}")
    tol = checks.positive("tol", tol)
    max_steps = checks.integer("max_steps", max_steps, 1)
    out = []
    for guess in guesses:
        try:
            V0, omega = guess
        except (TypeError, ValueError):
            raise TypeError(f"guesses must be pairs (V0, omega0), got {guess!r}") from None
        V0, omega = check_velocity(V0), checks.real("guesses (omega0)", omega)
        V, lam = V0, 1j * omega
        for _ in range(max_steps):
            w, vl, vr = eig(matrix(V), left=True, right=True)
            i = int(np.argmin(np.abs(w - lam)))
            lam = w[i]
            dV = min(1e-6 * max(V, 1.0), 0.5 * V)  # V - dV stays a speed
            A_V = (matrix(V + dV) - matrix(V - dV)) / (2 * dV)
            dlam = (vl[:, i].conj() @ A_V @ vr[:, i]) / (vl[:, i].conj() @ vr[:, i])
            step = lam.real / dlam.real
            V -= step
            if not V > 0:  # Newton left the speeds (the matrix is defined for V > 0 only): no crossing near
                V = np.nan
                break
            if abs(step) <= tol * max(abs(V), 1.0):
                break
        else:
            V = np.nan
        out.append(V if np.isfinite(V) and abs(V - V0) <= 0.5 * V0 else np.nan)
    return np.array(out)


@dataclass(frozen=True)
class Convergence:
    """Hopf speeds of the semi-discretised model against the exact-delay ones.

    Attributes
    ----------
    N : ndarray, shape (k,)
    exact : ndarray, shape (h,)
        Exact Hopf speeds (:func:`hopf_points`); the semi-discrete ones are found by Newton's method
        from them (:func:`semidiscrete_hopf`), NaN where a coarse scheme has no crossing near by.
    semidiscrete : ndarray, shape (k, h)
    error : ndarray, shape (k, h)
        ``|semidiscrete - exact|``.
    order : ndarray, shape (h,)
        Least-squares slope of ``-log(error)`` against ``log N`` over the finite errors (NaN if
        fewer than two).
    """

    N: np.ndarray
    exact: np.ndarray
    semidiscrete: np.ndarray
    error: np.ndarray
    order: np.ndarray


def convergence(p: Params, tyre: bt.BrushTyre, N: Sequence[int], V_grid: ArrayLike,
                matrix: Callable[[int, float], np.ndarray] | None = None, scheme: str = "upwind1") -> Convergence:
    """Hopf speeds of the ``N``-cell semi-discretisation versus the exact delay equation.

    Parameters
    ----------
    p, tyre
        The wheel and its tyre.
    N : sequence of int
        Cell counts.
    V_grid : array_like
        Speeds bracketing the exact Hopf points (see :func:`hopf_points`).
    matrix : callable, optional
        ``matrix(N, V)``, the semi-discrete Jacobian at ``x = 0``; default :func:`shimmylib.models.brush_tyre.semidiscrete_matrix`
        (pass ``lambda N, V: system(N).jac(zeros, parameters(p, tyre, V))`` to use the System).
    scheme : str
        Transport scheme of the default matrix (:data:`shimmylib.models.brush_tyre.SCHEMES`).
    """
    check_params(p)
    if matrix is not None and not callable(matrix):
        raise TypeError(f"matrix must be a callable (N, V) -> A or None, got {type(matrix).__name__}")
    N = [checks.integer("N", n, 2, bt.MAX_N) for n in np.atleast_1d(np.asarray(N, dtype=object))]
    if not N:
        raise ValueError("N must hold at least one cell count")
    bt.transport_stencil(N[0], scheme)  # checks scheme
    matrix = matrix or (lambda n, v: bt.semidiscrete_matrix(n, v, p, tyre, scheme))
    points = hopf_points(p, tyre, V_grid)
    exact = np.array([h.V for h in points])
    guesses = [(h.V, h.omega) for h in points]
    semi = np.array([semidiscrete_hopf(lambda v, n=n: matrix(n, v), guesses) for n in N]).reshape(len(N), -1)
    err = np.abs(semi - exact[None, :])
    logN = np.log(np.asarray(N, dtype=float))
    order = np.full(exact.size, np.nan)
    for j in range(exact.size):
        good = np.isfinite(err[:, j]) & (err[:, j] > 0)
        if good.sum() >= 2:
            order[j] = -np.polyfit(logN[good], np.log(err[good, j]), 1)[0]
    return Convergence(N=np.asarray(N), exact=exact, semidiscrete=semi, error=err, order=order)
