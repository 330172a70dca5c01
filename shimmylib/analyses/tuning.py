"""Linear tuning of the NLTVA by stability (Section 4.1): objective maps, a jump-aware optimiser, profiles.

For a fixed wheel, the set of towing velocities at which the trivial equilibrium is unstable,

    U(k_a, c_a) = {V > 0 : J0(V; k_a, c_a) has an eigenvalue with positive real part},

is a finite union of intervals whose ends are the positive roots of ``a_0(V)`` and of the Hurwitz
determinant ``Delta_{n-1}(V)`` (see :mod:`shimmylib.analyses.stability`). The tuning objectives are

* ``v_max = sup U`` (minimised), ``v_min = inf U`` (maximised),
* ``width = v_max - v_min`` (minimised) and ``measure = |U|``, the total length (minimised).

An empty U (stable for every V > 0) is the best outcome for each of them; we use the conventions
``sup {} = 0``, ``inf {} = inf`` and ``width = measure = 0`` for it, so it is ranked best without a
special case, and flag it separately (``stable_everywhere``). An unbounded U gives ``v_max = inf``.

The objectives are piecewise smooth: each is a smooth function of the interval ends while the number
of unstable intervals stays the same, and jumps where a thin interval appears or vanishes (a double
root of ``Delta_{n-1}``). :func:`optimise_absorber` therefore polishes the best grid cell with
Nelder-Mead, recognises when the result sits on such a boundary, and then locates the best boundary
point by bisection along rays (to floating-point resolution) with a zoom over the ray direction,
crossing the boundary when the far side is better.

Maps use the paper's frequency ratio ``gamma`` (absorber over wheel natural frequency,
``gamma**2 = (k_a / I_a) / (k_psi / I_t)``) and damping ratio ``zeta_a`` (``2 zeta_a (I_a k_a)**0.5 = c_a``)
as extra coordinates (formulas in :mod:`shimmylib.models.parameters`). The optimiser's default search
box is given in these terms (:data:`SEARCH_BOX`), so that it follows the absorber's inertia.
"""

from __future__ import annotations

import enum
import functools
import math
import warnings
from dataclasses import dataclass
from typing import Mapping

import numpy as np
import xarray as xr
from numpy.typing import ArrayLike
from scipy.ndimage import distance_transform_edt
from scipy.optimize import minimize

from . import stability
from .stability import UnstableSet, unstable_speeds
from ..engines.checks import choose
from ..engines.presets import Checked, integer, setting
from ..engines import checks
from ..models.parameters import (Absorber, Params, check_params, check_speed_grid, damping_for_ratio, damping_ratio,
                                 frequency_ratio, stiffness_for_ratio)
from ..models.wheel_model import WheelModel, check_model_argument
from ..models.wheels import paper_model

__all__ = ["OBJECTIVES", "TuningPreset", "PRESETS", "preset", "ZOOM_SPAN", "MAP_ATOL", "SEARCH_BOX",
           "OptimumKind", "TuningOptimum", "with_absorber", "search_box", "objective_values", "objective_maps", "zoom_maps",
           "optimise_absorber", "objective_profile", "scaled_objective", "interval_count_changes_at",
           "NearInstability", "near_instability", "stability_chart", "tuned_absorber"]

#: Tuning objectives and their sense: +1 is minimised, -1 is maximised (the measures of
#: :class:`~shimmylib.analyses.stability.UnstableSet`).
OBJECTIVES: dict[str, int] = {"v_max": 1, "v_min": -1, "width": 1, "measure": 1}

@dataclass(frozen=True)
class TuningPreset(Checked):
    """Resolution of the tuning chapter for one notebook quality (every size at least 2).

    Attributes
    ----------
    n_k, n_c : int
        Cells of the (k_a, c_a) objective maps per side.
    n_zoom : int
        Cells per side of the zoomed maps around each optimum (:func:`zoom_maps`).
    n_V : int
        Towing velocities at which the stability charts are sampled.
    n_chart : int
        Values of the second parameter of the stability charts (their boundaries are exact roots).
    """

    n_k: int = setting(integer(2))
    n_c: int = setting(integer(2))
    n_zoom: int = setting(integer(2))
    n_V: int = setting(integer(2))
    n_chart: int = setting(integer(2))


#: Resolutions for the notebook's ``quality`` parameter.
PRESETS: dict[str, TuningPreset] = {
    "test": TuningPreset(n_k=60, n_c=60, n_zoom=41, n_V=300, n_chart=480),
    "book": TuningPreset(n_k=300, n_c=300, n_zoom=161, n_V=800, n_chart=1920),
    "paper": TuningPreset(n_k=800, n_c=800, n_zoom=401, n_V=2000, n_chart=4800),
}

#: Relative half-widths in k_a and c_a of the zoomed maps around an optimum (:func:`zoom_maps`).
ZOOM_SPAN: tuple[float, float] = (0.015, 0.03)
#: Absolute slack of :meth:`TuningOptimum.is_best_of` (rounding of the objective on a map).
MAP_ATOL = 1e-9


def preset(quality: str) -> TuningPreset:
    """The :class:`TuningPreset` of notebook ``quality`` (``"test"``, ``"book"`` or ``"paper"``).

    >>> preset("book").n_chart
    1920
    """
    return choose(PRESETS, quality)


#: Default search box of :func:`optimise_absorber` in the absorber's own terms: frequency ratio
#: ``gamma`` and damping ratio ``zeta_a``. It holds the optima for inertia ratios I_a / I_z of 1-20 %.
SEARCH_BOX: dict[str, tuple[float, float]] = {"gamma": (0.7, 2.0), "zeta_a": (0.005, 0.3)}

_MAX_MOVES = 12  # boundary crossings of the optimiser before giving up
_RING = np.linspace(0.0, 2.0 * math.pi, 8, endpoint=False)  # probe directions around a candidate


def _check_objective(name: str) -> str:
    if not isinstance(name, str) or name not in OBJECTIVES:
        raise ValueError(f"unknown objective {name!r}; choose one of {sorted(OBJECTIVES)}")
    return name


def _inertia(p: Params, I_a: float | None) -> float:
    """``I_a`` (finite and positive), else the inertia of ``p``'s absorber, else 0.025 (= I_z / 20 of Table 1)."""
    if I_a is not None:
        return checks.positive("I_a", I_a)
    return 0.025 if p.absorber is None else p.absorber.I_a


def with_absorber(p: Params, k_a: float, c_a: float, I_a: float | None = None) -> Params:
    """``p`` with a linear absorber ``(k_a, c_a, I_a)``; ``I_a`` defaults to p's absorber or 0.025."""
    check_params(p)
    if p.absorber is None:
        return p.replace(absorber=Absorber(k_a=k_a, c_a=c_a, I_a=_inertia(p, I_a)))
    return p.replace(k_a=k_a, c_a=c_a, I_a=_inertia(p, I_a))


def tuned_absorber(p: Params, gamma: float, zeta: float) -> Params:
    """``p`` with the absorber of frequency ratio ``gamma`` and damping ratio ``zeta`` (its ``I_a`` and ``k_nl`` kept)."""
    check_params(p, absorber=True)
    gamma, zeta = checks.positive("gamma", gamma), checks.real("zeta", zeta)
    if zeta < 0:
        raise ValueError(f"zeta must be non-negative, got {zeta!r}")
    ab = p.absorber
    k_a = float(stiffness_for_ratio(gamma, ab.I_a, p.I_t, p.k_psi))
    return p.replace(k_a=k_a, c_a=float(damping_for_ratio(zeta, k_a, ab.I_a)))


def search_box(p: Params, I_a: float | None = None, gamma: tuple[float, float] = SEARCH_BOX["gamma"],
               zeta_a: tuple[float, float] = SEARCH_BOX["zeta_a"]
               ) -> tuple[tuple[float, float], tuple[float, float]]:
    """The ``(k_a, c_a)`` ranges that cover ``gamma x zeta_a`` for an absorber of inertia ``I_a``.

    ``I_a`` defaults to ``p``'s absorber or 0.025. The k_a range is exactly the gamma range; the c_a
    range runs from the smallest ``zeta_a`` at the smallest k_a to the largest at the largest k_a.
    """
    check_params(p)
    if not (0 < gamma[0] < gamma[1] and 0 < zeta_a[0] < zeta_a[1]):
        raise ValueError(f"gamma and zeta_a ranges must be positive and increasing, got {gamma} and {zeta_a}")
    I_a = _inertia(p, I_a)
    k_a = tuple(float(k) for k in stiffness_for_ratio(np.asarray(gamma), I_a, p.I_t, p.k_psi))
    c_a = tuple(float(c) for c in damping_for_ratio(np.asarray(zeta_a), np.asarray(k_a), I_a))
    return k_a, c_a


# --------------------------------------------------------------------------- vectorised objectives
def _reduce(lo: np.ndarray, hi: np.ndarray, unstable: np.ndarray) -> dict[str, np.ndarray]:
    """Objectives of partitions ``(lo, hi, unstable)`` (..., K), with the empty-set conventions."""
    anywhere = unstable.any(axis=-1)
    v_min = np.min(np.where(unstable, lo, np.inf), axis=-1)
    v_max = np.where(anywhere, np.max(np.where(unstable, hi, -np.inf), axis=-1), 0.0)
    starts = unstable & ~np.concatenate([np.zeros_like(unstable[..., :1]), unstable[..., :-1]], axis=-1)
    with np.errstate(invalid="ignore"):  # inf - inf cannot occur: lo is finite wherever unstable
        measure = np.sum(np.where(unstable, hi - lo, 0.0), axis=-1)
    return {"v_max": v_max, "v_min": v_min, "width": np.where(anywhere, v_max - v_min, 0.0),
            "measure": measure, "n_intervals": starts.sum(axis=-1), "stable_everywhere": ~anywhere}


def objective_values(p: Params, grid: Mapping[str, ArrayLike] | None = None) -> dict[str, np.ndarray]:
    """Every tuning objective of ``p`` on a broadcast parameter ``grid``, from the exact boundaries.

    Returns a dict with ``v_max``, ``v_min``, ``width``, ``measure`` (float arrays),
    ``n_intervals`` (number of disjoint unstable intervals) and ``stable_everywhere`` (bool), each
    of the broadcast grid shape. No scanning in V is involved.
    """
    return _reduce(*stability.unstable_segments(p, grid))


def objective_maps(p: Params, k_a: ArrayLike, c_a: ArrayLike, I_a: float | None = None) -> xr.Dataset:
    """Maps of every objective over the (k_a, c_a) grid, one vectorised call.

    Parameters
    ----------
    p : Params
        The wheel (an absorber in ``p`` only supplies ``I_a`` unless ``I_a`` is given).
    k_a, c_a : array_like, 1-D
        Absorber stiffness and damping values (non-dimensional), strictly positive.
    I_a : float, optional
        Absorber inertia (default: ``p``'s, or 0.025 = I_z / 20).

    Returns
    -------
    xarray.Dataset
        Variables as in :func:`objective_values` on dims ``("k_a", "c_a")``, with coordinates
        ``gamma`` (along k_a) and ``zeta_a`` (2-D) and attribute ``I_a``.
    """
    check_params(p)
    k_a, c_a = (np.asarray(v, dtype=float) for v in (k_a, c_a))
    if k_a.ndim != 1 or c_a.ndim != 1 or np.any(k_a <= 0) or np.any(c_a <= 0):
        raise ValueError("k_a and c_a must be 1-D arrays of positive values")
    base = with_absorber(p, float(k_a[0]), float(c_a[0]), I_a)
    values = objective_values(base, {"k_a": k_a[:, None], "c_a": c_a[None, :]})
    I_a = base.absorber.I_a
    coords = {"k_a": k_a, "c_a": c_a, "gamma": ("k_a", frequency_ratio(k_a, I_a, base.I_t, base.k_psi)),
              "zeta_a": (("k_a", "c_a"), damping_ratio(c_a[None, :], k_a[:, None], I_a))}
    ds = xr.Dataset({name: (("k_a", "c_a"), v) for name, v in values.items()}, coords=coords)
    return ds.assign_attrs(I_a=I_a, e=base.e)


# --------------------------------------------------------------------------- the optimiser
@dataclass(frozen=True)
class _Resolution:
    """Resolution of the optimiser's refinement for one evaluator.

    ``lines`` bisected lines per stage of the walk along a region boundary (:func:`_boundary_walk`),
    the ``smallest`` spread of them (cells) before the final bisection to ``bisection`` cells (Nelder-
    Mead's tolerance in cells is 100 times that, ``fatol`` its relative tolerance in the objective),
    ``probes`` around a point that estimate the boundary's normal (:func:`_outward_normal`), and
    ``rtol``, the relative rounding of the objective below which a neighbour is no better.
    """

    lines: int
    smallest: float
    bisection: float
    fatol: float
    probes: int
    rtol: float


#: Where the objectives are vectorised over the tunings (a stage of the walk costs one call), and where
#: each tuning is one call of ``unstable_speeds`` (the abscissa method's ends are accurate to 1e-10 relative).
_VECTORISED = _Resolution(lines=33, smallest=1e-7, bisection=1e-13, fatol=1e-15, probes=64, rtol=1e-13)
_POINTWISE = _Resolution(lines=9, smallest=1e-4, bisection=1e-10, fatol=1e-10, probes=16, rtol=1e-9)


class _Objectives:
    """Every objective of :func:`objective_values` at tunings ``(k_a, c_a)`` of one wheel model: the
    optimiser's one evaluator.

    For the paper wheel (:func:`~shimmylib.analyses.stability.is_paper_wheel`) the exact Hurwitz
    boundaries vectorised over the tunings (:func:`objective_values`); for any other model its
    :func:`~shimmylib.analyses.stability.unstable_speeds` (the exact Hurwitz route where its Jacobian
    is affine in V, the abscissa method on ``V_grid`` otherwise), one tuning at a time (each
    remembered: the walk along a boundary comes back to its points), with a coarser :class:`_Resolution`.
    """

    def __init__(self, model: WheelModel, base: Params, V_grid: np.ndarray | None):
        self.model, self.base, self.V_grid = model, base, V_grid
        self.vectorised = stability.is_paper_wheel(model)
        self.resolution = _VECTORISED if self.vectorised else _POINTWISE
        self._sets: dict[tuple[float, float], UnstableSet] = {}

    def __call__(self, k_a: ArrayLike, c_a: ArrayLike) -> dict[str, np.ndarray]:
        """The objectives at the broadcast tunings ``k_a``, ``c_a``, each of their shape."""
        if self.vectorised:
            return objective_values(self.base, {"k_a": k_a, "c_a": c_a})
        k_a, c_a = np.broadcast_arrays(np.asarray(k_a, dtype=float), np.asarray(c_a, dtype=float))
        sets = [self.unstable(k, c) for k, c in zip(k_a.ravel().tolist(), c_a.ravel().tolist())]
        out = {name: np.array([U.objective(name) for U in sets]) for name in OBJECTIVES}
        out |= {"n_intervals": np.array([len(U.intervals) for U in sets]),
                "stable_everywhere": np.array([U.empty for U in sets])}
        return {name: v.reshape(k_a.shape) for name, v in out.items()}

    def unstable(self, k_a: float, c_a: float) -> UnstableSet:
        """The unstable set at the tuning ``(k_a, c_a)``."""
        key = (float(k_a), float(c_a))
        if key not in self._sets:
            self._sets[key] = unstable_speeds(self.model, self.base.replace(k_a=key[0], c_a=key[1]), self.V_grid)
        return self._sets[key]


class OptimumKind(enum.Enum):
    """What kind of optimum :func:`optimise_absorber` found, its value the name a sweep stores.

    ``INTERIOR``: a smooth optimum; ``JUMP``: at a discontinuity of the objective (the optimum is a
    limit that the other side does not share); ``KINK``: continuous but not smooth there;
    ``STABLE_EVERYWHERE``: U is empty at the best grid tuning (the best possible outcome); ``EDGE``:
    a smooth optimum at the end of the searched range; ``UNBOUNDED``: unstable for all large V on the
    whole grid.
    """

    INTERIOR = "interior"
    JUMP = "jump"
    KINK = "kink"
    STABLE_EVERYWHERE = "stable_everywhere"
    EDGE = "edge"
    UNBOUNDED = "unbounded"

    @property
    def label(self) -> str:
        """The kind in words, as tables print it (``"stable everywhere"``)."""
        return self.value.replace("_", " ")


@dataclass(frozen=True)
class TuningOptimum:
    """Result of :func:`optimise_absorber`.

    Attributes
    ----------
    objective : str
        ``"v_max"``, ``"v_min"``, ``"width"`` or ``"measure"``.
    k_a, c_a, I_a, gamma, zeta_a : float
        The optimal tuning. At a jump it lies a hair (about 1e-13 relative) inside the good side.
    value : float
        The objective there; at a jump this equals the limit (infimum or supremum) of the objective.
    unstable : UnstableSet
        The unstable set at the tuning.
    kind : OptimumKind
        Interior, jump, kink, stable everywhere, on the edge of the searched range, or unbounded.
    on_edge : bool
        True when the tuning lies on the boundary of the search box (whatever ``kind``): the true
        optimum may lie outside it, so widen the box.
    box : ((float, float), (float, float))
        The searched ``(k_a, c_a)`` ranges.
    jump_to : float
        The objective just across the boundary (NaN unless ``kind`` is ``JUMP`` or ``KINK``).
    sharpness : dict of str to float
        Change of the objective for relative steps ``+step`` / ``-step`` in k_a and in c_a, keys
        ``"k_a+"``, ``"k_a-"``, ``"c_a+"``, ``"c_a-"``; positive means worse.
    step : float
        The relative step used for ``sharpness``.
    tolerance : float
        Estimated absolute accuracy of ``value`` (spread of the last refinement stage).
    grid_k_a, grid_c_a, grid_value : float
        The best cell of the brute-force map and its value.
    reason : str
        How the optimum was characterised, in words.
    """

    objective: str
    k_a: float
    c_a: float
    I_a: float
    gamma: float
    zeta_a: float
    value: float
    unstable: UnstableSet
    kind: OptimumKind
    on_edge: bool
    box: tuple[tuple[float, float], tuple[float, float]]
    jump_to: float
    sharpness: dict
    step: float
    tolerance: float
    grid_k_a: float
    grid_c_a: float
    grid_value: float
    reason: str

    def params(self, p: Params) -> Params:
        """``p`` with this tuning's absorber."""
        check_params(p)
        return with_absorber(p, self.k_a, self.c_a, self.I_a)

    def is_best_of(self, values: ArrayLike, atol: float = MAP_ATOL) -> bool:
        """Whether no entry of ``values`` (the objective on a map or a line, NaN ignored) beats ``value``
        by more than ``atol``, in the sense of :data:`OBJECTIVES`."""
        sense = OBJECTIVES[self.objective]
        signed = sense * np.asarray(values, dtype=float)
        return bool(sense * self.value <= np.nanmin(signed) + atol)

    def distance(self, other: "TuningOptimum") -> float:
        """The larger relative difference of ``k_a`` and of ``c_a`` between ``other`` and this tuning."""
        return max(abs(other.k_a / self.k_a - 1), abs(other.c_a / self.c_a - 1))


class _Space:
    """The objective in cell coordinates ``u = (log(k_a / k0) / h_k, log(c_a / c0) / h_c)``.

    One unit is one cell of the brute-force grid. A *region* is a connected set of tunings with the
    same number of disjoint unstable intervals; inside a region the ends of U are simple roots that move
    smoothly, so the objective is smooth there and can only jump or kink on a region's boundary.
    """

    def __init__(self, values: _Objectives, objective: str, k0: float, c0: float, h: tuple[float, float]):
        self.values, self.objective, self.sense = values, objective, OBJECTIVES[objective]
        self.k0, self.c0, self.h = k0, c0, np.asarray(h)

    def box(self, k_a: tuple[float, float], c_a: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
        """The search ranges as ``(lower, upper)`` corners in cell coordinates."""
        return (np.log([k_a[0] / self.k0, c_a[0] / self.c0]) / self.h,
                np.log([k_a[1] / self.k0, c_a[1] / self.c0]) / self.h)

    def tuning(self, u: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        u = np.asarray(u, dtype=float)
        return self.k0 * np.exp(u[..., 0] * self.h[0]), self.c0 * np.exp(u[..., 1] * self.h[1])

    def evaluate(self, u: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """Signed objective (smaller is better) and number of unstable intervals at points ``u`` (..., 2)."""
        values = self.values(*self.tuning(u))
        return self.sense * values[self.objective], values["n_intervals"]

    def signed(self, u: ArrayLike) -> float:
        return float(self.evaluate(u)[0])


def optimise_absorber(p: Params, objective: str = "v_max", I_a: float | None = None,
                      k_a: tuple[float, float] | None = None, c_a: tuple[float, float] | None = None,
                      n_k: int = 200, n_c: int = 200, step: float = 1e-3, *,
                      gamma: tuple[float, float] = SEARCH_BOX["gamma"],
                      zeta_a: tuple[float, float] = SEARCH_BOX["zeta_a"], model: WheelModel | None = None,
                      V_grid: ArrayLike | None = None) -> TuningOptimum:
    """Optimal linear absorber ``(k_a, c_a)`` of a wheel model for one objective, refined beyond the grid resolution.

    The objective of a tuning is a measure of its unstable speeds: for the paper wheel (the default
    ``model``) from the exact Hurwitz boundaries, vectorised over the tunings
    (:func:`objective_values`); for any other model from its
    :func:`~shimmylib.analyses.stability.unstable_speeds`, one tuning at a time.

    1. Brute force: the objective on a log-spaced ``n_k x n_c`` grid over the ranges ``k_a`` and
       ``c_a``; the best cell starts the refinement.
    2. Nelder-Mead on the exact objective. If a ring of probes 1e-7 cells around its result stays in
       the same region (same number of unstable intervals) and none is better, the optimum is smooth.
    3. Otherwise the optimum is on the boundary of a region, where the objective jumps or kinks. It
       is located by a walk: from an anchor, rays are bisected to their first exit from the region
       (to about 1e-13 cells), the best ray is found by a zoom over the angle, and the search radius
       shrinks around the best boundary point until it stops improving.
    4. If the other side of that boundary is better (e.g. an interval collapses and U becomes empty
       beyond it), the search moves across and starts again from step 2.

    At a jump the tuning returned lies just inside the good side, ``value`` is the limit of the
    objective there and ``jump_to`` the value just across.

    Parameters
    ----------
    p : Params
        The wheel; an absorber in it only supplies ``I_a`` unless given.
    objective : str
        ``"v_max"`` (minimised), ``"v_min"`` (maximised), ``"width"`` or ``"measure"`` (minimised).
    I_a : float, optional
        Absorber inertia (default: ``p``'s or 0.025 = I_z / 20).
    k_a, c_a : (float, float), optional
        Search ranges (positive), both or neither. Default: :func:`search_box` of ``gamma`` and
        ``zeta_a``, which follows the absorber's inertia.
    n_k, n_c : int
        Brute-force grid size (at least 3 each).
    step : float
        Relative step for the sharpness report.
    gamma, zeta_a : (float, float)
        The default box in the absorber's dimensionless terms (:data:`SEARCH_BOX`); ignored when
        ``k_a`` and ``c_a`` are given.
    model : WheelModel or None
        The wheel model (with the NLTVA; ``p`` supplies its parameters); None: the paper wheel
        (:func:`~shimmylib.models.wheels.paper_model`).
    V_grid : array of increasing positive speeds, or None
        The speed grid of the abscissa method, required for a model whose unstable speeds it finds
        (:func:`~shimmylib.analyses.stability.unstable_speeds`); the unstable sets of such a model
        start at its first speed.

    Returns
    -------
    TuningOptimum
        With a warning (and ``reason``) if the result is not a local optimum to the sharpness step;
        ``on_edge`` says whether it lies on the boundary of the box.
    """
    check_params(p)
    _check_objective(objective)
    check_model_argument(model, optional=True)
    model = paper_model() if model is None else model
    if V_grid is not None:
        V_grid = check_speed_grid(V_grid)
    if (k_a is None) != (c_a is None):
        raise ValueError("give both search ranges k_a and c_a, or neither (the gamma x zeta_a box)")
    if k_a is None:
        k_a, c_a = search_box(p, I_a, gamma, zeta_a)
    if not (0 < k_a[0] < k_a[1] and 0 < c_a[0] < c_a[1]) or min(n_k, n_c) < 3:
        raise ValueError("ranges must be positive and increasing, with at least 3 grid points each")
    K, C = np.geomspace(*k_a, n_k), np.geomspace(*c_a, n_c)
    base = with_absorber(p, K[0], C[0], I_a)
    values = _Objectives(model, base, V_grid)
    maps = values(K[:, None], C[None, :])
    sense = OBJECTIVES[objective]
    i, j = np.unravel_index(np.argmin(sense * maps[objective]), maps[objective].shape)
    grid = (float(K[i]), float(C[j]), float(maps[objective][i, j]))
    finish = functools.partial(_result, values, objective, step=step, grid=grid, box=(tuple(k_a), tuple(c_a)))
    if maps["stable_everywhere"][i, j]:  # report the stable cell farthest from any unstable one
        depth = distance_transform_edt(np.pad(maps["stable_everywhere"], 1, constant_values=True))[1:-1, 1:-1]
        i, j = np.unravel_index(np.argmax(np.where(maps["stable_everywhere"], depth, -1.0)), depth.shape)
        share = float(np.mean(maps["stable_everywhere"]))
        return finish(float(K[i]), float(C[j]), kind=OptimumKind.STABLE_EVERYWHERE, reason=(
            f"U is empty (stable for every V > 0), the best possible outcome; {share:.1%} of the searched "
            f"grid is stable everywhere and the tuning reported is the stable grid cell farthest from any "
            f"unstable one"))
    if math.isinf(grid[2]) and sense > 0:
        warnings.warn(f"{objective} is infinite on the whole grid: unstable for all large V", RuntimeWarning)
        return finish(grid[0], grid[1], kind=OptimumKind.UNBOUNDED, reason="unstable for all large V at every grid tuning")
    space = _Space(values, objective, grid[0], grid[1], (math.log(K[1] / K[0]), math.log(C[1] / C[0])))
    lower, upper = space.box(k_a, c_a)
    u, simplex, fine = np.zeros(2), 1.0, values.resolution
    for _ in range(_MAX_MOVES):
        with np.errstate(invalid="ignore"):  # -inf - (-inf) where v_min is infinite (U empty)
            res = minimize(space.signed, u, method="Nelder-Mead", bounds=list(zip(lower, upper)),
                           options={"xatol": 100 * fine.bisection, "fatol": fine.fatol * max(1.0, abs(grid[2])), "maxiter": 3000,
                                    "initial_simplex": u + simplex * np.array([[0.0, 0.0], [1.0, 0.0],
                                                                               [0.0, 1.0]])})
        u = np.clip(res.x, lower, upper)
        value, n = space.evaluate(u)
        ring = u + 1e-7 * np.stack([np.cos(_RING), np.sin(_RING)], axis=-1)
        ring_values, ring_n = space.evaluate(np.clip(ring, lower, upper))
        k, c = (float(x) for x in space.tuning(u))
        if n == 0:
            return finish(k, c, kind=OptimumKind.STABLE_EVERYWHERE, reason=(
                "U is empty (stable for every V > 0), the best possible outcome, found by the refinement "
                "in a stable region that the grid missed"))
        if np.all(ring_n == n) and np.all(ring_values >= value - fine.rtol * abs(value)):
            on_edge = bool(np.any(np.isclose(u, lower, atol=1e-9) | np.isclose(u, upper, atol=1e-9)))
            return finish(k, c, kind=OptimumKind.EDGE if on_edge else OptimumKind.INTERIOR,
                          tolerance=float(np.ptp(res.final_simplex[1])),
                          reason="at the end of the searched range" if on_edge else
                          "smooth local optimum (Nelder-Mead converged, no better point within 1e-7 cells)")
        u_in, u_out, tol = _boundary_walk(space, int(n), u, lower, upper)
        if np.array_equal(u_in, u_out):
            k, c = (float(x) for x in space.tuning(u_in))
            return finish(k, c, kind=OptimumKind.EDGE, tolerance=tol, reason="at the end of the searched range")
        value = space.signed(u_in)
        beyond = u_out + np.outer([1e-9, 1e-6, 1e-3], (u_out - u_in) / np.linalg.norm(u_out - u_in))
        beyond_values = space.evaluate(np.clip(beyond, lower, upper))[0]
        if np.min(beyond_values) < value - max(tol, 10 * fine.rtol * abs(value)):  # the other side is better
            u, simplex = beyond[int(np.argmin(beyond_values))], 0.1
            continue
        break
    else:
        warnings.warn(f"the search for the {objective} optimum crossed {_MAX_MOVES} boundaries without "
                      "settling", RuntimeWarning)
    k, c = (float(x) for x in space.tuning(u_in))
    jump_to = sense * space.signed(u_out)
    kind = OptimumKind.JUMP if not math.isclose(jump_to, sense * value, rel_tol=1e-4) else OptimumKind.KINK
    return finish(k, c, kind=kind, jump_to=jump_to, tolerance=tol, reason=(
        f"on a boundary where the number of unstable intervals changes; the objective "
        f"{'jumps there, to' if kind is OptimumKind.JUMP else 'is continuous but not smooth there, with'} "
        f"{jump_to:.6g} just across, so the optimum is a limit approached from the good side"))


def _boundary_walk(space: _Space, n: int, anchor: np.ndarray, lower: np.ndarray, upper: np.ndarray,
                   span: float = 1.0) -> tuple[np.ndarray, np.ndarray, float]:
    """Best point of the boundary of region ``n`` near ``anchor`` (a point on it), by a walk along it.

    The boundary is parametrised locally as a graph over its tangent: lines parallel to the outward
    normal (their number, ``smallest`` and ``bisection`` from the evaluator's :class:`_Resolution`),
    spread over ``[-span, span]`` cells along the tangent, are each bisected to their crossing of the
    boundary. If the best crossing is at an end of the spread, the walk moves there and re-estimates
    the normal; otherwise the spread shrinks around it, down to ``smallest``, where the crossings are
    bisected to ``bisection`` cells. Points outside the searched range count as worst.
    Returns the inside and outside ends of the best crossing and the spread of the objective over its
    neighbours (the accuracy of the value).
    """
    n_lines, smallest = space.values.resolution.lines, space.values.resolution.smallest
    normal = _outward_normal(space, n, anchor)
    current = space.signed(anchor)
    for _ in range(_MAX_MOVES * 8):
        precise = span <= smallest
        offsets = np.linspace(-span, span, n_lines)
        points = anchor + offsets[:, None] * np.array([-normal[1], normal[0]])
        u_in, u_out, crosses = _crossings(space, n, points, normal, span, precise)
        in_box = np.all((u_in >= lower) & (u_in <= upper), axis=-1)
        values = np.where(crosses & in_box, space.evaluate(u_in)[0], np.inf)
        best = int(np.argmin(values))
        improves = values[best] <= current
        if improves and best in (0, n_lines - 1) and values[best] < current:
            anchor, current = u_in[best], values[best]  # still improving beyond the spread: walk on
            normal = _outward_normal(space, n, anchor)
            continue
        if precise and np.isfinite(values[best]):
            near = values[max(best - 1, 0): best + 2]
            return u_in[best], u_out[best], float(np.ptp(near[np.isfinite(near)]))
        if improves:
            anchor, current = u_in[best], values[best]
        span = 2.0 * span / (n_lines - 1)
        if span < 1e-3 * smallest:
            break
    warnings.warn("the walk along the boundary did not settle", RuntimeWarning)
    return u_in[best], u_out[best], math.inf


def _outward_normal(space: _Space, n: int, centre: np.ndarray, radius: float = 1e-3) -> np.ndarray:
    """Unit normal of the boundary of region ``n`` at ``centre``, from a ring of probes around it."""
    angles = np.linspace(0.0, 2.0 * math.pi, space.values.resolution.probes, endpoint=False)
    ring = np.stack([np.cos(angles), np.sin(angles)], axis=-1)
    outside = space.evaluate(centre + radius * ring)[1] != n
    if outside.all() or not outside.any():
        raise RuntimeError("the boundary walk lost the boundary (probe ring entirely on one side)")
    direction = np.sum(np.where(outside[:, None], ring, -ring), axis=0)
    return direction / np.linalg.norm(direction)


def _crossings(space: _Space, n: int, points: np.ndarray, normal: np.ndarray, reach: float,
               precise: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bisect the lines ``points + t normal``, ``|t| <= reach``, to their crossing of region ``n``'s boundary.

    Returns the inside and outside ends (to the evaluator's ``bisection`` cells if ``precise``, else
    1e-4 of ``reach``) and whether the line crosses at all (inside at ``-reach``, outside at ``+reach``).
    """
    t_in, t_out = np.full(len(points), -reach), np.full(len(points), reach)
    line = lambda t: points + t[:, None] * normal
    crosses = (space.evaluate(line(t_in))[1] == n) & (space.evaluate(line(t_out))[1] != n)
    tol = space.values.resolution.bisection if precise else 1e-4 * reach
    for _ in range(int(math.ceil(math.log2(2.0 * reach / tol)))):
        t_mid = 0.5 * (t_in + t_out)
        inside = space.evaluate(line(t_mid))[1] == n
        t_in, t_out = np.where(inside, t_mid, t_in), np.where(inside, t_out, t_mid)
    return line(t_in), line(t_out), crosses


def _result(values: _Objectives, objective: str, k: float, c: float, *, step: float,
            grid: tuple[float, float, float], box: tuple[tuple[float, float], tuple[float, float]],
            kind: OptimumKind, reason: str, jump_to: float = math.nan, tolerance: float = 0.0) -> TuningOptimum:
    p = values.base.replace(k_a=k, c_a=c)
    U = values.unstable(k, c)
    value = U.objective(objective)
    sense = OBJECTIVES[objective]
    k_s = np.array([k * (1 + step), k * (1 - step), k, k])
    c_s = np.array([c, c, c * (1 + step), c * (1 - step)])
    moved = values(k_s, c_s)[objective]
    with np.errstate(invalid="ignore"):  # inf - inf: an empty U stays empty
        change = np.where(moved == value, 0.0, sense * (moved - value))
    sharp = dict(zip(("k_a+", "k_a-", "c_a+", "c_a-"), (float(x) for x in change)))
    if kind is not OptimumKind.EDGE and min(sharp.values()) < -max(tolerance, 1e-9 * abs(value)):
        reason += f"; WARNING: a step of {step:g} improves the objective, so this is not a local optimum"
        warnings.warn(f"{objective}: the refined tuning is not a local optimum ({sharp})", RuntimeWarning)
    on_edge = bool(np.any(np.isclose(np.log([k, k, c, c]), np.log(np.ravel(box)), rtol=0.0, atol=1e-9)))
    if on_edge and kind is not OptimumKind.EDGE:
        reason += "; the tuning lies on the boundary of the search box, so a better one may lie outside it"
    return TuningOptimum(objective=objective, k_a=k, c_a=c, I_a=p.absorber.I_a, gamma=p.gamma,
                         zeta_a=p.zeta_a, value=value, unstable=U, kind=kind, on_edge=on_edge, box=box,
                         jump_to=jump_to,
                         sharpness=sharp, step=step, tolerance=tolerance, grid_k_a=grid[0],
                         grid_c_a=grid[1], grid_value=grid[2], reason=reason)


# --------------------------------------------------------------------------- profiles and charts
def _grid_along(p: Params, name: str, values: np.ndarray) -> dict[str, np.ndarray]:
    """Parameter grid for a line through ``p`` in ``name``; ``gamma`` and ``zeta_a`` map to k_a and c_a."""
    if name == "gamma":
        return {"k_a": stiffness_for_ratio(values, p.absorber.I_a, p.I_t, p.k_psi)}
    if name == "zeta_a":
        return {"c_a": damping_for_ratio(values, p.absorber.k_a, p.absorber.I_a)}
    return {name: values}


def _line_values(p: Params, name: str, values: ArrayLike) -> np.ndarray:
    if p.absorber is None and name in ("gamma", "zeta_a"):
        raise ValueError(f"{name} needs a parameter set with an absorber")
    values = np.asarray(values, dtype=float)
    if values.ndim != 1 or values.size == 0:
        raise ValueError(f"values of {name!r} must be a non-empty 1-D array")
    return values


def objective_profile(p: Params, name: str, values: ArrayLike) -> xr.Dataset:
    """Every objective along a line through the tuning of ``p`` in one parameter (Fig. 6 sensitivity).

    ``name`` is ``"gamma"`` (k_a changed at fixed I_a, I_t and k_psi), ``"zeta_a"`` (c_a changed at
    fixed k_a) or any parameter name (``"k_a"``, ``"c_a"``, ``"e"``, ...). Returns a Dataset on dim
    ``name`` with the variables of :func:`objective_values`.
    """
    check_params(p)
    values = _line_values(p, name, values)
    out = objective_values(p, _grid_along(p, name, values))
    return xr.Dataset({k: ((name,), v) for k, v in out.items()}, coords={name: values})


def zoom_maps(p: Params, optimum: TuningOptimum, n: int, span: tuple[float, float] = ZOOM_SPAN) -> xr.Dataset:
    """:func:`objective_maps` on ``n x n`` linear cells around ``optimum``: k_a and c_a within the relative
    half-widths ``span`` of the optimum's, at its inertia (the jumps show as sharp edges)."""
    check_params(p)
    if isinstance(n, bool) or not isinstance(n, int) or n < 2:
        raise ValueError(f"n must be an integer of at least 2, got {n!r}")
    if not all(0 < s < 1 for s in span):
        raise ValueError(f"span must be two relative half-widths in (0, 1), got {span!r}")
    k_a = optimum.k_a * np.linspace(1 - span[0], 1 + span[0], n)
    c_a = optimum.c_a * np.linspace(1 - span[1], 1 + span[1], n)
    return objective_maps(p, k_a, c_a, I_a=optimum.I_a)


def _current(p: Params, name: str) -> float:
    """The value of ``name`` in ``p``: a parameter, or the absorber's ratio ``gamma`` or ``zeta_a``."""
    if name in ("gamma", "zeta_a"):
        if p.absorber is None:
            raise ValueError(f"{name} needs a parameter set with an absorber")
        return float(getattr(p, name))
    if name not in p.values():
        raise ValueError(f"unknown parameter {name!r}")
    return float(p.values()[name])


def scaled_objective(p: Params, name: str, factor: float, objective: str = "v_max") -> float:
    """Objective ``objective`` of ``p`` with ``name`` (a parameter, ``"gamma"`` or ``"zeta_a"``, as in
    :func:`objective_profile`) multiplied by ``factor``: the mistuning of paper Fig. 6.

    >>> from shimmylib.models.paper import paper_params
    >>> round(scaled_objective(paper_params(), "c_a", 1.1), 3)
    5.811
    """
    check_params(p)
    profile = objective_profile(p, name, [factor * _current(p, name)])
    return float(profile[_check_objective(objective)][0])


def interval_count_changes_at(p: Params, name: str, values: ArrayLike) -> float:
    """The first of ``values`` of ``name`` (as in :func:`objective_profile`) at which the unstable set has
    a different number of intervals than at ``values[0]``; NaN if none has.

    The resolution is that of ``values``: the result lies within one step above the change.
    """
    check_params(p)
    values = _line_values(p, name, values)
    n = objective_profile(p, name, values)["n_intervals"].values
    changed = n != n[0]
    return float(values[np.argmax(changed)]) if changed.any() else math.nan


@dataclass(frozen=True)
class NearInstability:
    """How close to instability a wheel comes on a band of speeds, against its decay elsewhere.

    Attributes
    ----------
    growth : float
        The largest growth rate (real part of an eigenvalue) on the band (1/s); negative where stable.
    decay : float
        Minus the median, over the other speeds, of the largest growth rate at each (1/s).
    """

    growth: float
    decay: float

    def within(self, percent: float) -> bool:
        """Whether ``-growth`` is less than ``percent`` % of ``decay``: nearly unstable on the band."""
        return bool(-self.growth < percent / 100 * self.decay)


def near_instability(p: Params, band: tuple[float, float], rest: tuple[float, float],
                     n: int = 2001) -> NearInstability:
    """:class:`NearInstability` of ``p`` on the speeds ``band`` against ``rest`` (each (V_low, V_high),
    m/s), from the eigenvalues at ``n`` evenly spaced speeds in each."""
    check_params(p)
    if not (0 < band[0] < band[1] and 0 < rest[0] < rest[1]):
        raise ValueError(f"band and rest must be increasing positive speed ranges, got {band} and {rest}")
    growth = float(np.max(stability.eigenvalues(p, np.linspace(*band, n)).real))
    rest_growth = np.max(stability.eigenvalues(p, np.linspace(*rest, n)).real, axis=-1)
    return NearInstability(growth=growth, decay=-float(np.median(rest_growth)))


def stability_chart(p: Params, name: str, values: ArrayLike, V: ArrayLike) -> xr.Dataset:
    """Stability chart of the trivial equilibrium in the (V, ``name``) plane, from the exact boundaries.

    Parameters
    ----------
    p : Params
        Wheel, with or without absorber.
    name : str
        The second chart axis, as in :func:`objective_profile` (e.g. ``"e"``, ``"gamma"``, ``"c_a"``).
    values : array_like, 1-D
        Values of ``name``.
    V : array_like, 1-D
        Towing velocities at which the stable/unstable mask is sampled (positive).

    Returns
    -------
    xarray.Dataset
        ``stable`` (bool, dims ``(name, "V")``), the exact partition ``lo``, ``hi``, ``unstable``
        (dims ``(name, "piece")``) and ``boundary`` (dims ``(name, "root")``): the roots at which
        stability actually changes, NaN elsewhere. (``Delta_{n-1}`` also vanishes inside unstable
        regions, where two real eigenvalues are ``+-a``; those roots are not boundaries.)
    """
    check_params(p)
    values = _line_values(p, name, values)
    V = np.asarray(V, dtype=float)
    if V.ndim != 1 or np.any(V <= 0) or not np.all(np.isfinite(V)):
        raise ValueError("V must be a 1-D array of finite positive velocities")
    lo, hi, bad = stability.unstable_segments(p, _grid_along(p, name, values))
    inside = (lo[:, None, :] < V[None, :, None]) & (V[None, :, None] < hi[:, None, :])
    stable = ~np.any(inside & bad[:, None, :], axis=-1)
    boundary = np.where(bad[:, :-1] != bad[:, 1:], hi[:, :-1], np.nan)
    return xr.Dataset({"stable": ((name, "V"), stable), "lo": ((name, "piece"), lo),
                       "hi": ((name, "piece"), hi), "unstable": ((name, "piece"), bad),
                       "boundary": ((name, "root"), boundary)},
                      coords={name: values, "V": V})

