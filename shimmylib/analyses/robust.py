"""Robust absorber design for an uncertain wheel: worst case over a box, nonlinear safety, integrity, inertia.

:func:`solve` answers a :class:`~shimmylib.analyses.robust_problem.DesignProblem` on any
:class:`~shimmylib.models.wheel_model.WheelModel`:

1. the tuning ``(k_a, c_a)`` minimising the worst case over the box of ``v_max`` or of the unstable
   measure in ``[0, V_max]`` (:func:`~shimmylib.analyses.robust_search.optimise_worst_case`), and
   the worst case of the nominal absorber (the reference tuning) for comparison, each with a
   :class:`~shimmylib.analyses.robust_search.Certificate` (a grid four times finer, an eigenvalue
   re-evaluation, the largest violation);
2. where ``problem.k_nl`` is given, the nonlinear study (:func:`nonlinear_study`): the range of
   ``k_nl`` for which every Hopf point of ``x = 0`` over the box's sampled wheels is supercritical
   (``l1`` is affine in ``k_nl``: :func:`~shimmylib.analyses.hopf.hopf_point`), and for
   each candidate softening the bistable speed length at the worst-case wheels
   (:func:`~shimmylib.analyses.limit_cycles.hopf_branches`, :func:`~shimmylib.analyses.limit_cycles.unsafe_ranges`);
3. where ``problem.lim`` is given, the integrity constraint (:func:`lim_check`, the LIM of
   :func:`~shimmylib.analyses.integrity.local_integrity_measure` at the worst-case wheel and the box's vertices): the
   robust tuning is the best of the outer grid's tunings, in order of their worst case, that
   satisfies it (a budget of candidates);
4. where ``problem.front`` is given, the front of the best worst case against the absorber inertia.

Each part is cached (:func:`shimmylib.analyses.robust_store.cached`), so an interrupted run resumes
where it stopped; every search is deterministic (fixed Sobol seed, fixed grids).
"""

from __future__ import annotations

import dataclasses
import enum
import itertools
import math
from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from ..engines.checks import choose
from ..engines.intervals import IntervalSet
from ..models.parameters import Params
from . import hopf, integrity
from .abscissa import abscissa
from .stability import UnstableSet
from . import limit_cycles as lc
from .robust_problem import (OTHER_MODELS, PRESETS, V_FLOOR, DesignProblem, LIMConstraint, Resolution, objective_value,
                             speed_grid)
from .robust_search import Certificate, CertificateStatus, WorstCase, certify, optimise_worst_case, worst_case
from .robust_store import cached

__all__ = ["NonlinearStatus", "NonlinearStudy", "nonlinear_study", "LIMCheck", "lim_check", "Design",
           "DesignStatus", "FrontPoint", "RobustDesign", "solve", "worst_case_chart", "LIM_CANDIDATES", "PRESETS",
           "OTHER_MODELS", "Resolution", "DesignProblem", "LIMConstraint", "summary", "EDGE_FRACTION", "MIN_REFINE",
           "on_edge", "hurwitz_worst", "HURWITZ_TOLERANCE", "CYCLE_STEPS"]

#: An optimum within this fraction of a searched ratio range from its end lies "on the edge": a better
#: tuning may lie beyond the searched box.
EDGE_FRACTION = 0.01

#: The certificate's grid is at least this many times finer than the search's (per uncertain
#: parameter and in V): the issue's verification requirement.
MIN_REFINE = 4

#: Relative agreement (of ``V_max``) required between a worst case and the exact Hurwitz value at its wheel.
HURWITZ_TOLERANCE = 1e-6

#: Budget of outer-grid tunings tried in turn when the best one fails the LIM constraint.
LIM_CANDIDATES = 4

#: Step control of the nonlinear study's cycle branches (:func:`shimmylib.analyses.limit_cycles.hopf_branches`;
#: their mesh and steps are the :class:`Resolution`'s): arclength steps and the first cycle's amplitude.
CYCLE_STEPS = {"ds": 0.01, "ds_max": 0.5, "amplitude0": 1e-3, "adapt_every": 3}


class NonlinearStatus(enum.Enum):
    """How the nonlinear study ended."""

    OK = "every cycle branch complete"
    BRANCH_FAILED = "a cycle branch stopped early: a bistable range may be missing"
    NO_HOPF = "no Hopf point within [0, V_max] on the sampled wheels"
    HOPF_ONLY = "cycle branches not continued (no wheel asked for): bistability not checked"


@dataclass(frozen=True)
class NonlinearStudy:
    """Hopf criticality over the box and bistability at the worst-case wheels for one tuning.

    Attributes
    ----------
    k_nl_range : (float, float)
        The softenings for which every Hopf point found is supercritical (``l1 < 0``): open interval,
        ends may be infinite; ``(nan, nan)`` where no ``k_nl`` makes them all so.
    n_hopf : int
        Hopf points found over the ``n_wheels`` sampled wheels.
    k_nl : tuple of float
        The candidate softenings; per candidate ``supercritical`` (inside ``k_nl_range``),
        ``bistable`` (largest total bistable length over the worst-case wheels, speed; NaN where
        no branch was continued) and ``safe`` (both: supercritical and no bistable range).
    status : NonlinearStatus
    """

    k_nl_range: tuple[float, float]
    n_hopf: int
    n_wheels: int
    k_nl: tuple[float, ...]
    supercritical: tuple[bool, ...]
    bistable: tuple[float, ...]
    safe: tuple[bool, ...]
    status: NonlinearStatus


def _hopf_speeds(problem: DesignProblem, p: Params, V: np.ndarray) -> tuple[IntervalSet, list[float]]:
    U = problem.unstable(p, V)
    return U, [v for v in U.ends if V[0] < v < problem.V_max]


def nonlinear_study(problem: DesignProblem, k_a: float, c_a: float, wheels: np.ndarray, cycle_wheels: np.ndarray,
                    res: Resolution) -> NonlinearStudy:
    """The ``k_nl`` range of supercritical Hopf points over ``wheels`` and bistability at ``cycle_wheels``.

    Parameters
    ----------
    problem : DesignProblem
        With ``k_nl`` candidates.
    k_a, c_a : float
        The tuning.
    wheels, cycle_wheels : array (m, d)
        Uncertain-parameter values: where the Hopf points are evaluated, and where the cycle branches
        are continued (over ``[V_FLOOR, V_max]``, ``res.cycle_steps`` steps, ``res.ntst`` intervals).
    res : Resolution

    Raises
    ------
    ValueError
        If ``problem.model`` does not have ``k_nl`` in third-order terms only
        (``l1_affine_in_k_nl``): the supercritical range needs ``l1`` affine in ``k_nl``.
    """
    if not problem.model.l1_affine_in_k_nl:
        raise ValueError(f"problem.model {problem.model.name!r} is not known to have l1 affine in k_nl "
                         f"(l1_affine_in_k_nl), which the supercritical k_nl range needs")
    V = speed_grid(problem.V_max, res.n_V)
    lo, hi, n = -math.inf, math.inf, 0
    for theta in wheels:
        p = problem.tuned(k_a, c_a, theta)
        for v in _hopf_speeds(problem, p, V)[1]:
            c = hopf.hopf_point(problem.model, p.replace(k_nl=0.0), v)
            n += 1
            if c.dl1_dk_nl > 0:
                hi = min(hi, c.k_nl_critical)
            elif c.dl1_dk_nl < 0:
                lo = max(lo, c.k_nl_critical)
            elif c.l1 >= 0:
                lo, hi = math.inf, -math.inf
    rng = (lo, hi) if lo < hi else (math.nan, math.nan)
    bistable, failed = [], False
    for k in problem.k_nl:
        worst = 0.0 if len(cycle_wheels) else math.nan
        for theta in cycle_wheels:
            q = problem.tuned(k_a, c_a, theta).replace(k_nl=k)
            ranges, speeds = _hopf_speeds(problem, q, V)
            branches = lc.hopf_branches(q, speeds, (V_FLOOR, problem.V_max), "test", model=problem.model,
                                        ntst=res.ntst, max_steps=res.cycle_steps, **CYCLE_STEPS)
            failed |= any(not b.outcome.complete for b in branches)
            worst = max(worst, lc.unsafe_ranges(q, branches, ranges).measure)
        bistable.append(worst)
    sup = tuple(bool(lo < k < hi) for k in problem.k_nl)
    status = NonlinearStatus.NO_HOPF if n == 0 else NonlinearStatus.HOPF_ONLY if not len(cycle_wheels) else \
        NonlinearStatus.BRANCH_FAILED if failed else NonlinearStatus.OK
    return NonlinearStudy(rng, n, len(wheels), problem.k_nl, sup, tuple(bistable),
                          tuple(s and b == 0.0 for s, b in zip(sup, bistable)), status)


@dataclass(frozen=True)
class LIMCheck:
    """The LIM constraint for one tuning: the LIM (weighted norm) per checked wheel and speed.

    ``lim`` has shape ``(len(wheels), len(speeds))`` (0 where the straight run is unstable);
    ``satisfied``: every entry at least ``minimum``.
    """

    speeds: tuple[float, ...]
    wheels: tuple[tuple[float, ...], ...]
    lim: tuple[tuple[float, ...], ...]
    minimum: float
    smallest: float
    satisfied: bool


def lim_check(problem: DesignProblem, k_a: float, c_a: float, wheels: np.ndarray, quality: str) -> LIMCheck:
    """The LIM of ``x = 0`` at the constraint's speeds for the tuning at each of ``wheels`` (values of the
    uncertain parameters), with the estimator of the book's LIM at ``quality``
    (:func:`~shimmylib.analyses.integrity.lim_estimator`, seed 0), ``k_nl`` the nominal's."""
    est = integrity.lim_estimator(quality)
    rows = []
    for theta in wheels:
        p = problem.tuned(k_a, c_a, theta)
        stable = abscissa(problem.model, p, np.array(problem.lim.speeds)) < 0
        rows.append(tuple(float(integrity.local_integrity_measure(p, v, est, model=problem.model).radius)
                          if s else 0.0 for v, s in zip(problem.lim.speeds, stable)))
    smallest = float(np.min(rows))
    return LIMCheck(problem.lim.speeds, tuple(tuple(map(float, t)) for t in wheels), tuple(rows), problem.lim.minimum,
                    smallest, smallest >= problem.lim.minimum)


@dataclass(frozen=True)
class Design:
    """One tuning, evaluated: its worst case, its certificate, its value at the nominal wheel, and the
    nonlinear and LIM studies (None where the problem asks for none)."""

    k_a: float
    c_a: float
    worst: WorstCase
    certificate: Certificate
    nominal_value: float
    nonlinear: NonlinearStudy | None
    lim: LIMCheck | None


class DesignStatus(enum.Enum):
    """The verdict on a robust design."""

    OK = "certified, and every constraint met"
    NOT_CERTIFIED = "the certificate found a worse case or disagreeing eigenvalues"
    LIM_UNMET = "no tuning within the candidate budget meets the LIM constraint"
    NOT_BETTER = "the robust tuning's certified worst case is worse than the reference's"


@dataclass(frozen=True)
class FrontPoint:
    """A point of the front: the best worst case found at the absorber inertia ``I_a``, and its tuning.

    ``violation`` and ``status`` are the certificate's (a grid four times finer). Each point is an
    optimisation on the coarser ``front_grid``, but the problem's own inertia, which is the main
    design's optimum (before the LIM constraint, which the front does not impose).
    """

    I_a: float
    k_a: float
    c_a: float
    worst: float
    fine_worst: float
    violation: float
    status: CertificateStatus


@dataclass(frozen=True)
class RobustDesign:
    """The answer to a design problem.

    Attributes
    ----------
    robust, reference : Design
        The robust tuning and the nominal absorber's (the reference tuning), both evaluated alike.
    gamma, zeta_a : float
        The robust tuning's ratios at the nominal wheel.
    grid : dict of arrays
        The outer search's grid (:class:`~shimmylib.analyses.robust_search.Optimum`): ``gamma``,
        ``zeta_a``, ``k_a``, ``c_a`` and the worst case ``score``, shape ``(n, n)``.
    front : tuple of FrontPoint
    on_edge : bool
        Whether ``gamma`` or ``zeta_a`` lies within :data:`EDGE_FRACTION` of an end of the searched
        range (:func:`on_edge`): a better tuning may then lie beyond the box.
    price : float
        The robust tuning's objective at the nominal wheel minus the reference's there (what the
        robustness costs at the nominal point; positive is worse).
    margin : float
        The reference's certified worst case minus the robust tuning's (what it gains).
    status : DesignStatus
    """

    robust: Design
    reference: Design
    gamma: float
    zeta_a: float
    grid: dict
    front: tuple[FrontPoint, ...]
    on_edge: bool
    price: float
    margin: float
    status: DesignStatus

    @property
    def costs_at_nominal(self) -> bool:
        """Whether the robustness has a price: the robust tuning is worse at the nominal wheel (``price`` positive)."""
        return self.price > 0

    @property
    def no_worse(self) -> bool:
        """Whether the robust tuning's certified worst case is at most the reference's (``margin`` not negative)."""
        return self.margin >= 0


def _wheels(problem: DesignProblem, theta: tuple[float, ...], n_inner: int) -> tuple[np.ndarray, np.ndarray]:
    """The wheels of the nonlinear and LIM checks (values of the uncertain parameters).

    For the Hopf points: a grid of the box with the search's points per axis
    (``ceil(n_inner ** (1/d)) + 1``), the vertices and ``theta``; for cycles and the LIM: ``theta``
    first, then the other vertices.
    """
    d = len(problem.names)
    if d == 0:
        return np.zeros((1, 0)), np.zeros((1, 0))
    vertices = np.array(list(itertools.product(*zip(problem.lower, problem.upper))))
    axes = [np.linspace(a, b, math.ceil(n_inner ** (1.0 / d)) + 1) for a, b in zip(problem.lower, problem.upper)]
    corners = np.concatenate([[theta], [v for v in vertices if not np.array_equal(v, theta)]])
    return np.unique(np.concatenate([np.array(list(itertools.product(*axes))), corners]), axis=0), corners


def _evaluate(problem: DesignProblem, k_a: float, c_a: float, res: Resolution, quality: str, key: dict) -> Design:
    """A :class:`Design` for the tuning (each part cached under ``key`` and the tuning)."""
    tag = key | {"k_a": k_a, "c_a": c_a}
    w = cached("worst", tag, lambda: worst_case(problem, k_a, c_a, res.n_V, res.n_inner, res.n_local))
    cert = cached("certificate", tag,
                  lambda: certify(problem, k_a, c_a, w, res.n_V, res.n_inner, res.refine))
    V = speed_grid(problem.V_max, res.n_V)
    nominal = problem.nominal.replace(I_a=problem.I_a, k_a=k_a, c_a=c_a)
    value = objective_value(problem.objective, problem.unstable(nominal, V), problem.V_max)
    hopf_wheels, corners = _wheels(problem, w.theta, res.n_inner)
    nl = None if problem.k_nl is None else cached(
        "nonlinear", tag,
        lambda: nonlinear_study(problem, k_a, c_a, hopf_wheels, corners[:res.cycle_wheels], res))
    lim = None if problem.lim is None else cached(
        "lim", tag | {"quality": quality}, lambda: lim_check(problem, k_a, c_a, corners, quality))
    return Design(k_a, c_a, w, cert, value, nl, lim)


def _front(problem: DesignProblem, res: Resolution, key: dict, progress: bool, own: Design) -> tuple[FrontPoint, ...]:
    """The front over ``problem.front``; at the problem's own inertia, its optimum ``own`` itself."""
    out = []
    for I_a in tqdm(problem.front, desc="inertia front", disable=not progress):
        if I_a == problem.I_a:
            c = own.certificate
            out.append(FrontPoint(I_a, own.k_a, own.c_a, own.worst.value, c.fine_worst, c.violation, c.status))
            continue
        sub = dataclasses.replace(problem, I_a=I_a, k_nl=None, lim=None, front=())

        def compute(sub=sub, I_a=I_a) -> FrontPoint:
            o = optimise_worst_case(sub, res.n_V, res.n_inner, res.n_local, res.front_grid, res.max_evaluations // 2)
            c = certify(sub, o.k_a, o.c_a, o.worst, res.n_V, res.n_inner, res.refine)
            return FrontPoint(I_a, o.k_a, o.c_a, o.worst.value, c.fine_worst, c.violation, c.status)

        out.append(cached("front", key | {"I_a": I_a}, compute))
    return tuple(out)


def solve(problem: DesignProblem, quality: str = "book", *, resolution: Resolution | None = None,
          progress: bool = True) -> RobustDesign:
    """The robust design of ``problem`` at the resolution of ``quality`` (:data:`PRESETS`).

    Parameters
    ----------
    problem : DesignProblem
    quality : str
        ``"test"``, ``"book"`` or ``"paper"``: the resolution (and the LIM estimator's budget).
    resolution : Resolution or None
        Overrides the preset.
    progress : bool
        Show tqdm progress bars.

    Returns
    -------
    RobustDesign
        Its ``status`` says whether both certificates hold, the LIM constraint is met and the
        robust worst case (fine grid) is at most the reference's.
    """
    choose(PRESETS, quality)
    res = resolution or PRESETS[quality]
    key = {"problem": problem.description(), "resolution": res}
    total = res.n_grid ** 2 + res.max_evaluations + 3

    def optimise() -> dict:
        with tqdm(total=total, desc=f"robust design ({problem.model.name})", disable=not progress) as bar:
            o = optimise_worst_case(problem, res.n_V, res.n_inner, res.n_local, res.n_grid, res.max_evaluations, bar)
        return {"best": np.array([o.k_a, o.c_a, o.gamma, o.zeta_a]), **o.grid}

    opt = cached("optimum", key, optimise)
    grid = {k: v for k, v in opt.items() if k != "best"}
    k_a, c_a, gamma, zeta_a = map(float, opt["best"])
    design = lambda k, c: _evaluate(problem, k, c, res, quality, key)
    robust = best = design(k_a, c_a)
    lim_met = robust.lim is None or robust.lim.satisfied
    if not lim_met:  # the grid's tunings in order of their worst case, within the budget
        for i in np.argsort(grid["score"], axis=None, kind="stable")[:LIM_CANDIDATES]:
            trial = design(float(grid["k_a"].flat[i]), float(grid["c_a"].flat[i]))
            if trial.lim.satisfied:
                robust, gamma, zeta_a, lim_met = (trial, float(grid["gamma"].flat[i]),
                                                  float(grid["zeta_a"].flat[i]), True)
                break
    ab = problem.nominal.absorber
    reference = design(ab.k_a, ab.c_a)
    front = _front(problem, res, key, progress, best)
    margin = reference.certificate.fine_worst - robust.certificate.fine_worst
    certified = all(d.certificate.status is CertificateStatus.CERTIFIED for d in (robust, reference))
    status = DesignStatus.NOT_CERTIFIED if not certified else DesignStatus.LIM_UNMET if not lim_met else \
        DesignStatus.NOT_BETTER if margin < -robust.certificate.tolerance else DesignStatus.OK
    edge = on_edge(gamma, problem.gamma) or on_edge(zeta_a, problem.zeta_a)
    return RobustDesign(robust, reference, gamma, zeta_a, grid, front, edge,
                        robust.nominal_value - reference.nominal_value, margin, status)


def on_edge(x: float, bounds: tuple[float, float]) -> bool:
    """Whether ``x`` lies within :data:`EDGE_FRACTION` of the range ``bounds`` from either of its ends."""
    lo, hi = bounds
    return min(abs(x - lo), abs(x - hi)) < EDGE_FRACTION * (hi - lo)


def hurwitz_worst(problem: DesignProblem, d: Design) -> tuple[float, bool]:
    """An exact check of ``d``'s worst case for the paper wheel's Params model.

    Chapter 3's Hurwitz intervals (:class:`~shimmylib.analyses.stability.UnstableSet`) of the tuning at
    ``d``'s worst wheel give its exact ``v_max``.

    Returns
    -------
    v_max : float
        The exact ``v_max`` there (may exceed ``problem.V_max``).
    agrees : bool
        Whether ``min(v_max, V_max)`` equals the search's worst case within
        :data:`HURWITZ_TOLERANCE` ``* V_max``.
    """
    if problem.model.name != "paper":
        raise ValueError(f"problem must be on the paper wheel (chapter 3's Hurwitz intervals), got the "
                         f"{problem.model.name!r} model")
    v_max = UnstableSet.of(problem.tuned(d.k_a, d.c_a, d.worst.theta)).v_max
    return v_max, abs(min(v_max, problem.V_max) - d.worst.value) < HURWITZ_TOLERANCE * problem.V_max


def worst_case_chart(problem: DesignProblem, k_a: float, c_a: float, theta: tuple[float, ...], name: str,
                     n_values: int, n_V: int) -> dict[str, np.ndarray]:
    """The stability chart over ``(V, name)`` for the tuning, the other uncertain parameters at ``theta``.

    Returns ``values`` (``n_values`` points over ``name``'s range, shape ``(n_values,)``), ``V``
    (log-spaced over ``[V_FLOOR, V_max]``, shape ``(n_V,)``) and ``growth``, the largest real part of
    the eigenvalues at ``x = 0`` (:func:`~shimmylib.analyses.abscissa.abscissa`), shape ``(n_values, n_V)``.
    """
    if name not in problem.names:
        raise ValueError(f"name must be one of the uncertain parameters {problem.names}, got {name!r}")
    i = problem.names.index(name)
    values = np.linspace(*problem.box[name], n_values)
    V = speed_grid(problem.V_max, n_V)
    rows = []
    for v in values:
        t = np.array(theta, dtype=float)
        t[i] = v
        rows.append(abscissa(problem.model, problem.tuned(k_a, c_a, t), V))
    return {"values": values, "V": V, "growth": np.array(rows)}


def summary(d: Design, names: tuple[str, ...]) -> dict[str, float | str]:
    """One tuning's numbers as a flat row (a table's): the tuning, where and how bad its worst case is
    (search, fine grid, eigenvalues, violation), its value at the nominal wheel, the supercritical
    ``k_nl`` range and the smallest LIM (NaN where not studied), and the certificate's verdict."""
    c = d.certificate
    lo, hi = d.nonlinear.k_nl_range if d.nonlinear else (math.nan, math.nan)
    return {"k_a": d.k_a, "c_a": d.c_a} | {f"worst {n}": t for n, t in zip(names, d.worst.theta)} | {
        "worst case (search)": d.worst.value, "worst case (fine grid)": c.fine_worst,
        "eigenvalues at worst": c.eigen_value, "violation": c.violation, "at nominal": d.nominal_value,
        "k_nl from": lo, "k_nl to": hi, "smallest LIM": d.lim.smallest if d.lim else math.nan,
        "certificate": c.status.name}
