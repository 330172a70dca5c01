"""Dynamical integrity of a wheel's straight run, for any wheel model: the LIM study of Sect. 4.3 (Fig. 10).

The estimators are generic (:mod:`shimmylib.engines.basins.lim`); this module poses a wheel model's
problem and asks the paper's questions of it. Every function takes a
:class:`~shimmylib.models.wheel_model.WheelModel` as ``model`` (default: the paper's wheel,
:func:`shimmylib.models.wheels.paper_model`, in ``wheels.SHIMMY_SPACE``, the public
DynIn example's weights, box and large-angle stop), whose phase space and weights pose the problem:

* :func:`shimmy_problem`, the model's straight run at one towing speed in its phase space;
* :func:`local_integrity_measure`, one estimate (DynIn-compatible by default, as in the paper);
* :func:`lim_grid`, the (k_nl, V) maps of Fig. 10 (and chapter 8's maps of the other models): every
  cell estimated by several independent series (seeds), the smallest kept and the spread reported,
  in parallel over cells, cached on disk as a :class:`LIMGrid`;
* :func:`lim_estimator`, the estimator of the LIM the book states (chapters 6, 8 and 9): DynIn's
  sampling with runs still decaying at ``t_final`` counted as returning;
* :func:`static_equilibria`, the equilibria a softening absorber adds (they bound the LIM), and
  :func:`box_radius`, the largest LIM the model's box can show;
* :data:`QUALITY`, what the notebooks' ``quality`` means: grid size and estimator budget, nothing else.
"""

from __future__ import annotations

import math
import dataclasses
from dataclasses import dataclass
from typing import Sequence

import numba
import numpy as np
from numpy.typing import ArrayLike

from ..engines import checks
from ..engines.basins import lim
from ..engines.basins.lim import DynIn, LIMResult, Problem, RayBisection
from ..engines.continuation.arclength import correct_at
from ..engines.continuation.equilibria import EquilibriumProblem
from ..engines.presets import POSITIVE, Checked, integer, setting
from ..models.parameters import Params, check_params, check_velocity
from ..models.wheel_model import WheelModel, check_model_argument
from ..models.wheels import paper_model
from ..runtime.cache import cached_result
from ..runtime.fanout import fan_out

__all__ = ["Quality", "QUALITY", "preset", "lim_estimator", "shimmy_problem", "local_integrity_measure",
           "box_radius", "LIMGrid", "lim_grid", "grid_seed", "static_equilibria"]

#: The most worker processes a grid starts.
MAX_WORKERS = 256


@dataclass(frozen=True)
class Quality(Checked):
    """What a notebook's ``quality`` means for Fig. 10: grid size and estimator budget (every count at
    least 1, ``t_final`` positive).

    Attributes
    ----------
    n_k_nl, n_V : int
        Grid points in k_nl and in V per panel.
    n_runs, t_final : int, float
        DynIn runs per series and the longest run (s).
    n_seeds : int
        Independent DynIn series per grid cell (the smallest estimate is kept).
    n_directions, n_bisect : int
        Ray estimator: directions and bisection steps.
    """

    n_k_nl: int = setting(integer(1))
    n_V: int = setting(integer(1))
    n_runs: int = setting(integer(1))
    t_final: float = setting(POSITIVE)
    n_seeds: int = setting(integer(1))
    n_directions: int = setting(integer(1))
    n_bisect: int = setting(integer(1))

    def dynin(self, **changes) -> DynIn:
        """The DynIn-compatible estimator at this budget (other settings as in the paper's DynIn set-up)."""
        return DynIn(n_runs=self.n_runs, t_final=self.t_final).replace(**changes)

    def rays(self, **changes) -> RayBisection:
        """The ray estimator at this budget."""
        return RayBisection(n_directions=self.n_directions, n_bisect=self.n_bisect,
                            t_final=self.t_final).replace(**changes)


#: The notebooks' quality levels. "book" and "paper" both draw Fig. 10 at the paper's resolution (21 x 15
#: cells per panel, 80 runs per series); "paper" keeps the smallest of three series per cell, "book" runs one.
#: "test" has 5 softenings, the fewest for which Fig. 10's axis ``linspace(-0.15, 0.05, n)`` holds
#: ``k_nl = 0`` (``n - 1`` a multiple of 4): the linear absorber is the baseline of the LIM comparisons.
QUALITY: dict[str, Quality] = {
    "test": Quality(n_k_nl=5, n_V=2, n_runs=24, t_final=300.0, n_seeds=2, n_directions=32, n_bisect=6),
    "book": Quality(n_k_nl=21, n_V=15, n_runs=80, t_final=2000.0, n_seeds=1, n_directions=128, n_bisect=8),
    "paper": Quality(n_k_nl=21, n_V=15, n_runs=80, t_final=2000.0, n_seeds=3, n_directions=512, n_bisect=10),
}


def preset(quality: str) -> Quality:
    """The :class:`Quality` of notebook ``quality`` (``"test"``, ``"book"`` or ``"paper"``); a
    :class:`ValueError` naming a bad one.

    >>> preset("book").n_runs
    80
    """
    return checks.choose(QUALITY, quality)


def lim_estimator(quality: str) -> DynIn:
    """The estimator of the LIM the book states at ``quality``: DynIn's sampling at the budget of
    :data:`QUALITY` with runs still decaying at ``t_final`` (their Lyapunov function still falling,
    :attr:`~shimmylib.engines.basins.batched.BatchResult.late_ratio`) counted as returning
    (``slow_as_converging``).

    DynIn itself counts such runs as escapes. They are slow transients, not another attractor: run
    ten times longer, they return (``tests/test_integrity.py`` checks one with another integrator).
    Near the Hopf points and for strong softening they are common, and counted as escapes they put
    the estimate at the distance a slowly decaying run happened to reach: for the paper's wheel above
    the unstable range at ``k_nl`` -0.12 to -0.14, a median LIM several times below this one's
    (chapter 6 draws both maps). Chapter 6 states its findings with this estimator, chapter 8 maps
    every model with it and chapter 9 checks its LIM constraint with it.

    Raises
    ------
    ValueError
        Naming ``quality`` if it is not a key of :data:`QUALITY`.
    """
    return preset(quality).dynin(slow_as_converging=True)


def _model(model: WheelModel | None) -> WheelModel:
    """``model``, or the paper's wheel for None; :class:`TypeError` naming ``model`` for anything else
    (:func:`~shimmylib.models.wheel_model.check_model_argument`)."""
    check_model_argument(model, optional=True)
    return paper_model() if model is None else model


def _estimator(estimator: DynIn | RayBisection | None) -> DynIn | RayBisection:
    """``estimator``, or ``DynIn()`` for None; :class:`TypeError` naming ``estimator`` for anything else."""
    if estimator is None:
        return DynIn()
    if not isinstance(estimator, (DynIn, RayBisection)):
        raise TypeError(f"estimator must be a DynIn, a RayBisection or None, got {type(estimator).__name__}")
    return estimator


def shimmy_problem(p: Params, V: float, model: WheelModel | None = None) -> Problem:
    """The straight run of ``model`` (default: the paper's wheel) at towing speed ``V``, in the model's
    phase space (:attr:`~shimmylib.models.wheel_model.WheelModel.space`: its weights, box and escape limits).

    Parameters
    ----------
    p : Params
        The wheel and its absorber (every model has the NLTVA).
    V : float
        Towing speed (non-dimensional), finite and positive.
    model : WheelModel or None
        The wheel model; None: :func:`~shimmylib.models.wheels.paper_model`.

    Raises
    ------
    TypeError
        Naming ``p`` or ``model`` if they are not a :class:`Params` and a :class:`WheelModel`.
    ValueError
        If ``p`` has no absorber, or ``V`` is not a finite positive number.
    """
    check_params(p, absorber=True)
    model = _model(model)
    return Problem(system=model.system, par=np.asarray(model.par(p, check_velocity(V)), dtype=float),
                   x_e=model.equilibrium, space=model.space)


def box_radius(model: WheelModel | None = None) -> float:
    """The largest LIM measurable in ``model``'s box (default: the paper's wheel): the weighted
    distance from its straight run to the nearest face, dimensionless as the LIM."""
    model = _model(model)
    return lim.box_radius(model.space, model.equilibrium)


def local_integrity_measure(p: Params, V: float, estimator: DynIn | RayBisection | None = None,
                            seed: int = 0, model: WheelModel | None = None) -> LIMResult:
    """LIM of the straight run of ``model`` (default: the paper's wheel) with the NLTVA at towing speed ``V``.

    ``estimator`` defaults to ``DynIn()``, the DynIn set-up of the paper (80 runs, ``t_final = 2000``,
    tolerance 1e-6, 1001 cells per axis, a 3-cell convergence hypercube, runs still undecided at
    ``t_final`` counted as escapes); the LIM the book states is :func:`lim_estimator`'s.

    Raises
    ------
    TypeError
        If ``seed`` is not an integer, ``estimator`` is not an estimator, or as :func:`shimmy_problem`.
    ValueError
        If ``p`` has no absorber, the straight run is not linearly stable at ``V`` (its LIM is zero), or
        ``V`` is so large that the run cannot be integrated within the step budget (each naming ``V``).

    Examples
    --------
    >>> from shimmylib.models.paper import paper_params
    >>> res = local_integrity_measure(paper_params(k_nl=-0.05), 0.5, DynIn(n_runs=4))  # doctest: +SKIP
    """
    problem = shimmy_problem(p, V, model)
    estimator = _estimator(estimator)
    seed = checks.integer("seed", seed, 0, 2**63 - 1)
    try:
        return estimator.estimate(problem, seed)
    except ValueError as exc:
        raise ValueError(f"V = {float(V):g}: {exc}") from None


def grid_seed(seed: int, i: int, j: int, n_V: int) -> int:
    """The seed of cell ``(i, j)`` of a grid with ``n_V`` velocities for the base seed ``seed``."""
    return seed * 1_000_003 + i * n_V + j


def _grid_arguments(k_nl: ArrayLike, V: ArrayLike, seeds: Sequence[int], workers: int, chunk: int
                    ) -> tuple[np.ndarray, np.ndarray, list[int], int, int]:
    """The checked arguments of :func:`lim_grid`: the grids as float arrays, the seeds, workers and chunk.

    Raises
    ------
    TypeError, ValueError
        If ``workers`` (at most :data:`MAX_WORKERS`) or ``chunk`` is not a positive integer, ``seeds`` is
        empty or holds a seed that is not a non-negative integer, or the grids are not non-empty,
        one-dimensional and finite (each naming the argument).
    """
    workers, chunk = checks.integer("workers", workers, 1, MAX_WORKERS), checks.integer("chunk", chunk, 1)
    try:
        given = [] if isinstance(seeds, (str, bytes)) else list(seeds)
    except TypeError:
        given = []
    if not given:
        raise ValueError(f"seeds must be a non-empty sequence of non-negative integers, got {seeds!r}")
    seeds = [checks.integer("seeds", s, 0, 2**62) for s in given]
    axes = []
    for name, given_axis in (("k_nl", k_nl), ("V", V)):
        try:
            axis = np.asarray(given_axis, dtype=float)
        except (TypeError, ValueError):
            axis = np.empty(0)
        if axis.ndim != 1 or not axis.size or not np.all(np.isfinite(axis)):
            raise ValueError(f"{name} must be a non-empty one-dimensional grid of finite numbers, got {given_axis!r}")
        axes.append(axis)
    return axes[0], axes[1], seeds, workers, chunk


def _grid_task(task: tuple) -> list[tuple[float, ...]]:
    """Estimate a chunk of grid cells ``(k_nl, V, seed)`` in one batch; ``threads`` > 0 sets Numba's
    thread count first. Per cell: radius, lower bound, limited_by_box, undecided and slow runs."""
    model, p, cells, estimator, threads = task
    if threads:
        numba.set_num_threads(threads)
    problems = [shimmy_problem(p.replace(k_nl=k), V, model) for k, V, _ in cells]
    res = estimator.estimate(problems, [s for _, _, s in cells])
    return [(r.radius, r.lower_bound, r.limited_by_box, r.n_undecided, r.n_slow) for r in res]


def _seed_grid(model: WheelModel, p: Params, estimator: DynIn | RayBisection, k_nl: np.ndarray, V: np.ndarray,
               seeds: list[int], stable: np.ndarray, known: np.ndarray | None, workers: int, chunk: int,
               progress: bool) -> np.ndarray:
    """Each seed's values of every stable cell, shape ``(5, n_k, n_V, n_seeds)`` (NaN where not stable).

    The (cell, seed) pairs (seed-major, then row-major over the cells) not already in ``known`` (same
    shape; a pair whose series had no slow run there is copied) are split into chunks of ``chunk``,
    each estimated in one batch by :func:`_grid_task` on ``workers`` local processes (one Numba thread
    each) through :func:`~shimmylib.runtime.fanout.fan_out`, or here with ``workers=1``.
    """
    out = np.full((5, len(k_nl), len(V), len(seeds)), np.nan)
    done = np.zeros(out.shape[1:], bool)
    if known is not None:
        done = (known[4] == 0) & stable[..., None]
        out[:, done] = known[:, done]
    todo = [(i, j, s) for s in range(len(seeds)) for i, j in zip(*np.nonzero(stable)) if not done[i, j, s]]
    chunks = [todo[a:a + chunk] for a in range(0, len(todo), chunk)]
    threads = 1 if workers > 1 else 0
    tasks = [((model, p, [(k_nl[i], V[j], grid_seed(seeds[s], i, j, len(V))) for i, j, s in c], estimator,
               threads),) for c in chunks]
    results = fan_out(_grid_task, tasks, jobs=workers, desc=f"LIM grid ({model.name}, {type(estimator).__name__})",
                      progress=progress)
    for c, values in zip(chunks, results):
        for (i, j, s), vals in zip(c, values):
            out[:, i, j, s] = vals
    return out


def _model_description(model: WheelModel) -> dict:
    """What identifies ``model`` in a cache key: its name, its System's expressions (their key), its
    phase space and its straight run (the map ``par`` is code: the key's code fingerprint covers it)."""
    return {"name": model.name, "system": model.system.key, "space": model.space, "x_e": model.equilibrium}


@dataclass(frozen=True)
class LIMGrid:
    """The LIM of a straight run over a (k_nl, V) grid, every cell from one or more series (seeds):
    :func:`lim_grid`'s result. The cell values (the smallest estimate, ...) are properties of
    ``per_seed``; cells where the straight run is not linearly stable hold NaN.

    Attributes
    ----------
    k_nl : array (n_k,)
        The cubic absorber stiffnesses of the rows, in :class:`~shimmylib.models.parameters.Params`' scaling.
    V : array (n_V,)
        The towing speeds of the columns (non-dimensional).
    stable : bool array (n_k, n_V)
        Whether the straight run is linearly stable in the cell (the others are not estimated).
    per_seed : array (5, n_k, n_V, n_seeds)
        Each series' radius, certified lower bound (weighted norm), limited_by_box (1 or 0), undecided
        runs and runs still decaying at ``t_final``; NaN where not stable.
    runs : float
        The estimator's runs per cell over all series, what ``n_undecided`` counts out of (NaN for the
        ray estimator).
    slow_returning : bool
        Whether runs still decaying at ``t_final`` were counted as returning (the estimator's
        ``slow_as_converging``).
    """

    k_nl: np.ndarray
    V: np.ndarray
    stable: np.ndarray
    per_seed: np.ndarray
    runs: float
    slow_returning: bool

    @property
    def radius_seeds(self) -> np.ndarray:
        """Each series' LIM estimate (weighted norm), shape ``(n_k, n_V, n_seeds)``."""
        return self.per_seed[0]

    @property
    def radius(self) -> np.ndarray:
        """The LIM of each cell, the smallest estimate of its series (weighted norm), shape ``(n_k, n_V)``."""
        return np.min(self.per_seed[0], axis=2)

    @property
    def spread(self) -> np.ndarray:
        """Largest over smallest estimate of each cell, minus 1 (-), shape ``(n_k, n_V)``."""
        return np.max(self.per_seed[0], axis=2) / self.radius - 1.0

    @property
    def lower_bound(self) -> np.ndarray:
        """The largest certified lower bound of each cell (weighted norm), shape ``(n_k, n_V)``."""
        return np.max(self.per_seed[1], axis=2)

    @property
    def limited_by_box(self) -> np.ndarray:
        """Whether the smallest estimate of each cell is the box radius (bool), shape ``(n_k, n_V)``."""
        best = np.argmin(np.where(np.isnan(self.per_seed[0]), np.inf, self.per_seed[0]), axis=2)[..., None]
        return (np.take_along_axis(self.per_seed[2], best, axis=2)[..., 0] == 1) & self.stable

    @property
    def n_undecided(self) -> np.ndarray:
        """Runs undecided at ``t_final``, summed over the series, shape ``(n_k, n_V)`` (NaN where not stable)."""
        return np.sum(self.per_seed[3], axis=2)

    @property
    def n_slow(self) -> np.ndarray:
        """Undecided runs still decaying at ``t_final``, summed over the series, shape ``(n_k, n_V)``."""
        return np.sum(self.per_seed[4], axis=2)

    @property
    def escaping_undecided(self) -> np.ndarray:
        """The undecided runs of each cell counted as escapes, shape ``(n_k, n_V)`` (NaN where not
        stable): all of them, or with slow transients returning (``slow_returning``, chapter 6's rule)
        those not still decaying."""
        return self.n_undecided - self.n_slow if self.slow_returning else self.n_undecided

    def columns(self, which: slice) -> "LIMGrid":
        """The grid at the speeds ``V[which]`` only (same type, the other fields unchanged)."""
        return dataclasses.replace(self, V=self.V[which], stable=self.stable[:, which],
                                   per_seed=self.per_seed[:, :, which])


def lim_grid(p: Params, k_nl: ArrayLike, V: ArrayLike, estimator: DynIn | RayBisection | None = None,
             seeds: Sequence[int] = (0,), workers: int = 2, chunk: int = 4, progress: bool = True,
             model: WheelModel | None = None) -> LIMGrid:
    """LIM of the straight run of ``model`` (default: the paper's wheel) over a (k_nl, V) grid, every
    cell from several seeds, cached on disk.

    Each cell ``(i, j)`` where the straight run is linearly stable
    (:attr:`~shimmylib.engines.basins.lim.Problem.linearly_stable`, what the estimators require) is
    estimated once per base seed ``s`` in ``seeds``, with the seed :func:`grid_seed` ``(s, i, j, len(V))``
    (so the result does not depend on the chunking or the workers); the cell's LIM is the smallest of
    these estimates (each is an upper bound of the LIM, so their minimum is one too). The other cells
    get NaN. The (cell, seed) pairs are split into chunks of ``chunk``, each estimated in one batch;
    chunks run on ``workers`` local processes (one Numba thread each; ``model`` must then pickle, as
    the built-in ones and :meth:`WheelModel.from_sympy <shimmylib.models.wheel_model.WheelModel.from_sympy>`'s
    do), or in this process with ``workers=1``.

    For an estimator with ``slow_as_converging=True`` the grid of the same estimator with
    ``slow_as_converging=False`` is computed first (or read from the cache): a (cell, seed) whose
    series there had no slow run (``per_seed`` row 4 is zero) is copied from it, since the two rules
    then decide every run alike and the series are identical; only the others are computed.

    Returns
    -------
    LIMGrid
        The axes, the stable cells and each series' values (``runs``: the estimator's runs per cell
        over all seeds; ``slow_returning``: its ``slow_as_converging``).

    Raises
    ------
    TypeError, ValueError
        As :func:`shimmy_problem` and for bad grids, seeds, workers or chunk (each named).
    """
    check_params(p, absorber=True)
    model, estimator = _model(model), _estimator(estimator)
    k_nl, V, seeds, workers, chunk = _grid_arguments(k_nl, V, seeds, workers, chunk)
    description = dict(model=_model_description(model), p=p.replace(k_nl=0.0), k_nl=k_nl, V=V,
                       estimator=estimator, seeds=seeds)

    def compute() -> LIMGrid:
        stable = np.array([[shimmy_problem(p.replace(k_nl=float(k)), float(v), model).linearly_stable for v in V]
                           for k in k_nl])
        known = None
        if estimator.slow_as_converging:
            known = lim_grid(p, k_nl, V, estimator.replace(slow_as_converging=False), seeds, workers, chunk,
                             progress, model).per_seed
        out = _seed_grid(model, p, estimator, k_nl, V, seeds, stable, known, workers, chunk, progress)
        runs = float(estimator.n_runs * len(seeds)) if isinstance(estimator, DynIn) else math.nan
        return LIMGrid(k_nl=k_nl, V=V, stable=stable, per_seed=out, runs=runs,
                       slow_returning=bool(estimator.slow_as_converging))

    return cached_result("lim_grid", description, compute)


# --------------------------------------------------------------------------- static equilibria
def static_equilibria(p: Params, V: float, model: WheelModel | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The equilibria other than the straight run that a softening absorber spring adds to ``model``
    (default: the paper's wheel), and their distance.

    The absorber torque ``k_a d + k_nl d**3`` (``d = psi - phi``) vanishes again at
    ``d = +-sqrt(-k_a / k_nl)`` for ``k_nl < 0``; from ``phi = -+d`` (the other states at the straight
    run) Newton's method of the continuation engine
    (:func:`~shimmylib.engines.continuation.arclength.correct_at` on the model's
    :class:`~shimmylib.engines.continuation.equilibria.EquilibriumProblem`, ``V`` fixed) solves the
    full equations ``f(x) = 0``.

    Returns
    -------
    x : array (m, n)
        The equilibria (m = 0 for ``k_nl >= 0``, else 2).
    distance : array (m,)
        Their distance from the straight run in the LIM's weighted norm (the model's weights).

    Raises
    ------
    ValueError
        If ``p`` has no absorber, ``V`` is not a finite positive number, or the model has no state
        named ``phi`` (the absorber's angle).
    RuntimeError
        If Newton's method does not converge from a guess, or the guess or the field there overflows
        (a ``k_nl`` of about ``-1e-90`` or closer to zero).
    """
    check_params(p, absorber=True)
    model, V = _model(model), check_velocity(V)
    S, ab = model.system, p.absorber
    if "phi" not in S.states:
        raise ValueError(f"model {model.name} has no state named phi (the absorber's angle), states {S.states}")
    if ab.k_nl >= 0:
        return np.empty((0, model.n)), np.empty(0)
    d = math.sqrt(-ab.k_a / ab.k_nl)
    if not math.isfinite(d):
        raise RuntimeError(f"{model.name}: no static equilibrium found: k_nl = {ab.k_nl!r} puts it at phi = +-{d}, "
                           f"beyond double precision")
    problem = EquilibriumProblem(S, model.par(p, V), "V")
    xs = []
    for sign in (1.0, -1.0):
        guess = model.equilibrium.copy()
        guess[S.states.index("phi")] -= sign * d
        u, _, reason = correct_at(problem, problem.point(guess), V)
        if u is None:
            raise RuntimeError(f"{model.name}: no static equilibrium found near phi = {-sign * d:.4g}: {reason}")
        x = problem.split(u)[0]
        if not np.all(np.isfinite(S.f(x, model.par(p, V)))):  # a state so large that the field overflows
            raise RuntimeError(f"{model.name}: no static equilibrium found near phi = {-sign * d:.4g}: "
                               f"the field overflows there (k_nl = {ab.k_nl!r})")
        xs.append(x)
    x = np.array(xs)
    return x, np.sqrt(np.sum(np.asarray(model.weights) * (x - model.equilibrium) ** 2, axis=1))
