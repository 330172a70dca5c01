"""Quasiperiodic motion near the Neimark-Sacker points of any wheel model, and whether it is marginal.

The paper calls its quasiperiodic motion *marginal*: the tori it finds lie where the straight run is
already unsafe. This module tests that claim on any model (the paper's wheel, the string / brush
tyre, the rigid wheel of :mod:`shimmylib.models.wheels`) by continuation by simulation
(:func:`~shimmylib.analyses.simulate.system_sweep`, every run classified at the section ``psi = 0``):

* :func:`quasi_windows` and :func:`quasi_grid` place the sweep speeds around the located NS points;
* :func:`quasi_study` sweeps them up and down, grows a window whose edge is still on a torus, then
  refines the speed grid where a torus range ends beside the stable straight run and re-runs
  undecided runs with a longer record, until the verdict is decided or the quality's budget of
  rounds is spent;
* :func:`quasi_verdict` decides from the measured widths, with their resolution, whether the motion
  is marginal (:data:`QUASI_THRESHOLD`, fixed before any run).

Speeds are in the model's speed unit (non-dimensional ``V`` for the wheels), widths in the same unit.
The *unstable width* ``W`` is the measure (total length) of the straight run's unstable speeds within
the study's bounds, not the span from the lowest to the highest of them: the paper calls its tori
marginal because they lie where the straight run is already unstable, so they are compared with the
unstable speeds themselves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Mapping, Protocol, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..engines.checks import choose
from ..runtime.fanout import fan_out
from ..engines.dynamics import ClassifySettings, Kind
from ..engines.intervals import IntervalSet
from ..engines.system import System
from ..models.parameters import Params, check_params
from .simulate import PRESETS, SweepRun, restarts, system_sweep
from .verdict import Verdict

__all__ = ["QUASI_THRESHOLD", "QUASI_GRID", "PATIENCE", "ModelLike", "QuasiStudy", "quasi_windows", "quasi_grid",
           "edge_resolution", "quasi_study", "quasi_verdict"]

#: The bound of "quasiperiodic motion is marginal", fixed before any run: the speeds at which an
#: attracting torus coexists with a linearly stable straight run (speeds the linear analysis would
#: call safe) cover less than this fraction of the unstable speed range, at every softening.
QUASI_THRESHOLD: float = 0.10


#: Sweep grid of :func:`quasi_study` per quality: ``near`` evenly spaced velocities within
#: ``QUASI_THRESHOLD`` times the unstable width of each Neimark-Sacker point (a window; its spacing is
#: the grid step), ``between`` coarse probes in each gap between windows, at most ``rounds``
#: outward extensions of a window whose edge sample is still on a torus, and at most ``refine``
#: rounds of refinement (each halves the spacing where a torus range ends beside the stable run).
QUASI_GRID: dict[str, dict[str, int]] = {"test": {"near": 3, "between": 0, "rounds": 2, "refine": 2},
                                         "book": {"near": 5, "between": 2, "rounds": 3, "refine": 3},
                                         "paper": {"near": 11, "between": 8, "rounds": 5, "refine": 3}}

#: A run left undecided is run once more from the same state with this many times the preset's
#: record extensions (and wall-clock budget): a longer record decides most slow contractions.
PATIENCE: int = 3


class ModelLike(Protocol):
    """What :func:`quasi_study` needs of a model (a :class:`~shimmylib.models.wheel_model.WheelModel`)."""

    name: str
    system: System
    par: Callable[[Params, ArrayLike], list]


@dataclass(frozen=True)
class QuasiStudy:
    """Where the motion is quasiperiodic near a model's Neimark-Sacker points: :func:`quasi_study`'s result.

    Speeds and widths are in the model's speed unit. The grid speeds of all softenings are stacked
    (``r`` of them, sorted by speed within each softening, the softenings in :attr:`softenings`' order);
    the per-softening fields have one entry for each of the ``k`` softenings with NS points in the bounds.

    Attributes
    ----------
    k_nl, V : ndarray (r,)
        Each grid speed's softening and speed.
    lo, hi : ndarray (r,)
        The speeds its sample stands for (its cell; empty, ``lo == hi == V``, for a probe between windows).
    up, down : tuple of Kind or None (r,)
        What the upward and the downward sweep's run there settled on
        (:class:`~shimmylib.engines.dynamics.Kind`; None for a direction not run).
    amplitude : ndarray (r,)
        Largest max ``|psi|`` (rad) of a torus there, NaN if none.
    softenings : ndarray (k,)
        The softenings ``k_nl`` studied.
    torus_width, stable_width : ndarray (k,)
        Total width of the quasiperiodic cells, and its part where ``x = 0`` is linearly stable.
    undecided_width, undecided_stable_width : ndarray (k,)
        Width of the cells with no torus but an undecided run, and its part where ``x = 0`` is stable.
    divergent_width : ndarray (k,)
        Width of the cells where a run diverged.
    step : ndarray (k,)
        The windows' grid step.
    resolution : ndarray (k,)
        :func:`edge_resolution` of ``stable_width``: the larger of the tori's and the tori-or-undecided's.
    is_open : bool ndarray (k,)
        Whether a torus (or an undecided run) reaches a window's edge or a probe, so that it may reach
        beyond the windows (its widths are then lower bounds).
    rounds, refined, retried : int ndarray (k,)
        Outward rounds run, speeds added by the refinement, undecided runs run again.
    unstable_width : float
        ``W``, the measure of the straight run's unstable speeds within the study's bounds.
    threshold : float
        The bound of the verdict, a fraction of ``W`` (:data:`QUASI_THRESHOLD`).
    k_nl_grid : ndarray (g,)
        The softenings whose branches were searched for NS points, descending.
    ns_outside : int
        NS points outside the study's bounds (not studied).
    seconds : float
        Wall time (s) of its computation when it was computed
        (:func:`~shimmylib.analyses.tyre_study.quasi_studies`); NaN where not timed.
    """

    k_nl: np.ndarray
    V: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    up: tuple[Kind | None, ...]
    down: tuple[Kind | None, ...]
    amplitude: np.ndarray
    softenings: np.ndarray
    torus_width: np.ndarray
    stable_width: np.ndarray
    undecided_width: np.ndarray
    undecided_stable_width: np.ndarray
    divergent_width: np.ndarray
    step: np.ndarray
    resolution: np.ndarray
    is_open: np.ndarray
    rounds: np.ndarray
    refined: np.ndarray
    retried: np.ndarray
    unstable_width: float
    threshold: float
    k_nl_grid: np.ndarray
    ns_outside: int
    seconds: float = math.nan

    def __post_init__(self) -> None:
        for name in ("k_nl", "lo", "hi", "amplitude", "up", "down"):
            if len(getattr(self, name)) != len(self.V):
                raise ValueError(f"{name} must have one entry per grid speed ({len(self.V)}), "
                                 f"got {len(getattr(self, name))}")
        for name in ("torus_width", "stable_width", "undecided_width", "undecided_stable_width", "divergent_width",
                     "step", "resolution", "is_open", "rounds", "refined", "retried"):
            if len(getattr(self, name)) != len(self.softenings):
                raise ValueError(f"{name} must have one entry per softening ({len(self.softenings)}), "
                                 f"got {len(getattr(self, name))}")

    def of_kind(self, kind: Kind | str) -> np.ndarray:
        """Whether either sweep's run at each grid speed settled on ``kind`` (a
        :class:`~shimmylib.engines.dynamics.Kind` or its value), bool array ``(r,)``."""
        return np.array([u == kind or d == kind for u, d in zip(self.up, self.down)], dtype=bool)

    @property
    def torus(self) -> np.ndarray:
        """Whether the motion is quasiperiodic at each grid speed (either sweep on a torus), bool ``(r,)``."""
        return self.of_kind(Kind.QUASIPERIODIC)

    @property
    def bound(self) -> float:
        """The verdict's bound on ``stable_width``: ``threshold`` times ``unstable_width`` (speed units)."""
        return self.threshold * self.unstable_width


def quasi_windows(ns_V: ArrayLike, half_width: float, bounds: tuple[float, float]) -> IntervalSet:
    """The first windows of :func:`quasi_study`: ``[v - half_width, v + half_width]`` around each NS
    speed ``v`` of ``ns_V`` inside ``bounds`` (those outside are dropped), clipped to ``bounds`` and
    merged where they overlap (speed units)."""
    lo_b, hi_b = bounds
    ns_V = np.asarray(ns_V, dtype=float).ravel()
    return IntervalSet((max(v - half_width, lo_b), min(v + half_width, hi_b)) for v in ns_V if lo_b <= v <= hi_b)


def quasi_grid(windows: Sequence[tuple[float, float]], step: float, between: int) -> tuple[np.ndarray, np.ndarray]:
    """Sorted sweep velocities and which of them sample a window, ``(V, fine)``, both ``(n,)``.

    Each window ``(lo, hi)`` is sampled evenly from end to end at a spacing of at most ``step``
    (two samples at least); each gap between consecutive windows wider than ``2 step`` gets
    ``between`` evenly spaced probes (``fine`` False). Speeds closer than ``1e-3 step`` count once.
    """
    if not step > 0:
        raise ValueError(f"step must be positive, got {step!r}")
    windows = IntervalSet(windows)
    if not windows:
        return np.zeros(0), np.zeros(0, dtype=bool)
    parts = [np.linspace(lo, hi, max(2, int(np.ceil((hi - lo) / step - 1e-9)) + 1)) for lo, hi in windows]
    probes = [np.linspace(a, b, between + 2)[1:-1] for (_, a), (b, _) in zip(windows[:-1], windows[1:])
              if b - a > 2 * step]
    V = np.concatenate(parts + probes)
    fine = np.concatenate([np.ones(sum(p.size for p in parts), dtype=bool)] + [np.zeros(p.size, dtype=bool)
                                                                              for p in probes])
    order = np.argsort(V, kind="stable")
    V, fine = V[order], fine[order]
    keep = np.concatenate([[True], np.diff(V) > 1e-3 * step])
    return V[keep], fine[keep]


def _cells(V: np.ndarray, fine: np.ndarray, step: float, bounds: tuple[float, float]) -> np.ndarray:
    """The ``(len(V), 2)`` speed cells of a sorted grid ``V``: a window sample ``fine`` reaches to the
    midpoints to its neighbours but at most ``step / 2`` on either side (so a window's edge sample
    does not stand for an unsampled gap), within ``bounds``; a probe between windows has an empty cell."""
    gap = np.diff(V)
    left = np.minimum(np.concatenate([[np.inf], gap]), step) / 2
    right = np.minimum(np.concatenate([gap, [np.inf]]), step) / 2
    lo, hi = np.maximum(V - left, bounds[0]), np.minimum(V + right, bounds[1])
    return np.column_stack([np.where(fine, lo, V), np.where(fine, hi, V)])


def _edges(fine: np.ndarray, cells: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Indices ``a`` of neighbouring window samples ``a, a + 1`` with touching cells on either side of
    an edge of ``mask`` (one in the set, the other not)."""
    a = np.arange(fine.size - 1)
    touching = fine[:-1] & fine[1:] & (cells[:-1, 1] >= cells[1:, 0] - 1e-12 * (1 + np.abs(cells[1:, 0])))
    return a[touching & (mask[:-1] != mask[1:])]


def _stable_part(lo: float, hi: float, unstable: IntervalSet) -> float:
    return (IntervalSet([(lo, hi)]) - unstable).measure if hi > lo else 0.0


def edge_resolution(V: ArrayLike, fine: ArrayLike, cells: ArrayLike, mask: ArrayLike,
                    unstable: IntervalSet) -> float:
    """How far the stable part of the cells in ``mask`` can be from the true one: the sampling error.

    Between neighbouring window samples on either side of an edge of the set (one sample in it, one
    not), the true edge lies somewhere between them and the cells put it at the midpoint ``m``; the
    measured width beside the stable run is then off by at most the larger stable part (outside the
    ``unstable`` ranges) of ``[V_a, m]`` and ``[m, V_b]``. The sum over all such edges is returned
    (speed units). It assumes one edge at most between neighbouring samples, as any sampling does.

    Parameters
    ----------
    V, fine, cells, mask : array_like
        Sorted speeds ``(n,)``, which sample a window ``(n,)``, their cells ``(n, 2)`` (as
        :attr:`QuasiStudy.lo` and ``hi``) and the set measured ``(n,)`` (e.g. the
        speeds on a torus).
    unstable : IntervalSet
        Where the straight run is linearly unstable.
    """
    V, fine, cells, mask = (np.asarray(V, dtype=float), np.asarray(fine, dtype=bool),
                            np.asarray(cells, dtype=float), np.asarray(mask, dtype=bool))
    error = 0.0
    for a in _edges(fine, cells, mask):
        m = cells[a, 1]
        error += max(_stable_part(V[a], m, unstable), _stable_part(m, V[a + 1], unstable))
    return error


def _extend(windows: IntervalSet, V: np.ndarray, fine: np.ndarray, qp: np.ndarray,
            grow: float, bounds: tuple[float, float], step: float) -> tuple[IntervalSet, bool]:
    """One outward round of :func:`quasi_study`: ``(windows, open)``.

    A window whose lowest (highest) sample ``qp`` may be on a torus (``quasi_study`` passes the tori and
    the undecided runs) grows down (up) by ``grow``, within ``bounds``; such a probe gets a window of
    ``grow`` either side. ``open``: some window edge (off the bounds) or probe was in ``qp``, so the
    torus may reach beyond the sampled windows.
    """
    tol = 1e-3 * step
    out, is_open = [], False
    for lo, hi in windows:
        inside = np.flatnonzero(fine & (V >= lo - tol) & (V <= hi + tol))
        down = inside.size > 0 and qp[inside[0]] and lo > bounds[0] + tol
        up = inside.size > 0 and qp[inside[-1]] and hi < bounds[1] - tol
        is_open |= bool(down or up)
        out.append((max(lo - grow, bounds[0]) if down else lo, min(hi + grow, bounds[1]) if up else hi))
    for v in V[~fine & qp]:
        is_open = True
        out.append((max(v - grow, bounds[0]), min(v + grow, bounds[1])))
    return IntervalSet(out).bridged(step * (1 + 1e-9)), is_open  # windows less than one step apart joined


@dataclass
class _Sweeps:
    """The runs at one softening, on the sorted speed grid ``V`` (``(n,)``): per direction the kinds
    (``""`` where not run), end states ``(n, states)`` and amplitudes; ``fine`` marks window samples,
    ``retried`` the samples whose undecided runs were run again; ``is_open``: the torus (or an undecided
    run) reaches a window's edge or a probe."""

    V: np.ndarray
    fine: np.ndarray
    kinds: dict[str, np.ndarray]
    ends: dict[str, np.ndarray]
    amps: dict[str, np.ndarray]
    retried: np.ndarray | None = None
    is_open: bool = False
    rounds: int = 0
    refined: int = 0

    def __post_init__(self):
        if self.retried is None:
            self.retried = np.zeros(self.V.size, dtype=bool)

    def of_kind(self, kind: str) -> np.ndarray:
        return np.logical_or.reduce([k == kind for k in self.kinds.values()])

    def insert(self, V: float, runs: Mapping[str, tuple[str, np.ndarray, float]]) -> None:
        """A window sample at ``V`` between two others, with its run ``(kind, x_end, amplitude)`` per direction."""
        i = int(np.searchsorted(self.V, V))
        self.V, self.fine = np.insert(self.V, i, V), np.insert(self.fine, i, True)
        self.retried = np.insert(self.retried, i, False)
        for d, (kind, end, amp) in runs.items():
            self.kinds[d] = np.insert(self.kinds[d], i, kind)
            self.ends[d] = np.insert(self.ends[d], i, end, axis=0)
            self.amps[d] = np.insert(self.amps[d], i, amp)
        self.refined += 1


def _from_sweep(run: SweepRun, order: slice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.array(run.kind, dtype=object)[order], run.x_end[order], run.amplitude[order]


def _model_sweep(model: Callable[[], ModelLike], p: Params, V: np.ndarray, x0: np.ndarray,
                 settings: ClassifySettings, use_cache: bool) -> SweepRun:
    """:func:`system_sweep` of ``model()`` at ``p`` along ``V`` (the section and amplitude on ``psi``)."""
    m = model()
    par = np.array([m.par(p, v) for v in V], dtype=float)
    return system_sweep(m.system, par, V, x0, settings, observable="psi",
                        progress=False, use_cache=use_cache)


def _run_all(calls: list[dict], factory: Callable[[], ModelLike] | None, built: ModelLike,
             jobs: int | None) -> list[SweepRun]:
    """The sweeps ``calls`` (keyword arguments of :func:`_model_sweep`), in ``jobs`` processes when the
    model comes from a picklable ``factory``, else in this process on ``built``."""
    if factory is None or len(calls) < 2 or jobs == 1:
        return fan_out(_model_sweep, [call | {"model": lambda: built} for call in calls])
    return fan_out(_model_sweep, calls, jobs=jobs)


@dataclass(frozen=True)
class _Measure:
    """What the runs of one softening say (widths in speed units)."""

    cells: np.ndarray
    qp: np.ndarray
    undecided: np.ndarray
    width: float
    stable: float
    undecided_stable: float
    resolution: float

    def decided(self, bound: float, is_open: bool) -> bool:
        """Whether the widths settle :func:`quasi_verdict` at this softening (``bound = threshold W``)."""
        return (self.stable - self.resolution >= bound
                or (not is_open and self.stable + self.undecided_stable + self.resolution < bound))


def _measure(s: _Sweeps, step: float, bounds: tuple[float, float], unstable: IntervalSet) -> _Measure:
    cells = _cells(s.V, s.fine, step, bounds)
    qp = s.of_kind("quasiperiodic")
    undecided = ~qp & s.of_kind("undecided")

    def stable_width(mask: np.ndarray) -> float:
        return (IntervalSet(cells[mask]) - unstable).measure

    resolution = max(edge_resolution(s.V, s.fine, cells, qp, unstable),
                     edge_resolution(s.V, s.fine, cells, qp | undecided, unstable))
    return _Measure(cells, qp, undecided, IntervalSet(cells[qp]).measure, stable_width(qp),
                    stable_width(undecided), resolution)


def _start(s: _Sweeps, d: str, before: int | None, x0: np.ndarray, seed_size: float) -> np.ndarray:
    """Where the ``d`` sweep's run after sample ``before`` starts (``x0`` for the first run, or where the
    sweep restarts: :func:`~shimmylib.analyses.simulate.restarts`)."""
    if before is None or restarts(s.kinds[d][before], s.ends[d][before], seed_size):
        return x0
    return s.ends[d][before]


def _refinement(s: _Sweeps, m: _Measure, unstable: IntervalSet, min_gap: float
                ) -> tuple[list[float], list[int]]:
    """The speeds to add (midpoints of the edges of the torus set, and of torus-or-undecided, that have a
    stable part and are wider than ``min_gap``) and the undecided samples to run again (those whose cell
    has a stable part, not yet run again)."""
    new = set()
    for mask in (m.qp, m.qp | m.undecided):
        for a in _edges(s.fine, m.cells, mask):
            if s.V[a + 1] - s.V[a] > min_gap and _stable_part(s.V[a], s.V[a + 1], unstable) > 0:
                new.add(0.5 * (s.V[a] + s.V[a + 1]))
    retry = [int(i) for i in np.flatnonzero(m.undecided & ~s.retried)
             if _stable_part(*m.cells[i], unstable) > 0]
    return sorted(new), retry


def quasi_study(model: ModelLike | Callable[[], ModelLike], p: Params, ns: ArrayLike, unstable: Sequence[tuple[float, float]],
                bounds: tuple[float, float], quality: str = "book", *, x0: ArrayLike | None = None,
                jobs: int | None = None, use_cache: bool = True,
                k_nl: Sequence[float] | None = None) -> QuasiStudy:
    """Where is the motion quasiperiodic near each Neimark-Sacker point? Sweeps by simulation, any model.

    For each softening with located NS points, velocity sweeps (continuation by simulation:
    :func:`~shimmylib.analyses.simulate.system_sweep`, in the preset's ``directions``: upwards, and
    downwards too at book and paper quality) run on :func:`quasi_grid` over windows around the
    points (:func:`quasi_windows`, half-width ``QUASI_THRESHOLD`` times the unstable width ``W``,
    step ``2 QUASI_THRESHOLD W / (near - 1)`` of :data:`QUASI_GRID`); every run is classified (rest,
    cycle, torus, ...) by :func:`~shimmylib.engines.dynamics.classify_attractor` with the section
    ``psi = 0``. A speed is quasiperiodic if either sweep ended on a torus there.

    Rules of the measurement:

    * Outward search: while a window's edge sample (off ``bounds``) or a probe between windows is on a
      torus or undecided, that window grows outwards (a probe gets a window of its own), by
      ``2^(r+1)`` times the half-width in round ``r``, and the softening's sweeps are rerun on the new
      grid, at most ``rounds`` times; the search stops early once the tori beside the stable run
      exceed ``QUASI_THRESHOLD W`` by more than their resolution (the verdict is then False whatever
      lies beyond). A softening whose torus (or an undecided run) still reaches an edge or a probe at
      the end is *open* (``k_open``): its widths are lower bounds and it is not decided True.
    * Cells: a window sample stands for the speeds out to the midpoints to its neighbours, at most
      half a step on either side (:func:`_cells`); probes and unsampled gaps count for nothing.
    * Refinement: while a closed softening is still undecided (its torus width beside the stable run
      lies within :func:`edge_resolution` of the bound, or undecided runs there could tip it), at
      most ``refine`` rounds: a run is added at the midpoint of each pair of neighbouring samples on
      either side of an edge of the tori (or of tori-or-undecided) with a stable part between them,
      each direction's run starting where that sweep's run before it ended (a locally finer sweep),
      and every undecided run whose cell has a stable part is run once more, from where its
      neighbour's run in that sweep ended, with :data:`PATIENCE` times the record extensions (its
      new kind replaces the old one if decided).

    Parameters
    ----------
    model : ModelLike or callable
        A :class:`~shimmylib.models.wheel_model.WheelModel` (paper, string / brush tyre, rigid wheel):
        ``model.system`` has a state ``"psi"``; ``model.par(p, V)`` its parameter vector. Or a
        picklable function returning one, e.g. ``functools.partial(shimmylib.models.wheels.model, "paper", N)``:
        then the sweeps run in ``jobs`` processes, each rebuilding the model (a System need not pickle);
        a model itself runs them in this process.
    p : Params
        The wheel and absorber (``k_nl`` is replaced by each softening of ``ns``).
    ns : array_like (m, 2)
        ``(k_nl, V)`` of the located NS points (``cycle_study(...).ns``); may be empty.
    unstable : sequence of (low, high)
        The speed ranges where ``x = 0`` is linearly unstable (``k_nl`` does not change them).
    bounds : (low, high)
        The study's speed range: unstable ranges and windows are clipped to it (the rigid wheel's
        unstable range is unbounded).
    quality : str
        A key of :data:`~shimmylib.analyses.simulate.PRESETS` (classifier settings) and of
        :data:`QUASI_GRID`.
    x0 : array_like (n,), optional
        First state of each sweep (default ``psi = 0.05`` rad, the rest zero).
    jobs : int, optional
        Processes for the independent sweeps.
    k_nl : sequence of float, optional
        The softenings whose branches were searched for NS points (for the verdict's text when none
        was found); default those of ``ns``.

    Returns
    -------
    QuasiStudy
        Per grid speed its cell and the kinds of its runs, per softening the measured widths, their
        resolution and whether the range is open, and the unstable width ``W``.
    """
    check_params(p)
    choose(QUASI_GRID, quality)
    ns = np.asarray(ns, dtype=float).reshape(-1, 2)
    lo_b, hi_b = bounds
    # NaN rows (padding of tyre_study.tuning_study's ranges) dropped; an unbounded range clipped
    ranges = IntervalSet((float(a), float(b)) for a, b in unstable if not math.isnan(a))
    clipped = ranges & IntervalSet([(lo_b, hi_b)])
    W = clipped.measure
    if not W > 0:
        raise ValueError(f"unstable ranges {unstable!r} leave no width within bounds {bounds!r}")
    factory = None if hasattr(model, "system") else model
    built = model if factory is None else factory()
    S = built.system
    ipsi = S.states.index("psi")
    if x0 is None:
        x0 = np.zeros(S.n)
        x0[ipsi] = 0.05
    x0 = np.asarray(x0, dtype=float)
    seed_size = float(np.max(np.abs(x0)))
    grid, settings, directions = QUASI_GRID[quality], PRESETS[quality].classify, PRESETS[quality].directions
    patient = settings.replace(max_extensions=PATIENCE * max(settings.max_extensions, 1),
                               max_seconds=PATIENCE * settings.max_seconds)
    softenings = sorted(set(ns[:, 0].tolist()), reverse=True)
    half = QUASI_THRESHOLD * W
    step, bound = 2 * half / max(grid["near"] - 1, 1), QUASI_THRESHOLD * W
    windows = {k: quasi_windows(ns[ns[:, 0] == k, 1], half, bounds) for k in softenings}
    outside = int(np.sum((ns[:, 1] < lo_b) | (ns[:, 1] > hi_b)))

    def call(k: float, V: np.ndarray, start: np.ndarray, s: ClassifySettings = settings) -> dict:
        return dict(model=factory, p=p.replace(k_nl=k), V=V, x0=start, settings=s, use_cache=use_cache)

    # outward search: whole sweeps over growing windows
    result: dict[float, _Sweeps] = {}
    todo, rounds = [k for k in softenings if windows[k]], 0
    while todo:
        grids = {k: quasi_grid(windows[k], step, grid["between"]) for k in todo}
        runs = iter(_run_all([call(k, grids[k][0] if d == "up" else grids[k][0][::-1], x0)
                              for k in todo for d in directions], factory, built, jobs))
        again = []
        for k in todo:
            V, fine = grids[k]
            empty = (np.full(V.size, "", dtype=object), np.full((V.size, S.n), np.nan), np.full(V.size, np.nan))
            parts = {d: empty for d in ("up", "down")}
            for d in directions:
                parts[d] = _from_sweep(next(runs), slice(None) if d == "up" else slice(None, None, -1))
            s = _Sweeps(V, fine, *[{d: parts[d][j] for d in parts} for j in range(3)], rounds=rounds)
            m = _measure(s, step, bounds, clipped)
            grown, s.is_open = _extend(windows[k], V, fine, m.qp | m.undecided, half * 2 ** (rounds + 1), bounds,
                                       step)
            result[k] = s
            if s.is_open and rounds < grid["rounds"] and m.stable - m.resolution < bound:
                windows[k] = grown
                again.append(k)
        todo, rounds = again, rounds + 1

    # refinement at the edges beside the stable run, and undecided runs run again
    for _ in range(grid["refine"]):
        plan = []
        for k, s in result.items():
            m = _measure(s, step, bounds, clipped)
            if s.is_open or m.decided(bound, s.is_open):
                continue
            new, retry = _refinement(s, m, clipped, step / 2 ** (grid["refine"] + 1))
            for v in new:
                a = int(np.searchsorted(s.V, v)) - 1
                plan += [(k, "new", v, d, call(k, np.array([v]), _start(s, d, a if d == "up" else a + 1, x0,
                                                                         seed_size))) for d in directions]
            for i in retry:
                s.retried[i] = True
                for d in directions:
                    if s.kinds[d][i] == "undecided":
                        before = (i - 1 if i > 0 else None) if d == "up" else (i + 1 if i + 1 < s.V.size else None)
                        plan.append((k, "retry", i, d, call(k, s.V[i:i + 1], _start(s, d, before, x0, seed_size),
                                                            patient)))
        if not plan:
            break
        runs = _run_all([c for *_, c in plan], factory, built, jobs)
        added: dict[tuple[float, float], dict] = {}
        for (k, what, where, d, _), run in zip(plan, runs):
            kind, end, amp = (x[0] for x in _from_sweep(run, slice(None)))
            s = result[k]
            if what == "retry":
                if kind != "undecided":
                    s.kinds[d][where], s.ends[d][where], s.amps[d][where] = kind, end, amp
            else:
                added.setdefault((k, where), {})[d] = (kind, end, amp)
        for (k, v), by_direction in added.items():
            s = result[k]
            for d in ("up", "down"):  # a direction not run stays empty
                by_direction.setdefault(d, ("", np.full(S.n, np.nan), np.nan))
            s.insert(v, by_direction)
        for k, s in result.items():  # a retried window edge may have turned out a torus, or stayed undecided
            m = _measure(s, step, bounds, clipped)
            s.is_open = _extend(windows[k], s.V, s.fine, m.qp | m.undecided, 0.0, bounds, step)[1]

    studied = [k for k in softenings if k in result]
    s_of, m_of = [result[k] for k in studied], [_measure(result[k], step, bounds, clipped) for k in studied]

    def stacked(parts: list[np.ndarray]) -> np.ndarray:
        return np.concatenate(parts) if parts else np.zeros(0)

    def kinds(d: str) -> tuple[Kind | None, ...]:
        return tuple(Kind(kind) if kind else None for s in s_of for kind in s.kinds[d])

    def per(values: list, dtype: type = float) -> np.ndarray:
        return np.array(values, dtype=dtype)

    amps = [np.fmax.reduce([np.where(s.kinds[d] == "quasiperiodic", s.amps[d], np.nan) for d in ("up", "down")])
            for s in s_of]
    searched = np.array(sorted(set(softenings) | set(k_nl if k_nl is not None else []), reverse=True), dtype=float)
    return QuasiStudy(
        k_nl=stacked([np.full(s.V.size, k) for k, s in zip(studied, s_of)]), V=stacked([s.V for s in s_of]),
        lo=stacked([m.cells[:, 0] for m in m_of]), hi=stacked([m.cells[:, 1] for m in m_of]),
        up=kinds("up"), down=kinds("down"), amplitude=stacked(amps), softenings=per(studied),
        torus_width=per([m.width for m in m_of]), stable_width=per([m.stable for m in m_of]),
        undecided_width=per([IntervalSet(m.cells[m.undecided]).measure for m in m_of]),
        undecided_stable_width=per([m.undecided_stable for m in m_of]),
        divergent_width=per([IntervalSet(m.cells[s.of_kind("divergent")]).measure for s, m in zip(s_of, m_of)]),
        step=per([step] * len(studied)), resolution=per([m.resolution for m in m_of]),
        is_open=per([s.is_open for s in s_of], bool), rounds=per([s.rounds for s in s_of], int),
        refined=per([s.refined for s in s_of], int), retried=per([int(s.retried.sum()) for s in s_of], int),
        unstable_width=float(W), threshold=QUASI_THRESHOLD, k_nl_grid=searched, ns_outside=outside)


def quasi_verdict(study: QuasiStudy) -> tuple[Verdict, str]:
    """Is quasiperiodic motion marginal? ``(verdict, numbers)`` from a :func:`quasi_study` result.

    Marginal (fixed before the runs, after the paper's argument that its tori lie where the straight
    run is already unsafe): at every softening, the speeds with an attracting torus where ``x = 0`` is
    linearly stable cover less than :data:`QUASI_THRESHOLD` of the unstable width ``W``. A measured
    width beside the stable run is uncertain by its sampling error ``r`` (``resolution``,
    :func:`edge_resolution`), so:

    * ``FAILS`` when at some softening the tori beside the stable run cover at least
      ``QUASI_THRESHOLD W + r`` (an open range only adds to it);
    * ``HOLDS`` when at every softening the range is closed (not ``is_open``) and the tori, with every
      undecided run there counted as a torus, stay below ``QUASI_THRESHOLD W - r``;
    * ``UNDECIDED`` otherwise: within the resolution of the bound, undecided runs decide, or a torus range is
      open (the width then reads "≥").
    * No Neimark-Sacker point (within the study's bounds), or no attracting torus found near them with
      every run decided: ``NOT_APPLICABLE`` (nothing is there to be marginal; the conclusion's test
      does not apply, and a pass would be vacuous).

    ``numbers`` gives, per softening, the total torus width and its part beside the stable straight
    run (with its resolution), each as a fraction of the unstable width.
    """
    W, thr, ks = study.unstable_width, study.threshold, study.softenings
    if ks.size == 0:
        grid = study.k_nl_grid
        at = f" at k_nl = {', '.join(f'{k:g}' for k in grid)}" if grid.size else ""
        where = f" within the speed bounds ({study.ns_outside} outside)" if study.ns_outside else ""
        return Verdict.NOT_APPLICABLE, f"no Neimark-Sacker point on the branches computed{where}{at}"
    res, is_open = study.resolution, study.is_open
    stable, doubt = study.stable_width, study.stable_width + study.undecided_stable_width
    if not np.any(study.torus_width > 0) and not np.any(study.undecided_width > 0):
        return Verdict.NOT_APPLICABLE, (f"no attracting torus near the Neimark-Sacker points at k_nl = "
                      f"{', '.join(f'{k:g}' for k in ks)} (every run decided): nothing to be marginal")
    verdict = (Verdict.FAILS if np.any(stable - res >= study.bound) else
               Verdict.HOLDS if np.all(~is_open & (doubt + res < study.bound)) else Verdict.UNDECIDED)
    parts = []
    for j, k in enumerate(ks):
        at_least = "≥ " if is_open[j] else ""
        text = (f"k_nl = {k:g}: tori over {at_least}{study.torus_width[j] / W:.0%} of the unstable width, "
                f"{at_least}{stable[j] / W:.1%} ± {res[j] / W:.1%} beside the stable run")
        if study.undecided_width[j] > 0:
            text += f" ({study.undecided_width[j] / W:.0%} undecided)"
        if study.divergent_width[j] > 0:
            text += f" ({study.divergent_width[j] / W:.0%} diverging)"
        if is_open[j]:
            text += " (torus or undecided run at the edge of the sweep)"
        parts.append(text)
    return verdict, "; ".join(parts) + f" (bound {thr:.0%}; V step {float(np.max(study.step)):.2g})"
