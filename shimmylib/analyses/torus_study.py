"""Chapter 5's experiment on the paper wheel: tori found by velocity sweeps, checked against the cycles
they surround and their Neimark-Sacker points (Sect. 4.3, Figs. 8 and 9).

* :func:`speed_sweeps`, continuation by simulation at several k_nl, up and down, in parallel;
* :func:`shooting_branches` and :func:`compare_ns`, the cycles inside the tori followed by shooting
  from the sweeps' first stable cycle, and their Neimark-Sacker points compared with the continuation
  engine's (:class:`NSComparison`);
* :func:`fig9_velocity` and :func:`fig9_record`, the quasiperiodic motion of Fig. 9 (:class:`Fig9Record`);
* :func:`ns_boundary`, where the Neimark-Sacker locus crosses the upper stability boundary
  (:class:`NSBoundary`), and :func:`torus_probe`, a torus looked for beside the stable straight run
  (:class:`TorusProbe`);
* :func:`amplitude_ratios`, torus amplitudes against the unstable and the neighbouring stable cycles
  (:class:`AmplitudeRatios`);
* :data:`CRITERIA`, the study's settings that are not resolution (:class:`Criteria`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..engines.presets import POSITIVE, Checked, integer, setting
from ..engines.dynamics import Attractor, Kind
from ..models.parameters import Params, check_params
from ..models.towed_wheel import STATE_NAMES
from ..runtime.fanout import fan_out
from . import limit_cycles as lc
from . import simulate as sim
from .stability import is_stable, unstable_intervals

__all__ = ["Criteria", "CRITERIA", "speed_sweeps", "first_stable_cycles", "shooting_branches", "NSComparison",
           "compare_ns", "fig9_velocity", "Fig9Record", "fig9_record", "NSBoundary", "ns_boundary", "TorusProbe",
           "torus_probe", "AmplitudeRatios", "amplitude_ratios"]


@dataclass(frozen=True)
class Criteria(Checked):
    """Settings of chapter 5's checks that do not change with the quality.

    Raises
    ------
    ValueError
        For a setting out of range (``fig9_digits`` an integer in [0, 15], the others positive), named.

    Attributes
    ----------
    ns_tolerance : float
        Largest difference of a shooting and a collocation Neimark-Sacker velocity, as a fraction of
        the shooting step (-).
    V_end_slack : float
        Slack (m/s) with which the last velocity of a shooting branch may reach the sweep's end.
    fig9_digits : int
        Decimals to which the velocity of Fig. 9 (the middle of a torus range) is rounded.
    n_beats : float
        Beats of the amplitude drawn in Fig. 9's time series.
    n_section_beats : float
        Multiple of that window over which Fig. 9's Poincaré section is collected.
    dt_fig9 : float
        Output step of Fig. 9's time series (s).
    n_zoom_returns : float
        Returns to the section shown in the zoom of Fig. 9's time series.
    section_tolerance : float
        Largest ``|psi|`` (rad) of a section point.
    probe_inside : float
        The probe's first velocity lies this many times the Neimark-Sacker point's distance from the
        stability boundary inside the unstable range (-).
    probe_beyond : float
        Its second velocity lies this fraction of that distance beyond the boundary (-).
    probe_enlarge : float
        Factor on the engine's cycle at the Neimark-Sacker point that starts the probe (-).
    probe_transients : float
        Classifier transients the probe spends at each velocity before its windows (-).
    """

    ns_tolerance: float = setting(POSITIVE, 0.25)
    V_end_slack: float = setting(POSITIVE, 1e-9)
    fig9_digits: int = setting(integer(0, 15), 1)
    n_beats: float = setting(POSITIVE, 4.0)
    n_section_beats: float = setting(POSITIVE, 10.0)
    dt_fig9: float = setting(POSITIVE, 0.02)
    n_zoom_returns: float = setting(POSITIVE, 8.0)
    section_tolerance: float = setting(POSITIVE, 1e-8)
    probe_inside: float = setting(POSITIVE, 2.0)
    probe_beyond: float = setting(POSITIVE, 0.25)
    probe_enlarge: float = setting(POSITIVE, 1.02)
    probe_transients: float = setting(POSITIVE, 3.0)


#: The chapter's settings.
CRITERIA = Criteria()


def speed_sweeps(p: Params, k_nl: Sequence[float], V: ArrayLike, x0: ArrayLike, preset: sim.SweepSettings,
                 jobs: int | None = None) -> dict[float, tuple[sim.SweepRun, ...]]:
    """Velocity sweeps (:func:`shimmylib.analyses.simulate.velocity_sweep`) of ``p`` at each ``k_nl``,
    in each of ``preset.directions`` (``"up"`` over ``V``, ``"down"`` over it reversed), on ``jobs``
    processes.

    Returns
    -------
    dict
        k_nl -> one sweep per direction, in the order of ``preset.directions``.
    """
    check_params(p)
    V = np.asarray(V, dtype=float)
    grids = {"up": V, "down": V[::-1]}
    calls = [dict(p=p.replace(k_nl=k), V=grids[d], x0=x0, settings=preset.classify, progress=False)
             for k in k_nl for d in preset.directions]
    runs = iter(fan_out(sim.velocity_sweep, calls, jobs=jobs))
    return {k: tuple(next(runs) for _ in preset.directions) for k in k_nl}


def first_stable_cycles(sweeps: Mapping[float, Sequence[sim.SweepRun]]) -> dict[float, int]:
    """For each k_nl, the index of the first periodic run of its first (upward) sweep; k_nl without one
    are left out."""
    first = {k: np.flatnonzero(runs[0].of_kind(Kind.PERIODIC)) for k, runs in sweeps.items()}
    return {k: int(i[0]) for k, i in first.items() if i.size}


def shooting_branches(p: Params, sweeps: Mapping[float, Sequence[sim.SweepRun]], V_end: float,
                      dV: float, jobs: int | None = None, criteria: Criteria = CRITERIA
                      ) -> dict[float, sim.ShootingBranch]:
    """The cycles of each k_nl followed by shooting (:func:`shimmylib.analyses.simulate.cycle_branch`)
    in steps of ``dV`` up to ``V_end``, from the first stable cycle of its upward sweep."""
    check_params(p)
    first = first_stable_cycles(sweeps)
    calls = [dict(p=p.replace(k_nl=k), x_start=sweeps[k][0].x_end[i],
                  V=np.arange(sweeps[k][0].V[i], V_end + criteria.V_end_slack, dV), progress=False)
             for k, i in first.items()]
    return dict(zip(first, fan_out(sim.cycle_branch, calls, jobs=jobs)))


@dataclass(frozen=True)
class NSComparison:
    """Neimark-Sacker points by shooting and by collocation, side by side.

    Attributes
    ----------
    pairs : list of (k_nl, V_shooting, V_collocation)
        Each shooting point with the nearest collocation point (NaN if none).
    n_covered : int
        Collocation points within the V span on which a shooting branch converged.
    worst : float
        Largest ``|V_shooting - V_collocation|`` (m/s; NaN without pairs).
    tolerance : float
        The allowed difference (m/s).
    agrees : bool
        As many pairs as covered points (at least one) and ``worst <= tolerance``.
    """

    pairs: list[tuple[float, float, float]]
    n_covered: int
    worst: float
    tolerance: float
    agrees: bool


def compare_ns(ns_points: Mapping[float, Sequence], shooting: Mapping[float, sim.ShootingBranch],
               dV: float, criteria: Criteria = CRITERIA) -> NSComparison:
    """Compare the located collocation NS points (``ns_points``: k_nl -> special points with ``.V``)
    with those of the shooting branches (``shooting``, step ``dV``)."""
    ns_shooting = {k: sim.neimark_sacker_velocities(b) for k, b in shooting.items()}
    pairs = [(k, float(v), min((s.V for s in ns_points[k]), key=lambda w: abs(w - v), default=np.nan))
             for k, vs in ns_shooting.items() for v in vs]
    spans = {k: b.V[b.converged] for k, b in shooting.items() if b.converged.any()}
    covered = [s.V for k, Vc in spans.items() for s in ns_points[k] if Vc.min() <= s.V <= Vc.max()]
    worst = max((abs(v - w) for _, v, w in pairs), default=np.nan)
    tolerance = criteria.ns_tolerance * dV
    return NSComparison(pairs=pairs, n_covered=len(covered), worst=worst, tolerance=tolerance,
                        agrees=bool(len(pairs) == len(covered) > 0 and worst <= tolerance))


def fig9_velocity(torus_V: ArrayLike, criteria: Criteria = CRITERIA) -> float:
    """The velocity of Fig. 9: the middle of the torus velocities ``torus_V`` (m/s), rounded to
    ``criteria.fig9_digits`` decimals.

    Raises
    ------
    ValueError
        If ``torus_V`` is empty.
    """
    torus_V = np.asarray(torus_V, dtype=float)
    if not torus_V.size:
        raise ValueError("torus_V is empty: no torus to draw")
    return round(0.5 * (torus_V.min() + torus_V.max()), criteria.fig9_digits)


@dataclass(frozen=True)
class Fig9Record:
    """The quasiperiodic motion of Fig. 9 after its transient.

    Attributes
    ----------
    traj : Trajectory
        ``criteria.n_beats`` beats of the amplitude from the classified run's end.
    t_section, section : arrays (k,), (5, k)
        Crossings of the section over ``criteria.n_section_beats`` times as long.
    beats : tuple of arrays
        The envelope of psi (:func:`shimmylib.analyses.simulate.envelope`).
    zoom : (float, float)
        The time window (s) of ``criteria.n_zoom_returns`` returns.
    on_section : bool
        Every crossing has ``|psi|`` below ``criteria.section_tolerance`` and psi_dot > 0.
    """

    traj: object = field(repr=False)
    t_section: np.ndarray = field(repr=False)
    section: np.ndarray = field(repr=False)
    beats: tuple = field(repr=False)
    zoom: tuple[float, float]
    on_section: bool

    @property
    def psi(self) -> np.ndarray:
        """The yaw angle psi (rad) along ``traj``, shape ``(m,)``."""
        return self.traj.x[STATE_NAMES.index("psi")]


def fig9_record(p: Params, V: float, attractor: Attractor, criteria: Criteria = CRITERIA) -> Fig9Record:
    """Record Fig. 9's motion from the end of its classified run ``attractor`` (a quasiperiodic one,
    whose ``frequencies`` are the return and the modulation frequency, Hz)."""
    check_params(p)
    f_return, f_mod = attractor.frequencies
    window = criteria.n_beats / f_mod
    traj = sim.simulate(p, V, attractor.x_end, window, dt=criteria.dt_fig9)
    t_sec, P = sim.poincare_section(p, V, attractor.x_end, criteria.n_section_beats * window)
    return Fig9Record(traj=traj, t_section=t_sec, section=P, beats=sim.envelope(traj.t, traj.x[0]),
                      zoom=(0.0, criteria.n_zoom_returns / f_return),
                      on_section=bool(np.max(np.abs(P[0])) < criteria.section_tolerance and np.all(P[1] > 0)))


@dataclass(frozen=True)
class NSBoundary:
    """The Neimark-Sacker points and locus against the upper stability boundary.

    Attributes
    ----------
    V_H : float
        The upper stability boundary (m/s; k_nl enters only the cubic terms).
    in_stable : dict
        k_nl -> the engine's NS points where rest is stable.
    crossings : list of Crossing
        The locus' crossings of ``V_H``.
    ends : list of float
        Their k_nl.
    spans : list of (float or None, float or None)
        The k_nl spans of the locus beyond ``V_H`` (None: an end of the computed locus).
    """

    V_H: float
    in_stable: dict
    crossings: list
    ends: list[float]
    spans: list[tuple[float | None, float | None]]

    def first_in_stable(self, k_nl: float):
        """The first, in branch order, of the engine's NS points at ``k_nl`` where rest is stable (a
        :class:`~shimmylib.analyses.limit_cycles.CyclePoint`), or None if there is none."""
        return next(iter(self.in_stable.get(k_nl, ())), None)


def ns_boundary(p: Params, ns_points: Mapping[float, Sequence], quality: str) -> NSBoundary:
    """Where the NS points of ``ns_points`` (k_nl -> points) and chapter 4's NS locus
    (:func:`shimmylib.analyses.limit_cycles.paper_ns_locus`) lie against the upper stability boundary."""
    V_H = unstable_intervals(p)[0][1]
    in_stable = {k: [s for s in pts if is_stable(p.replace(k_nl=k), s.V)] for k, pts in ns_points.items()}
    locus = lc.paper_ns_locus(p, quality)
    crossings = lc.crossings(locus, V_H)
    return NSBoundary(V_H=V_H, in_stable=in_stable, crossings=crossings, ends=[c.k_nl for c in crossings],
                      spans=lc.locus_spans_beyond(locus, V_H))


@dataclass(frozen=True)
class TorusProbe:
    """A torus looked for beside the stable straight run, beyond a Neimark-Sacker point.

    Attributes
    ----------
    V_ns, V_in, V_probe : float
        The NS point, the velocity inside the unstable range where the torus is first reached, and the
        probed velocity beyond the boundary (m/s).
    windows : SectionWindows
        The spread of psi_dot at the section in consecutive windows at ``V_probe``.
    t_window : float
        Length of a window (s).
    limit : float
        The extrapolated spread (rad/s).
    torus : bool
        Whether a torus persists.
    rest_stable : bool
        Whether rest is stable at ``V_probe``.
    """

    V_ns: float
    V_in: float
    V_probe: float
    windows: sim.SectionWindows = field(repr=False)
    t_window: float
    limit: float
    torus: bool
    rest_stable: bool


def torus_probe(p: Params, ns_point, V_H: float, preset: sim.SweepSettings, criteria: Criteria = CRITERIA
                ) -> TorusProbe:
    """Look for a torus at a velocity beyond ``V_H`` where rest is stable, from the engine's cycle at
    the NS point ``ns_point`` (its ``.V`` beyond ``V_H``, its ``.orbit`` a collocation orbit of ``p``)
    enlarged by ``criteria.probe_enlarge``: first inside the unstable range, then beyond it, each for
    ``criteria.probe_transients`` classifier transients, then in three windows of the classifier's
    record time (:func:`shimmylib.analyses.simulate.section_windows`)."""
    check_params(p)
    X = ns_point.orbit.collocation(p).split(ns_point.orbit.u)[0]
    distance = ns_point.V - V_H
    V_in = V_H - criteria.probe_inside * distance
    V_probe = V_H + criteria.probe_beyond * distance
    t_window = preset.classify.t_record
    windows = sim.section_windows(functools.partial(sim.shimmy_flow, p), [V_in, V_probe],
                                  criteria.probe_enlarge * X[0],
                                  criteria.probe_transients * preset.classify.t_transient, t_window)
    return TorusProbe(V_ns=ns_point.V, V_in=V_in, V_probe=V_probe, windows=windows, t_window=t_window,
                      limit=windows.limit(), torus=windows.torus(), rest_stable=bool(is_stable(p, V_probe)))


@dataclass(frozen=True)
class AmplitudeRatios:
    """Torus amplitudes (max ``|psi|``) against cycle amplitudes.

    Attributes
    ----------
    worst : float
        Largest torus / unstable-cycle ratio at the same V (NaN if none compared).
    k_worst, V_worst : float
        Where it is.
    n_compared, n_tori : int
        Tori with a finite ratio, and all tori.
    nearest : float
        Largest torus / neighbouring stable cycle ratio of a sweep (NaN if none).
    k_nearest, V_torus, V_cycle : float
        Where it is: k_nl, the torus' and the cycle's velocity.
    """

    worst: float
    k_worst: float
    V_worst: float
    n_compared: int
    n_tori: int
    nearest: float
    k_nearest: float
    V_torus: float
    V_cycle: float


def amplitude_ratios(sweeps: Mapping[float, Sequence[sim.SweepRun]], branches: Mapping[float, object],
                     torus_points: Sequence[tuple[float, float]]) -> AmplitudeRatios:
    """Compare every torus ``(k_nl, V)`` of ``torus_points`` with the unstable cycle of ``branches``
    (k_nl -> continuation branch) at the same V, and every torus of a sweep with the stable cycle at
    its neighbouring periodic grid velocity (:func:`shimmylib.analyses.simulate.neighbour_cycle_ratios`)."""
    ratio = {(k, v): sim.torus_amplitude(sweeps[k], v) / sim.unstable_cycle_amplitude(branches[k], v)
             for k, v in torus_points}
    finite = {key: r for key, r in ratio.items() if np.isfinite(r)}
    (k_w, V_w), worst = max(finite.items(), key=lambda item: item[1]) if finite else ((np.nan, np.nan), np.nan)
    nearest = [(r, k, V_t, V_c) for k, runs in sweeps.items() for run in runs
               for r, V_t, V_c in sim.neighbour_cycle_ratios(run)]
    r_n, k_n, V_nt, V_nc = max(nearest) if nearest else (np.nan,) * 4
    return AmplitudeRatios(worst=float(worst), k_worst=k_w, V_worst=V_w, n_compared=len(finite),
                           n_tori=len(ratio), nearest=float(r_n), k_nearest=k_n, V_torus=V_nt, V_cycle=V_nc)
