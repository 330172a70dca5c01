"""Hopf bifurcations of the trivial equilibrium: Hopf points, criticality, Bautin points (Sections 3.2, 4.2).

The normal form itself is generic and lives in :mod:`shimmylib.engines.normal_form` (Kuznetsov's
first Lyapunov coefficient ``l1`` with ``<q, q> = 1``, ``<p, q> = 1``; ``l1 < 0`` supercritical,
``l1 > 0`` subcritical). This module finds the wheel's Hopf points and applies the engine to
:func:`shimmylib.models.towed_wheel.system` at x = 0. In polar form, ``z = r exp(i theta)``, the normal
form is Eq. (10) of the paper,

.. math::  \\dot r = r\\,(\\lambda_V (V - V_{cr}) + \\omega\\, l_1\\, r^2),

so the small cycle has ``r^2 = -lambda_V (V - V_cr) / (omega l1)`` and, to first order,
``x(t) = 2 Re(r q exp(i omega t))``.

The Hopf velocities are the positive real roots of the Hurwitz determinant Delta_{n-1}(V) (see
:mod:`shimmylib.analyses.stability`) at which the characteristic polynomial has a pair ``+-i omega``:
where Delta_{n-1} vanishes two eigenvalues sum to zero, and the point is a Hopf point when they are a
conjugate pair on the imaginary axis (two real ones ``+-mu`` make a neutral saddle). The pair is the
one of the Jacobian's eigenvalues whose sum vanishes nearest that V, so a second pair close to the
axis (a nearly undamped absorber) is not mistaken for it; its frequency is checked against the
characteristic polynomial.

The paper's constant ``rho`` of Eq. (10) is the same cubic coefficient for another amplitude: the
real Jordan coordinates ``(y1, y2)`` of the unit eigenvector, ``x = y1 Re(q) - y2 Im(q)``, with
``r = |(y1, y2)| = 2 |z|``. Then ``rho = Re(c1) / 4 = omega l1 / 4`` (:data:`RHO_NORMALISATION`), which
reproduces the k_nl-slopes of the paper's Eqs. (13)-(14) to four digits. Signs, and every sign change
(criticality, Bautin points, :func:`critical_k_nl`), do not depend on the normalisation. The paper's
k_nl-free parts are reproduced too, to every quoted digit, once the slip dependence of the relaxation
length is dropped from the cubic terms (``frozen_sigma=True``, :data:`FROZEN_SIGMA_NOTE`); the default
keeps the model of Eq. (1).
"""

from __future__ import annotations

import enum
import functools
import math
import warnings
from dataclasses import dataclass
from typing import Mapping

import numpy as np
from numpy.typing import ArrayLike

from ..engines.checks import choose
from ..engines.presets import Checked, integer, setting
from ..engines import checks
from ..engines import normal_form as nf
from ..engines.system import System, from_source
from ..models import SOURCES
from ..models import towed_wheel
from ..models.paper import paper_params
from ..models.parameters import Absorber, Params, check_params, check_velocity
from ..models.wheel_model import WheelModel, check_model
from .stability import (NEAR_REAL_RTOL, boundary_polynomials, characteristic_polynomial, real_roots,
                        trail_stable_for_all_V)

__all__ = ["HopfCriticality", "HopfPoint", "hopf_points", "hopf_point", "rho_in_k_nl", "CriticalStiffness", "critical_k_nl", "predicted_amplitude",
           "predicted_cycle", "HopfBoundary", "BoundaryPoint", "hopf_boundary", "boundary_trails", "BautinPoint",
           "bautin_points", "RHO_NORMALISATION", "FROZEN_SIGMA_NOTE", "HopfPreset", "PRESETS", "preset",
           "TRAIL_MIN", "TRAIL_MARGIN", "PAIR_RTOL", "SPECTRUM_RTOL"]

Grid = Mapping[str, ArrayLike] | None

#: The paper's ``rho`` (Eq. 10) is ``RHO_NORMALISATION * Re(c1) = RHO_NORMALISATION * omega * l1``.
RHO_NORMALISATION = 0.25

#: Tolerance of the checks on the critical pair at a Hopf point (:func:`_crossing_pairs`): its growth rate,
#: relative to the spectral radius, and the characteristic polynomial at it, relative to the size of its
#: terms; beyond it the parameter set is refused, because double precision cannot resolve its eigenvalues
#: (time scales too far apart).
PAIR_RTOL = 1e-6

#: Tolerance of the same polynomial check on the rest of the spectrum, which enters the normal form through
#: the resolvents ``A^{-1}`` and ``(2 i omega - A)^{-1}``: a tiny eigenvalue (V near 0 with no steering
#: stiffness) has few correct digits of its own and is accepted, one that is wrong at the scale of the
#: spectrum (masses of 1e50) is not.
SPECTRUM_RTOL = 1e-3

#: Why :func:`hopf_points` and friends offer ``frozen_sigma``.
FROZEN_SIGMA_NOTE = ("Holding the relaxation length at sigma0 in the cubic terms of the normal form (instead of "
                     "sigma0 exp(-alpha'^2), as Eq. 1 states) reproduces the paper's Eqs. (13)-(14) to every "
                     "quoted digit; with the slip-dependent sigma the k_nl-free parts are 1.5-3.7 % lower.")



@dataclass(frozen=True)
class HopfPreset(Checked):
    """Resolution of the Hopf charts for one notebook quality.

    Attributes
    ----------
    n_samples : int
        Samples of the parameter (the trail e) along the stability boundary, at least 2.
    """

    n_samples: int = setting(integer(2))


#: Resolution of the charts per notebook quality.
PRESETS: dict[str, HopfPreset] = {"test": HopfPreset(n_samples=120), "book": HopfPreset(n_samples=600),
                                  "paper": HopfPreset(n_samples=3000)}

#: The smallest mechanical trail e (m) of the charts along the boundary (:func:`boundary_trails`); the
#: boundary reaches e = 0 only at V = 0.
TRAIL_MIN = 0.005
#: The charts of the wheel's boundary end this fraction below the trail above which the wheel is stable at
#: every V (:func:`~shimmylib.analyses.stability.trail_stable_for_all_V`), where its two Hopf points merge.
TRAIL_MARGIN = 1e-9


def preset(quality: str) -> HopfPreset:
    """The :class:`HopfPreset` of notebook ``quality`` (``"test"``, ``"book"`` or ``"paper"``).

    >>> preset("test").n_samples
    120
    """
    return choose(PRESETS, quality)


# --------------------------------------------------------------------------- the wheel as a System at x = 0
@functools.cache
def _frozen_sigma_system(n: int) -> System:
    """The wheel with the relaxation length held at sigma0 in the nonlinear terms, as a System.

    ``sigma0 exp(-alpha'^2)`` enters the field only as a factor ``exp(+-alpha'^2)`` of terms that are
    at least linear in the state, so setting that factor to one changes the third derivatives at
    x = 0 and leaves the Jacobian and the second derivatives there unchanged.
    """
    wheel = towed_wheel.system(n)
    return from_source(wheel.states, wheel.params, functools.partial(_frozen_sigma_equations, n),
                       sources=(__file__, *SOURCES), label=f"hopf._frozen_sigma_system({n})",
                       name=f"towed wheel ({n} states), sigma frozen")


def _frozen_sigma_equations(n: int) -> tuple:
    """States, parameters and field of :func:`_frozen_sigma_system`, symbolically."""
    import sympy as sp

    m = towed_wheel.symbolic_model(n)
    alpha = m.x[2]
    f = m.f.subs({sp.exp(-alpha**2): 1, sp.exp(alpha**2): 1}, simultaneous=True)
    if f.has(sp.exp):
        raise AssertionError("the relaxation length no longer enters the field as exp(-alpha**2)")
    return m.x, (m.V, *m.params), list(f)


def _system(p: Params, frozen_sigma: bool) -> System:
    return _frozen_sigma_system(p.n_states) if frozen_sigma else towed_wheel.system(p.n_states)


def _par(p: Params, V: ArrayLike, grid: Grid) -> list:
    """The parameter sequence ``(V, *parameters)`` of :func:`shimmylib.models.towed_wheel.system`."""
    return [np.asarray(V, dtype=float), *towed_wheel.parameter_values(p, grid).values()]


def _hopf_velocities(p: Params, name: str, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """V and omega of every Hopf point for each value of parameter ``name``; shapes (N, K), sorted by V.

    NaN-padded. The V are the positive real roots of Delta_{n-1}(V) at which a conjugate pair is on the
    imaginary axis (:func:`_crossing_pairs`; module docstring). Two pairs crossing together (a double
    root of Delta_{n-1}, which an undamped absorber produces) give two points at one V; a pair that
    crosses near two roots (within :data:`~shimmylib.analyses.stability.NEAR_REAL_RTOL`) is counted once,
    at the root where it is the crossing pair.
    """
    _, delta = boundary_polynomials(p, {name: values})
    roots = real_roots(delta).reshape(values.size, -1)  # (N, K), NaN-padded
    found = np.isfinite(roots)
    pairs = len(np.triu_indices(p.n_states, 1)[0])
    omega, best = np.full(roots.shape + (pairs,), np.nan), np.zeros(roots.shape + (pairs,), bool)
    if np.any(found):
        omega[found], best[found] = _crossing_pairs(p, name, np.broadcast_to(values[:, None], roots.shape)[found],
                                                    roots[found])
    V = np.broadcast_to(roots[..., None], omega.shape).reshape(values.size, -1)
    omega, best = omega.reshape(V.shape), best.reshape(V.shape)
    near = lambda x: np.abs(x[:, :, None] - x[:, None, :]) <= NEAR_REAL_RTOL * np.abs(x[:, :, None])
    repeated = np.any(near(V) & near(omega) & best[:, None, :], axis=-1) & ~best  # counted where it is best
    V = np.where(np.isfinite(omega) & ~repeated, V, np.nan)
    order = np.argsort(V, axis=-1, kind="stable")  # NaN last
    V, omega = np.take_along_axis(V, order, axis=-1), np.take_along_axis(omega, order, axis=-1)
    keep = max(1, int(np.max(np.sum(np.isfinite(V), axis=-1), initial=0)))
    return V[:, :keep], omega[:, :keep]


@functools.cache
def _linear_parameters(n: int) -> frozenset[str]:
    """Names of the parameters that enter the Jacobian at x = 0 of the ``n``-state wheel (not k_nl, Bt, ...)."""
    m = towed_wheel.symbolic_model(n)
    J0 = m.jacobian.subs({s: 0 for s in m.x})
    return frozenset(str(s) for s in J0.free_symbols) & set(m.param_names)


def _extreme_parameters(p: Params) -> str:
    """The parameters of ``p`` that enter the linearisation and lie furthest from Table 1, for a refusal."""
    ref = paper_params(k_nl=1.0).values()
    linear = _linear_parameters(p.n_states)
    ratio = {k: abs(math.log10(abs(v) / abs(ref[k]))) for k, v in p.values().items()
             if k in linear and v != 0 and ref[k] != 0}
    worst = sorted(ratio, key=ratio.get, reverse=True)
    far = [k for k in worst if ratio[k] > 3] or worst[:1]
    return ", ".join(f"{k} = {p.values()[k]:.3g}" for k in far)


def _crossing_pairs(p: Params, name: str, values: np.ndarray, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The pairs ``+-i omega`` on the imaginary axis at roots V (shape (M,)) of Delta_{n-1}.

    Delta_{n-1} is, up to a factor, the product of ``lambda_i + lambda_j`` over the pairs of eigenvalues,
    so at its root V some pair sums to zero: a conjugate pair on the imaginary axis (a Hopf point) or
    two real eigenvalues ``+-mu`` (a neutral saddle, no Hopf point). The pair is found among the
    eigenvalues of the Jacobian: of the conjugate pairs and the pairs of real eigenvalues, the one whose
    sum, followed to first order in V (``d lambda / dV`` from the eigenvectors), vanishes nearest V.
    Comparing crossings in V, not distances to the axis, tells the crossing pair from a second pair that
    stays close to the axis (a nearly undamped absorber), which spoils the frequency that the
    characteristic polynomial alone gives (the common root of its even and odd parts). Any other
    conjugate pair that is on the axis too (to :data:`PAIR_RTOL`) and crosses within ``NEAR_REAL_RTOL V``
    of V crosses there as well (a double Hopf point): that is the width of a cluster of roots that
    :func:`~shimmylib.analyses.stability.real_roots` takes at its centre, which is where two pairs that
    cross close together (both within rounding of the axis, so that Delta_{n-1} cannot separate them)
    have their boundary.
    Each Hopf pair is then checked: its growth rate vanishes to :data:`PAIR_RTOL` of the spectral
    radius, it is a root of the characteristic polynomial to :data:`PAIR_RTOL` of the size of its terms
    (two independent computations: LAPACK and the symbolic coefficients), and so is every other
    eigenvalue to :data:`SPECTRUM_RTOL` (the normal form uses them all).

    Returns
    -------
    omega : ndarray, shape (M, P)
        For each of the ``P = n (n - 1) / 2`` pairs of eigenvalues, the frequency of a conjugate pair
        that crosses the axis at V, NaN for the others.
    best : ndarray of bool, shape (M, P)
        The pair that vanishes nearest V (True also where it is a neutral saddle).

    Raises
    ------
    ValueError
        If a check fails: double precision does not resolve the eigenvalues of the parameter set (the
        message names the parameters that enter the linearisation furthest from Table 1).
    """
    system = towed_wheel.system(p.n_states)
    x0 = np.zeros((p.n_states,) + V.shape)
    par = _par(p, V, {name: values})
    J = np.moveaxis(system.jac(x0, par), (0, 1), (-2, -1))  # (M, n, n)
    J_V = np.moveaxis(system.jac_dpar(x0, par, "V"), (0, 1), (-2, -1))  # the equilibrium stays at x = 0
    lam, Q = np.linalg.eig(J)
    dlam = np.diagonal(np.linalg.solve(Q, J_V @ Q), axis1=-2, axis2=-1)
    i, j = np.triu_indices(p.n_states, 1)
    conjugate = (lam[:, i].imag > 0) & (lam[:, j] == np.conj(lam[:, i]))
    candidate = conjugate | ((lam[:, i].imag == 0) & (lam[:, j].imag == 0))
    with np.errstate(divide="ignore", invalid="ignore"):
        distance = np.abs((lam[:, i] + lam[:, j]).real / (dlam[:, i] + dlam[:, j]).real)
    distance = np.where(candidate & ~np.isnan(distance), distance, np.inf)
    best = np.arange(i.size) == np.argmin(distance, axis=-1)[:, None]
    off = np.abs(lam[:, i].real) / np.abs(lam).max(axis=-1, keepdims=True)
    hopf = conjugate & (best | ((distance <= NEAR_REAL_RTOL * V[:, None]) & (off <= PAIR_RTOL)))
    off_axis = np.where(conjugate & best, off, 0.0)
    c = characteristic_polynomial(p, {name: values})
    a = np.moveaxis(c[:, 0] + V * c[:, 1], 0, -1)[:, None, :]  # (M, 1, n + 1), highest power first
    terms = a * lam[..., None] ** np.arange(a.shape[-1] - 1, -1, -1)  # (M, n, n + 1)
    residual = np.abs(np.sum(terms, axis=-1)) / np.sum(np.abs(terms), axis=-1)  # (M, n)
    pair_residual = np.where(hopf, residual[:, i], 0.0)
    on_hopf = hopf.any(axis=-1)
    checks = [  # (measure per root, eigenvalue it is worst at, tolerance, what it says)
        (off_axis.max(axis=-1), lam[np.arange(V.size), i[np.argmax(off_axis, axis=-1)]], PAIR_RTOL,
         "of the spectral radius from the axis"),
        (pair_residual.max(axis=-1), lam[np.arange(V.size), i[np.argmax(pair_residual, axis=-1)]], PAIR_RTOL,
         "relative residual as a root of the characteristic polynomial"),
        (np.where(on_hopf, residual.max(axis=-1), 0.0), lam[np.arange(V.size), np.argmax(residual, axis=-1)],
         SPECTRUM_RTOL, "relative residual as a root of the characteristic polynomial")]
    for measure, at, tol, what in checks:
        bad = ~(measure <= tol)
        if np.any(bad):
            k = int(np.argmax(np.where(bad, np.nan_to_num(measure, nan=np.inf), -np.inf)))
            scale = abs(at[k]) / np.abs(lam[k]).max()
            raise ValueError(f"the parameter set is outside what double precision resolves ({_extreme_parameters(p)}): "
                             f"the Hurwitz determinant vanishes at V = {V[k]:.6g}, but the eigenvalue {at[k]:.6g} "
                             f"of the Jacobian there ({scale:.1e} of the spectral radius) has {measure[k]:.1e} "
                             f"{what} (more than {tol:g}): its time scales are too far apart")
    return np.where(hopf, lam[:, i].imag, np.nan), best


def _normal_form(p: Params, name: str, values: np.ndarray, V: np.ndarray, omega: np.ndarray,
                 frozen_sigma: bool = False) -> tuple[nf.LyapunovData, np.ndarray]:
    """Normal-form data and exact ``d lambda / dV`` at Hopf points ``(values, V)`` with the crossing pair's
    ``omega`` (:func:`_crossing_pairs`), all shape (M,)."""
    system = _system(p, frozen_sigma)
    x0 = np.zeros((p.n_states,) + V.shape)
    par = _par(p, V, {name: values})
    L = nf.lyapunov_coefficient(system, x0, par, omega=omega)
    return L, nf.eigenvalue_derivative(system, x0, par, "V", L)


# --------------------------------------------------------------------------- Hopf points of the shimmy model
class HopfCriticality(enum.Enum):
    """The criticality of a Hopf point, its value the word the book prints.

    ``SUPERCRITICAL``: the first Lyapunov coefficient is negative, the small cycles born at the point
    are stable; ``SUBCRITICAL``: positive, they are unstable; ``DEGENERATE``: zero (a Bautin point,
    the cubic normal form cannot decide).
    """

    SUPERCRITICAL = "supercritical"
    SUBCRITICAL = "subcritical"
    DEGENERATE = "degenerate"

    @classmethod
    def of(cls, l1: float) -> HopfCriticality:
        """The criticality of a point with first Lyapunov coefficient ``l1`` (or any quantity of its sign, rho).

        >>> HopfCriticality.of(-0.5), HopfCriticality.of(0.0)
        (<HopfCriticality.SUPERCRITICAL: 'supercritical'>, <HopfCriticality.DEGENERATE: 'degenerate'>)
        """
        return cls.SUPERCRITICAL if l1 < 0 else cls.SUBCRITICAL if l1 > 0 else cls.DEGENERATE


@dataclass(frozen=True, eq=False)
class HopfPoint:
    """One Hopf point of the trivial equilibrium.

    Attributes
    ----------
    V : float
        Critical towing velocity V_cr.
    omega : float
        Frequency of the critical pair (rad/s); the small cycle has period ``2 pi / omega``.
    dRe_dV : float
        Transversality ``d Re(lambda) / dV`` (lambda_V of Eq. 10): positive where stability is lost
        as V increases.
    l1 : float
        First Lyapunov coefficient, Kuznetsov's normalisation (module docstring).
    rho : float
        The paper's Poincare-Lyapunov constant, ``RHO_NORMALISATION * omega * l1``.
    criticality : HopfCriticality
        ``SUPERCRITICAL`` (l1 < 0), ``SUBCRITICAL`` (l1 > 0) or ``DEGENERATE`` (l1 = 0).
    q, p_adj : ndarray, complex, shape (n,)
        Critical and adjoint eigenvectors in the state order of :mod:`shimmylib.models.towed_wheel`.
    dIm_dV : float
        ``d Im(lambda) / dV``, the linear frequency drift.
    c1 : complex
        Cubic normal-form coefficient (``Re(c1) = omega l1``).
    dl1_dk_nl : float
        ``d l1 / d k_nl``: ``l1`` is affine in the absorber's cubic stiffness (``l1_at``); NaN where
        not known (no absorber, or a model not known to have ``k_nl`` in third-order terms only).
    residual : float
        ``|Re lambda| / |lambda|`` of the critical pair: how far the point is from an exact Hopf point.
    k_nl : float
        The absorber's cubic stiffness at which ``l1`` is given (NaN without absorber).
    """

    V: float
    omega: float
    dRe_dV: float
    l1: float
    rho: float
    criticality: HopfCriticality
    q: np.ndarray
    p_adj: np.ndarray
    dIm_dV: float
    c1: complex
    dl1_dk_nl: float = math.nan
    residual: float = math.nan
    k_nl: float = math.nan

    def l1_at(self, k_nl: float) -> float:
        """``l1`` at the cubic stiffness ``k_nl`` (the point's ``l1`` at its own ``k_nl`` plus the slope
        times the change; NaN where the slope is not known)."""
        return self.l1 + self.dl1_dk_nl * (checks.real("k_nl", k_nl) - self.k_nl)

    @property
    def k_nl_critical(self) -> float:
        """The ``k_nl`` at which ``l1`` vanishes (the criticality changes); NaN where the slope is not
        known or zero."""
        return self.k_nl - self.l1 / self.dl1_dk_nl if self.dl1_dk_nl else math.nan


def _points_at(p: Params) -> tuple[np.ndarray, np.ndarray]:
    """V and omega, shape (K,), of the Hopf points of ``p`` itself."""
    V, omega = _hopf_velocities(p, "e", np.array([p.e]))
    ok = np.isfinite(V[0])
    return V[0][ok], omega[0][ok]


def hopf_points(p: Params, frozen_sigma: bool = False) -> list[HopfPoint]:
    """Every Hopf point of the trivial equilibrium of ``p``, sorted by V.

    The V are exact roots of the Hurwitz determinant (see :mod:`shimmylib.analyses.stability`) where
    the characteristic polynomial has a pair ``+-i omega`` (module docstring), so they are the ends of
    the unstable intervals where a complex pair crosses; l1 uses the exact second and third
    derivatives of the field at x = 0 (:func:`shimmylib.engines.normal_form.lyapunov_coefficient`).

    ``frozen_sigma=True`` holds the relaxation length at sigma0 in the cubic terms instead of
    sigma0 exp(-alpha'^2) (:data:`FROZEN_SIGMA_NOTE`); it exists to explain the paper's numbers, the
    default is the model of Eq. (1).

    Raises
    ------
    ValueError
        If the eigenvalues of the parameter set cannot be resolved in double precision at a Hopf
        point (:data:`PAIR_RTOL`; for example an inertia of 1e50 next to Table 1 values): the message
        names the parameters that enter the linearisation furthest from Table 1 (never k_nl), and says
        which check failed. Undamped and nearly undamped absorbers are resolved: each crossing pair is
        told from a second pair close to the axis by the eigenvalues (:func:`_crossing_pairs`).

    >>> [(round(h.V, 4), h.criticality.value) for h in hopf_points(Params())]
    [(0.2247, 'supercritical'), (89.712, 'supercritical')]
    """
    check_params(p)
    V, omega = _points_at(p)
    if V.size == 0:
        return []
    L, dlam = _normal_form(p, "e", np.full(V.shape, p.e), V, omega, frozen_sigma)
    if np.any(dlam.real == 0):
        warnings.warn("a Hopf point with zero transversality: its amplitude prediction is invalid",
                      RuntimeWarning, stacklevel=2)
    ab = p.absorber
    slope = _c1_slope(ab, L).real / L.omega if ab is not None and ab.k_a > 0 else np.full(V.shape, np.nan)
    return [HopfPoint(V=float(V[i]), omega=float(L.omega[i]), dRe_dV=float(dlam[i].real),
                      l1=float(L.l1[i]), rho=float(RHO_NORMALISATION * L.c1[i].real),
                      criticality=HopfCriticality.of(L.l1[i]), q=L.q[i], p_adj=L.p_adj[i],
                      dIm_dV=float(dlam[i].imag), c1=complex(L.c1[i]), dl1_dk_nl=float(slope[i]),
                      residual=float(L.residual[i]), k_nl=math.nan if ab is None else ab.k_nl)
            for i in range(V.size)]


def hopf_point(model: WheelModel, p: Params, V: float) -> HopfPoint:
    """The Hopf point of the straight run of any wheel model at the speed ``V``: its normal form and
    criticality (``V`` an end of :func:`~shimmylib.analyses.stability.unstable_speeds`).

    The normal form of the engine (:mod:`shimmylib.engines.normal_form`) at ``model``'s straight
    run: with the exact third-derivative tensor where ``model.exact_d3``, else with central
    differences of the exact Hessian (:func:`~shimmylib.engines.normal_form.hessian_difference_form`),
    for the large semi-discretised tyres. Where ``model.l1_affine_in_k_nl``, ``dl1_dk_nl`` is the
    exact slope ``l1(k_nl = 1) - l1(k_nl = 0)``; NaN otherwise. For the paper wheel
    :func:`hopf_points` gives the same points from the exact Hurwitz roots, batched.

    Parameters
    ----------
    model : WheelModel
    p : Params
        The wheel and its absorber (``l1`` at its ``k_nl``).
    V : float
        The speed (finite, positive); where the straight run is not at a Hopf point, ``residual``
        says how far it is.

    Returns
    -------
    HopfPoint
        ``q`` and ``p_adj`` in the model's state order.
    """
    check_model(model, p)
    V = check_velocity(V)
    x = model.equilibrium
    here = straight_run_normal_form(model, model.par(p, V))
    slope = math.nan
    if model.l1_affine_in_k_nl:
        base = here if p.absorber.k_nl == 0 else straight_run_normal_form(model, model.par(p.replace(k_nl=0.0), V))
        slope = float(straight_run_normal_form(model, model.par(p.replace(k_nl=1.0), V)).l1 - base.l1)
    dlam = complex(nf.eigenvalue_derivative(model.system, x, model.par(p, V), "V", here))
    return HopfPoint(V=V, omega=float(here.omega), dRe_dV=dlam.real, l1=float(here.l1),
                     rho=float(RHO_NORMALISATION * here.c1.real), criticality=HopfCriticality.of(float(here.l1)),
                     q=here.q, p_adj=here.p_adj, dIm_dV=dlam.imag, c1=complex(here.c1), dl1_dk_nl=slope,
                     residual=float(here.residual), k_nl=p.absorber.k_nl)


def straight_run_normal_form(model: WheelModel, par: list) -> nf.LyapunovData:
    """The normal-form data at ``model``'s straight run for its parameter vector ``par``
    (:meth:`~shimmylib.models.wheel_model.WheelModel.par`): with the exact third derivatives where
    ``model.exact_d3``, else with central differences of the exact Hessian; the critical pair is
    the eigenvalue with positive imaginary part nearest the imaginary axis."""
    x = model.equilibrium
    if model.exact_d3:
        return nf.lyapunov_coefficient(model.system, x, par)
    S = model.system
    A, D2 = S.jac(x, par), S.hess(x, par)
    B = lambda u, v: np.einsum("ijk,j,k->i", D2, u, v)
    return nf.first_lyapunov_coefficient(A, B, nf.hessian_difference_form(S, x, par))


def rho_in_k_nl(p: Params, frozen_sigma: bool = False) -> tuple[np.ndarray, np.ndarray]:
    r"""The paper's rho at each Hopf point as an affine function of k_nl: ``rho = rho_0 + k_nl * slope``.

    k_nl enters the field linearly and only through the cubic term ``k_nl d^3`` of the absorber torque
    (``d = psi - phi``), so the linearisation (V, omega, q, p) and the second derivatives do not
    depend on it and c1 is affine in it. ``rho_0`` is the normal form at k_nl = 0; the slope is that
    cubic term alone,

    .. math::  \frac{\partial c_1}{\partial k_{nl}} = -3\, |d|^2 d\, \frac{i \omega\, \bar p_\varphi}{k_a},
               \qquad d = q_\psi - q_\varphi = \frac{-I_a \omega^2 q_\varphi}{k_a + i c_a \omega},

    where both fractions come from the eigenvector equations (the ``phi_dot`` row of ``A q = i omega q``
    and the ``phi`` column of ``conj(p)^T A = i omega conj(p)^T``). Written so, no small quantity is a
    difference of large ones, and the slope keeps its digits for a very stiff absorber, where ``psi``
    and ``phi`` move almost as one body. Entries follow the order of :func:`hopf_points`;
    ``frozen_sigma`` as there.

    Returns
    -------
    rho_0, slope : ndarray, shape (K,)
        ``rho`` at k_nl = 0 and ``d rho / d k_nl`` (the paper's Eqs. 13-14 in this form).

    Raises
    ------
    ValueError
        If ``p`` has no absorber or its ``k_a`` is not positive, or as :func:`hopf_points`.
    """
    check_params(p)
    _, _, rho_0, slope = _rho_lines(p, frozen_sigma)
    return rho_0, slope


def _rho_lines(p: Params, frozen_sigma: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """V, omega, rho_0 and slope, each shape (K,), of the Hopf points of ``p`` (:func:`rho_in_k_nl`)."""
    if p.absorber is None:
        raise ValueError("rho_in_k_nl needs a parameter set with an absorber (k_nl is one of its fields)")
    ab = p.absorber
    if not ab.k_a > 0:
        raise ValueError(f"rho_in_k_nl needs a positive absorber stiffness k_a, got {ab.k_a!r}")
    V, omega = _points_at(p)
    L, _ = _normal_form(p.replace(k_nl=0.0), "e", np.full(V.shape, p.e), V, omega, frozen_sigma)
    return V, L.omega, RHO_NORMALISATION * L.c1.real, RHO_NORMALISATION * _c1_slope(ab, L).real


def _c1_slope(ab: Absorber, L: nf.LyapunovData) -> np.ndarray:
    """``d c1 / d k_nl`` at the paper wheel's Hopf points ``L`` with the absorber ``ab`` (``k_a > 0``):
    the closed form of :func:`rho_in_k_nl`."""
    i_phi = towed_wheel.STATE_NAMES.index("phi")
    q_phi, p_phi = L.q[..., i_phi], L.p_adj[..., i_phi]
    d = -ab.I_a * L.omega**2 * q_phi / (ab.k_a + 1j * ab.c_a * L.omega)
    return -3.0 * np.abs(d) ** 2 * d * 1j * L.omega * np.conj(p_phi) / ab.k_a


@dataclass(frozen=True)
class CriticalStiffness:
    """Where one Hopf point changes criticality as the absorber's cubic stiffness k_nl varies.

    ``rho = rho_0 + k_nl * slope`` is exact (:func:`rho_in_k_nl`), so the point is supercritical
    (``rho < 0``) on one side of ``k_nl`` and subcritical on the other.

    Attributes
    ----------
    V : float
        The Hopf point's critical towing velocity (m/s); it does not depend on k_nl.
    omega : float
        Its frequency (rad/s).
    rho_0 : float
        The paper's rho (Eq. 10) at k_nl = 0.
    slope : float
        ``d rho / d k_nl`` (the paper's Eqs. 13-14 are ``rho_0 + slope k_nl``).
    k_nl : float
        ``-rho_0 / slope``, where rho vanishes (independent of the normalisation of rho); NaN where rho
        does not depend on k_nl (the critical eigenvector does not stretch the absorber's spring).
    """

    V: float
    omega: float
    rho_0: float
    slope: float
    k_nl: float

    @property
    def softening_makes_supercritical(self) -> bool:
        """Whether the point is subcritical at k_nl = 0 and a softening spring (k_nl < ``self.k_nl`` < 0)
        makes it supercritical."""
        return bool(self.rho_0 > 0 and self.slope > 0)


def critical_k_nl(p: Params, frozen_sigma: bool = False) -> list[CriticalStiffness]:
    """The absorber's cubic stiffness at which each Hopf point changes criticality, one record per point.

    ``-rho_0 / slope`` from :func:`rho_in_k_nl`; records in the order of :func:`hopf_points`;
    ``frozen_sigma`` as there.

    Raises
    ------
    ValueError
        If ``p`` has no absorber, or as :func:`hopf_points`.

    >>> [(round(c.V, 4), round(c.k_nl, 5)) for c in critical_k_nl(paper_params())][:2]
    [(0.7467, -0.02502), (5.4833, -0.04356)]
    """
    check_params(p)
    V, omega, rho_0, slope = _rho_lines(p, frozen_sigma)
    with np.errstate(divide="ignore", invalid="ignore"):
        k_nl = np.where(slope != 0, -rho_0 / slope, np.nan)
    return [CriticalStiffness(V=float(V[i]), omega=float(omega[i]), rho_0=float(rho_0[i]), slope=float(slope[i]),
                              k_nl=float(k_nl[i])) for i in range(V.size)]


# --------------------------------------------------------------------------- the small cycle
def _radius(p: Params, hp: HopfPoint, V: ArrayLike) -> np.ndarray:
    """Normal-form amplitude ``|z|`` of the small cycle at V (NaN where no cycle exists)."""
    if np.shape(hp.q) != (p.n_states,):
        raise ValueError(f"Hopf point has {np.size(hp.q)} states, the parameter set {p.n_states}")
    V = np.asarray(V, dtype=float)
    if not np.all(np.isfinite(V) & (V > 0)):
        check_velocity(float(V.flat[np.argmax(~(np.isfinite(V) & (V > 0)))]))
    if hp.l1 == 0:
        return np.full(V.shape, np.nan)  # degenerate (Bautin) point: no cubic amplitude law
    r2 = -hp.dRe_dV * (V - hp.V) / (hp.omega * hp.l1)
    return np.sqrt(np.where(r2 >= 0, r2, np.nan))


def predicted_amplitude(p: Params, hp: HopfPoint, V: ArrayLike) -> np.ndarray:
    """Normal-form prediction of ``max |psi|`` on the small cycle born at ``hp``; shape of ``V``.

    ``2 |z| |q_psi|`` with ``|z|^2 = -dRe_dV (V - V_cr) / (omega l1)``: valid to leading order in
    ``|V - V_cr|``; NaN on the side of ``hp.V`` where the normal form has no cycle, and everywhere
    if ``l1 = 0``.
    """
    check_params(p)
    return 2.0 * _radius(p, hp, V) * np.abs(hp.q[0])


def predicted_cycle(p: Params, hp: HopfPoint, V: float, n_points: int = 101
                    ) -> tuple[np.ndarray, np.ndarray, float]:
    """First-order small cycle ``x(t) = 2 Re(|z| q exp(i omega t))`` over one period, at V.

    Parameters
    ----------
    p : Params
    hp : HopfPoint
        A point from :func:`hopf_points` of the same ``p``.
    V : float
        Towing velocity on the side of ``hp.V`` where the cycle exists.
    n_points : int
        Samples of the closed orbit, ``t`` from 0 to the period inclusive (``x[:, -1] == x[:, 0]``).

    Returns
    -------
    t : ndarray, shape (n_points,)
        Time (s).
    x : ndarray, shape (n, n_points)
        States ``(psi, psi_dot, alpha[, phi, phi_dot])`` on the predicted cycle.
    period : float
        ``2 pi / omega`` (s).

    Raises
    ------
    ValueError
        If no cycle exists at V according to the normal form (wrong side of ``hp.V``, or l1 = 0), or
        ``n_points < 2``.
    """
    check_params(p)
    if n_points < 2:
        raise ValueError(f"n_points must be at least 2, got {n_points}")
    r = float(_radius(p, hp, check_velocity(V)))
    if hp.l1 == 0:
        raise ValueError(f"the Hopf point at V = {hp.V:.6g} is degenerate (l1 = 0): no cubic amplitude law")
    if not np.isfinite(r):
        side = "above" if hp.dRe_dV * hp.l1 < 0 else "below"
        raise ValueError(f"no small cycle at V = {V}: the {hp.criticality.value} Hopf point at V = {hp.V:.6g} "
                         f"has its cycles {side} it")
    period = 2.0 * np.pi / hp.omega
    t = np.linspace(0.0, period, n_points)
    x = 2.0 * r * np.real(hp.q[:, None] * np.exp(1j * hp.omega * t))
    return t, x, period


# --------------------------------------------------------------------------- Hopf boundary in a parameter plane
@dataclass(frozen=True, eq=False)
class HopfBoundary:
    """The Hopf curves of the trivial equilibrium in the plane (V, ``name``), sampled in ``name``.

    Row ``i`` holds every Hopf point at ``values[i]``, sorted by V; column ``k`` is the k-th Hopf
    point from the left (a branch of the boundary while the number of points does not change).
    All arrays of shape (N, K) are NaN where a row has fewer than K points.

    Attributes
    ----------
    name : str
        The parameter along the boundary (e.g. ``"e"``, the mechanical trail).
    values : ndarray, shape (N,)
    V, omega, dRe_dV, l1, rho : ndarray, shape (N, K)
        As in :class:`HopfPoint`.
    """

    name: str
    values: np.ndarray
    V: np.ndarray
    omega: np.ndarray
    dRe_dV: np.ndarray
    l1: np.ndarray
    rho: np.ndarray

    @property
    def count(self) -> np.ndarray:
        """Number of Hopf points at each sample, shape (N,)."""
        return np.sum(np.isfinite(self.V), axis=1)

    def segments(self) -> np.ndarray:
        """The boundary as straight pieces between samples, shape (M, 2, 2) of (row, column) indices.

        Between two samples with the same number of points the k-th points are joined (Hopf curves
        are roots of one polynomial in V, so they cannot cross). Where two points appear or vanish
        between samples, the curve turns back in ``name``: the two adjacent points that have no
        partner are joined to each other and the rest are matched in order (the pair chosen
        minimises the distance in log V). Larger jumps in the count mean the sampling is too coarse
        there; they are left unjoined, with a warning.
        """
        pieces = []
        logV = np.log(self.V)
        for i in range(self.values.size - 1):
            m, n = self.count[i], self.count[i + 1]
            if m == n:
                pieces += [((i, k), (i + 1, k)) for k in range(m)]
                continue
            if abs(m - n) != 2:
                warnings.warn(f"{self.name}: Hopf count jumps from {m} to {n} between samples {i} and {i + 1}; "
                              "refine the sampling there", RuntimeWarning, stacklevel=2)
                continue
            few, many = (i, i + 1) if m < n else (i + 1, i)
            a, b = logV[few, : min(m, n)], logV[many, : max(m, n)]
            cost = [np.sum(np.abs(a - np.delete(b, [j, j + 1]))) for j in range(max(m, n) - 1)]
            j = int(np.argmin(cost))
            keep = [k for k in range(max(m, n)) if k not in (j, j + 1)]
            pieces += [tuple(sorted(((few, k), (many, kk)))) for k, kk in enumerate(keep)]
            pieces.append(((many, j), (many, j + 1)))
        return np.array(pieces, dtype=int).reshape(-1, 2, 2)

    def largest_rho(self) -> BoundaryPoint:
        """The sampled Hopf point with the largest rho: the least supercritical (or most subcritical) one.

        Raises
        ------
        ValueError
            If the boundary has no Hopf point.
        """
        if not np.any(np.isfinite(self.rho)):
            raise ValueError("the boundary has no Hopf point")
        i, k = np.unravel_index(np.nanargmax(self.rho), self.rho.shape)
        return BoundaryPoint(name=self.name, value=float(self.values[i]), V=float(self.V[i, k]),
                             rho=float(self.rho[i, k]))

    def closed_spans(self) -> list[tuple[float, float]]:
        """The range of ``name`` spanned by each closed curve of :meth:`curves` (an island of instability
        inside the sampled range), ``(lowest, highest)`` sampled value, in the order of :meth:`curves`."""
        return [(float(self.values[path[:, 0]].min()), float(self.values[path[:, 0]].max()))
                for path in self.curves() if len(path) > 1 and tuple(path[0]) == tuple(path[-1])]

    def curves(self) -> list[np.ndarray]:
        """The pieces of :meth:`segments` chained into connected curves, each (L, 2) of (row, column).

        Open curves (ending at the first or last sample) come first, from one end to the other; closed
        curves follow, their first point repeated at the end.
        """
        neighbours: dict[tuple, list[tuple]] = {}
        for a, b in map(lambda ab: (tuple(ab[0]), tuple(ab[1])), self.segments()):
            neighbours.setdefault(a, []).append(b)
            neighbours.setdefault(b, []).append(a)
        ends = [node for node, nb in neighbours.items() if len(nb) == 1]
        seen: set[tuple] = set()
        out = []
        for start in ends + list(neighbours):
            if start in seen:
                continue
            path, prev = [start], None
            seen.add(start)
            while True:
                nxt = [n for n in neighbours[path[-1]] if n != prev and (n not in seen or n == start)]
                if not nxt:
                    break
                prev = path[-1]
                path.append(nxt[0])
                if nxt[0] == start:
                    break
                seen.add(nxt[0])
            out.append(np.array(path, dtype=int))
        return out


@dataclass(frozen=True)
class BoundaryPoint:
    """One sampled Hopf point of a :class:`HopfBoundary`.

    Attributes
    ----------
    name : str
        The parameter along the boundary.
    value : float
        Its value at the point.
    V : float
        The critical towing velocity there (m/s).
    rho : float
        The paper's rho there.
    """

    name: str
    value: float
    V: float
    rho: float

    @property
    def criticality(self) -> HopfCriticality:
        """``SUPERCRITICAL`` (rho < 0), ``SUBCRITICAL`` (rho > 0) or ``DEGENERATE``."""
        return HopfCriticality.of(self.rho)


def boundary_trails(p: Params, n_samples: int, e_max: float | None = None) -> np.ndarray:
    """Trails e (m) at which to sample the Hopf boundary of ``p``: ``n_samples`` evenly spaced values.

    From :data:`TRAIL_MIN` to ``e_max``; by default to :data:`TRAIL_MARGIN` below the trail above which
    ``p`` is stable at every V (:func:`~shimmylib.analyses.stability.trail_stable_for_all_V`), so the
    last sample still has its Hopf points.

    Returns
    -------
    ndarray, shape (n_samples,)

    Raises
    ------
    ValueError
        If ``n_samples < 2`` or ``e_max`` is not above :data:`TRAIL_MIN`.
    """
    check_params(p)
    n_samples = HopfPreset(n_samples=n_samples).n_samples
    if e_max is None:
        e_max = trail_stable_for_all_V(p) * (1 - TRAIL_MARGIN)
    if not e_max > TRAIL_MIN:
        raise ValueError(f"e_max must be larger than TRAIL_MIN = {TRAIL_MIN}, got {e_max!r}")
    return np.linspace(TRAIL_MIN, e_max, n_samples)


def hopf_boundary(p: Params, values: ArrayLike, name: str = "e", frozen_sigma: bool = False) -> HopfBoundary:
    """Every Hopf point, with its first Lyapunov coefficient, for each value of parameter ``name``.

    One vectorised evaluation: the boundary V come from the exact Hurwitz polynomial at each sample,
    the normal-form coefficients from one batched call over all points found.

    Parameters
    ----------
    p : Params
        The other parameters.
    values : array_like, shape (N,)
        Samples of the parameter ``name`` (any field of ``p`` or of its absorber).
    name : str
        Parameter varied along the boundary; default the mechanical trail ``e``.
    frozen_sigma : bool
        As in :func:`hopf_points`.
    """
    check_params(p)
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or values.size == 0:
        raise ValueError(f"values must be a non-empty 1-d array, got shape {values.shape}")
    if name not in p.values():
        raise ValueError(f"unknown parameter {name!r} for a {p.n_states}-state model")
    V, omega = _hopf_velocities(p, name, values)
    ok = np.isfinite(V)
    out = {k: np.full(V.shape, np.nan) for k in ("omega", "dRe_dV", "l1", "rho")}
    if np.any(ok):
        L, dlam = _normal_form(p, name, np.broadcast_to(values[:, None], V.shape)[ok], V[ok], omega[ok],
                               frozen_sigma)
        out["omega"][ok], out["dRe_dV"][ok], out["l1"][ok] = L.omega, dlam.real, L.l1
        out["rho"][ok] = RHO_NORMALISATION * L.c1.real
    return HopfBoundary(name=name, values=values, V=V, **out)


@dataclass(frozen=True)
class BautinPoint:
    """A generalised Hopf (Bautin) point: l1 = 0 on the Hopf boundary.

    Attributes
    ----------
    name : str
        The second parameter (besides V).
    value : float
        Its value at the Bautin point.
    V : float
        Critical velocity there.
    omega : float
        Frequency there (rad/s).
    """

    name: str
    value: float
    V: float
    omega: float


def bautin_points(p: Params, values: ArrayLike, name: str = "e", tol: float = 1e-12,
                  frozen_sigma: bool = False) -> list[BautinPoint]:
    """Bautin points on the Hopf boundary in the plane (V, ``name``), located by root-finding.

    Each piece of :meth:`HopfBoundary.segments` across which l1 changes sign brackets a point; the
    engine (:func:`shimmylib.engines.normal_form.locate_bautin`) then solves for the Hopf point with
    ``l1 = 0`` in the two unknowns ``(V, name)``, starting from the linear interpolation. This works
    through turning points of the boundary, where ``name`` alone is not a coordinate. A sign change
    of l1 through a pole (resonance) has no root; it is reported with a warning and left out.

    Parameters
    ----------
    p : Params
    values : array_like, shape (N,)
        Increasing samples of ``name``; the resolution decides which points are found (two points
        closer than one step may cancel).
    name : str
        The second parameter; default the mechanical trail ``e``.
    tol : float
        Tolerance of the two-equation solve, in ``(0, 1e-3]`` (:class:`TypeError` / :class:`ValueError`
        naming ``tol`` otherwise: a negative one finds nothing, NaN or 0 cannot be met).
    frozen_sigma : bool
        As in :func:`hopf_points`.

    Returns
    -------
    list of BautinPoint
        Sorted by ``value``; duplicates (one point bracketed by two pieces) are merged.
    """
    check_params(p)
    if np.any(np.diff(np.asarray(values, dtype=float)) <= 0):
        raise ValueError("values must be strictly increasing")
    tol = checks.positive("tol", tol, maximum=1e-3)
    bd = hopf_boundary(p, values, name, frozen_sigma)
    scale = float(np.nanmax(np.abs(bd.l1), initial=0.0))
    system = _system(p, frozen_sigma)
    found: list[BautinPoint] = []
    for (i, k), (j, m) in bd.segments():
        la, lb = bd.l1[i, k], bd.l1[j, m]
        if not la * lb < 0:
            continue
        w = la / (la - lb)
        V, s = (1 - w) * bd.V[i, k] + w * bd.V[j, m], (1 - w) * bd.values[i] + w * bd.values[j]
        start = [float(v) for v in _par(p, V, {name: s})]
        res = nf.locate_bautin(system, np.zeros(p.n_states), start, ("V", name), l1_scale=scale, tol=tol)
        if res.status is not nf.BautinStatus.LOCATED or not res["V"] > 0:
            warnings.warn(f"l1 changes sign near {name} = {s:.6g}, V = {V:.6g} without a root of l1 (a pole?); "
                          f"residual {res.residual:.2e}", RuntimeWarning, stacklevel=2)
            continue
        V, s = res["V"], res[name]
        if any(abs(b.value - s) < 1e-8 and abs(b.V - V) < 1e-8 * V for b in found):
            continue
        found.append(BautinPoint(name=name, value=float(s), V=float(V), omega=res.omega))
    return sorted(found, key=lambda b: b.value)
