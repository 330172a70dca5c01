"""Fig. 10's experiment and the paper's statements of Sect. 4.3 tested on it.

:mod:`shimmylib.analyses.integrity` estimates the LIM of one cell or a grid; this module designs the
chapter's experiment and asks the paper's questions of its result:

* :func:`fig10_maps`, the two panels of Fig. 10 on the paper's axes (:data:`FIG10_K_NL`,
  :data:`FIG10_V`), under both rules for slow transients (:class:`Fig10Maps`);
* :func:`final_time_study`, one cell's DynIn estimate at fractions of the final time;
* :func:`fig10_findings`, the statements of Sect. 4.3 (hardening lowers the LIM, softening raises
  it, the box radius is reached, the LIM falls at large softening, the static equilibria cap it, no
  other attractor) as numbers and verdicts (:class:`Fig10Findings`);
* :func:`sustained_run`, a run that neither returns nor leaves the box, integrated again with another
  solver (:class:`SustainedRun`);
* :data:`CRITERIA`, the allowances of these tests (:class:`Criteria`): settings of the study, not of
  the resolution.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from ..engines.basins import batched
from ..engines.presets import FRACTION, POSITIVE, Checked, each, setting
from ..engines.basins.lim import DynIn, LIMResult, RayBisection
from ..models.parameters import Params, check_params
from ..models.paper import FIG10_K_NL, FIG10_V
from ..models.towed_wheel import STATE_NAMES
from ..models.wheels import SHIMMY_WEIGHTS
from . import simulate
from .integrity import LIMGrid, lim_grid, local_integrity_measure, static_equilibria

__all__ = ["Criteria", "CRITERIA", "Fig10Maps", "fig10_axes", "fig10_maps", "final_time_study",
           "Fig10Findings", "fig10_findings", "SustainedRun", "sustained_run", "undecided_runs_away", "radii_in_box",
           "weighted_distance"]


@dataclass(frozen=True)
class Criteria(Checked):
    """The allowances with which the paper's statements are tested on the LIM maps.

    Raises
    ------
    ValueError
        For a setting out of range (fractions in (0, 1], the others positive), named.

    Attributes
    ----------
    allowance : float
        Relative sampling allowance of a LIM comparison (-): ``a`` is below ``b`` when
        ``a <= (1 + allowance) b``.
    fall_share : float
        Share of the velocities (-) at which the LIM at the most negative k_nl must lie below the best
        softening value for "the LIM falls again" to hold.
    t_final_fractions : tuple of float
        Fractions of the final time at which one cell's DynIn series is repeated.
    far : float
        Weighted distance beyond which an undecided run's last state is away from the equilibrium.
    undecided_factor : float
        The undecided runs of one estimate sit on another attractor when each ends beyond
        ``undecided_factor`` times the LIM estimate.
    away_factor : float
        A re-integrated run sits on another attractor when its distance stays above ``away_factor``
        times the LIM estimate (not a slow transient).
    transient_fraction : float
        Fraction of a re-integrated run (-) discarded before its late part is examined.
    dt : float
        Output step of a re-integrated run (s).
    portrait_window : float
        Length of the phase portrait of a re-integrated run (s), at its end.
    periodic_span : float
        Largest spread of the Poincaré section's (phi, phi_dot) for a periodic orbit (rad, rad/s).
    zero_k_nl : float
        ``|k_nl|`` below which a value of the axis counts as the linear absorber.
    """

    allowance: float = setting(FRACTION, 0.05)
    fall_share: float = setting(FRACTION, 0.5)
    t_final_fractions: tuple[float, ...] = setting(each(FRACTION), (0.25, 0.5, 1.0))
    far: float = setting(POSITIVE, 0.1)
    undecided_factor: float = setting(POSITIVE, 10.0)
    away_factor: float = setting(POSITIVE, 5.0)
    transient_fraction: float = setting(FRACTION, 0.8)
    dt: float = setting(POSITIVE, 0.01)
    portrait_window: float = setting(POSITIVE, 20.0)
    periodic_span: float = setting(POSITIVE, 1e-3)
    zero_k_nl: float = setting(POSITIVE, 1e-12)


#: The chapter's allowances.
CRITERIA = Criteria()


def fig10_axes(n_k_nl: int, n_V: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fig. 10's axes: ``n_k_nl`` values over :data:`FIG10_K_NL`, ``n_V`` speeds over each panel's range.

    Returns
    -------
    k_nl : array (n_k_nl,)
        Cubic absorber stiffness (N m / rad^3).
    V_left, V_right : arrays (n_V,)
        Towing velocities (m/s) of the panel below and the panel above the unstable range.

    Raises
    ------
    ValueError
        If ``n_k_nl`` or ``n_V`` is not an integer of at least 2.
    """
    for name, n in (("n_k_nl", n_k_nl), ("n_V", n_V)):
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 2:
            raise ValueError(f"{name} must be an integer of at least 2, got {n!r}")
    V_left, V_right = (np.linspace(*span, n_V) for span in FIG10_V)
    return np.linspace(*FIG10_K_NL, n_k_nl), V_left, V_right


@dataclass(frozen=True)
class Fig10Maps:
    """Fig. 10's LIM maps under both rules for slow transients.

    Attributes
    ----------
    k_nl : array (n_k,)
        The k_nl axis (N m / rad^3).
    V : array (2 n_V,)
        Both panels' velocities (m/s), the left panel first.
    n_V : int
        Velocities per panel.
    grid : LIMGrid
        :func:`shimmylib.analyses.integrity.lim_grid` with undecided runs failing (DynIn's rule).
    grid_slow : LIMGrid
        The same with runs still decaying at the final time counted as returning.
    """

    k_nl: np.ndarray
    V: np.ndarray
    n_V: int
    grid: LIMGrid = field(repr=False)
    grid_slow: LIMGrid = field(repr=False)

    @property
    def sides(self) -> dict[str, slice]:
        """The columns of each panel, by its name."""
        return {"(a) below": slice(0, self.n_V), "(b) above": slice(self.n_V, None)}

    def panels(self, slow: bool = False) -> list[LIMGrid]:
        """The two panels (:meth:`LIMGrid.columns <shimmylib.analyses.integrity.LIMGrid.columns>`) of
        ``grid_slow`` if ``slow`` else of ``grid``, as
        :func:`shimmylib.compendium.plotting.integrity.lim_maps` draws them."""
        g = self.grid_slow if slow else self.grid
        return [g.columns(s) for s in self.sides.values()]


def fig10_maps(p: Params, n_k_nl: int, n_V: int, estimator: DynIn | RayBisection, seeds: Sequence[int],
               workers: int = 2) -> Fig10Maps:
    """Fig. 10 for ``p``: the LIM over :func:`fig10_axes` with ``estimator``, cached on disk.

    Every cell is estimated once per seed in ``seeds`` (the smallest kept), first with the
    estimator's rule for slow transients as given, then with them counted as returning (only the
    series that had one are computed again; :func:`shimmylib.analyses.integrity.lim_grid`).

    Raises
    ------
    ValueError
        As :func:`fig10_axes` and :func:`shimmylib.analyses.integrity.lim_grid`.
    """
    check_params(p)
    k_nl, V_left, V_right = fig10_axes(n_k_nl, n_V)
    V = np.concatenate([V_left, V_right])
    grid = lim_grid(p, k_nl, V, estimator, seeds=seeds, workers=workers, progress=False)
    grid_slow = lim_grid(p, k_nl, V, estimator.replace(slow_as_converging=True), seeds=seeds, workers=workers,
                         progress=False)
    return Fig10Maps(k_nl=k_nl, V=V, n_V=int(n_V), grid=grid, grid_slow=grid_slow)


def final_time_study(p: Params, V: float, estimator: DynIn, seed: int = 0,
                     fractions: Sequence[float] = CRITERIA.t_final_fractions) -> dict[float, float]:
    """The LIM of one cell with ``estimator``'s series repeated at fractions of its final time.

    Returns
    -------
    dict
        Final time (s) -> LIM estimate (weighted norm), in the order of ``fractions``.
    """
    check_params(p)
    return {estimator.t_final * f: local_integrity_measure(
        p, V, estimator.replace(t_final=estimator.t_final * f), seed=seed).radius for f in fractions}


def weighted_distance(x: np.ndarray) -> np.ndarray:
    """Weighted distance (:data:`~shimmylib.models.wheels.SHIMMY_WEIGHTS`) of states ``x`` of
    shape ``(5, ...)`` from the straight run, of shape ``x.shape[1:]``."""
    weights = np.asarray(SHIMMY_WEIGHTS).reshape((5,) + (1,) * (np.ndim(x) - 1))
    return np.sqrt(np.sum(weights * np.asarray(x) ** 2, axis=0))


@dataclass(frozen=True)
class Fig10Findings:
    """The statements of Sect. 4.3 tested on the map with slow transients returning.

    Only the velocities at which the equilibrium is stable for every k_nl are compared.

    Attributes
    ----------
    V : array (m,)
        Those velocities (m/s).
    lim : array (n_k, m)
        The LIM there.
    hard_ratio : float
        Largest LIM(k_nl > 0) / LIM(0) over those cells.
    best_soft : array (m,)
        Best LIM over k_nl < 0 at each velocity.
    soft_share : float
        Share of the velocities where ``best_soft`` is at least LIM(0) within the allowance.
    reached : bool array (m,)
        Whether some k_nl < 0 reaches the box radius.
    fall : bool array (m,)
        Whether the LIM at the most negative k_nl lies below ``best_soft`` by more than the allowance.
    d_static : array (n_k,)
        Smallest weighted distance of the static equilibria at the right panel's first velocity (NaN
        for k_nl >= 0).
    inside : bool array (n_k,)
        k_nl < 0 whose static equilibria lie inside the box radius.
    static_ratio : array (n_inside, m)
        LIM over that distance.
    sustained : array (n_inside,) of int
        Runs on a sustained oscillation (undecided, not decaying) at each of those k_nl.
    hardening_lowers, softening_raises, box_reached, falls_again, below_static, no_other_attractor : bool
        The verdicts.
    """

    V: np.ndarray
    lim: np.ndarray
    hard_ratio: float
    best_soft: np.ndarray
    soft_share: float
    reached: np.ndarray
    fall: np.ndarray
    d_static: np.ndarray
    inside: np.ndarray
    static_ratio: np.ndarray
    sustained: np.ndarray
    hardening_lowers: bool
    softening_raises: bool
    box_reached: bool
    falls_again: bool
    below_static: bool
    no_other_attractor: bool


def fig10_findings(p: Params, maps: Fig10Maps, box_radius: float, criteria: Criteria = CRITERIA) -> Fig10Findings:
    """Test the statements of Sect. 4.3 on ``maps.grid_slow`` (see :class:`Fig10Findings`).

    Raises
    ------
    ValueError
        If the k_nl axis has no linear absorber (``|k_nl| <= criteria.zero_k_nl``), no hardening or
        no softening value, or no velocity is stable at every k_nl.
    """
    check_params(p)
    g, k_nl = maps.grid_slow, maps.k_nl
    cols = g.stable.all(axis=0)
    hard, soft = k_nl > criteria.zero_k_nl, k_nl < -criteria.zero_k_nl
    zero = np.abs(k_nl) <= criteria.zero_k_nl
    if not (zero.any() and hard.any() and soft.any()):
        raise ValueError("maps.k_nl must hold zero, positive and negative values")
    if not cols.any():
        raise ValueError("maps has no velocity stable at every k_nl")
    lim = g.radius[:, cols]
    base = lim[int(np.argmin(np.abs(k_nl)))]
    low = 1.0 - criteria.allowance
    hard_ratio = float(np.max(lim[hard] / base))
    best_soft = np.max(lim[soft], axis=0)
    reached = g.limited_by_box[:, cols][soft].any(axis=0)
    fall = lim[0] < low * best_soft
    V_static = maps.V[maps.n_V]
    d_static = np.array([static_equilibria(p.replace(k_nl=k), V_static)[1].min() if k < 0 else np.nan
                         for k in k_nl])
    inside = soft & (d_static < box_radius)
    ratio = lim[inside] / d_static[inside, None]
    sustained = (g.n_undecided - g.n_slow)[:, cols][inside].sum(axis=1).astype(int)
    return Fig10Findings(
        V=maps.V[cols], lim=lim, hard_ratio=hard_ratio, best_soft=best_soft,
        soft_share=float(np.mean(best_soft >= low * base)), reached=reached, fall=fall, d_static=d_static,
        inside=inside, static_ratio=ratio, sustained=sustained,
        hardening_lowers=bool(hard_ratio <= 1.0 + criteria.allowance),
        softening_raises=bool(np.all(best_soft >= low * base)), box_reached=bool(reached.all()),
        falls_again=bool(fall.mean() >= criteria.fall_share),
        below_static=bool(ratio.max() <= 1.0 + criteria.allowance) if ratio.size else True,
        no_other_attractor=bool(sustained.sum() == 0))


@dataclass(frozen=True)
class SustainedRun:
    """An undecided run of a LIM estimate integrated again with DOP853 (tolerance 1e-8).

    Attributes
    ----------
    probe : LIMResult
        The estimate whose run it is.
    x0 : array (5,)
        Its initial state.
    t, x : arrays (N,), (5, N)
        The re-integrated run (s; state).
    distance : array (N,)
        Its weighted distance from the straight run.
    late : bool array (N,)
        The samples after the transient (``criteria.transient_fraction`` of the run).
    t_cross, section : arrays (k,), (5, k)
        Its crossings of psi = 0 with psi_dot > 0 after the transient.
    portrait : array (5, M)
        The run over its last ``criteria.portrait_window`` seconds.
    stays_away : bool
        Whether its late distance stays above ``criteria.away_factor`` times the LIM estimate.
    periodic : bool
        Whether the section's spread in (phi, phi_dot) is below ``criteria.periodic_span``.
    """

    probe: LIMResult = field(repr=False)
    x0: np.ndarray
    t: np.ndarray = field(repr=False)
    x: np.ndarray = field(repr=False)
    distance: np.ndarray = field(repr=False)
    late: np.ndarray = field(repr=False)
    t_cross: np.ndarray = field(repr=False)
    section: np.ndarray = field(repr=False)
    portrait: np.ndarray = field(repr=False)
    stays_away: bool
    periodic: bool

    @property
    def psi(self) -> np.ndarray:
        """The yaw angle psi (rad) along the re-integrated run, shape ``(N,)``."""
        return self.x[STATE_NAMES.index("psi")]

    @property
    def section_span(self) -> np.ndarray:
        """The section's spread in phi (rad) and phi_dot (rad/s), shape ``(2,)``."""
        return np.ptp(self.section[[3, 4]], axis=1)


def sustained_run(p: Params, V: float, estimator: DynIn | RayBisection, seed: int = 0,
                  criteria: Criteria = CRITERIA) -> SustainedRun | None:
    """The first run of ``estimator``'s LIM estimate at ``V`` that ends undecided far from the
    equilibrium (beyond ``criteria.far``), integrated again over ``estimator.t_final`` with
    :func:`shimmylib.analyses.simulate.simulate` (DOP853), and its Poincaré section; ``None`` if no
    run ends so.

    Raises
    ------
    ValueError
        As :func:`shimmylib.analyses.integrity.local_integrity_measure`.
    RuntimeError
        If the re-integration fails.
    """
    probe = local_integrity_measure(p, V, estimator, seed=seed)
    stay = np.flatnonzero((probe.status == batched.UNDECIDED) & (probe.d_end > criteria.far))
    if not stay.size:
        return None
    x0, t_final = probe.x0[stay[0]], estimator.t_final
    run = simulate.simulate(p, V, x0, t_final, dt=criteria.dt)
    if not run.success:
        raise RuntimeError(f"the run from {x0} at V = {V:g} could not be integrated again")
    distance = weighted_distance(run.x)
    late = run.t >= criteria.transient_fraction * t_final
    t_cross, section = simulate.poincare_section(p, V, x0, t_final,
                                                 t_transient=criteria.transient_fraction * t_final)
    return SustainedRun(probe=probe, x0=x0, t=run.t, x=run.x, distance=distance, late=late, t_cross=t_cross,
                        section=section, portrait=run.x[:, run.t >= t_final - criteria.portrait_window],
                        stays_away=bool(distance[late].min() > criteria.away_factor * probe.radius),
                        periodic=bool(np.ptp(section[[3, 4]], axis=1).max() < criteria.periodic_span))


def undecided_runs_away(result: LIMResult, criteria: Criteria = CRITERIA) -> bool:
    """Whether every undecided run of ``result`` ends beyond ``criteria.undecided_factor`` times its
    LIM estimate: the runs sit on another attractor, they are not slow transients."""
    undecided = result.status == batched.UNDECIDED
    return bool(np.all(result.d_end[undecided] > criteria.undecided_factor * result.radius))


def radii_in_box(radius: np.ndarray, box_radius: float) -> bool:
    """Whether every LIM estimate of ``radius`` (any shape) is positive and at most ``box_radius``
    (to rounding): what an estimate of a stable equilibrium's LIM in that box must be."""
    radius = np.asarray(radius, dtype=float)
    return bool(np.all(radius > 0) and np.all((radius <= box_radius) | np.isclose(radius, box_radius)))
