"""The local integrity measure (LIM) of a stable equilibrium of any system, and two estimators of it.

The LIM of an asymptotically stable equilibrium ``x_e`` is the radius of the largest ball centred on
``x_e`` that lies entirely in its basin of attraction, in the weighted norm

.. math::  d(x) = \\sqrt{\\textstyle\\sum_i w_i (x_i - x_{e,i})^2},

within a phase-space box (Habib 2021, Nonlinear Dyn. 106, 2073). A :class:`Problem` is everything the
estimators need: a :class:`~shimmylib.engines.system.System`, its parameter vector, the equilibrium and
a :class:`PhaseSpace` (weights, box, escape limits). Nothing here knows which system it integrates.

Basins are only ever sampled, so both estimators bound the LIM from above: a run that does not return
proves that each of its points lies outside the basin, and the LIM cannot exceed the distance of the
closest such point (:attr:`LIMResult.upper_bound`). The estimate is that bound, capped by the box
radius (the largest LIM the box can show).

:class:`DynIn`
    The iterative procedure of Habib (2021) as in the DynIn toolbox (``type_x0 = 2``): one run at a
    time, each new initial condition from a bisection between the last returning and non-returning
    points or, after a returning run, a random point of the sphere of radius ``restart_factor * R``.
    A run returns when it enters the hypercube of ``cells_around**n`` grid cells centred on ``x_e``
    (``n_cells`` cells per axis of the box); it fails when it leaves the box or is still undecided at
    ``t_final``.
:class:`RayBisection`
    Many quasi-random directions of the weighted sphere integrated as one batch; along each a
    bisection between the certified radius and the box radius locates the basin boundary. Runs stop
    on entering a sublevel set of a quadratic Lyapunov function on which the nonlinear terms cannot
    undo the decrease (:func:`lyapunov_certificate`), whose largest weighted ball is a lower bound.

Both estimators can count runs still undecided at ``t_final`` whose Lyapunov function kept falling
over their last half as returning (``slow_as_converging``): DynIn counts them as failures, which near a
Hopf point caps the LIM at whatever distance a slowly decaying run happened to reach.

Differences from the DynIn toolbox, on purpose
----------------------------------------------
DynIn samples each run every ``Ts`` and remembers the grid cells visited by earlier runs: a run that
enters a cell of an earlier returning run is stopped as returning, one that enters a cell of an earlier
failing run as failing, and one that revisits its own cells often enough as a new attractor. Here
every run is integrated until it enters the hypercube, leaves the box or reaches ``t_final``, and its
closest distance is taken over all its accepted steps (DynIn: over its samples up to the stop). With
1001 cells per axis in five or more dimensions such coincidences of cells are rare, so the
classification is the same up to the cell resolution (an argument, not a measurement). The
first initial condition is uniform in the ball of the box radius (DynIn draws it uniformly in the
whole box; the series then starts by bisecting along that one ray).

Runs that settle into the linear regime of the equilibrium are stopped as returning once the linear
flow, with room for the nonlinear terms measured along the run, enters the hypercube well before
``t_final`` (``linear_stop``, :class:`~shimmylib.engines.basins.batched.LinearRegime`): they would have
entered it anyway, so the estimates are those of the full runs (checked against them in the tests and
in ``benchmarks/bench_integrity.py``), at a fraction of the cost of the slow final decay. A ball in which
a quadratic Lyapunov function provably decreases (:func:`lyapunov_certificate`) would be a proof, but for
the wheel it lies mostly inside the hypercube (at most about twice its size): the decay rates (down to
1e-3 1/s) are small against the pointwise size of the nonlinear terms.

The DynIn sequence starts with ``R`` at the box radius and restarts on the sphere of radius
``restart_factor * R``. Where the basin reaches the box in most directions, the restart sphere then
lies just outside the box radius, where the basin of another attractor may cover only a few per cent
of the sphere and a fraction of the points escapes through the nearest box face at once; a series
that draws no point of that basin early stays near the box radius (a heavy upper tail over seeds).
:func:`min_over_seeds` combines independent series; each is an upper bound, so their minimum is too.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import warnings
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from numpy.typing import ArrayLike
from scipy import linalg, stats

from ..system import System
from . import batched
from .space import PhaseSpace

__all__ = ["PhaseSpace", "Problem", "Certificate", "LIMResult", "DynIn", "RayBisection", "DynInSeries",
           "box_radius", "stop_rules", "sphere_directions", "lyapunov_matrix", "lyapunov_certificate",
           "returns", "min_over_seeds"]

#: Half-width of the stability interval of DOPRI5 on the negative real axis (Hairer & Wanner, IV.2).
_DOPRI5_STABILITY = 3.3


# --------------------------------------------------------------------------- the problem
@dataclass(frozen=True, eq=False)
class Problem:
    """A stable equilibrium of a system at one parameter vector, and where its LIM is measured.

    Attributes
    ----------
    system : System
        The ODE (any :class:`~shimmylib.engines.system.System`).
    par : array (k,)
        Its parameter vector.
    x_e : array (n,)
        The equilibrium, ``f(x_e, par) = 0``, strictly inside the box.
    space : PhaseSpace
        Weights, box and escape limits.

    Raises
    ------
    ValueError
        If the shapes do not match the system, ``x_e`` is outside the box or not an equilibrium.
    """

    system: System
    par: np.ndarray
    x_e: np.ndarray
    space: PhaseSpace

    def __post_init__(self) -> None:
        if not isinstance(self.system, System):
            raise TypeError(f"system must be a shimmylib.engines.system.System, got {type(self.system).__name__}")
        par = np.asarray(self.par, dtype=float).reshape(-1)
        x_e = np.asarray(self.x_e, dtype=float).reshape(-1)
        if par.shape != (self.system.k,):
            raise ValueError(f"par must hold {self.system.k} values {list(self.system.params)}, got {par.size}")
        if x_e.shape != (self.system.n,) or self.space.n != self.system.n:
            raise ValueError(f"x_e and the phase space must have {self.system.n} states, got {x_e.size} and "
                             f"{self.space.n}")
        if not np.all(np.isfinite(par)) or not np.all(np.isfinite(x_e)):
            raise ValueError("par and x_e must be finite")
        if not np.all((np.asarray(self.space.lower) < x_e) & (x_e < np.asarray(self.space.upper))):
            raise ValueError("the equilibrium x_e lies outside the phase-space box")
        object.__setattr__(self, "par", par)
        object.__setattr__(self, "x_e", x_e)
        residual = self.system.f(x_e, list(par))
        scale = 1.0 + np.max(np.abs(self.jacobian())) * (1.0 + np.max(np.abs(x_e)))
        if not np.all(np.isfinite(residual)) or np.max(np.abs(residual)) > 1e-8 * scale:
            raise ValueError(f"x_e is not an equilibrium: |f(x_e)| = {np.max(np.abs(residual)):.3g}")

    @property
    def n(self) -> int:
        """Number of states."""
        return self.system.n

    def jacobian(self, X: ArrayLike | None = None) -> np.ndarray:
        """Exact Jacobian at ``x_e`` (shape ``(n, n)``), or at the points ``X`` of shape ``(n, m)`` (``(n, n, m)``)."""
        if X is None:
            return self.system.jac(self.x_e, list(self.par))
        return self.system.jac(np.asarray(X, dtype=float), list(self.par))

    @property
    def linearly_stable(self) -> bool:
        """Whether ``x_e`` is linearly asymptotically stable (every eigenvalue of the Jacobian there has a
        negative real part): what the estimators require of a problem.

        Raises
        ------
        ValueError
            If the Jacobian at ``x_e`` is not finite.
        """
        return bool(np.max(np.linalg.eigvals(_linearisation(self)).real) < 0)


def box_radius(space: PhaseSpace, x_e: ArrayLike | None = None) -> float:
    """Weighted distance from ``x_e`` (default: the origin) to the nearest face of the box.

    This is the largest LIM the estimators can report.

    Raises
    ------
    ValueError
        If ``x_e`` is not strictly inside the box.
    """
    x_e = np.zeros(space.n) if x_e is None else np.asarray(x_e, dtype=float)
    return float(np.min(np.sqrt(space.weights) * _box_half(space, x_e)))


def _box_half(space: PhaseSpace, x_e: np.ndarray) -> np.ndarray:
    lo, hi = np.asarray(space.lower), np.asarray(space.upper)
    if x_e.shape != lo.shape or not np.all((lo < x_e) & (x_e < hi)):
        raise ValueError("the equilibrium lies outside the phase-space box")
    return np.minimum(x_e - lo, hi - x_e)


# --------------------------------------------------------------------------- Lyapunov functions
@dataclass(frozen=True)
class Certificate:
    """A sublevel set ``E = {dx^T P dx <= level}`` in which every trajectory converges to ``x_e``.

    Attributes
    ----------
    P : array (n, n)
        Solution of ``A^T P + P A = -diag(w)`` (A the Jacobian at ``x_e``).
    level : float
        Certified level (0 if nothing could be certified).
    radius : float
        Largest weighted ball inside ``E``: a lower bound of the LIM.
    mu : float
        Decay rate of the linear part, ``dV/dt <= -mu V`` for the linearisation.
    margin : float
        Sampled ``sup ||J(y) - A||_P`` over ``E`` divided by ``mu / 2`` (below the safety factor).
    """

    P: np.ndarray
    level: float
    radius: float
    mu: float
    margin: float


def lyapunov_matrix(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """``(A, P)``: the Jacobian at ``x_e`` and the solution of ``A^T P + P A = -diag(weights)``.

    Raises
    ------
    ValueError
        If the Jacobian is not finite or the equilibrium is not linearly asymptotically stable.
    """
    A = _linearisation(problem)
    if not problem.linearly_stable:
        raise ValueError("the equilibrium is not linearly asymptotically stable: its LIM is zero")
    P = linalg.solve_continuous_lyapunov(A.T, -np.diag(problem.space.weights))
    return A, 0.5 * (P + P.T)


def _linearisation(problem: Problem) -> np.ndarray:
    A = problem.jacobian()
    if not np.all(np.isfinite(A)):
        raise ValueError("the Jacobian at the equilibrium is not finite at these parameters")
    return A


def lyapunov_certificate(problem: Problem, safety: float = 0.5, n_samples: int = 16384,
                         seed: int = 0) -> Certificate:
    """Quadratic Lyapunov function of the linearisation and a level where it provably decreases.

    With ``A = J(x_e)``, ``P`` solving ``A^T P + P A = -W`` (``W = diag(w)``), ``P = L L^T`` and
    ``||M||_P = ||L^T M L^{-T}||_2``, the exact identity
    ``f(x) = A dx + G(x) dx`` with ``G(x) = int_0^1 (J(x_e + s dx) - A) ds`` gives

    .. math::  \\dot V \\le -(\\mu - 2 \\sup_{y \\in E_c} \\|J(y) - A\\|_P)\\, V,
               \\qquad \\mu = \\lambda_{\\min}(W, P),

    on the convex set ``E_c = {V <= c}``. So ``V`` decreases on ``E_c``, which is then forward
    invariant and inside the basin, as soon as ``sup ||J - A||_P < mu / 2``. The supremum is taken
    over ``n_samples`` exact Jacobians at quasi-random points of the largest admissible ellipsoid
    (inside the escape limits and the box), and ``c`` is the largest level whose samples stay below
    ``safety * mu / 2``. The safety factor covers the sampling; this is a conservative numerical
    bound, not an interval-arithmetic proof.

    Raises
    ------
    ValueError
        If the equilibrium is not linearly asymptotically stable, or ``safety`` is not in (0, 1].
    """
    if not 0 < safety <= 1:
        raise ValueError(f"safety must be in (0, 1], got {safety!r}")
    n, space = problem.n, problem.space
    A, P = lyapunov_matrix(problem)
    W = np.diag(space.weights)
    mu = float(linalg.eigh(W, P, eigvals_only=True)[0])
    L = np.linalg.cholesky(P)
    P_inv_diag = np.diag(np.linalg.inv(P))
    limits = np.inf if space.limits is None else np.asarray(space.limits)
    bound = np.minimum(limits, _box_half(space, problem.x_e))
    c_max = float(np.min(bound**2 / P_inv_diag))
    # quasi-random points dx = rho L^{-T} z, z on the unit sphere, rho in (0, sqrt(c_max)]
    u = _sobol(n + 1, n_samples, seed)
    z = stats.norm.ppf(np.clip(u[:, :n], 1e-12, 1 - 1e-12))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    rho = math.sqrt(c_max) * 10.0 ** (-4.0 * u[:, n])  # log-uniform over four decades of radius
    dx = rho[:, None] * linalg.solve_triangular(L.T, z.T, lower=False).T
    J = problem.jacobian(problem.x_e[:, None] + dx.T) - A[:, :, None]
    M = np.einsum("ji,jkm,kl->mil", L, J, np.linalg.inv(L).T)  # L^T (J - A) L^{-T}
    g = np.linalg.norm(M, ord=2, axis=(1, 2))
    order = np.argsort(rho)
    sup = np.maximum.accumulate(g[order])
    ok = sup <= safety * mu / 2
    k = int(np.argmin(ok)) if not ok.all() else len(ok)  # first sample that breaks the bound
    level = float(rho[order][k - 1] ** 2) if k > 0 else 0.0
    if k == len(ok):
        level = c_max
    margin = float(sup[k - 1] / (mu / 2)) if k > 0 else 0.0
    lam_max = float(linalg.eigh(P, W, eigvals_only=True)[-1])
    return Certificate(P=P, level=level, radius=math.sqrt(level / lam_max), mu=mu, margin=margin)


# --------------------------------------------------------------------------- sampling helpers
def sphere_directions(n_dir: int, weights: ArrayLike, seed: int = 0) -> np.ndarray:
    """``n_dir`` quasi-random unit vectors of the weighted norm, uniform on the weighted sphere.

    Scrambled Sobol points mapped to normal deviates give uniformly distributed directions
    ``z / |z|``; dividing component i by ``sqrt(w_i)`` maps the unit sphere onto the weighted one.
    Returns shape ``(n_dir, n)``.
    """
    w = np.asarray(weights, dtype=float)
    u = _sobol(len(w), n_dir, seed)
    z = stats.norm.ppf(np.clip(u, 1e-12, 1 - 1e-12))
    z /= np.linalg.norm(z, axis=1, keepdims=True)
    return z / np.sqrt(w)


def _sobol(d: int, count: int, seed: int) -> np.ndarray:
    """The first ``count`` points of a scrambled Sobol sequence in ``[0, 1)^d``, shape ``(count, d)``."""
    return stats.qmc.Sobol(d, scramble=True, seed=seed).random_base2(max(0, math.ceil(math.log2(count))))[:count]


def _random_on_sphere(rng: np.random.Generator, R: float, w: np.ndarray) -> np.ndarray:
    z = rng.standard_normal(len(w)) / np.sqrt(w)
    return R * z / math.sqrt(np.sum(w * z**2))


def _random_in_ball(rng: np.random.Generator, R: float, w: np.ndarray) -> np.ndarray:
    return _random_on_sphere(rng, R * rng.random() ** (1 / len(w)), w)


def _seeds(seed, count: int) -> list[int]:
    """One integer seed per problem from an int or a sequence of ints; TypeError naming ``seed`` otherwise."""
    values = [seed] * count if np.ndim(seed) == 0 and not isinstance(seed, (str, bytes)) else seed
    if isinstance(values, (str, bytes)) or not all(
            isinstance(s, numbers.Integral) and not isinstance(s, bool) for s in values):
        raise TypeError(f"seed must be an integer or a sequence of integers, got {seed!r}")
    if len(values) != count:
        raise ValueError(f"seed has {len(values)} entries for {count} problems")
    if any(s < 0 for s in values):
        raise ValueError(f"seed must be non-negative, got {seed!r}")
    return [int(s) for s in values]


# --------------------------------------------------------------------------- results
@dataclass(frozen=True)
class LIMResult:
    """A LIM estimate and the runs behind it.

    Attributes
    ----------
    radius : float
        The estimated LIM (weighted norm): ``min(box_radius, upper_bound)``.
    upper_bound : float
        Weighted distance of the closest point proven outside the basin (a point of a run that did
        not return); ``inf`` if every run returned. The LIM cannot exceed it.
    lower_bound : float
        Certified lower bound (the Lyapunov ball; 0 without a certificate).
    box_radius : float
        Weighted distance from the equilibrium to the nearest face of the box.
    limited_by_box : bool
        True if no run failed inside the box radius: the equilibrium is globally stable within the
        box as far as the runs can tell, and ``radius == box_radius``.
    n_runs : int
        Number of runs.
    n_slow : int
        Undecided runs still decaying at ``t_final`` (returning only with ``slow_as_converging``).
    method : str
        Name of the estimator's class (``"DynIn"``, ``"RayBisection"``).
    x0 : array (N, n)
        Initial conditions, in the order they were run.
    status : int8 array (N,)
        :class:`shimmylib.engines.basins.batched.Outcome` of each run.
    returned : bool array (N,)
        Which runs counted as returning to the equilibrium.
    d_min : array (N,)
        Closest weighted distance of each run from the equilibrium.
    t_end : array (N,)
        Stopping time of each run.
    d_end : array (N,)
        Weighted distance of each run's last state (large for a run sitting on another attractor).
    history : array (N,)
        DynIn: the estimate after each run. RayBisection: the estimate using the first 1, 2, ...
        directions.
    reason : str
        What limits the estimate, and any caveat (undecided or failed runs), for people to read.
    extra : dict
        Estimator-specific diagnostics (RayBisection: ``ray_boundary``, ``ray_lower``, ``certificate``).
    n_predicted : int
        Runs stopped by the linear-regime stop (``PREDICTED``), counted as returning.
    """

    radius: float
    upper_bound: float
    lower_bound: float
    box_radius: float
    limited_by_box: bool
    n_runs: int
    n_slow: int
    method: str
    x0: np.ndarray
    status: np.ndarray
    returned: np.ndarray
    d_min: np.ndarray
    t_end: np.ndarray
    d_end: np.ndarray
    history: np.ndarray
    reason: str = ""
    extra: dict = field(default_factory=dict)
    n_predicted: int = 0

    @property
    def n_undecided(self) -> int:
        """Runs still undecided at ``t_final``."""
        return int(np.sum(self.status == batched.UNDECIDED))


def min_over_seeds(results: Sequence[LIMResult]) -> tuple[LIMResult, float]:
    """The estimate of several independent series of one problem: the smallest, and the spread.

    Each series' estimate is an upper bound of the LIM, so the smallest is one too (and the best).
    Returns ``(result with the smallest radius, spread)`` with ``spread = max / min - 1`` of the radii.
    """
    if not results:
        raise ValueError("results must hold at least one LIMResult")
    radii = np.array([r.radius for r in results])
    best = results[int(np.argmin(radii))]
    return best, float(radii.max() / radii.min() - 1.0)


# --------------------------------------------------------------------------- estimators
def _positive_int(obj, name: str, minimum: int = 1) -> None:
    value = getattr(obj, name)
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < minimum:
        raise ValueError(f"{type(obj).__name__}.{name} must be an integer >= {minimum}, got {value!r}")


def _positive_float(obj, name: str) -> None:
    value = getattr(obj, name)
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not (0 < value < math.inf):
        raise ValueError(f"{type(obj).__name__}.{name} must be positive and finite, got {value!r}")


@dataclass(frozen=True)
class _Estimator:
    """Settings shared by the estimators: the runs' budget and when a run counts as returning.

    Attributes
    ----------
    t_final : float
        Longest run (time units of the system).
    rtol, atol : float
        Tolerances of the DOPRI5 integrator (RMS norm).
    n_cells, cells_around : int
        Grid cells per axis of the box and the side, in cells, of the convergence hypercube around
        the equilibrium (DynIn's ``discr`` and ``num_of_cell_around_equilibrium``; an even side is
        lowered by one, as in DynIn).
    escape_at_box : bool
        A run also fails when it leaves the box (DynIn's "diverged out of the phase space").
    slow_as_converging : bool
        Count undecided runs whose Lyapunov function still falls over their last quarter
        (``late_ratio < slow_limit``) as returning.
    slow_limit : float
        Threshold on :attr:`shimmylib.engines.basins.batched.BatchResult.late_ratio`.
    max_steps : int
        Step budget of one run (a run over it is :attr:`~batched.Outcome.FAILED`).
    linear_stop : bool
        Stop a run as returning once it is in the linear regime of the equilibrium and the linear flow
        enters the convergence hypercube well before ``t_final``
        (:class:`~shimmylib.engines.basins.batched.LinearRegime`, status ``PREDICTED``). Such runs would
        have entered the hypercube anyway (checked against full runs in the tests), so the estimates
        are unchanged; only the runs' ``t_end`` and ``d_end`` are those of the stop.
    """

    t_final: float = 2000.0
    rtol: float = 1e-6
    atol: float = 1e-6
    n_cells: int = 1001
    cells_around: int = 3
    escape_at_box: bool = True
    slow_as_converging: bool = False
    slow_limit: float = 0.9
    max_steps: int = 10_000_000
    linear_stop: bool = True

    def __post_init__(self) -> None:
        for name in ("t_final", "rtol", "atol", "slow_limit"):
            _positive_float(self, name)
        for name in ("n_cells", "cells_around", "max_steps"):
            _positive_int(self, name)

    def replace(self, **changes):
        """A copy with some settings changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def estimate(self, problems: Problem | Sequence[Problem], seed: int | Sequence[int] = 0):
        """LIM estimates of one problem or of several sharing one system, equilibrium and phase space.

        Parameters
        ----------
        problems : Problem or sequence of Problem
            Several are integrated in one batch (their parameter vectors may differ).
        seed : int or sequence of int
            One non-negative seed per problem (an int is used for all); results are deterministic
            given the seeds.

        Returns
        -------
        LIMResult, or a list of them when ``problems`` is a sequence.

        Raises
        ------
        TypeError
            If ``seed`` is not an integer or a sequence of integers.
        ValueError
            If an equilibrium is not linearly stable, or too stiff for the explicit integrator over
            ``t_final`` within ``max_steps`` steps.
        """
        single = isinstance(problems, Problem)
        problems = [problems] if single else list(problems)
        if not problems or not all(isinstance(p, Problem) for p in problems):
            raise TypeError("problems must be a Problem or a non-empty sequence of Problem")
        first = problems[0]
        if any(p.system is not first.system or p.space != first.space or not np.array_equal(p.x_e, first.x_e)
               for p in problems):
            raise ValueError("problems estimated together must share one system, equilibrium and phase space")
        seeds = _seeds(seed, len(problems))
        for p in problems:
            self._check(p)
        out = self._estimate(problems, seeds)
        return out[0] if single else out

    def _check(self, problem: Problem) -> None:
        A = _linearisation(problem)
        rho = float(np.max(np.abs(np.linalg.eigvals(A))))
        if not math.isfinite(rho) or self.t_final * rho > _DOPRI5_STABILITY * self.max_steps:
            raise ValueError(f"the problem is too stiff for the explicit integrator: t_final * spectral radius "
                             f"of the Jacobian = {self.t_final * rho:.3g} exceeds {_DOPRI5_STABILITY} * max_steps "
                             f"= {_DOPRI5_STABILITY * self.max_steps:.3g}")
        lyapunov_matrix(problem)  # raises if not linearly stable

    def _estimate(self, problems: list[Problem], seeds: list[int]) -> list[LIMResult]:
        raise NotImplementedError

    def _linear(self, problems: Sequence[Problem]) -> batched.LinearRegime | None:
        """The problems' linear regimes for the ``PREDICTED`` stop (None without ``linear_stop``)."""
        if not self.linear_stop:
            return None
        return batched.LinearRegime.make(np.stack([_linearisation(p) for p in problems]),
                                         problems[0].space.weights, self.t_final)

    def _integrate(self, problems: Sequence[Problem], x0: np.ndarray, par: np.ndarray, rules: batched.StopRules,
                   P: np.ndarray, level: np.ndarray, linear: batched.LinearRegime | None) -> batched.BatchResult:
        return batched.integrate(problems[0].system.numba_rhs, x0, par, self.t_final, rules, P=P, level=level,
                                 rtol=self.rtol, atol=self.atol, max_steps=self.max_steps, linear=linear)


def stop_rules(problem: Problem, estimator: _Estimator) -> batched.StopRules:
    """The integrator's stop rules of ``problem`` under ``estimator``'s settings.

    Escape box: the escape limits around ``x_e``, intersected with the phase-space box if
    ``escape_at_box``; convergence box: the ``cells_around**n`` grid cells centred on ``x_e``.
    """
    space = problem.space
    lim = np.full(problem.n, np.inf) if space.limits is None else np.asarray(space.limits)
    lower, upper = problem.x_e - lim, problem.x_e + lim
    if estimator.escape_at_box:
        lower = np.maximum(lower, space.lower)
        upper = np.minimum(upper, space.upper)
    dh = (np.asarray(space.upper) - np.asarray(space.lower)) / estimator.n_cells
    half = (estimator.cells_around // 2 + 0.5) * dh  # DynIn forces the hypercube side to be odd
    return batched.StopRules.make(problem.n, x_e=problem.x_e, weights=space.weights, lower=lower, upper=upper,
                                  cell_half=half)


def returns(runs: batched.BatchResult, estimator: _Estimator) -> np.ndarray:
    """Which runs count as returning to the equilibrium under ``estimator``'s settings."""
    return runs.converged | (estimator.slow_as_converging & _slow(runs, estimator))


def _slow(runs: batched.BatchResult, estimator: _Estimator) -> np.ndarray:
    return (runs.status == batched.UNDECIDED) & (runs.late_ratio < estimator.slow_limit)


def _result(problem: Problem, estimator: _Estimator, runs: batched.BatchResult, x0: np.ndarray,
            history: np.ndarray, lower: float, extra: dict | None = None) -> LIMResult:
    status, d_min = runs.status, runs.d_min
    box = box_radius(problem.space, problem.x_e)
    back = returns(runs, estimator)
    failed = ~back
    slow = int(np.sum(_slow(runs, estimator)))
    upper = float(d_min[failed].min()) if failed.any() else math.inf
    radius = min(box, upper)
    limited = upper >= box
    undecided = int(np.sum(status == batched.UNDECIDED))
    bad = int(np.sum(status == batched.FAILED))
    predicted = int(np.sum(status == batched.PREDICTED))
    if limited:
        reason = "no run failed inside the box radius: LIM = distance to the box edge"
    else:
        k = int(np.flatnonzero(failed)[np.argmin(d_min[failed])])
        reason = f"closest non-basin point from run {k} ({batched.STATUS_NAMES[status[k]]})"
    if undecided:
        reason += f"; {undecided} run(s) undecided at t_final = {estimator.t_final:g}"
        if slow:
            verdict = "returning" if estimator.slow_as_converging else "non-returning, as in DynIn"
            reason += f", of which {slow} still decaying (slow transients, counted as {verdict})"
    if predicted:
        reason += (f"; {predicted} run(s) stopped in the linear regime (predicted to enter the cell box, "
                   "counted as returning)")
    if bad:
        reason += f"; {bad} run(s) failed numerically"
        warnings.warn(f"{bad} LIM run(s) failed numerically (non-finite state, step underflow or step budget)",
                      RuntimeWarning, stacklevel=4)
    w = np.asarray(problem.space.weights)
    return LIMResult(radius=radius, upper_bound=upper, lower_bound=lower, box_radius=box,
                     limited_by_box=bool(limited), n_runs=len(status), n_slow=slow,
                     method=type(estimator).__name__, x0=x0, status=status, returned=back, d_min=d_min,
                     t_end=runs.t_end, d_end=np.sqrt(np.sum(w * (runs.x_end - problem.x_e) ** 2, axis=1)),
                     history=history, reason=reason, extra=extra or {}, n_predicted=predicted)


def _stack(runs: Sequence[batched.BatchResult]) -> batched.BatchResult:
    """Concatenate batch results along the trajectory axis."""
    return batched.BatchResult(**{f: np.concatenate([getattr(r, f) for r in runs])
                                  for f in batched.BatchResult.__dataclass_fields__})


# --------------------------------------------------------------------------- DynIn
@dataclass(frozen=True)
class DynIn(_Estimator):
    """The DynIn-compatible estimator (Habib 2021, ``type_x0 = 2``); shared settings in :class:`_Estimator`.

    Attributes
    ----------
    n_runs : int
        Runs per estimate (DynIn's ``number_of_steps``).
    restart_factor : float
        Radius factor of the random restarts (1.1 in DynIn).
    bisection_steps : int
        Bisection steps per series (DynIn's ``bis_iter_max``).

    Examples
    --------
    >>> DynIn(n_runs=80, t_final=2000.0).n_runs
    80
    """

    n_runs: int = 80
    restart_factor: float = 1.1
    bisection_steps: int = 5

    def __post_init__(self) -> None:
        super().__post_init__()
        _positive_int(self, "n_runs")
        _positive_int(self, "bisection_steps", minimum=0)
        _positive_float(self, "restart_factor")

    def _estimate(self, problems: list[Problem], seeds: list[int]) -> list[LIMResult]:
        """DynIn series of several problems in lock-step (one batch of runs per iteration)."""
        rules = stop_rules(problems[0], self)
        P = np.stack([lyapunov_matrix(p)[1] for p in problems])  # for late_ratio only
        par = np.stack([p.par for p in problems])
        linear = self._linear(problems)
        series = [DynInSeries(p, self, np.random.default_rng(s)) for p, s in zip(problems, seeds)]
        N, n = self.n_runs, problems[0].n
        x0s, runs, hist = np.empty((len(problems), N, n)), [], np.empty((len(problems), N))
        for i in range(N):
            x0 = np.stack([s.x0 for s in series])
            x0s[:, i] = x0
            res = self._integrate(problems, x0, par, rules, P, np.zeros(len(problems)), linear)
            runs.append(res)
            back = returns(res, self)
            for j, s in enumerate(series):
                s.update(bool(back[j]), float(res.d_min[j]), res.x_closest[j])
                hist[j, i] = s.R
        return [_result(p, self, _stack([r.take(slice(j, j + 1)) for r in runs]), x0s[j], hist[j], 0.0)
                for j, p in enumerate(problems)]


class DynInSeries:
    """The DynIn sequence of initial conditions for one problem (DynIn's ``type_x0 = 2``).

    ``x0`` is the next initial condition and ``R`` the current estimate; after each run call
    :meth:`update` with its outcome. The first point is uniform in the ball of the box radius.
    After a returning run the bisection goes on towards the last non-returning point (at most
    ``bisection_steps`` times), or restarts at a random point of the sphere of radius
    ``restart_factor * R``. After a non-returning run ``R = min(R, d_min)`` and the bisection
    restarts between ``x_e`` and the run's closest point, unless that point is the initial one.
    A next point outside the box is replaced by a random point of the sphere of radius ``R``.
    """

    def __init__(self, problem: Problem, estimator: DynIn, rng: np.random.Generator):
        self.est, self.xe, self.rng = estimator, problem.x_e, rng
        self.w = np.asarray(problem.space.weights)
        self.lo, self.hi = np.asarray(problem.space.lower), np.asarray(problem.space.upper)
        self.R = box_radius(problem.space, problem.x_e)
        self.x0 = self.xe + _random_in_ball(rng, self.R, self.w)
        self.count, self.was_conv, self.was_div = 0, False, False
        self.last_conv = self.last_div = self.xe

    def update(self, returned: bool, d_min: float, x_closest: np.ndarray) -> None:
        """Take the outcome of the run from ``self.x0`` and choose the next initial condition."""
        x0, est = self.x0, self.est
        if returned:
            if self.count <= est.bisection_steps and self.was_div:
                self.last_conv, self.was_conv = x0, True
                nxt = 0.5 * (self.last_conv + self.last_div)
                self.count += 1
            else:
                self.was_div = self.was_conv = False
                self.count = 0
                nxt = self.xe + _random_on_sphere(self.rng, est.restart_factor * self.R, self.w)
        else:
            self.R = min(self.R, d_min)
            if not np.array_equal(x_closest, x0) or self.count > est.bisection_steps:
                self.was_div, self.was_conv, self.count = True, False, 1
                self.last_div = x_closest
                nxt = 0.5 * (self.xe + self.last_div)
            else:
                self.last_div = x0
                nxt = 0.5 * ((self.last_conv if self.was_conv else self.xe) + self.last_div)
                self.was_div = True
                self.count += 1
        if np.any(nxt < self.lo) or np.any(nxt > self.hi):
            nxt = self.xe + _random_on_sphere(self.rng, self.R, self.w)
        self.x0 = nxt


# --------------------------------------------------------------------------- ray bisection
@dataclass(frozen=True)
class RayBisection(_Estimator):
    """The batched ray estimator; shared settings in :class:`_Estimator`.

    Attributes
    ----------
    n_directions : int
        Quasi-random directions on the weighted sphere.
    n_bisect : int
        Bisection steps along each direction (after the run at the box radius).
    certificate : bool
        Stop runs on entering the certified Lyapunov set (:func:`lyapunov_certificate`).
    certificate_safety : float
        Fraction of the admissible nonlinear perturbation used by the certificate, in (0, 1].
    slow_as_converging : bool
        As in :class:`_Estimator`; True by default here.
    """

    slow_as_converging: bool = True
    n_directions: int = 256
    n_bisect: int = 10
    certificate: bool = True
    certificate_safety: float = 0.5

    def __post_init__(self) -> None:
        super().__post_init__()
        _positive_int(self, "n_directions")
        _positive_int(self, "n_bisect", minimum=0)
        if not 0 < self.certificate_safety <= 1:
            raise ValueError(f"RayBisection.certificate_safety must be in (0, 1], got {self.certificate_safety!r}")

    def _estimate(self, problems: list[Problem], seeds: list[int]) -> list[LIMResult]:
        """Directions times bisection steps, for several problems at once (one batch per step)."""
        rules = stop_rules(problems[0], self)
        D, G = self.n_directions, len(problems)
        box = box_radius(problems[0].space, problems[0].x_e)
        if self.certificate:
            certs = [lyapunov_certificate(p, self.certificate_safety, seed=s) for p, s in zip(problems, seeds)]
        else:
            certs = [Certificate(P=lyapunov_matrix(p)[1], level=0.0, radius=0.0, mu=math.nan, margin=math.nan)
                     for p in problems]
        P = np.stack([c.P for c in certs]).repeat(D, axis=0)
        level = np.array([c.level for c in certs]).repeat(D)
        U = np.concatenate([sphere_directions(D, problems[0].space.weights, s) for s in seeds])  # (G*D, n)
        xe = np.stack([p.x_e for p in problems]).repeat(D, axis=0)
        par = np.stack([p.par for p in problems]).repeat(D, axis=0)
        lo = np.array([c.radius for c in certs]).repeat(D)
        linear = self._linear(problems)
        owner = np.arange(G).repeat(D)  # the problem of each direction
        hi = np.full(G * D, box)
        r = hi.copy()  # the first batch tests the box radius itself
        active = np.ones(G * D, bool)
        run_dir, run_x0, runs = [], [], []
        for step in range(self.n_bisect + 1):
            idx = np.flatnonzero(active)
            x0 = xe[idx] + r[idx, None] * U[idx]
            res = self._integrate(problems, x0, par[idx], rules, P[idx], level[idx],
                                  None if linear is None else linear.take(owner[idx]))
            back = returns(res, self)
            if step == 0:
                active[idx[back]] = False  # the basin reaches the box radius along these directions
            lo[idx[back]] = np.maximum(lo[idx[back]], r[idx[back]])
            hi[idx[~back]] = r[idx[~back]]
            run_dir.append(idx)
            run_x0.append(x0)
            runs.append(res)
            r = 0.5 * (lo + hi)
        all_dir, all_x0, all_runs = np.concatenate(run_dir), np.concatenate(run_x0), _stack(runs)
        out = []
        for g, problem in enumerate(problems):
            mine = (all_dir >= g * D) & (all_dir < (g + 1) * D)
            runs_g = all_runs.take(mine)
            failed = ~returns(runs_g, self)
            per_dir = np.full(D, box)
            np.minimum.at(per_dir, all_dir[mine][failed] - g * D, runs_g.d_min[failed])
            boundary = np.where(hi[g * D:(g + 1) * D] >= box, np.inf, hi[g * D:(g + 1) * D])
            out.append(_result(problem, self, runs_g, all_x0[mine], np.minimum.accumulate(per_dir),
                               certs[g].radius, extra={"ray_boundary": boundary, "ray_lower": lo[g * D:(g + 1) * D],
                                                       "certificate": certs[g]}))
        return out
