"""Results made by hand, for tests of what reads them: LIM maps of one series per cell
(:class:`~shimmylib.analyses.integrity.LIMGrid`), sweeps by simulation
(:class:`~shimmylib.analyses.simulate.SweepRun`) and shooting branches
(:class:`~shimmylib.analyses.simulate.ShootingBranch`), quasiperiodic-motion studies
(:class:`~shimmylib.analyses.quasi.QuasiStudy`) and chapter 8's tuning and cycle studies.
Their values are given, not computed."""

from __future__ import annotations

import math

import numpy as np

from shimmylib.analyses.integrity import LIMGrid
from shimmylib.analyses.quasi import QuasiStudy
from shimmylib.analyses.simulate import ShootingBranch, SweepRun
from shimmylib.analyses.tyre_study import CycleStudy, TuningStudy
from shimmylib.engines.dynamics import Kind, Status


def one_series(k_nl, radius, V=None, stable=None, lower_bound=None, limited_by_box=None, n_undecided=None,
               n_slow=None, runs: float = math.nan, slow_returning: bool = False, cls: type = LIMGrid) -> LIMGrid:
    """A grid of one series per cell with these cell values (shape ``(len(k_nl), n_V)``; defaults:
    ``V`` 1, 2, ..., ``stable`` where ``radius`` is not NaN, bounds and counts zero)."""
    radius = np.asarray(radius, dtype=float)
    zeros = np.zeros(radius.shape)
    stable = ~np.isnan(radius) if stable is None else np.asarray(stable, bool)
    rows = [radius, lower_bound, limited_by_box, n_undecided, n_slow]
    per_seed = np.stack([zeros if r is None else np.asarray(r, dtype=float) for r in rows])[..., None]
    V = np.arange(1.0, radius.shape[1] + 1) if V is None else np.asarray(V, dtype=float)
    return cls(k_nl=np.asarray(k_nl, dtype=float), V=V, stable=stable, per_seed=per_seed, runs=float(runs),
               slow_returning=slow_returning)


def sweep_run(V, kinds, amplitude=None) -> SweepRun:
    """A sweep whose runs at ``V`` settled on ``kinds`` (values of :class:`Kind`) with ``amplitude``
    (default NaN); every run completed, the other fields NaN."""
    V = np.asarray(V, dtype=float)
    nan = np.full(V.size, np.nan)
    return SweepRun(V=V, kind=tuple(Kind(k) for k in kinds), status=(Status.COMPLETED,) * V.size,
                    amplitude=nan if amplitude is None else np.asarray(amplitude, dtype=float), period=nan, f_1=nan,
                    f_2=nan, lyapunov=nan, x_end=np.full((V.size, 2), np.nan))


def shooting_branch(V, mu_max=None, mu_complex=None, amplitude=None, converged=None) -> ShootingBranch:
    """A shooting branch at ``V`` with these leading multipliers' moduli (default 0.5), complex by
    default, converged everywhere by default; other fields NaN."""
    V = np.asarray(V, dtype=float)
    given = lambda value, default: np.full(V.size, default) if value is None else np.asarray(value)
    return ShootingBranch(V=V, converged=given(converged, True).astype(bool),
                          amplitude=given(amplitude, np.nan).astype(float), period=np.full(V.size, np.nan),
                          mu_max=given(mu_max, 0.5).astype(float), mu_complex=given(mu_complex, True).astype(bool),
                          x=np.full((V.size, 2), np.nan))


def tuning_rows(objectives=("given", "v_max"), **rows) -> TuningStudy:
    """A tuning study with these ``rows`` (arrays over ``objectives``; the others NaN, no optimum kind)."""
    r = len(objectives)
    fields = {k: np.full(r, np.nan) for k in ("k_a", "c_a", "gamma", "zeta_a", "v_min", "v_max", "width")}
    fields |= {k: np.asarray(v, dtype=float) for k, v in rows.items()}
    fields.setdefault("ranges", np.full((r, 4, 2), np.nan))
    return TuningStudy(objective=tuple(objectives), kind=(None,) * r, **fields)


def cycle_rows(k_nl=(), amplitude=(), stable=None, valid=None, hopf_V=None, V=None, stop_reasons=(),
               **tables) -> CycleStudy:
    """A cycle study with these branch points (``stable`` and ``valid`` True, ``hopf_V`` and ``V`` NaN by
    default) and tables (``bistable``, ``stops``, ``limit``, ``ends``, ``ns``, ``unstable``; empty by default)."""
    k_nl = np.asarray(k_nl, dtype=float)
    points = lambda v, default: np.full(k_nl.size, default) if v is None else np.asarray(v)
    columns = {"bistable": 3, "stops": 3, "limit": 4, "ends": 5, "ns": 2, "unstable": 2}
    given = {k: np.asarray(tables.get(k, np.zeros((0, n))), dtype=float).reshape(-1, n) for k, n in columns.items()}
    return CycleStudy(k_nl=k_nl, hopf_V=points(hopf_V, np.nan).astype(float), V=points(V, np.nan).astype(float),
                      amplitude=np.asarray(amplitude, dtype=float), stable=points(stable, True).astype(bool),
                      valid=points(valid, True).astype(bool), stop_reasons=tuple(stop_reasons), **given)


#: The per-softening fields of a :class:`QuasiStudy` and the defaults of :func:`quasi_rows`.
QUASI_PER_SOFTENING = dict(softenings=[-0.1], torus_width=[1.0], stable_width=[0.0], undecided_width=[0.0],
                           undecided_stable_width=[0.0], divergent_width=[0.0], step=[0.05], resolution=[0.05],
                           is_open=[False], rounds=[0], refined=[0], retried=[0])


def quasi_rows(unstable_width: float = 2.0, threshold: float = 0.1, **per_softening) -> QuasiStudy:
    """A quasiperiodic-motion study with no grid speeds and these per-softening fields (lists; by default
    one softening, -0.1, with a torus width 1, step and resolution 0.05, nothing beside the stable run,
    undecided or diverging, closed, no runs added or retried)."""
    per = QUASI_PER_SOFTENING | per_softening
    types = dict(is_open=bool, rounds=int, refined=int, retried=int)
    empty = np.zeros(0)
    return QuasiStudy(k_nl=empty, V=empty, lo=empty, hi=empty, up=(), down=(), amplitude=empty,
                      **{k: np.array(v, dtype=types.get(k, float)) for k, v in per.items()},
                      unstable_width=float(unstable_width), threshold=float(threshold), k_nl_grid=empty, ns_outside=0)
