"""Hopf normal form of an equilibrium: first Lyapunov coefficient, transversality, Bautin points.

Generic: every function takes a :class:`~shimmylib.engines.system.System` (or plain arrays) and an
equilibrium, and knows nothing of any particular model.

At a Hopf point the Jacobian ``A`` at the equilibrium has a pair of eigenvalues ``+-i omega``; with
``A q = i omega q``, ``A^T p = -i omega p`` and the Euclidean normalisation ``<q, q> = 1``,
``<p, q> = 1`` (``<u, v> = conj(u) . v``), the dynamics on the centre manifold, written as
``x = x* + z q + conj(z q) + O(|z|^2)``, has the normal form

.. math::

    \\dot z = \\lambda(\\mathrm{par}) z + c_1 z |z|^2 + O(|z|^4), \\qquad
    c_1 = \\tfrac12 \\langle p, C(q, q, \\bar q) + B(\\bar q, h_{20}) + 2 B(q, h_{11}) \\rangle,

with ``h_20 = (2 i omega I - A)^{-1} B(q, q)``, ``h_11 = -A^{-1} B(q, conj(q))`` and ``B``, ``C`` the
second and third derivatives of the vector field at the equilibrium as multilinear forms. The first
Lyapunov coefficient is ``l1 = Re(c1) / omega`` (Kuznetsov, *Elements of Applied Bifurcation
Theory*, 3rd ed., Eq. 3.20); ``l1 < 0`` is a supercritical (soft) bifurcation, ``l1 > 0`` a
subcritical (hard) one, and a point of a Hopf curve where ``l1`` changes sign is a generalised Hopf
(Bautin) point.

:func:`first_lyapunov_coefficient` works on arrays (any ``A``, ``B``, ``C``, batched);
:func:`lyapunov_coefficient` evaluates the exact tensors of a :class:`System` at an equilibrium and
calls it; :func:`eigenvalue_derivative` gives the transversality ``d lambda / d par_k``;
:func:`locate_bautin` solves for a Bautin point in two parameters.
"""

from __future__ import annotations

import enum
import warnings
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from . import checks
from .system import System

__all__ = ["HOPF_RTOL", "EQUILIBRIUM_RTOL", "LyapunovData", "first_lyapunov_coefficient", "multilinear_forms",
           "hessian_difference_form", "equilibrium_tensors",
           "lyapunov_coefficient", "eigenvalue_derivative", "BautinStatus", "BautinPoint", "locate_bautin"]

Bilinear = Callable[[np.ndarray, np.ndarray], np.ndarray]
Trilinear = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]

#: Tolerance on ``|Re lambda| / |lambda|`` of the critical pair above which a matrix is reported as
#: not being at a Hopf point.
HOPF_RTOL = 1e-7
#: Largest residual ``max |f(x)| / (1 + max |A| max |x|)`` at which :func:`lyapunov_coefficient`
#: accepts ``x`` as an equilibrium (``A`` the Jacobian there); beyond it the normal form is not the
#: point's, and the call is refused.
EQUILIBRIUM_RTOL = 1e-8


@dataclass(frozen=True)
class LyapunovData:
    """Normal-form data of (a batch of) Hopf points; leading axes ``...`` are the batch.

    Attributes
    ----------
    omega : ndarray, shape (...)
        Frequency of the critical pair ``+-i omega`` (rad per unit time), positive.
    q : ndarray, complex, shape (..., n)
        Critical eigenvector, ``A q = i omega q``, ``<q, q> = 1``, largest component real positive.
    p_adj : ndarray, complex, shape (..., n)
        Adjoint eigenvector, ``A^T p = -i omega p``, ``<p, q> = 1``.
    c1 : ndarray, complex, shape (...)
        Cubic normal-form coefficient; ``Im(c1)`` is the amplitude correction of the frequency.
    l1 : ndarray, shape (...)
        First Lyapunov coefficient ``Re(c1) / omega``.
    residual : ndarray, shape (...)
        ``|Re lambda| / |lambda|`` of the pair used: how far ``A`` is from an exact Hopf point.
    """

    omega: np.ndarray
    q: np.ndarray
    p_adj: np.ndarray
    c1: np.ndarray
    l1: np.ndarray
    residual: np.ndarray


def _dot(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched Euclidean product ``<u, v> = sum(conj(u) v)`` over the last axis."""
    return np.sum(np.conj(u) * v, axis=-1)


def _solve(M: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Batched ``M^{-1} b`` with ``M`` (..., n, n) and ``b`` (..., n)."""
    return np.linalg.solve(M, b[..., None])[..., 0]


def _critical_index(w: np.ndarray, omega: np.ndarray | None) -> np.ndarray:
    """Index (...,) of the critical eigenvalue among ``w`` (..., n): see :func:`first_lyapunov_coefficient`."""
    if omega is not None:
        return np.argmin(np.abs(w - 1j * omega[..., None]), axis=-1)
    score = np.where(w.imag > 0, np.abs(w.real), np.inf)
    if np.any(np.all(np.isinf(score), axis=-1)):
        raise ValueError("A has no complex eigenvalue pair: there is no Hopf point here")
    return np.argmin(score, axis=-1)


def first_lyapunov_coefficient(A: ArrayLike, B: Bilinear, C: Trilinear, omega: ArrayLike | None = None
                               ) -> LyapunovData:
    """First Lyapunov coefficient of ``x' = A x + B(x, x)/2 + C(x, x, x)/6 + ...`` at x = 0.

    The formulas are those of the module docstring (Kuznetsov's normalisation ``<q, q> = 1``,
    ``<p, q> = 1``).

    Parameters
    ----------
    A : array_like, shape (..., n, n)
        Jacobian at the equilibrium; the leading axes are a batch.
    B : callable
        ``B(u, v)`` -> shape (..., n): the symmetric bilinear form of second derivatives,
        ``B_i(u, v) = sum_jk d2f_i/dx_j dx_k u_j v_k``, for complex ``u``, ``v`` of shape (..., n).
    C : callable
        ``C(u, v, w)`` -> shape (..., n): the symmetric trilinear form of third derivatives.
    omega : array_like, shape (...), optional
        The critical frequency where it is known independently (for example from the characteristic
        polynomial): the eigenvalue nearest ``i omega`` is the critical one (compare the returned
        ``omega`` with the given one to see whether the eigenvalue solver resolves it). Without it,
        the eigenvalue with positive imaginary part nearest the imaginary axis is.

    Returns
    -------
    LyapunovData
        ``omega`` (of the eigenvalue used), ``q``, ``p_adj``, ``c1``, ``l1`` and ``residual`` with the
        batch shape.

    Raises
    ------
    ValueError
        If ``A`` is not a batch of square matrices, or (without ``omega``) has no complex eigenvalue
        pair.

    Warns
    -----
    RuntimeWarning
        If the critical pair is not on the imaginary axis to :data:`HOPF_RTOL` (``residual`` says
        by how much): the coefficient is then that of a nearby, not the given, matrix.

    Examples
    --------
    The planar normal form ``z' = i z + beta2 z |z|^2`` (``z = x + i y``) has ``l1 = 2 beta2`` in this
    normalisation:

    >>> beta2 = -0.3
    >>> B = lambda u, v: np.zeros_like(u)
    >>> C = lambda u, v, w: 2 * beta2 * (u * (v @ w) + v * (u @ w) + w * (u @ v))
    >>> round(float(first_lyapunov_coefficient([[0, -1], [1, 0]], B, C).l1), 12)
    -0.6
    """
    A = np.asarray(A, dtype=float)
    if A.ndim < 2 or A.shape[-1] != A.shape[-2]:
        raise ValueError(f"A must have shape (..., n, n), got {A.shape}")
    if omega is not None:
        omega = np.broadcast_to(np.asarray(omega, dtype=float), A.shape[:-2])
    w, vecs = np.linalg.eig(A)
    k = _critical_index(w, omega)
    lam = np.take_along_axis(w, k[..., None], axis=-1)[..., 0]
    residual = np.abs(lam.real) / np.abs(lam)
    if np.any(residual > HOPF_RTOL):
        warnings.warn(f"critical pair off the imaginary axis by |Re/lambda| up to {residual.max():.2e}; "
                      "l1 refers to the nearest Hopf point only approximately", RuntimeWarning, stacklevel=2)
    omega = lam.imag
    left = np.conj(np.linalg.inv(vecs))  # rows: conjugated left eigenvectors, A^T conj(row) = conj(lam) conj(row)
    q = np.take_along_axis(vecs, k[..., None, None], axis=-1)[..., 0]
    p_adj = np.take_along_axis(left, k[..., None, None], axis=-2)[..., 0, :]
    big = np.take_along_axis(q, np.argmax(np.abs(q), axis=-1)[..., None], axis=-1)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True) * (np.abs(big) / big)
    p_adj = p_adj / np.conj(_dot(p_adj, q))[..., None]

    n = A.shape[-1]
    qb = np.conj(q)
    h20 = _solve(2j * omega[..., None, None] * np.eye(n) - A, B(q, q))
    h11 = -_solve(A.astype(complex), B(q, qb))
    c1 = 0.5 * _dot(p_adj, C(q, q, qb) + B(qb, h20) + 2.0 * B(q, h11))
    return LyapunovData(omega=omega, q=q, p_adj=p_adj, c1=c1, l1=c1.real / omega, residual=residual)


def multilinear_forms(D2: ArrayLike, D3: ArrayLike) -> tuple[Bilinear, Trilinear]:
    """The forms ``B(u, v)`` and ``C(u, v, w)`` of derivative tensors with the batch on the leading axes.

    Parameters
    ----------
    D2 : array_like, shape (..., n, n, n)
        ``d2 f_i / dx_j dx_k`` as ``D2[..., i, j, k]``.
    D3 : array_like, shape (..., n, n, n, n)
        ``d3 f_i / dx_j dx_k dx_l`` as ``D3[..., i, j, k, l]``.
    """
    D2, D3 = np.asarray(D2), np.asarray(D3)
    B = lambda u, v: np.einsum("...ijk,...j,...k->...i", D2, u, v)
    C = lambda u, v, w: np.einsum("...ijkl,...j,...k,...l->...i", D3, u, v, w)
    return B, C


def hessian_difference_form(system: System, x: ArrayLike, par: Sequence[float], h: float = 1e-4) -> Trilinear:
    """``C(u, v, w)`` of ``system`` at ``x`` (shape ``(n,)``, one point) by a central difference of its
    exact second-derivative tensor along ``w`` (real and imaginary parts separately).

    For a large model whose third-derivative tensor would take minutes to generate; the error is
    ``O(h**2)`` times the fourth derivatives (``h`` finite and positive, the step relative to ``|w|``).
    """
    x = np.asarray(x, dtype=float)
    if x.shape != (system.n,):
        raise ValueError(f"x must have shape ({system.n},) for {system.name}, got {x.shape}")
    h = checks.positive("h", h)

    def C(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        out = np.zeros(system.n, dtype=complex)
        for part, scale in ((w.real, 1.0), (w.imag, 1j)):
            size = np.linalg.norm(part)
            if size == 0:
                continue
            d = h / size
            dH = (system.hess(x + d * part, par) - system.hess(x - d * part, par)) / (2 * d)
            out += scale * np.einsum("ijk,j,k->i", dH, u, v)
        return out

    return C


def _batch_last_to_first(T: np.ndarray, rank: int, shape: tuple[int, ...]) -> np.ndarray:
    """A System tensor ``(n,)*rank + batch`` broadcast to ``shape`` and moved to ``batch + (n,)*rank``."""
    T = np.broadcast_to(T, T.shape[:rank] + shape)
    return np.moveaxis(T, tuple(range(rank)), tuple(range(-rank, 0)))


def _batch_shape(system: System, x: np.ndarray, par: Sequence[ArrayLike]) -> tuple[int, ...]:
    return np.broadcast_shapes(x.shape[1:], *(np.shape(v) for v in par))


def equilibrium_tensors(system: System, x: ArrayLike, par: Sequence[ArrayLike]
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The exact Jacobian, second and third derivative tensors at ``x``, batch axes first.

    Parameters
    ----------
    system : System
    x : array_like, shape (n, ...)
        The equilibrium (the field is not checked to vanish there).
    par : sequence of k array_like
        Parameter values, scalars or arrays broadcasting against ``x[0]``.

    Returns
    -------
    A : ndarray, shape (..., n, n)
    D2 : ndarray, shape (..., n, n, n)
    D3 : ndarray, shape (..., n, n, n, n)
        Indexed ``[..., i, j, ...]`` = derivative of ``f_i`` with respect to ``x_j``, ...
    """
    x = np.asarray(x, dtype=float)
    shape = _batch_shape(system, x, par)
    return tuple(_batch_last_to_first(getattr(system, name)(x, par), rank, shape)
                 for name, rank in (("jac", 2), ("hess", 3), ("d3", 4)))


def lyapunov_coefficient(system: System, x: ArrayLike, par: Sequence[ArrayLike], omega: ArrayLike | None = None
                         ) -> LyapunovData:
    """Normal-form data of ``system`` at the equilibrium ``x`` for parameters ``par`` (batched).

    Parameters
    ----------
    system : System
        Any system; its exact ``jac``, ``hess`` and ``d3`` are evaluated at ``x``.
    x : array_like, shape (n, ...)
        An equilibrium at a Hopf point (``f(x, par) = 0``); the trailing axes are a batch.
    par : sequence of k array_like
        Parameter values broadcasting against ``x[0]``.
    omega : array_like, optional
        The critical frequency, if known (see :func:`first_lyapunov_coefficient`).

    Returns
    -------
    LyapunovData
        With the batch shape of ``x[0]`` and ``par`` broadcast together.

    Raises
    ------
    ValueError
        If ``x`` is not an equilibrium: its residual ``max |f(x)| / (1 + max |A| max |x|)`` exceeds
        :data:`EQUILIBRIUM_RTOL` (the message names ``x`` and the residual).

    Examples
    --------
    The Hopf normal form ``z' = (mu + i) z - z |z|^2`` in Cartesian coordinates at ``mu = 0``:

    >>> import sympy as sp
    >>> from shimmylib.engines.system import from_sympy
    >>> u, v, mu = sp.symbols("u v mu")
    >>> s = from_sympy([u, v], [mu], [mu * u - v - u * (u**2 + v**2), u + mu * v - v * (u**2 + v**2)])
    >>> round(float(lyapunov_coefficient(s, [0.0, 0.0], [0.0]).l1), 12)
    -2.0
    """
    A, D2, D3 = equilibrium_tensors(system, x, par)
    x = np.asarray(x, dtype=float)
    f = _batch_last_to_first(system.f(x, par), 1, A.shape[:-2])
    size = np.max(np.abs(_batch_last_to_first(x, 1, A.shape[:-2])), axis=-1)
    residual = np.max(np.abs(f), axis=-1) / (1.0 + np.max(np.abs(A), axis=(-2, -1)) * size)
    if not np.all(residual <= EQUILIBRIUM_RTOL):
        worst = np.unravel_index(np.argmax(np.where(np.isfinite(residual), residual, np.inf)), residual.shape)
        raise ValueError(f"x is not an equilibrium: the residual max |f(x)| / (1 + max |A| max |x|) is "
                         f"{float(residual[worst]):.3g} at batch index {tuple(map(int, worst))} (x = "
                         f"{_batch_last_to_first(x, 1, A.shape[:-2])[worst]}), above EQUILIBRIUM_RTOL = "
                         f"{EQUILIBRIUM_RTOL:g}")
    return first_lyapunov_coefficient(A, *multilinear_forms(D2, D3), omega=omega)


def eigenvalue_derivative(system: System, x: ArrayLike, par: Sequence[ArrayLike], k: str,
                          data: LyapunovData) -> np.ndarray:
    """``d lambda / d par_k`` of the critical eigenvalue ``i omega``, following the equilibrium.

    With the equilibrium moving as ``dx/dpar_k = -A^{-1} f_k``, the Jacobian changes by
    ``J_k + D2 (dx/dpar_k)``, and for the simple eigenvalue with the normalised eigenvectors of
    ``data``, ``d lambda = <p, dA q>``. ``Re`` of it is the transversality of the Hopf point.

    Parameters
    ----------
    system, x, par
        As in :func:`lyapunov_coefficient`.
    k : str
        The parameter's name (one of ``system.params``).
    data : LyapunovData
        From :func:`lyapunov_coefficient` at the same points.

    Returns
    -------
    ndarray, complex, shape (...)
    """
    checks.named("k", k, system.params, "parameter")
    x = np.asarray(x, dtype=float)
    shape = _batch_shape(system, x, par)
    A = _batch_last_to_first(system.jac(x, par), 2, shape)
    D2 = _batch_last_to_first(system.hess(x, par), 3, shape)
    f_k = _batch_last_to_first(system.dpar(x, par, k), 1, shape)
    J_k = _batch_last_to_first(system.jac_dpar(x, par, k), 2, shape)
    dx = -_solve(A, f_k)
    dA = J_k + np.einsum("...ijk,...k->...ij", D2, dx)
    return _dot(data.p_adj, np.einsum("...ij,...j->...i", dA, data.q))


class BautinStatus(enum.Enum):
    """How :func:`locate_bautin` ended."""

    #: The three conditions (equilibrium, critical pair on the axis, l1 = 0) hold to the tolerance.
    LOCATED = "located"
    #: The solver stopped without a root (a sign change of l1 through a pole, or a bad start).
    NOT_CONVERGED = "not converged"


@dataclass(frozen=True, eq=False)
class BautinPoint:
    """Result of :func:`locate_bautin`.

    Attributes
    ----------
    x : ndarray, shape (n,)
        The equilibrium at the point.
    par : ndarray, shape (k,)
        All parameters there (the two free ones solved for), in the order of ``params``;
        ``point[name]`` reads one by name.
    omega : float
        Frequency of the critical pair (rad per unit time).
    status : BautinStatus
    residual : float
        Largest scaled residual of the defining equations at ``x``, ``par``.
    """

    x: np.ndarray
    par: np.ndarray
    omega: float
    status: BautinStatus
    residual: float
    params: tuple[str, ...] = ()

    def __getitem__(self, name: str) -> float:
        """The parameter ``name`` at the point; :class:`ValueError` naming it if unknown."""
        return float(self.par[checks.named("name", name, self.params, "parameter")])


def locate_bautin(system: System, x: ArrayLike, par: Sequence[float], free: tuple[str, str], *,
                  l1_scale: float = 1.0, tol: float = 1e-12, residual_tol: float = 1e-8) -> BautinPoint:
    """Solve for a Bautin point (Hopf point with l1 = 0) in the two parameters ``free``.

    The unknowns are the equilibrium ``x`` and the two free parameters; the ``n + 2`` equations are
    ``f(x, par) = 0``, ``Re(lambda) / |lambda| = 0`` for the eigenvalue with positive imaginary part
    nearest the imaginary axis, and ``l1 / l1_scale = 0``. They are solved by Powell's hybrid method
    from the given start (a point near the Hopf curve, e.g. interpolated between two samples across
    which l1 changes sign). Turning points of the Hopf curve in either parameter do not matter.

    Parameters
    ----------
    system : System
    x : array_like, shape (n,)
        Start for the equilibrium.
    par : sequence of k float
        Start for the parameters (the non-free ones are held).
    free : pair of str
        The names of the two parameters solved for.
    l1_scale : float
        Typical size of l1 near the point, so that the equations are of comparable size.
    tol : float
        Relative step tolerance of the solver (``xtol``).
    residual_tol : float
        Largest scaled residual accepted as :attr:`BautinStatus.LOCATED`.

    Returns
    -------
    BautinPoint
        ``status`` says whether the point was located; a sign change of l1 through a pole
        (resonance) gives :attr:`BautinStatus.NOT_CONVERGED`.

    Raises
    ------
    ValueError
        If ``x`` or ``par`` have the wrong length, ``free`` does not name two distinct parameters,
        or ``l1_scale`` is not finite and positive.
    """
    x0 = np.asarray(x, dtype=float)
    par0 = np.asarray(par, dtype=float)
    if x0.shape != (system.n,) or par0.shape != (system.k,):
        raise ValueError(f"x and par must have shapes ({system.n},) and ({system.k},) for {system.name}, "
                         f"got {x0.shape} and {par0.shape}")
    if not isinstance(free, (tuple, list)) or len(free) != 2:
        raise ValueError(f"free must name two distinct parameters, got {free!r}")
    i, j = (checks.named("free", f, system.params, "parameter") for f in free)
    if i == j:
        raise ValueError(f"free must name two distinct parameters, got {free!r}")
    if not (np.isfinite(l1_scale) and l1_scale > 0):
        raise ValueError(f"l1_scale must be finite and positive, got {l1_scale!r}")

    def split(y: np.ndarray) -> tuple[np.ndarray, list[float]]:
        p = par0.copy()
        p[[i, j]] = y[system.n:]
        return y[: system.n], list(p)

    def equations(y: np.ndarray) -> np.ndarray:
        xs, p = split(y)
        f = system.f(xs, p)
        A, D2, D3 = equilibrium_tensors(system, xs, p)
        w = np.linalg.eigvals(A)
        if not np.any(w.imag > 0):
            return np.full(y.size, 1e3)  # a trial step without a complex pair: a large residual sends it back
        lam = w[_critical_index(w, None)]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # off the Hopf curve while iterating
            L = first_lyapunov_coefficient(A, *multilinear_forms(D2, D3))
        return np.r_[f, lam.real / abs(lam), float(L.l1) / l1_scale]

    y0 = np.r_[x0, par0[[i, j]]]
    from scipy.optimize import root  # here, not on import: only this function needs scipy.optimize

    sol = root(equations, y0, method="hybr", options={"xtol": tol})
    residual = float(np.max(np.abs(equations(sol.x))))
    xs, p = split(sol.x)
    ok = bool(residual < residual_tol)  # the residual decides: hybr may report failure at an exact root at 0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        omega = float(lyapunov_coefficient(system, xs, p).omega) if ok else float("nan")
    return BautinPoint(x=xs, par=np.asarray(p), omega=omega,
                       status=BautinStatus.LOCATED if ok else BautinStatus.NOT_CONVERGED, residual=residual,
                       params=tuple(system.params))
