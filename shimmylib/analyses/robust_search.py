"""The worst-case searches of the robust design: inner (over the box), outer (over the tuning), certificate.

* :func:`worst_case`: the largest objective over the uncertainty box for one tuning -- the box's
  vertices, a scrambled Sobol set (fixed seed) and the nominal point, then Nelder-Mead in the box's
  unit cube from the best of them (a budget of evaluations).
* :func:`optimise_worst_case`: the tuning minimising that worst case, with the jump-surviving grid
  and Nelder-Mead of :func:`minimise_over_ratios`.
* :func:`certify`: the reported worst case checked afterwards on a grid ``refine`` times finer (per
  uncertain parameter and in speed), with the objective along each parameter's axis through the
  worst case (is it monotone?), and re-evaluated at the worst case by an independent method: the
  eigenvalues of the linearisation evaluated directly at every speed of the fine grid (no affine
  Jacobian map, no mode tracking, no root finding).
"""

from __future__ import annotations

import enum
import itertools
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np
from scipy.optimize import minimize
from scipy.stats import qmc

from ..engines import checks
from ..models.parameters import Params, check_params
from .robust_problem import DesignProblem, Objective, objective_value, speed_grid

__all__ = ["SEED", "SearchStatus", "WorstCase", "start_points", "worst_case", "Optimum", "minimise_over_ratios",
           "optimise_worst_case", "CertificateStatus",
           "Certificate", "certify", "eigen_objective"]

#: Fixed seed of the Sobol points (deterministic searches).
SEED = 20261225


class SearchStatus(enum.Enum):
    """How the inner search ended."""

    CONVERGED = "local refinement converged"
    BUDGET = "local refinement stopped at its budget"
    POINT = "the box is a point: nothing to search"


@dataclass(frozen=True)
class WorstCase:
    """The worst case over the box for one tuning.

    ``theta`` are the values of :attr:`DesignProblem.names` (shape ``(d,)``) at which ``value`` (the
    objective, non-dimensional speed) is largest of the ``n_evaluations`` tried; ``at_vertex``: the
    worst case is a vertex of the box.
    """

    theta: tuple[float, ...]
    value: float
    n_evaluations: int
    status: SearchStatus
    at_vertex: bool


def _evaluate(problem: DesignProblem, k_a: float, c_a: float, theta, V: np.ndarray) -> float:
    U = problem.unstable(problem.tuned(k_a, c_a, theta), V)
    return objective_value(problem.objective, U, problem.V_max)


def start_points(problem: DesignProblem, n_inner: int) -> np.ndarray:
    """The inner search's starting set in the box: vertices, nominal (clipped), ``n_inner`` Sobol points.

    Returns an array of shape ``(m, d)``; ``(1, 0)`` for a box without a range.
    """
    lo, hi, d = problem.lower, problem.upper, len(problem.names)
    if d == 0:
        return np.zeros((1, 0))
    vertices = np.array(list(itertools.product(*zip(lo, hi))))
    nominal = np.clip([getattr(problem.nominal, n) for n in problem.names], lo, hi)[None]
    sobol = qmc.scale(qmc.Sobol(d, scramble=True, seed=SEED).random(n_inner), lo, hi)
    return np.concatenate([vertices, nominal, sobol])


def worst_case(problem: DesignProblem, k_a: float, c_a: float, n_V: int, n_inner: int, n_local: int) -> WorstCase:
    """The largest objective over ``problem``'s box for the absorber ``(k_a, c_a)``.

    Parameters
    ----------
    problem : DesignProblem
    k_a, c_a : float
        The absorber's stiffness and damping (non-dimensional).
    n_V : int
        Speeds of the linear scan (:func:`~shimmylib.analyses.robust_problem.speed_grid`).
    n_inner : int
        Sobol points (:func:`start_points`; with the ``2**d`` vertices and the nominal point).
    n_local : int
        Budget of Nelder-Mead's evaluations from the best start, in the unit cube of the box (a point
        outside is clipped onto the box).
    """
    V = speed_grid(problem.V_max, n_V)
    starts = start_points(problem, n_inner)
    values = np.array([_evaluate(problem, k_a, c_a, t, V) for t in starts])
    i = int(np.argmax(values))
    d = starts.shape[1]
    if d == 0:
        return WorstCase((), float(values[0]), 1, SearchStatus.POINT, False)
    lo, hi = problem.lower, problem.upper
    found = {"u": (starts[i] - lo) / (hi - lo), "value": float(values[i])}

    def negative(u: np.ndarray) -> float:
        u = np.clip(u, 0.0, 1.0)
        v = _evaluate(problem, k_a, c_a, lo + u * (hi - lo), V)
        if v > found["value"]:
            found.update(u=u, value=v)
        return -v

    size = 1.0 / max(2.0, n_inner ** (1.0 / d))
    u0 = found["u"]
    simplex = [u0] + [np.clip(u0 + size * np.eye(d)[k] * (1 if u0[k] < 0.5 else -1), 0, 1) for k in range(d)]
    res = minimize(negative, u0, method="Nelder-Mead",
                   options={"maxfev": n_local, "initial_simplex": simplex, "xatol": 1e-4, "fatol": 1e-6})
    theta = lo + found["u"] * (hi - lo)
    vertex = bool(np.all((found["u"] == 0.0) | (found["u"] == 1.0)))
    status = SearchStatus.CONVERGED if res.success else SearchStatus.BUDGET
    return WorstCase(tuple(map(float, theta)), found["value"], len(starts) + int(res.nfev), status, vertex)


@dataclass(frozen=True)
class Optimum:
    """The tuning with the smallest worst case found, and the outer grid behind it.

    ``grid`` holds ``gamma``, ``zeta_a`` (shape ``(n, n)``), the tunings ``k_a``, ``c_a`` and the
    worst-case objective ``score`` there.
    """

    k_a: float
    c_a: float
    gamma: float
    zeta_a: float
    worst: WorstCase
    grid: dict


def minimise_over_ratios(score: Callable[[float, float], float], gamma: tuple[float, float],
                         zeta: tuple[float, float], n_grid: int, max_evaluations: int,
                         start: tuple[float, float] | None = None) -> tuple[float, float, dict[str, np.ndarray]]:
    """Minimise ``score(gamma, zeta_a)`` over a ratio box that may hold jumps: a grid, then Nelder-Mead.

    The outer search of :func:`optimise_worst_case`. A worst case jumps where a thin unstable
    interval appears for some wheel of the box, so the result is the best point found, not a
    certified optimum (:func:`shimmylib.analyses.tuning.optimise_absorber` locates the jumps of one
    wheel's objective instead).

    Parameters
    ----------
    score : callable
        ``score(gamma, zeta_a) -> float`` to minimise (``inf`` allowed); it is called with ratios
        inside the box only (outside, the search scores ``inf`` itself).
    gamma, zeta : (float, float)
        The frequency-ratio range (linear grid) and damping-ratio range (log-spaced grid), both > 0.
    n_grid : int
        Cells per side of the grid.
    max_evaluations : int
        Budget of Nelder-Mead's objective evaluations from the best cell.
    start : (float, float) or None
        A known point ``(gamma, zeta_a)`` (a reference tuning), scored too: Nelder-Mead starts from
        it where it beats the grid's best cell, so the result is never worse than it.

    Returns
    -------
    gamma, zeta_a : float
        The best point found (the start, the grid's best cell, or where Nelder-Mead improved on it).
    grid : dict of arrays
        ``gamma`` and ``zeta_a`` (shape ``(n_grid, n_grid)``, ``indexing="ij"``) and ``score`` there.

    Raises
    ------
    TypeError, ValueError
        Naming the argument: ``score`` not callable, a range that is not an increasing pair of
        positive numbers, a count out of ``[2, 1000]`` (``n_grid``) or not positive
        (``max_evaluations``), a ``start`` that is not a pair of finite numbers (one outside the box,
        such as the ratios of an undamped absorber, scores ``inf`` and is not used).
    """
    if not callable(score):
        raise TypeError(f"score must be callable, got {type(score).__name__}")
    gamma, zeta = checks.interval("gamma", gamma, True), checks.interval("zeta", zeta, True)
    n_grid = checks.integer("n_grid", n_grid, 2, 1000)
    max_evaluations = checks.integer("max_evaluations", max_evaluations, 1)
    if start is not None:
        start = checks.pair("start", start)

    def inside(g: float, z: float) -> float:
        return score(g, z) if gamma[0] <= g <= gamma[1] and zeta[0] <= z <= zeta[1] else math.inf

    G, Z = np.meshgrid(np.linspace(*gamma, n_grid), np.geomspace(*zeta, n_grid), indexing="ij")
    S = np.array([[inside(g, z) for g, z in zip(gr, zr)] for gr, zr in zip(G, Z)])
    i, j = np.unravel_index(np.argmin(S), S.shape)
    x0, f0 = np.array([G[i, j], math.log(Z[i, j])]), S[i, j]
    if start is not None and (f := inside(*start)) < f0:
        x0, f0 = np.array([start[0], math.log(start[1])]), f
    step = np.array([(gamma[1] - gamma[0]) / n_grid, math.log(zeta[1] / zeta[0]) / n_grid])
    best = minimize(lambda u: inside(u[0], math.exp(u[1])), x0, method="Nelder-Mead",
                    options={"maxfev": max_evaluations, "initial_simplex": [x0, x0 + [step[0], 0], x0 + [0, step[1]]],
                             "xatol": 1e-6, "fatol": 1e-8})
    u = best.x if best.fun <= f0 else x0
    return float(u[0]), math.exp(u[1]), {"gamma": G, "zeta_a": Z, "score": S}


def optimise_worst_case(problem: DesignProblem, n_V: int, n_inner: int, n_local: int, n_grid: int,
                        max_evaluations: int, progress=None) -> Optimum:
    """Minimise :func:`worst_case` over the absorber's ratios (``problem.gamma`` x ``problem.zeta_a``).

    The outer search is :func:`minimise_over_ratios` (a grid, then
    Nelder-Mead from its best cell, which survives the objective's jumps), with the nominal absorber
    (the reference tuning) as a known start, so the result is never worse than it where it lies in
    the box; ``progress`` (a tqdm bar or None) is advanced once per outer evaluation.
    """
    def score(g: float, z: float) -> float:
        if progress is not None:
            progress.update(1)
        return worst_case(problem, *problem.ratios_to_tuning(g, z), n_V, n_inner, n_local).value

    ab = problem.nominal.absorber
    g, z, grid = minimise_over_ratios(score, problem.gamma, problem.zeta_a, n_grid, max_evaluations,
                                      start=problem.tuning_to_ratios(ab.k_a, ab.c_a))
    k_a, c_a = problem.ratios_to_tuning(g, z)
    tunings = np.array([[problem.ratios_to_tuning(a, b) for a, b in zip(ga, za)]
                        for ga, za in zip(grid["gamma"], grid["zeta_a"])])
    grid = grid | {"k_a": tunings[..., 0], "c_a": tunings[..., 1]}
    return Optimum(k_a, c_a, g, z, worst_case(problem, k_a, c_a, n_V, n_inner, n_local), grid)


class CertificateStatus(enum.Enum):
    """The verdict of :func:`certify`."""

    CERTIFIED = "the fine grid and the eigenvalues confirm the worst case"
    VIOLATED = "the fine grid found a worse case than the one reported"
    DISAGREES = "the eigenvalues at the worst case disagree with the reported value"


@dataclass(frozen=True)
class Certificate:
    """What was verified of a reported worst case, at which resolution, and the largest violation.

    Attributes
    ----------
    k_a, c_a : float
        The tuning verified.
    reported : float
        The reported worst-case objective; ``theta`` its parameters.
    fine_worst : float
        The largest objective on the fine grid (``fine_theta`` where).
    violation : float
        ``max(0, fine_worst - reported)``: by how much the fine grid beats the reported worst case.
    eigen_value : float
        The objective at ``theta`` from the eigenvalues on the fine speed grid; ``eigen_resolution``
        the speed step of that grid at the reported value (the agreement required).
    n_per_axis, n_V : int
        The fine grid: points per uncertain parameter (``refine`` times the search's) and speeds.
    monotone : tuple of bool
        Per uncertain parameter, whether the objective is monotone along its axis through ``theta``
        (sampled at ``n_per_axis`` points): where all are and the worst case is a vertex, the
        vertices decide the worst case.
    tolerance : float
        The violation allowed (rounding of the interval ends).
    """

    k_a: float
    c_a: float
    theta: tuple[float, ...]
    reported: float
    fine_worst: float
    fine_theta: tuple[float, ...]
    violation: float
    eigen_value: float
    eigen_resolution: float
    n_per_axis: int
    n_V: int
    monotone: tuple[bool, ...]
    tolerance: float
    status: CertificateStatus


def eigen_objective(problem: DesignProblem, p: Params, V: np.ndarray) -> tuple[float, float]:
    """The objective of the wheel ``p`` from the eigenvalues of the Jacobian at ``x = 0`` on the speeds ``V``.

    Each speed's Jacobian is evaluated by the model's generated code itself; a speed is unstable where
    the largest real part is positive. ``v_max`` is the highest unstable speed of the grid (``V_max``
    if it is the last; 0 if none), ``unstable_measure`` the summed lengths of the grid cells whose two
    ends are unstable plus half of each cell with one unstable end (resolution: the largest step
    times the number of stability changes).

    Returns
    -------
    value, resolution : float
        The objective and the grid's step at it (the agreement to expect with an exact end).
    """
    check_params(p)
    S, m = problem.model.system, problem.model
    J = np.moveaxis(np.broadcast_to(S.jac(np.zeros((S.n, V.size)), m.par(p, V)), (S.n, S.n, V.size)), -1, 0)
    unstable = np.linalg.eigvals(J).real.max(axis=-1) > 0
    step = np.diff(V)
    if problem.objective is Objective.V_MAX:
        if not unstable.any():
            return 0.0, float(step[0])
        k = int(np.flatnonzero(unstable)[-1])
        return float(V[k]), float(step[min(k, step.size - 1)])
    weight = (unstable[:-1].astype(float) + unstable[1:]) / 2
    changes = int(np.count_nonzero(unstable[:-1] != unstable[1:]))
    return float(np.sum(weight * step)), float(step.max()) * max(1, changes)


def certify(problem: DesignProblem, k_a: float, c_a: float, reported: WorstCase, n_V: int, n_inner: int,
            refine: int = 4, tolerance: float = 1e-6) -> Certificate:
    """Check a reported worst case of the tuning ``(k_a, c_a)`` on a grid ``refine`` times finer.

    The fine grid has ``refine * ceil(n_inner ** (1/d) + 1)`` points per uncertain parameter (the
    search's Sobol points and vertices per axis, times ``refine``) and ``refine * n_V`` speeds; the
    objective is evaluated at every point, and along each axis through the reported worst case.
    The reported case is then recomputed by :func:`eigen_objective` on the fine speeds.

    Returns
    -------
    Certificate
        ``VIOLATED`` if a fine-grid point beats the reported value by more than ``tolerance``
        (relative to ``max(1, reported)``); else ``DISAGREES`` if the eigenvalues' value differs from
        the reported by more than their grid step; else ``CERTIFIED``.
    """
    if refine < 4:
        raise ValueError(f"refine must be at least 4 (the certificate's grid is that many times finer), got {refine}")
    d = len(problem.names)
    V = speed_grid(problem.V_max, refine * n_V)
    n_axis = refine * (math.ceil(n_inner ** (1.0 / d)) + 1) if d else 1
    axes = [np.linspace(a, b, n_axis) for a, b in zip(problem.lower, problem.upper)]
    points = np.array(list(itertools.product(*axes))) if d else np.zeros((1, 0))
    values = np.array([_evaluate(problem, k_a, c_a, t, V) for t in points])
    i = int(np.argmax(values))
    theta = np.array(reported.theta)
    monotone = []
    for k, ax in enumerate(axes):
        line = np.repeat(theta[None], ax.size, axis=0)
        line[:, k] = ax
        f = np.array([_evaluate(problem, k_a, c_a, t, V) for t in line])
        monotone.append(bool(np.all(np.diff(f) >= -tolerance) or np.all(np.diff(f) <= tolerance)))
    eig, resolution = eigen_objective(problem, problem.tuned(k_a, c_a, theta), V)
    violation = max(0.0, float(values[i]) - reported.value)
    status = CertificateStatus.VIOLATED if violation > tolerance * max(1.0, reported.value) else \
        CertificateStatus.DISAGREES if abs(eig - reported.value) > resolution else CertificateStatus.CERTIFIED
    return Certificate(float(k_a), float(c_a), tuple(map(float, theta)), reported.value, float(values[i]),
                       tuple(map(float, points[i])), violation, eig, resolution, n_axis, V.size, tuple(monotone),
                       tolerance, status)
