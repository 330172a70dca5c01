"""Chapter 8: the paper's questions asked of every wheel model, through the one analysis of each.

Every function takes a :class:`~shimmylib.models.wheel_model.WheelModel` -- a
:class:`~shimmylib.engines.system.System` whose straight run is the equilibrium ``x = 0``, with a map
from the wheel's :class:`Params` and the towing speed ``V`` to its parameter vector (the built-in
models are in :mod:`shimmylib.models.wheels`), so the paper's tyre
(:mod:`shimmylib.models.towed_wheel`), the semi-discretised finite-contact tyre
(:mod:`shimmylib.models.brush_tyre`) and the rigid wheel (:mod:`shimmylib.models.rigid_wheel`) go
through the same code. Every question is asked of every model once, elsewhere: the unstable
speeds by :func:`shimmylib.analyses.stability.unstable_speeds` (exact Hurwitz boundaries for the
paper wheel, the eigenvalue abscissa for the others), the absorber tuning by
:func:`shimmylib.analyses.tuning.optimise_absorber`, the criticality of the Hopf points by
:func:`shimmylib.analyses.hopf.hopf_point` (``l1`` affine in ``k_nl``, so the softening that makes
a point supercritical is exact), the cycle branches by :mod:`shimmylib.analyses.limit_cycles`
(chapter 4's) and the LIM and static equilibria by :mod:`shimmylib.analyses.integrity` (chapter 6's).

* Basins: :func:`lim_study` maps each model's LIM (the paper's wheel on chapter 6's grid, read
  from its cache) and :func:`static_study` follows the static equilibria against the softening.
* Chapter 8's drivers: :data:`SETUPS` (what the chapter asks of each model) and the cached studies
  :func:`convergence_study`, :func:`tuning_studies`, :func:`criticality_studies`,
  :func:`cycle_studies`, :func:`quasi_studies`, :func:`lim_studies` (each result with the wall time
  it took, ``seconds``), :func:`static_studies` and :func:`chapter_checks`. The cycle branches and
  their bistable ranges are chapter 4's calls (:func:`shimmylib.analyses.limit_cycles.hopf_branches`,
  :func:`~shimmylib.analyses.limit_cycles.unsafe_ranges`) on each model; the nonlinear studies take
  the paper's wheel at the paper's tuning (:func:`nonlinear_tunings`), so chapters 4 to 8 give it the
  same numbers.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
from scipy.optimize import brentq

from ..engines.checks import choose
from ..engines import checks
from ..engines.intervals import IntervalSet
from ..models import brush_tyre as bt
from ..models import rigid_wheel as rw
from ..models.paper import FIG10_K_NL, FIG10_V, V_MAX_STATED
from ..models.parameters import Params, check_params, check_velocity
from ..models.wheels import model
from ..engines.continuation import StopReason
from ..runtime.cache import cached_result
from . import delay_stability as ds
from . import hopf, integrity, stability, tuning
from . import limit_cycles as lc
from .integrity_study import fig10_axes
from .stability import unstable_speeds
from .quasi import QuasiStudy, quasi_study
from .verdict import Verdict

__all__ = [
           "PRESETS", "speed_grid", "TuningStudy", "tuning_study", "CriticalityStudy", "criticality_study", "CycleStudy",
           "cycle_study", "lim_study", "StaticStudy", "ConvergenceStudy",
           "LIMStudy", "CONCLUSIONS", "LIM_HALVES", "CriterionValues", "criterion_values", "conclusions", "conclusions_table", "bistable_length", "static_study",
           "LIM_V", "ZETA_BOX", "V_RANGE", "ModelSetup", "SETUPS", "CONVERGENCE_V",
           "OWN_V", "EXACT_V", "ORDERS", "convergence_study", "convergence_order", "study_error", "orders_hold",
           "own_ranges", "tuning_studies", "design_tunings", "criticality_studies",
           "cycle_studies", "quasi_studies", "nonlinear_tunings", "lim_studies", "static_studies", "chapter_checks"]


def _preset(quality: str) -> dict:
    """``PRESETS[quality]``; :class:`ValueError` naming ``quality`` for an unknown key."""
    return choose(PRESETS, quality)


#: The damping-ratio box of the chapter's tuning searches (:func:`tuning_study`; log-spaced grid).
ZETA_BOX: tuple[float, float] = (0.01, 0.5)


# --------------------------------------------------------------------------- the study, per model
#: Resolutions for the chapter's ``quality``: cells ``N`` of the semi-discretised tyre (second-order
#: upwind) and the cell counts of its convergence study, speeds of the linear scans, tuning grid, the k_nl grid of the cycle study,
#: and the LIM map's speeds and softenings for the string tyre and the rigid wheel (the cycle
#: branches' mesh and steps are chapter 4's, :data:`shimmylib.analyses.limit_cycles.PRESETS`; the
#: estimator, and the paper's wheel's map, are chapter 6's: :func:`lim_study`).
PRESETS: dict[str, dict] = {
    "test": {"N": 10, "convergence_N": (10, 20, 40), "n_V": 160, "n_grid": 6, "k_nl": (0.0, -0.1),
             "lim_V": 2, "lim_k_nl": 5},
    "book": {"N": 10, "convergence_N": (5, 10, 20, 40, 80), "n_V": 300, "n_grid": 8, "k_nl": (0.0, -0.05, -0.1),
             "lim_V": 9, "lim_k_nl": 5},
    "paper": {"N": 20, "convergence_N": (5, 10, 20, 40, 80, 160), "n_V": 600, "n_grid": 12, "k_nl": tuple(np.linspace(0.1, -0.2, 13)),
              "lim_V": 15, "lim_k_nl": 21},
}

#: The speeds of the study's linear scans (non-dimensional): :func:`speed_grid`'s range.
V_RANGE: tuple[float, float] = (0.05, 200.0)


def speed_grid(n_V: int, V_range: tuple[float, float] = V_RANGE) -> np.ndarray:
    """``n_V`` (an integer >= 2) log-spaced speeds over ``V_range`` (finite, positive, increasing)."""
    n_V = checks.integer("n_V", n_V, 2)
    return np.geomspace(*checks.interval("V_range", V_range, True), n_V)


@dataclass(frozen=True)
class TuningStudy:
    """A model's optimal linear absorbers, one row per tuning: the paper's (row 0, objective
    ``"given"``), then the optimum of each objective (:func:`tuning_study`).

    Attributes
    ----------
    objective : tuple of str (r,)
        ``"given"``, then the objectives of :func:`~shimmylib.analyses.tuning.optimise_absorber`.
    kind : tuple of OptimumKind or None (r,)
        What each optimum is (:class:`~shimmylib.analyses.tuning.OptimumKind`); None for the paper's tuning.
    k_a, c_a : ndarray (r,)
        The absorber's linear stiffness and damping, in :class:`~shimmylib.models.parameters.Params`' scaling.
    gamma, zeta_a : ndarray (r,)
        Its frequency ratio and damping ratio (-).
    v_min, v_max, width : ndarray (r,)
        The objectives at each tuning (non-dimensional speeds).
    ranges : ndarray (r, 4, 2)
        The unstable speed intervals at each tuning, at most four kept, padded with NaN.
    seconds : float
        Wall time (s) of its computation when it was computed (:func:`tuning_studies`); NaN where not timed.
    """

    objective: tuple[str, ...]
    kind: tuple[tuning.OptimumKind | None, ...]
    k_a: np.ndarray
    c_a: np.ndarray
    gamma: np.ndarray
    zeta_a: np.ndarray
    v_min: np.ndarray
    v_max: np.ndarray
    width: np.ndarray
    ranges: np.ndarray
    seconds: float = math.nan

    def row(self, objective: str) -> int:
        """The row that holds ``objective``'s tuning (``"given"``: the paper's); :class:`ValueError`
        naming it if there is none."""
        if objective not in self.objective:
            raise ValueError(f"objective must be one of {list(self.objective)}, got {objective!r}")
        return self.objective.index(objective)

    @property
    def tuning_distance(self) -> float:
        """``sqrt((gamma_paper / gamma_opt - 1)**2 + ln(zeta_paper / zeta_opt)**2)`` between rows 0 (the
        paper's tuning) and 1 (the first optimum), dimensionless."""
        return math.hypot(self.gamma[0] / self.gamma[1] - 1, math.log(self.zeta_a[0] / self.zeta_a[1]))


def tuning_study(name: str, p: Params, objectives: Sequence[str], quality: str = "book",
                 gamma: tuple[float, float] = (0.6, 2.0)) -> TuningStudy:
    """The optimal linear absorbers of model ``name`` for each objective, and the paper's tuning (``p``'s):
    :func:`~shimmylib.analyses.tuning.optimise_absorber` over the box of frequency ratios ``gamma`` and
    damping ratios :data:`ZETA_BOX` (an ``n_grid`` square grid, then its jump-aware refinement).

    Returns the :class:`TuningStudy` of the rows ``["given", *objectives]`` (``seconds`` NaN: not timed here).
    """
    res = _preset(quality)
    check_params(p, absorber=True)
    m, V = model(name, res["N"]), speed_grid(res["n_V"])
    optima = [tuning.optimise_absorber(p, o, n_k=res["n_grid"], n_c=res["n_grid"], gamma=gamma, zeta_a=ZETA_BOX,
                                       model=m, V_grid=V) for o in objectives]
    sets = [unstable_speeds(m, p, V)] + [t.unstable for t in optima]
    ranges = np.full((len(sets), 4, 2), np.nan)
    for i, U in enumerate(sets):
        for j, iv in enumerate(U.intervals[:4]):
            ranges[i, j] = iv
    out = {k: np.array([getattr(p.absorber if k in ("k_a", "c_a") else p, k)] + [getattr(t, k) for t in optima])
           for k in ("k_a", "c_a", "gamma", "zeta_a")}
    out.update({k: np.array([U.objective(k) for U in sets]) for k in ("v_min", "v_max", "width")})
    return TuningStudy(objective=("given", *objectives), kind=(None, *(t.kind for t in optima)), ranges=ranges,
                       **out)


@dataclass(frozen=True)
class CriticalityStudy:
    """A model's Hopf points and their criticality (:func:`criticality_study`), one entry per point.

    Attributes
    ----------
    V, omega : ndarray (h,)
        Hopf speed (non-dimensional) and frequency (rad/s).
    l1 : ndarray (h,)
        First Lyapunov coefficient at ``k_nl = 0``.
    dl1_dk_nl : ndarray (h,)
        Its derivative with respect to ``k_nl`` (``l1`` is affine in ``k_nl``).
    k_nl_critical : ndarray (h,)
        The softening at which ``l1`` vanishes.
    residual : ndarray (h,)
        The normal form's residual.
    seconds : float
        Wall time (s) of its computation when it was computed (:func:`criticality_studies`); NaN where not timed.
    """

    V: np.ndarray
    omega: np.ndarray
    l1: np.ndarray
    dl1_dk_nl: np.ndarray
    k_nl_critical: np.ndarray
    residual: np.ndarray
    seconds: float = math.nan


def criticality_study(name: str, p: Params, quality: str = "book") -> CriticalityStudy:
    """Every Hopf point of ``x = 0`` (the ends of :func:`~shimmylib.analyses.stability.unstable_speeds`
    above the grid's first speed) of model ``name`` for ``p`` (:func:`~shimmylib.analyses.hopf.hopf_point`),
    ``l1`` at ``k_nl = 0``."""
    res = _preset(quality)
    check_params(p, absorber=True)
    m, V = model(name, res["N"]), speed_grid(res["n_V"])
    ends = [v for v in unstable_speeds(m, p, V).intervals.ends if v > V[0]]
    cs = [hopf.hopf_point(m, p.replace(k_nl=0.0), v) for v in ends]
    return CriticalityStudy(**{k: np.array([getattr(c, k) for c in cs]) for k in
                               ("V", "omega", "l1", "dl1_dk_nl", "k_nl_critical", "residual")})


@dataclass(frozen=True)
class CycleStudy:
    """A model's cycle branches from its Hopf points for each softening, and its bistable ranges
    (:func:`cycle_study`; speeds non-dimensional, amplitudes max ``|psi|`` in rad).

    Attributes
    ----------
    k_nl, hopf_V, V, amplitude : ndarray (q,)
        The branch points stacked: their softening, the Hopf speed their branch starts from, speed and amplitude.
    stable, valid : bool ndarray (q,)
        Whether each point is a stable cycle, and within the model's validity limit
        (:attr:`~shimmylib.analyses.limit_cycles.CycleBranch.valid`).
    bistable : ndarray (m, 3)
        The bistable intervals ``(k_nl, lo, hi)``.
    stops : ndarray (s, 3)
        Per branch ``(k_nl, hopf_V, ok)``, ``ok`` 1 for a branch complete within the model's validity
        (:attr:`~shimmylib.analyses.limit_cycles.CycleStatus.complete`).
    limit : ndarray (l, 4)
        The first orbit of each branch beyond the validity limit ``(k_nl, hopf_V, V, amplitude)``.
    ends : ndarray (e, 5)
        The last orbit of each branch ``(k_nl, hopf_V, V, amplitude, load)`` (``load`` NaN for a model
        without a limit).
    stop_reasons : tuple of StopReason (e,)
        Why the engine stopped at each of ``ends``
        (:class:`~shimmylib.engines.continuation.StopReason`).
    ns : ndarray (n, 2)
        The Neimark-Sacker points ``(k_nl, V)``.
    unstable : ndarray (r, 2)
        The straight run's unstable ranges (``k_nl`` does not change them).
    seconds : float
        Wall time (s) of its computation when it was computed (:func:`cycle_studies`); NaN where not timed.
    """

    k_nl: np.ndarray
    hopf_V: np.ndarray
    V: np.ndarray
    amplitude: np.ndarray
    stable: np.ndarray
    valid: np.ndarray
    bistable: np.ndarray
    stops: np.ndarray
    limit: np.ndarray
    ends: np.ndarray
    stop_reasons: tuple[StopReason, ...]
    ns: np.ndarray
    unstable: np.ndarray
    seconds: float = math.nan

    def largest_stable_amplitude(self, k_nl: float) -> float:
        """The largest amplitude (rad) of the stable cycles within the validity limit at the softening
        ``k_nl`` (0 where there is none)."""
        return float(np.max(self.amplitude[(self.k_nl == k_nl) & self.stable & self.valid], initial=0.0))


def cycle_study(name: str, p: Params, bounds: tuple[float, float], quality: str = "book",
                k_nl: Sequence[float] | None = None) -> CycleStudy:
    """Cycle branches from the Hopf points for each softening, and the bistable ranges.

    For each ``k_nl`` (default ``PRESETS[quality]["k_nl"]``) the branches of
    :func:`shimmylib.analyses.limit_cycles.hopf_branches` (chapter 4's settings,
    :data:`shimmylib.analyses.limit_cycles.PRESETS`) from the ends of the straight run's unstable
    ranges (:func:`~shimmylib.analyses.stability.unstable_speeds`) inside ``bounds``, reduced to bistable ranges by
    :func:`~shimmylib.analyses.limit_cycles.unsafe_ranges`: each stretch of stable cycles within the
    model's validity out to its located folds and torus points, less the unstable ranges.

    Returns the :class:`CycleStudy` (``seconds`` NaN: not timed here).
    """
    res = _preset(quality)
    check_params(p, absorber=True)
    bounds = checks.interval("bounds", bounds, True)
    softenings = res["k_nl"] if k_nl is None else [checks.real("k_nl", k) for k in k_nl]
    m, Vg = model(name, res["N"]), speed_grid(res["n_V"])
    cols = {k: [] for k in ("k_nl", "hopf_V", "V", "amplitude", "stable", "valid")}
    bistable, stops, limit, last, reasons, ns = [], [], [], [], [], []
    unstable = unstable_speeds(m, p, Vg).intervals  # k_nl enters only the cubic terms, not the Jacobian at x = 0
    speeds = [v for v in unstable.ends if v > Vg[0]]
    for k in softenings:
        q = p.replace(k_nl=float(k))
        branches = lc.hopf_branches(q, speeds, bounds, quality, model=m)
        for b in branches:
            for key, val in (("k_nl", np.full(b.V.size, k)), ("hopf_V", np.full(b.V.size, b.hopf_V)), ("V", b.V),
                             ("amplitude", b.amplitude), ("stable", b.stable), ("valid", b.valid)):
                cols[key].append(val)
            stops.append((k, b.hopf_V, float(b.outcome.complete)))
            if b.V.size:
                last.append((k, b.hopf_V, b.V[-1], b.amplitude[-1], math.nan if b.load is None else b.load[-1]))
                reasons.append(b.status)
            if b.first_invalid is not None:
                limit.append((k, b.hopf_V, b.V[b.first_invalid], b.amplitude[b.first_invalid]))
            ns += [(k, s.V) for s in b.points("NS")]
        bistable += [(k, lo, hi) for lo, hi in lc.unsafe_ranges(q, branches, unstable)]
    out = {key: np.concatenate(v) if v else np.zeros(0) for key, v in cols.items()}
    return CycleStudy(**out, bistable=np.array(bistable).reshape(-1, 3), stops=np.array(stops).reshape(-1, 3),
                      limit=np.array(limit).reshape(-1, 4), ends=np.array(last).reshape(-1, 5),
                      stop_reasons=tuple(reasons), ns=np.array(ns).reshape(-1, 2),
                      unstable=np.array(unstable, dtype=float).reshape(-1, 2))


#: Speed ranges of the LIM maps of the other models: above the string tyre's v_max (Fig. 10's right
#: panel), below the rigid wheel's onset (no absorber tuning stabilises it above).
LIM_V = {"string": FIG10_V[1], "rigid": (0.5, 4.5)}


@dataclass(frozen=True)
class LIMStudy(integrity.LIMGrid):
    """A :func:`lim_study` map (a :class:`~shimmylib.analyses.integrity.LIMGrid`) with the wall time
    it took.

    Attributes
    ----------
    seconds : float
        Wall time (s) of its computation when it was computed (:func:`lim_studies`); NaN where not timed.
    """

    seconds: float = math.nan


def lim_study(name: str, p: Params, quality: str = "book", workers: int = 2) -> LIMStudy:
    """The LIM map of the straight run of model ``name`` over ``(k_nl, V)``: chapter 6's call,
    :func:`shimmylib.analyses.integrity.lim_grid`, with the estimator of the book's LIM
    (:func:`shimmylib.analyses.integrity.lim_estimator`) and chapter 6's seeds at ``quality``.

    The paper's wheel: on Fig. 10's axes (:func:`shimmylib.analyses.integrity_study.fig10_axes`, chapter
    6's grid), so for the paper's tuning (``p`` of :func:`shimmylib.models.paper.paper_params`) it is
    read from chapter 6's cache; its right panel is returned. The others: ``PRESETS[quality]["lim_k_nl"]``
    softenings over :data:`~shimmylib.models.paper.FIG10_K_NL` and ``lim_V`` speeds over :data:`LIM_V`.

    Parameters
    ----------
    name : str
        ``"paper"`` or a key of :data:`LIM_V` (``"string"``, ``"rigid"``).
    p : Params
        The wheel and absorber; its ``k_nl`` is replaced by the grid's.
    quality : str
        ``"test"``, ``"book"`` or ``"paper"``: the estimator and seeds of
        :data:`shimmylib.analyses.integrity.QUALITY` and the grid of :data:`PRESETS`.
    workers : int
        Processes for the map (at least 1).

    Returns
    -------
    LIMStudy
        The map at the shown speeds (``seconds`` NaN: not timed here).
    """
    res = _preset(quality)
    check_params(p, absorber=True)
    if not isinstance(name, str) or name not in ("paper", *LIM_V):
        raise ValueError(f"name must be 'paper' or one of {sorted(LIM_V)}, got {name!r}")
    Q = integrity.QUALITY[quality]
    if name == "paper":
        k_nl, V_left, V_right = fig10_axes(Q.n_k_nl, Q.n_V)
        V, shown = np.concatenate([V_left, V_right]), slice(Q.n_V, None)
    else:
        k_nl, V = np.linspace(*FIG10_K_NL, res["lim_k_nl"]).round(12), np.linspace(*LIM_V[name], res["lim_V"])
        shown = slice(None)
    g = integrity.lim_grid(p, k_nl, V, integrity.lim_estimator(quality), list(range(Q.n_seeds)), workers=workers,
                           progress=False, model=model(name, res["N"]))
    return LIMStudy(**vars(g.columns(shown)))


@dataclass(frozen=True)
class StaticStudy:
    """A model's static equilibria against the softening (:func:`static_study`).

    For ``k_nl`` softer than ``k_box`` a non-trivial equilibrium, which is not in the basin of ``x = 0``,
    lies inside the ball the LIM can measure.

    Attributes
    ----------
    k_nl : ndarray (n,)
        The softenings, in :class:`~shimmylib.models.parameters.Params`' scaling.
    distance : ndarray (n,)
        Distance of the nearest equilibrium other than ``x = 0``
        (:func:`shimmylib.analyses.integrity.static_equilibria`, weighted norm; inf where there is none).
    box : float
        The model's :func:`~shimmylib.analyses.integrity.box_radius`.
    k_box : float
        The softening within the range of ``k_nl`` at which that distance reaches the box radius
        (Brent's method; NaN if it does not within the range).
    """

    k_nl: np.ndarray
    distance: np.ndarray
    box: float
    k_box: float


def static_study(name: str, p: Params, k_nl: Sequence[float], V: float, quality: str = "book") -> StaticStudy:
    """The static equilibria of model ``name`` at speed ``V`` against the softening (a :class:`StaticStudy`).

    Parameters
    ----------
    name : str
        One of :data:`~shimmylib.models.wheels.MODELS`.
    p : Params
        The wheel and absorber (``k_nl`` replaced by each of ``k_nl``).
    k_nl : sequence of float
        The softenings (the LIM map's rows), in :class:`~shimmylib.models.paper.Params`' scaling.
    V : float
        The speed, non-dimensional (the wheel is at rest at these equilibria: they do not depend on it).
    quality : str
        Key of :data:`PRESETS` (its ``N``).
    """
    check_params(p, absorber=True)
    m = model(name, _preset(quality)["N"])
    V = check_velocity(V)
    box = integrity.box_radius(m)
    dist = lambda k: float(integrity.static_equilibria(p.replace(k_nl=float(k)), V, m)[1].min(initial=math.inf))
    k_nl = np.array([checks.real("k_nl", k) for k in np.atleast_1d(np.asarray(k_nl, dtype=object))])
    negative = k_nl[k_nl < 0]
    k_box = math.nan
    soft = (float(negative.min()), float(negative.max())) if negative.size else None
    d = np.array([dist(k) for k in k_nl])
    if soft and d[k_nl == soft[0]][0] < box < d[k_nl == soft[1]][0]:
        k_box = brentq(lambda k: dist(k) - box, *soft, xtol=1e-10)
    return StaticStudy(k_nl=k_nl, distance=d, box=float(box), k_box=float(k_box))


#: The paper's conclusions, in the order of the chapter's table.
CONCLUSIONS = ("the absorber greatly enlarges the stable speed range",
               "large bistable regions exist with a linear absorber",
               "softening removes them and lowers the shimmy amplitude",
               "quasiperiodic motion is marginal",
               "softening raises the LIM (until the static loss of stability)")


def bistable_length(bistable: np.ndarray, k_nl: float) -> float:
    """Total length (in the non-dimensional speed V) of the bistable speed ranges at the softening ``k_nl``.

    ``bistable`` is :func:`cycle_study`'s array of shape ``(m, 3)``, one row ``(k_nl, lo, hi)`` per
    disjoint interval (speeds non-dimensional); the rows whose ``k_nl`` equals the given one exactly are
    summed (0 where there is none).
    """
    return IntervalSet(bistable[bistable[:, 0] == k_nl, 1:]).measure


#: The two halves of conclusion (5) as chapter 6 states them, the rows :func:`conclusions_table` shows
#: in its place.
LIM_HALVES = ("softening raises the LIM",
              "the LIM falls only where static equilibria enter the box")


#: Rule (5)'s bounds, fixed before any map was looked at. ``LIM_MARGIN``: a softening raises the LIM at
#: a speed where it exceeds the LIM at ``k_nl = 0`` by more than 5 % (chapter 6's margin);
#: ``LIM_CAPPED``: past the static loss of stability the LIM is capped by the static equilibria where
#: it is at least 0.8 times their distance everywhere (a lower LIM is a dynamic fall, which the
#: equilibria do not explain); ``LIM_ABOVE``: an estimate above 1.05 times that distance is an
#: estimator error (the equilibria are outside the basin); ``UNDECIDED_MAX``: above 10 % of the runs
#: of the compared rows undecided at ``t_final``, the estimates are too loose to decide.
LIM_MARGIN, LIM_CAPPED, LIM_ABOVE, UNDECIDED_MAX = 0.05, 0.8, 1.05, 0.10


def lim_rows(L: integrity.LIMGrid, static: StaticStudy | None = None) -> dict[str, np.ndarray]:
    """Per softening (row) of a LIM map, the LIM over the speeds stable at every ``k_nl`` against the
    distance of the nearest static equilibrium.

    Parameters
    ----------
    L : LIMGrid
        A :func:`lim_study` result.
    static : StaticStudy or None
        The :func:`static_study` result on ``L.k_nl`` (None: distances inf, none inside the box).

    Returns
    -------
    dict of arrays of shape ``(len(k_nl),)``
        ``k_nl``; ``distance`` (weighted norm, inf where there is none); ``inside_box`` (bool:
        closer than the box radius); ``median``, ``largest`` (LIM over the stable speeds, NaN if
        none); ``largest_ratio`` (largest LIM / distance, NaN outside the box); ``undecided``
        (fraction of the row's runs undecided at ``t_final`` and counted as escapes,
        :attr:`~shimmylib.analyses.integrity.LIMGrid.escaping_undecided`; NaN where ``runs`` is NaN).
    """
    ks, R = np.asarray(L.k_nl, dtype=float), L.radius
    cols = L.stable.all(axis=0)
    d = np.full(ks.size, np.inf) if static is None else np.asarray(static.distance, dtype=float)
    inside = d < (np.inf if static is None else static.box)
    Rc = R[:, cols]
    med = np.median(Rc, axis=1) if cols.any() else np.full(ks.size, np.nan)
    top = Rc.max(axis=1) if cols.any() else np.full(ks.size, np.nan)
    undecided = np.full(ks.size, np.nan)
    if cols.any():
        undecided = L.escaping_undecided[:, cols].sum(axis=1) / (L.runs * cols.sum())
    return {"k_nl": ks, "distance": d, "inside_box": inside, "median": med, "largest": top,
            "largest_ratio": np.where(inside, top / d, np.nan), "undecided": undecided}


def _yes(flag: bool) -> str:
    return "yes" if flag else "no"


_Half = tuple[Verdict, str]  # (verdict, the deciding number in words)


def _lim_verdict(L: integrity.LIMGrid, static: StaticStudy | None) -> tuple[Verdict, str, tuple[_Half, _Half]]:
    """Rule (5) of :func:`conclusions` on one model's LIM map ``L`` and static equilibria ``static``:
    ``(verdict, numbers, (raises, capped))``, the last the verdicts of the two halves of
    :data:`LIM_HALVES` with their deciding numbers."""
    open_ = ((Verdict.UNDECIDED, ""), (Verdict.UNDECIDED, ""))
    rows = lim_rows(L, static)
    ks, R = rows["k_nl"], L.radius
    cols = L.stable.all(axis=0)
    i0 = int(np.argmin(np.abs(ks)))
    if abs(ks[i0]) > 1e-9:
        return Verdict.UNDECIDED, f"no k_nl = 0 on the LIM map's grid (nearest {ks[i0]:g}): no linear-absorber baseline", open_
    soft = ks < 0
    if not soft.any() or not cols.any():
        return Verdict.UNDECIDED, "no softer k_nl or no stable speed on the LIM map", open_
    inside = soft & rows["inside_box"]
    before = soft & ~inside
    # the rows before the static loss of stability; if there is none, the mildest softening
    compared = before if before.any() else soft & (ks == ks[soft].max())
    base, med = R[i0, cols], np.median(R[compared][:, cols], axis=0)
    up = int(np.sum(med > (1 + LIM_MARGIN) * base))
    n = int(cols.sum())
    raises = up > n / 2
    text = (f"raises: {_yes(raises)}; median LIM over the {int(compared.sum())} softer k_nl before the static"
            f" loss of stability above {1 + LIM_MARGIN:g} x LIM(0) at {up}/{n} speeds"
            f" (median {np.median(base):.3g} -> {np.median(med):.3g})")
    verdict = Verdict.of(raises)
    raised: _Half = (verdict, f"above LIM(0) at {up}/{n} speeds")
    nu = L.escaping_undecided
    text += f"; runs undecided at t_final{' and not decaying' if L.slow_returning else ''}: " \
            f"{int(np.nansum(nu[i0]))} at k_nl = 0, {int(np.nansum(nu[compared]))} over the " \
            f"{int(compared.sum())} compared rows"
    frac = float(np.mean(rows["undecided"][compared | (np.arange(ks.size) == i0)]))  # NaN without runs
    if math.isfinite(frac):
        text += f" ({100 * frac:.2g} % of their runs)"
        if frac > UNDECIDED_MAX:
            verdict = Verdict.UNDECIDED
            raised = (verdict, f"{100 * frac:.2g} % of runs undecided")
            text += f", above {100 * UNDECIDED_MAX:g} %: too many to decide"
    if static is None:
        return verdict, text + "; static equilibria not computed", \
            (raised, (Verdict.UNDECIDED, "static equilibria not computed"))
    d, box = rows["distance"], static.box
    if not inside.any():  # nothing to cap: vacuous, so not applicable
        return verdict, text + (f"; capped by static equilibria: n/a, they stay outside the box (distance"
                              f" >= {d[soft].min():.3g} > {box:.3g}): no static loss of stability within the grid"), \
            (raised, (Verdict.NOT_APPLICABLE, f"no static equilibrium inside the box; nearest at {d[soft].min():.3g}"))
    ratio = R[inside][:, cols] / d[inside, None]
    lo, hi = float(np.nanmin(ratio)), float(np.nanmax(ratio))
    capped = lo >= LIM_CAPPED
    text += (f"; capped by static equilibria: {_yes(capped)}, inside the box from k_nl = {ks[inside].max():g}"
             f" (distance {d[inside].max():.3g} -> {d[inside].min():.3g}), LIM / distance there"
             f" {lo:.2f}-{hi:.2f} (capped: at least {LIM_CAPPED:g})")
    halves = (raised, (Verdict.of(capped), f"LIM / distance at least {lo:.2f}"))
    if hi > LIM_ABOVE:
        return Verdict.UNDECIDED, text + f"; an estimate above {LIM_ABOVE:g} x the distance is an estimator error", \
            (raised, (Verdict.UNDECIDED, f"LIM / distance up to {hi:.2f}: estimator error"))
    return (verdict if verdict is not Verdict.HOLDS else Verdict.of(capped)), text, halves


def conclusions(own: dict, tunes: dict[str, TuningStudy], cycles: dict[str, CycleStudy],
                lims: dict[str, integrity.LIMGrid], k_nl: Sequence[float],
                statics: dict[str, StaticStudy] | None = None, quasi: dict | None = None) -> list[dict]:
    """Verdict and numbers of each of :data:`CONCLUSIONS` for each model, from the study's results.

    Parameters
    ----------
    own : dict
        By model name: the unstable ranges without the absorber.
    tunes : dict
        By model name: :func:`tuning_study` results (row 1 is the design tuning used below).
    cycles : dict
        By model name: :func:`cycle_study` results (at :func:`nonlinear_tunings`) for the softenings
        ``k_nl``.
    lims : dict
        By model name: :func:`lim_study` results.
    statics : dict or None
        By model name: :func:`static_study` results on each LIM map's ``k_nl`` (None: not computed).
    quasi : dict or None
        By model name: ``(verdict, numbers)`` of conclusion (4)
        (:func:`shimmylib.analyses.quasi.quasi_verdict`), replacing the rule below where given.

    Returns
    -------
    list of dict
        ``model, conclusion``, ``verdict`` (a :class:`~shimmylib.analyses.verdict.Verdict`; its
        ``holds`` is True, False, or None where the numbers cannot decide it or the conclusion does
        not apply), ``numbers`` (str) and ``cell`` (the table's text); conclusion (5) also
        ``halves``: ``{half: (verdict, cell)}`` for each of :data:`LIM_HALVES`.

    Notes
    -----
    Rules: (1) the set of stable speeds grows greatly: where the best absorber leaves the wheel stable
    above a finite ``v_max``, that ``v_max`` is at most half the wheel's own; where the wheel is
    unstable for good above its onset with and without the absorber (``v_max`` inf), the absorber at
    least doubles the onset (the stable speeds are those below it; the high-speed instability
    remains, as the numbers say); (2) the
    bistable length at ``k_nl = 0`` is at least a quarter of the measure of the unstable speeds (the
    total length of ``cycles[m].unstable``, at the tuning of the cycle branches; not the span from
    the lowest to the highest unstable speed, which would count the stable gaps between unstable
    intervals, where the bistable ranges lie, as unstable: the paper's comparison is of the unsafe
    region with the unstable region itself; undecided when it is not and a branch at ``k_nl = 0``
    ended early: the missing part could hold more; a branch that ended beyond the model's validity
    limit, :attr:`~shimmylib.analyses.limit_cycles.CycleStatus.BEYOND_VALIDITY`, is complete as far
    as the model reaches, and only its orbits within the limit count); (3) some softening of the grid
    leaves no bistable range and the largest stable-cycle amplitude (within the validity limit) at
    the softest ``k_nl`` is below that at 0; not applicable where no ``k_nl`` of the grid has a
    bistable range and every branch is complete (nothing to remove), undecided where there is none at
    0 but branches ended early; (4) not applicable where no computed branch has a Neimark-Sacker
    point (no torus to be marginal), undecided otherwise (the torus' extent is not computed); where
    ``quasi`` gives a verdict it replaces this rule; (5) two parts, both reported ("raises",
    "capped by static equilibria"), with the bounds of :data:`LIM_MARGIN`: *raises*: at more than
    half of the map's speeds stable at every ``k_nl``, the median LIM over the softer rows before the
    static equilibria (:func:`static_equilibria`) enter the box (the mildest softening if none is)
    exceeds ``1 + LIM_MARGIN`` times the LIM at ``k_nl = 0``; *capped*: at every softer row where
    the static equilibria lie inside the box the LIM is at least ``LIM_CAPPED`` times their distance
    (the fall is the static loss of stability, not a dynamic one; vacuous where none lies inside).
    It holds when both do; undecided where ``k_nl = 0`` is not on the grid, where more than
    ``UNDECIDED_MAX`` of the runs of the compared rows (``k_nl = 0`` and those before the box) are
    undecided at ``t_final``, or where an estimate exceeds ``LIM_ABOVE`` times the distance (the
    equilibria are outside the basin: an estimator error).
    """
    soft = sorted(k for k in k_nl if k < 0)[::-1]
    out = []
    for m in tunes:
        t, c, L = tunes[m], cycles[m], lims[m]
        v_own, v_opt = own[m][-1][1], float(t.v_max[1])
        unstable_measure = IntervalSet(c.unstable).measure
        rows = []
        on_own, on_opt = own[m][0][0], float(t.v_min[1])
        if math.isfinite(v_opt):  # stable for good above v_max: the unstable range shrinks to at most half
            enlarged = v_opt <= 0.5 * v_own
        else:  # unstable for good above the onset with and without: the stable speeds are those below it
            enlarged = not math.isfinite(v_own) and on_opt >= 2 * on_own
        rows.append((Verdict.of(enlarged), f"v_max {v_own:.4g} without, {v_opt:.4g} with the best absorber"
                     + (f" (onset {on_own:.3g} -> {on_opt:.3g}, x{on_opt / on_own:.3g}: stable only below it)"
                        if not math.isfinite(v_opt) else ""),
                     f"$v_\\max$ {v_own:.4g} → {v_opt:.4g}" if math.isfinite(v_opt)
                     else f"onset {on_own:.3g} → {on_opt:.3g}"))
        L0 = bistable_length(c.bistable, 0.0)
        done = c.stops[c.stops[:, 0] == 0.0]
        note = f"; {int(done[:, 2].sum())}/{len(done)} branches complete" if len(done) else ""
        cut = c.limit[c.limit[:, 0] == 0.0]
        if len(cut):
            note += "; friction limit exceeded from V = " + ", ".join(
                f"{v:.3g} (yaw {a:.2g} rad)" for v, a in cut[:, 2:])
        large = L0 >= 0.25 * unstable_measure if math.isfinite(unstable_measure) else L0 > 0
        complete = bool(len(done)) and bool(done[:, 2].all())
        rows.append((Verdict.of(large if large or complete else None),
                     f"bistable length {L0:.3g} at k_nl = 0 (measure of the unstable speeds {unstable_measure:.3g}){note}",
                     f"bistable length {L0:.3g}"))
        removed = next((k for k in soft if bistable_length(c.bistable, k) == 0.0), None)
        amp = c.largest_stable_amplitude
        if L0 == 0.0:
            none_anywhere = all(bistable_length(c.bistable, k) == 0.0 for k in [0.0, *soft])
            every = bool(c.stops.size) and bool(c.stops[:, 2].all())
            rows.append((Verdict.NOT_APPLICABLE if none_anywhere and every else Verdict.UNDECIDED,
                         "no bistable range at k_nl = " + ", ".join(f"{k:g}" for k in [0.0, *soft])
                         + (f" (all {len(c.stops)} branches complete)" if every else " (branches ended early)")
                         + "; largest stable amplitude " + ", ".join(f"{amp(k):.3g}" for k in [0.0, *soft]) + " rad",
                         "no bistable range"))
        elif not soft:
            rows.append((Verdict.UNDECIDED, "no softening computed", ""))
        else:
            holds = removed is not None and amp(soft[-1]) < amp(0.0)
            rows.append((Verdict.of(holds), (f"removed at k_nl = {removed:g}" if removed is not None else
                                 f"not removed down to k_nl = {soft[-1]:g}")
                         + f"; largest amplitude {amp(0.0):.3g} -> {amp(soft[-1]):.3g} rad",
                         f"removed at $k_\\mathrm{{nl}}$ = {removed:g}" if removed is not None
                         else f"not removed down to $k_\\mathrm{{nl}}$ = {soft[-1]:g}"))
        ns = c.ns
        if quasi is not None and m in quasi:
            rows.append((*quasi[m], ""))
        else:
            rows.append((Verdict.NOT_APPLICABLE, "no Neimark-Sacker point on the computed branches", "no NS point")
                        if ns.size == 0
                        else (Verdict.UNDECIDED, "NS points at V = " + ", ".join(f"{v:.3g}" for v in np.unique(ns[:, 1].round(3)))
                              + " (torus extent not computed)", "torus extent not computed"))
        verdict5, numbers5, halves = _lim_verdict(L, None if statics is None else statics.get(m))
        rows.append((verdict5, numbers5, ""))
        for conclusion, (verdict, numbers, short) in zip(CONCLUSIONS, rows):
            row = {"model": m, "conclusion": conclusion, "verdict": verdict, "numbers": numbers,
                   "cell": verdict.cell(short)}
            if conclusion == CONCLUSIONS[4]:
                row["halves"] = {h: (v, v.cell(s)) for h, (v, s) in zip(LIM_HALVES, halves)}
            out.append(row)
    return out


def _table_rows(verdicts: list[dict]) -> dict[str, dict[str, tuple[Verdict, str]]]:
    """``{row: {model: (verdict, cell)}}`` in the table's order, conclusion (5) as its two halves."""
    rows: dict[str, dict[str, tuple[Verdict, str]]] = {}
    for r in verdicts:
        if "halves" in r:
            for half, verdict_cell in r["halves"].items():
                rows.setdefault(half, {})[r["model"]] = verdict_cell
        else:
            rows.setdefault(r["conclusion"], {})[r["model"]] = (r["verdict"], r["cell"])
    return {c: rows[c] for c in (*CONCLUSIONS[:4], *LIM_HALVES) if c in rows}


def conclusions_table(verdicts: list[dict]) -> dict[str, dict[str, str]]:
    """The conclusions of :func:`conclusions` as chapter 8 shows them: ``{conclusion: {model: cell}}``
    in the table's order, each cell the verdict in words with its deciding number; conclusion (5)
    as its two halves (:data:`LIM_HALVES`). The full numbers are each verdict's ``numbers``.
    """
    return {c: {m: cell for m, (_, cell) in by_model.items()} for c, by_model in _table_rows(verdicts).items()}


def answer_lines(verdicts: list[dict], names: dict[str, str] | None = None) -> list[str]:
    """One line per model for the top of chapter 8: how many of the conclusions (conclusion (5) as
    its two halves, as in :func:`conclusions_table`) hold, and which do not hold or stay undecided.

    ``names`` maps a model key to the name shown (default: the key).
    """
    table = _table_rows(verdicts)
    models = list(dict.fromkeys(r["model"] for r in verdicts))
    lines = []
    for m in models:
        of_model = {c: by_model[m][0] for c, by_model in table.items() if m in by_model}
        count = {v: [c for c, w in of_model.items() if w is v] for v in Verdict}
        text = f"{len(count[Verdict.HOLDS])} of {len(of_model)} conclusions hold"
        for v in (Verdict.FAILS, Verdict.UNDECIDED, Verdict.NOT_APPLICABLE):
            if count[v]:
                text += f"; {v.value}: " + ", ".join(f"*{c}*" for c in count[v])
        lines.append(f"**{(names or {}).get(m, m)}**: {text}.")
    return lines


# --------------------------------------------------------------------------- chapter 8's drivers
@dataclass(frozen=True)
class ModelSetup:
    """What chapter 8 asks of one model.

    Attributes
    ----------
    objectives : tuple of str
        The objectives of :func:`~shimmylib.analyses.tuning.optimise_absorber` re-optimised for it (``v_max``, ``v_min``, ``width``).
    gamma : (float, float)
        The absorber's frequency-ratio box of the search (the damping ratio's is 0.01-0.5).
    criterion : str
        The objective whose optimum is the model's design tuning, from which the nonlinear study starts.
    bounds : (float, float)
        Speed window (non-dimensional) of the cycle continuation.
    """

    objectives: tuple[str, ...]
    gamma: tuple[float, float]
    criterion: str
    bounds: tuple[float, float]


#: The chapter's models and what it asks of each. No linear absorber bounds the rigid wheel's unstable
#: range, so only its onset is optimised, over a wider frequency box (its optimum is stiffer).
SETUPS: dict[str, ModelSetup] = {
    "paper": ModelSetup(("v_max", "v_min", "width"), (0.6, 2.0), "v_max", (0.3, 20.0)),
    "string": ModelSetup(("v_max", "v_min", "width"), (0.6, 2.0), "v_max", (1.0, 30.0)),
    "rigid": ModelSetup(("v_min",), (0.6, 4.0), "v_min", (0.1, 10.0)),
}

#: Log-spaced speeds ``(lo, hi, n)`` of the exact delay equation's scans: bracketing the string tyre's
#: Hopf points in the convergence study, its unstable range without absorber, and at its design tuning.
CONVERGENCE_V, OWN_V, EXACT_V = (1.0, 40.0, 30), (0.5, 200.0, 40), (1.0, 40.0, 60)

#: The chapter's checks, fixed before the runs: the observed orders of the upwind schemes
#: (:data:`ORDERS`), the string tyre's v_max at its optimum against the exact delay equation
#: (``EXACT_REL``), the paper model's against the paper's stated stability boundary (``PAPER_REL``),
#: the Hopf points' normal-form residuals (``RESIDUAL_MAX``) and their critical softening against the
#: Hopf chapter's (``K_STAR_REL``), the paper's tuning against this chapter's paper-model optimum
#: (``TUNING_REL``: k_a, c_a).
ORDERS = {"upwind1": (0.8, 1.3), "upwind2": (1.7, 2.3)}
EXACT_REL, PAPER_REL, RESIDUAL_MAX, K_STAR_REL, TUNING_REL = 0.01, 0.02, 1e-7, 1e-6, (1e-3, 0.02)


def _cached(name: str, description: dict, compute: Callable[[], Any]) -> Any:
    """``compute()``'s result (a frozen dataclass with a ``seconds`` field) from the cache (keyed by
    ``description`` and this module's code), ``seconds`` the wall time it took when it was computed."""
    def timed() -> Any:
        start = time.perf_counter()
        out = compute()
        return dataclasses.replace(out, seconds=time.perf_counter() - start)

    return cached_result(f"tyre_study_{name}", description, timed)


@dataclass(frozen=True)
class ConvergenceStudy:
    """The string tyre's Hopf speeds for one scheme at several cell counts against the exact delay
    equation (:func:`convergence_study`).

    Attributes
    ----------
    N : ndarray (k,)
        The cell counts.
    exact : ndarray (h,)
        The exact Hopf speeds (non-dimensional).
    error : ndarray (k, h)
        The semi-discrete Hopf speeds' absolute errors.
    order : ndarray (h,)
        The observed order of each.
    seconds : float
        Wall time (s) of its computation when it was computed; NaN where not timed.
    """

    N: np.ndarray
    exact: np.ndarray
    error: np.ndarray
    order: np.ndarray
    seconds: float = math.nan

    def relative_error(self, N: int) -> np.ndarray:
        """The relative errors of the Hopf speeds at ``N`` cells (one of :attr:`N`), shape ``(h,)``."""
        return self.error[list(self.N).index(N)] / self.exact


def convergence_study(p: Params, quality: str = "book") -> dict[str, ConvergenceStudy]:
    """The string tyre's Hopf speeds at the cell counts ``PRESETS[quality]["convergence_N"]`` against
    the exact delay equation, per scheme of :data:`shimmylib.models.brush_tyre.SCHEMES` (cached, with
    ``seconds``)."""
    N = list(_preset(quality)["convergence_N"])
    string = bt.BrushTyre.from_magic_formula(p)
    V = np.geomspace(*CONVERGENCE_V)

    def run(scheme: str) -> ConvergenceStudy:
        c = ds.convergence(p, string, N, V, scheme=scheme)
        return ConvergenceStudy(N=np.array(N), exact=c.exact, error=c.error, order=c.order)

    return {s: _cached(f"convergence_{s}", {"p": p, "N": N, "quality": quality}, functools.partial(run, s))
            for s in bt.SCHEMES}


def convergence_order(conv: dict[str, ConvergenceStudy]) -> float:
    """The observed order of the second-order upwind scheme: the mean over the Hopf speeds of
    :func:`convergence_study`, to three decimals (as the chapter records it)."""
    return round(float(np.mean(conv["upwind2"].order)), 3)


def study_error(conv: dict[str, ConvergenceStudy], N: int) -> float:
    """The largest relative error of the Hopf speeds of the second-order scheme at ``N`` cells."""
    return float(conv["upwind2"].relative_error(N).max())


def orders_hold(conv: dict[str, ConvergenceStudy]) -> bool:
    """Whether every observed order of :func:`convergence_study` lies within its scheme's :data:`ORDERS`."""
    return all(lo < o < hi for s, (lo, hi) in ORDERS.items() for o in conv[s].order)


def own_ranges(p: Params) -> dict[str, IntervalSet]:
    """Each model's unstable speed ranges without the absorber, by independent methods: the Hurwitz
    conditions (paper), the exact delay equation (string tyre) and the closed form (rigid wheel)."""
    check_params(p)
    bare = p.replace(absorber=None)
    return {"paper": stability.unstable_intervals(bare),
            "string": ds.unstable_ranges(bare, bt.BrushTyre.from_magic_formula(p), np.geomspace(*OWN_V)),
            "rigid": IntervalSet([(float(rw.critical_speeds(bare, rw.RigidStrut.from_magic_formula(p))[0]), math.inf)])}


def tuning_studies(p: Params, quality: str = "book") -> dict[str, TuningStudy]:
    """:func:`tuning_study` of each model of :data:`SETUPS` (cached, with ``seconds``)."""
    return {m: _cached(f"tuning_{m}", {"p": p, "objectives": s.objectives, "gamma": s.gamma, "quality": quality},
                       functools.partial(tuning_study, m, p, s.objectives, quality, s.gamma))
            for m, s in SETUPS.items()}


def design_tunings(p: Params, tunes: dict[str, TuningStudy]) -> dict[str, Params]:
    """Each model's optimum for its :attr:`ModelSetup.criterion` as the wheel ``p`` with that linear absorber."""
    check_params(p)
    out = {}
    for m, s in SETUPS.items():
        i = tunes[m].row(s.criterion)
        out[m] = p.replace(k_a=float(tunes[m].k_a[i]), c_a=float(tunes[m].c_a[i]))
    return out


@dataclass(frozen=True)
class CriterionValues:
    """One model's design criterion (:attr:`ModelSetup.criterion`, an objective such as ``"v_max"``) at
    the paper's tuning and at the model's optimum for it (speeds non-dimensional)."""

    criterion: str
    paper_tuning: float
    optimum: float


def criterion_values(tunes: dict[str, TuningStudy]) -> dict[str, CriterionValues]:
    """By model of :data:`SETUPS`: its criterion in :func:`tuning_studies`' results ``tunes``."""
    out = {}
    for m, s in SETUPS.items():
        t = tunes[m]
        values = getattr(t, s.criterion)
        out[m] = CriterionValues(s.criterion, float(values[t.row("given")]), float(values[t.row(s.criterion)]))
    return out


def criticality_studies(design: dict[str, Params], quality: str = "book") -> dict[str, CriticalityStudy]:
    """:func:`criticality_study` of each model at its design tuning (cached, with ``seconds``).

    Each model's normal-form code (Hessian, and third derivatives where exact) is generated or read
    first, outside the timed computation: code generation is one-off and cached per machine.
    """
    for m, q in design.items():
        M = model(m, _preset(quality)["N"])
        M.system.hess(np.zeros(M.n), M.par(q, 1.0))
        if M.exact_d3:
            M.system.d3(np.zeros(M.n), M.par(q, 1.0))
    return {m: _cached(f"criticality_{m}", {"p": q, "quality": quality},
                       functools.partial(criticality_study, m, q, quality)) for m, q in design.items()}


def nonlinear_tunings(p: Params, design: dict[str, Params]) -> dict[str, Params]:
    """The tuning of each model's nonlinear studies (cycle branches, quasiperiodic motion, LIM map):
    the paper's for the paper model, the design tuning otherwise.

    The paper model's optimum differs from the paper's tuning by under :data:`TUNING_REL` (its
    slightly higher damping closes the thin unstable interval), so the paper's wheel is studied as
    chapters 4 to 6 study it, and its branches, bistable ranges and LIM map are theirs.
    """
    check_params(p)
    return design | {"paper": p}


def cycle_studies(tunings: dict[str, Params], quality: str = "book") -> dict[str, CycleStudy]:
    """:func:`cycle_study` of each model at its tuning (:func:`nonlinear_tunings`) in its window
    (cached, with ``seconds``)."""
    res = _preset(quality)
    return {m: _cached(f"cycles_{m}", {"p": q, "bounds": SETUPS[m].bounds, "k_nl": res["k_nl"], "quality": quality,
                                       "settings": lc.preset(quality)},
                       functools.partial(cycle_study, m, q, SETUPS[m].bounds, quality)) for m, q in tunings.items()}


def quasi_studies(tunings: dict[str, Params], cycles: dict[str, CycleStudy], quality: str = "book"
                  ) -> dict[str, QuasiStudy]:
    """:func:`shimmylib.analyses.quasi.quasi_study` near each model's Neimark-Sacker points at the tuning
    of its cycle branches (``cycles``, :func:`cycle_studies` of the same ``tunings``), with ``seconds``
    (its wall time here)."""
    out = {}
    for m, q in tunings.items():
        start = time.perf_counter()
        r = quasi_study(functools.partial(model, m, _preset(quality)["N"]), q, cycles[m].ns,
                        IntervalSet(cycles[m].unstable), SETUPS[m].bounds, quality,
                        k_nl=_preset(quality)["k_nl"])
        out[m] = dataclasses.replace(r, seconds=time.perf_counter() - start)
    return out


def lim_studies(tunings: dict[str, Params], quality: str = "book") -> dict[str, LIMStudy]:
    """:func:`lim_study` of each model at its tuning (cached, with ``seconds``)."""
    return {m: _cached(f"lim_{m}", {"p": q, "quality": quality}, functools.partial(lim_study, m, q, quality))
            for m, q in tunings.items()}


def static_studies(tunings: dict[str, Params], lims: dict[str, LIMStudy], quality: str = "book") -> dict[str, StaticStudy]:
    """:func:`static_study` of each model on its LIM map's softenings (at the map's last speed: the
    wheel is at rest there, so they do not depend on it)."""
    return {m: static_study(m, q, lims[m].k_nl, float(lims[m].V[-1]), quality) for m, q in tunings.items()}


def chapter_checks(p: Params, conv: dict[str, ConvergenceStudy], tunes: dict[str, TuningStudy],
                   design: dict[str, Params], crit: dict[str, CriticalityStudy], lims: dict[str, LIMStudy]
                   ) -> dict[str, bool]:
    """The chapter's checks of its numbers against independent ones (bounds in :data:`ORDERS` and
    :data:`EXACT_REL` ...), by name: each True where it passes.

    ``string optimum exact``: the string tyre's v_max at its optimum against the exact delay
    equation at that tuning (:data:`EXACT_V`); ``paper optimum``: the paper model's optimal v_max
    against the paper's stated stability boundary :data:`~shimmylib.models.paper.V_MAX_STATED`;
    ``residuals``: the normal form's; ``k_nl* of the Hopf chapter``: the paper model's critical
    softenings against :func:`shimmylib.analyses.hopf.critical_k_nl`; ``paper tuning is the
    optimum``: k_a and c_a within :data:`TUNING_REL`; ``LIM within the box``: every stable cell's
    LIM in ``(0, box radius]`` and every unstable one NaN.
    """
    string = bt.BrushTyre.from_magic_formula(p)
    exact = ds.unstable_ranges(design["string"], string, np.geomspace(*EXACT_V))
    semi = float(tunes["string"].v_max[1])
    ref = np.array([c.k_nl for c in hopf.critical_k_nl(design["paper"])])
    box = integrity.box_radius(model("paper"))
    lim_ok = all(np.all((L.radius[L.stable] > 0) & (L.radius[L.stable] <= box * (1 + 1e-12)))
                 and np.isnan(L.radius[~L.stable]).all() for L in lims.values())
    return {"orders": orders_hold(conv),
            "string optimum exact": abs(exact[-1][1] - semi) < EXACT_REL * semi,
            "paper optimum": abs(tunes["paper"].v_max[1] - V_MAX_STATED) < PAPER_REL * V_MAX_STATED,
            "residuals": all(bool(np.all(c.residual < RESIDUAL_MAX)) for c in crit.values()),
            "k_nl* of the Hopf chapter": all(np.nanmin(np.abs(ref - k)) < K_STAR_REL * abs(k)
                                             for k in crit["paper"].k_nl_critical),
            "paper tuning is the optimum": abs(tunes["paper"].k_a[1] / p.absorber.k_a - 1) < TUNING_REL[0]
            and abs(tunes["paper"].c_a[1] / p.absorber.c_a - 1) < TUNING_REL[1],
            "LIM within the box": lim_ok}
