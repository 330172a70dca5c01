"""Dynamical integrity of the towed wheel's straight run: the LIM study of Sect. 4.3 (Fig. 10).

The estimators are generic (:mod:`shimmylib.engines.basins.lim`); this module poses the wheel's
problem and asks the paper's questions of it:

* :func:`shimmy_problem`, the trivial equilibrium of :func:`shimmylib.models.towed_wheel.system` ``(5)``
  at one towing velocity, in :data:`shimmylib.models.wheels.SHIMMY_SPACE` (the public DynIn
  example's weights, box and large-angle stop);
* :func:`local_integrity_measure`, one estimate (DynIn-compatible by default, as in the paper);
* :func:`lim_grid`, the (k_nl, V) maps of Fig. 10: every cell estimated by several independent
  series (seeds), the smallest kept and the spread reported, in parallel over cells, by
  :func:`seed_grid` (which any model's map uses: :func:`shimmylib.analyses.tyre_study.lim_map`);
* :func:`static_equilibria`, the equilibria a softening absorber adds (they bound the LIM);
* :data:`QUALITY`, what the notebooks' ``quality`` means: grid size and estimator budget, nothing else.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Sequence

import numba
import numpy as np
from numpy.typing import ArrayLike
from scipy import optimize

from ..runtime.cache import cached_arrays
from ..runtime.fanout import fan_out
from ..engines.basins.lim import DynIn, LIMResult, Problem, RayBisection
from ..engines.checks import choose
from ..engines.presets import POSITIVE, Checked, integer, setting
from ..models import towed_wheel as model
from ..models.parameters import Params, check_params, check_velocity
from ..models.wheel_model import named_parameters
from ..models.wheels import SHIMMY_SPACE, SHIMMY_WEIGHTS
from .stability import is_stable

__all__ = ["Quality", "QUALITY", "preset",
           "parameter_vector", "shimmy_problem", "local_integrity_measure", "lim_grid", "grid_seed",
           "grid_arguments", "seed_grid", "static_equilibria"]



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
    return choose(QUALITY, quality)


def parameter_vector(p: Params, V: float) -> np.ndarray:
    """``par = (V, *parameters)`` of :func:`shimmylib.models.towed_wheel.system` for ``p`` at ``V``."""
    check_params(p)
    return np.array(named_parameters(model.system(p.n_states), p, check_velocity(V)), dtype=float)


def shimmy_problem(p: Params, V: float) -> Problem:
    """The trivial equilibrium x = 0 of the towed wheel with absorber at towing velocity ``V``, in :data:`~shimmylib.models.wheels.SHIMMY_SPACE`.

    Raises
    ------
    ValueError
        If ``p`` has no absorber (the phase space has five states).
    """
    check_params(p)
    if p.n_states != 5:
        raise ValueError("the LIM of Fig. 10 is defined for the wheel with absorber (5 states)")
    return Problem(system=model.system(5), par=parameter_vector(p, V), x_e=np.zeros(5), space=SHIMMY_SPACE)


def local_integrity_measure(p: Params, V: float, estimator: DynIn | RayBisection | None = None,
                            seed: int = 0) -> LIMResult:
    """LIM of the trivial equilibrium of the towed wheel with NLTVA at towing velocity ``V``.

    ``estimator`` defaults to ``DynIn()``, the DynIn set-up of the paper (80 runs, ``t_final = 2000``,
    tolerance 1e-6, 1001 cells per axis, a 3-cell convergence hypercube).

    Raises
    ------
    TypeError
        If ``seed`` is not an integer.
    ValueError
        If ``p`` has no absorber, the trivial equilibrium is not linearly stable at ``V``, or ``V``
        is so large that the run cannot be integrated within the step budget.

    Examples
    --------
    >>> from shimmylib.models.paper import paper_params
    >>> res = local_integrity_measure(paper_params(k_nl=-0.05), 0.5, DynIn(n_runs=4))  # doctest: +SKIP
    """
    check_params(p)
    V = check_velocity(V)
    problem = shimmy_problem(p, V)
    if not bool(is_stable(p, V)):
        raise ValueError(f"the trivial equilibrium is unstable at V = {V}: its LIM is zero")
    try:
        return (estimator or DynIn()).estimate(problem, seed)
    except ValueError as exc:
        raise ValueError(f"V = {V:g}: {exc}") from None


def grid_seed(seed: int, i: int, j: int, n_V: int) -> int:
    """The seed of cell ``(i, j)`` of a grid with ``n_V`` velocities for the base seed ``seed``."""
    return seed * 1_000_003 + i * n_V + j


def grid_arguments(k_nl: ArrayLike, V: ArrayLike, seeds: Sequence[int], workers: int, chunk: int
                   ) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """The checked arguments of a seeded LIM grid (:func:`lim_grid`, :func:`seed_grid`).

    Returns
    -------
    k_nl, V : arrays of shape ``(n_k,)``, ``(n_V,)``
        The grids as float arrays.
    seeds : list of int
        The base seeds.

    Raises
    ------
    ValueError
        If ``workers`` or ``chunk`` is not a positive integer, ``seeds`` is empty or has a negative
        seed, or the grids are not non-empty and one-dimensional.
    """
    for name, value in (("workers", workers), ("chunk", chunk)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be a positive integer, got {value!r}")
    seeds = list(seeds)
    if not seeds or any(isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0 for s in seeds):
        raise ValueError(f"seeds must be a non-empty sequence of non-negative integers, got {seeds!r}")
    seeds = [int(s) for s in seeds]
    k_nl, V = np.asarray(k_nl, dtype=float), np.asarray(V, dtype=float)
    if k_nl.ndim != 1 or V.ndim != 1 or not k_nl.size or not V.size:
        raise ValueError("k_nl and V must be non-empty one-dimensional grids")
    return k_nl, V, seeds


def seed_grid(task: Callable[[tuple], list[tuple[float, ...]]], context: tuple, estimator: DynIn | RayBisection,
              k_nl: np.ndarray, V: np.ndarray, seeds: Sequence[int], stable: np.ndarray, n_fields: int,
              known: tuple[np.ndarray, np.ndarray] | None = None, workers: int = 2, chunk: int = 4,
              desc: str = "LIM grid", progress: bool = True) -> dict[str, np.ndarray]:
    """Estimate every stable cell of a ``(k_nl, V)`` grid once per base seed, and reduce over the seeds.

    The (cell, seed) pairs ``(i, j, s)`` with ``stable[i, j]`` (seed-major, then row-major over the
    cells; those marked in ``known`` skipped) are split into chunks of ``chunk``; chunk ``c`` is
    estimated by ``task((*context, cells, estimator, threads))``, with ``cells`` the list of
    ``(k_nl[i], V[j], grid_seed(seeds[s], i, j, len(V)))``, ``threads`` 1 with several workers (one
    Numba thread per process) and 0 in this process, returning one tuple of ``n_fields`` numbers per
    cell: radius, lower bound, limited_by_box (0 or 1), undecided runs, then any others. The chunks
    run on ``workers`` local processes through :func:`shimmylib.runtime.fanout.fan_out`
    (``task`` must then be importable), or here with ``workers=1``. Arguments are those of
    :func:`grid_arguments` (already checked).

    Parameters
    ----------
    stable : bool array of shape ``(n_k, n_V)``
        The cells to estimate (the others stay NaN).
    known : (mask, values) or None
        ``mask`` (bool, shape ``(n_k, n_V, n_seeds)``): pairs already computed, whose ``values``
        (shape ``(n_fields, n_k, n_V, n_seeds)``) are copied and not estimated again.

    Returns
    -------
    dict of arrays of shape ``(n_k, n_V)`` unless stated
        ``per_seed`` (shape ``(n_fields, n_k, n_V, n_seeds)``: each seed's values, NaN where not
        stable); ``radius`` (the smallest estimate over the seeds: each is an upper bound of the LIM,
        so their minimum is one too); ``lower_bound`` (the largest over the seeds);
        ``limited_by_box`` (bool: the smallest estimate's flag, False where not stable);
        ``n_undecided`` (summed over the seeds).
    """
    n_k, n_V, n_s = len(k_nl), len(V), len(seeds)
    out = np.full((n_fields, n_k, n_V, n_s), np.nan)
    done = np.zeros((n_k, n_V, n_s), bool)
    if known is not None:
        done = known[0] & stable[..., None]
        out[:, done] = known[1][:, done]
    todo = [(i, j, s) for s in range(n_s) for i, j in zip(*np.nonzero(stable)) if not done[i, j, s]]
    chunks = [todo[a:a + chunk] for a in range(0, len(todo), chunk)]
    threads = 1 if workers > 1 else 0
    tasks = [(*context, [(k_nl[i], V[j], grid_seed(seeds[s], i, j, n_V)) for i, j, s in c], estimator, threads)
             for c in chunks]
    results = fan_out(task, [(t,) for t in tasks], jobs=workers, desc=desc, progress=progress)
    for c, values in zip(chunks, results):
        for (i, j, s), vals in zip(c, values):
            out[:, i, j, s] = vals
    best = np.argmin(np.where(np.isnan(out[0]), np.inf, out[0]), axis=2)[..., None]
    return {"per_seed": out, "radius": np.min(out[0], axis=2), "lower_bound": np.max(out[1], axis=2),
            "limited_by_box": (np.take_along_axis(out[2], best, axis=2)[..., 0] == 1) & stable,
            "n_undecided": np.sum(out[3], axis=2)}


def _grid_task(task: tuple) -> list[tuple[float, ...]]:
    """Estimate a chunk of grid cells in one batch; ``threads`` > 0 sets Numba's thread count first."""
    p, cells, estimator, threads = task
    if threads:
        numba.set_num_threads(threads)
    problems = [shimmy_problem(p.replace(k_nl=k), V) for k, V, _ in cells]
    res = estimator.estimate(problems, [s for _, _, s in cells])
    return [(r.radius, r.lower_bound, r.limited_by_box, r.n_undecided, r.n_slow) for r in res]


def lim_grid(p: Params, k_nl: ArrayLike, V: ArrayLike, estimator: DynIn | RayBisection | None = None,
             seeds: Sequence[int] = (0,), workers: int = 2, chunk: int = 4,
             progress: bool = True) -> dict[str, np.ndarray]:
    """LIM of the trivial equilibrium over a (k_nl, V) grid, every cell from several seeds, cached on disk.

    Each stable cell ``(i, j)`` is estimated once per base seed ``s`` in ``seeds``, with the seed
    :func:`grid_seed` ``(s, i, j, len(V))`` (so the result does not depend on the chunking or the
    workers); the cell's LIM is the smallest of these estimates (each is an upper bound of the LIM,
    so their minimum is one too). Cells where the equilibrium is linearly unstable get NaN.
    The (cell, seed) pairs are split into chunks of ``chunk``, each estimated in one batch; chunks run
    on ``workers`` local processes (one Numba thread each) through :func:`seed_grid`, or in this
    process with ``workers=1``.

    For an estimator with ``slow_as_converging=True`` the grid of the same estimator with
    ``slow_as_converging=False`` is computed first (or read from the cache): a (cell, seed) whose
    series there had no slow run (``per_seed`` row 4 is zero) is copied from it, since the two rules
    then decide every run alike and the series are identical; only the others are computed.

    Returns
    -------
    dict of arrays, each of shape ``(len(k_nl), len(V))`` unless stated
        ``k_nl``, ``V`` (the axes); ``radius`` (the smallest estimate); ``radius_seeds`` (shape
        ``(len(k_nl), len(V), len(seeds))``, each seed's estimate); ``spread`` (largest over smallest
        estimate minus 1); ``lower_bound`` (largest certified bound); ``limited_by_box`` (bool, of the
        smallest estimate); ``n_undecided``, ``n_slow`` (undecided runs and those still decaying,
        summed over the seeds); ``stable`` (bool); ``per_seed`` (shape ``(5, len(k_nl), len(V),
        len(seeds))``: each seed's radius, lower bound, limited_by_box, undecided and slow runs).

    Raises
    ------
    ValueError
        As :func:`grid_arguments`, or if ``p`` has no absorber.
    """
    check_params(p)
    estimator = estimator or DynIn()
    k_nl, V, seeds = grid_arguments(k_nl, V, seeds, workers, chunk)
    if p.n_states != 5:
        raise ValueError("lim_grid needs a parameter set with an absorber")
    description = dict(p=p.replace(k_nl=0.0), k_nl=k_nl, V=V, estimator=estimator, seeds=seeds)

    def compute() -> dict[str, np.ndarray]:
        stable = np.asarray(is_stable(p, V[None, :], grid={"k_nl": k_nl[:, None]}))
        stable = np.broadcast_to(stable, (len(k_nl), len(V)))
        known = None
        if getattr(estimator, "slow_as_converging", False):
            plain = lim_grid(p, k_nl, V, estimator.replace(slow_as_converging=False), seeds, workers,
                             chunk, progress)["per_seed"]
            known = (plain[4] == 0, plain)
        g = seed_grid(_grid_task, (p,), estimator, k_nl, V, seeds, stable, 5, known, workers, chunk,
                      f"LIM grid ({type(estimator).__name__})", progress)
        out = g["per_seed"]
        return {"k_nl": k_nl, "V": V, "radius": g["radius"], "radius_seeds": out[0],
                "spread": np.max(out[0], axis=2) / g["radius"] - 1.0, "lower_bound": g["lower_bound"],
                "limited_by_box": g["limited_by_box"], "n_undecided": g["n_undecided"],
                "n_slow": np.sum(out[4], axis=2), "stable": stable, "per_seed": out}

    return cached_arrays("lim_grid", description, compute)


# --------------------------------------------------------------------------- static equilibria
def static_equilibria(p: Params, V: float, weights: ArrayLike = SHIMMY_WEIGHTS) -> tuple[np.ndarray, np.ndarray]:
    """Non-trivial equilibria of the full model created by a softening absorber, and their distance.

    With ``k_nl < 0`` the absorber torque ``k_a d + k_nl d^3`` vanishes again at
    ``d = psi - phi = +-sqrt(-k_a / k_nl)``. Starting from ``psi = alpha' = 0``, ``phi = -+d`` the
    full five-state equilibrium equations ``f(x) = 0`` are solved with :func:`scipy.optimize.root`
    and the exact Jacobian.

    Returns
    -------
    x : array (m, 5)
        The equilibria found (m = 0 for ``k_nl >= 0``, else 2).
    distance : array (m,)
        Their weighted distance from the trivial equilibrium.
    """
    check_params(p)
    if p.n_states != 5:
        raise ValueError("static_equilibria needs a parameter set with an absorber")
    V = check_velocity(V)
    ab = p.absorber
    if ab.k_nl >= 0:
        return np.empty((0, 5)), np.empty(0)
    d = math.sqrt(-ab.k_a / ab.k_nl)
    xs = []
    for sign in (1.0, -1.0):
        sol = optimize.root(lambda x: model.vector_field(x, V, p), np.array([0, 0, 0, -sign * d, 0.0]),
                            jac=lambda x: model.jacobian(x, V, p), method="hybr", tol=1e-12)
        if not sol.success:
            raise RuntimeError(f"no static equilibrium found near phi = {-sign * d:.4g}: {sol.message}")
        xs.append(sol.x)
    x = np.array(xs)
    return x, np.sqrt(np.sum(np.asarray(weights) * x**2, axis=1))
