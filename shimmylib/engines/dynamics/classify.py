"""What a trajectory settles on: classification of attractors for any autonomous vector field.

:func:`classify_attractor` takes a :class:`~shimmylib.engines.dynamics.flows.Flow` and a Poincaré
:class:`~shimmylib.engines.dynamics.sections.Section` and decides what the trajectory from a given
state settles on after its transient, within a wall-clock budget.

How the classifier decides
--------------------------
1. Integrate ``t_transient``; a trajectory that leaves the box ``|x|_inf <= bound`` (or whose field
   stops being finite) is *divergent*. A run that exhausts the budget (``max_seconds`` for the whole
   classification, ``max_steps`` per integration) or whose solver fails is *undecided*, with the
   integration's :class:`~shimmylib.engines.dynamics.flows.Status` in :attr:`Attractor.status`.
2. Record ``t_record`` more: uniform samples, section crossings ``P_0, P_1, ...`` (located by the
   solver's event root finding) and the extrema of the observable ``x[observable]``.

   * *equilibrium* if the recorded trajectory stays within ``eq_tol`` of its end point;
   * *periodic* with ``k`` returns if ``max_j |P_{j+k} - P_j| <= periodic_tol * scale`` for the
     smallest ``k <= max_returns``; the period is the time of ``k`` returns;
   * if the section points (or, without crossings, the samples) are still contracting (the last
     quarter of the record spans less than ``contraction`` times the first quarter), the record is
     repeated from where it ended, up to ``max_extensions`` times; then the verdict is *undecided*.
3. Otherwise the largest Lyapunov exponent ``lambda_1`` is estimated (:func:`largest_lyapunov`: a
   tangent vector integrated with the exact Jacobian) and the section points are tested for lying on
   a curve (:func:`curve_test`).

   * *chaotic* if ``lambda_1 T_return > lyap_tol`` and ``lambda_1`` exceeds three standard errors;
   * *quasiperiodic* if ``|lambda_1| T_return <= lyap_tol`` and the points lie on a curve which
     they go round at least ``min_turns`` times (a recurrent, non-periodic orbit of zero exponent on
     an invariant closed curve: a two-frequency torus). The
     frequencies are the return frequency ``1 / T_return`` and ``rho / T_return`` with ``rho`` the
     rotation number of the section map (defined modulo the return frequency, folded to [0, 1/2]);
   * *undecided* otherwise, with the conflicting evidence in ``reason``.

The curve test alone does not separate a torus from a strongly dissipative chaotic attractor (the
Lorenz section is also thin); the Lyapunov exponent does.

Every decision keeps its evidence in :attr:`Attractor.evidence`; results are deterministic (the
tangent vector is drawn from a seeded generator).
"""

from __future__ import annotations

import dataclasses
import enum
import math
import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike
from scipy.signal import find_peaks
from scipy.spatial import cKDTree

from ..presets import POSITIVE, Checked, integer, positive, setting
from .flows import Budget, Flow, Status, Trajectory, integrate
from .lyapunov import largest_lyapunov
from .sections import Section, observed

__all__ = ["Kind", "KINDS", "ClassifySettings", "Attractor", "classify_attractor", "spectrum_peaks", "curve_test"]


class Kind(enum.StrEnum):
    """What a trajectory settles on (a string enum: ``Kind.PERIODIC == "periodic"``)."""

    EQUILIBRIUM = "equilibrium"
    PERIODIC = "periodic"
    QUASIPERIODIC = "quasiperiodic"
    CHAOTIC = "chaotic"
    DIVERGENT = "divergent"
    UNDECIDED = "undecided"


KINDS: tuple[str, ...] = tuple(k.value for k in Kind)


# --------------------------------------------------------------------------- evidence helpers
def spectrum_peaks(t: np.ndarray, y: np.ndarray, n_peaks: int = 6,
                   rel_height: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Strongest peaks of the amplitude spectrum of a uniformly sampled signal.

    Hann window, mean removed; each peak frequency is refined by a parabola through the logarithm
    of the three bins around it. Returns ``(frequencies, amplitudes)``, both ``(k,)`` with
    ``k <= n_peaks``, frequencies in cycles per time unit, amplitudes relative to the largest peak.
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    if t.size < 16 or not np.allclose(np.diff(t), t[1] - t[0], rtol=1e-6):
        raise ValueError("spectrum_peaks needs at least 16 uniformly spaced samples")
    dt = t[1] - t[0]
    mag = np.abs(np.fft.rfft((y - y.mean()) * np.hanning(y.size)))
    if mag.max() == 0:
        return np.empty(0), np.empty(0)
    idx, _ = find_peaks(mag, height=rel_height * mag.max())
    if idx.size == 0:
        return np.empty(0), np.empty(0)
    idx = idx[np.argsort(mag[idx])[::-1][:n_peaks]]
    lm = np.log(np.maximum(mag, 1e-300))
    a, b, c = lm[idx - 1], lm[idx], lm[np.minimum(idx + 1, mag.size - 1)]
    denom = a - 2 * b + c
    shift = np.where(denom != 0, 0.5 * (a - c) / np.where(denom != 0, denom, 1), 0.0)
    freqs = (idx + shift) / (y.size * dt)
    return freqs, mag[idx] / mag[idx].max()


def curve_test(points: np.ndarray, neighbours: int = 4) -> dict[str, float]:
    """Whether section points ``(k, d)`` lie on a curve, and the rotation number of their sequence.

    Returns a dict with

    * ``thickness``: median over the points of ``s_2 / s_1``, the ratio of the two largest singular
      values of each point's ``neighbours`` nearest neighbours (centred). Points sampled densely on a
      smooth curve give a small value (of order curvature times spacing); a cloud filling an area or
      a volume gives a value of order one.
    * ``rotation``: the dominant frequency, in cycles per return, of the sequence of the points'
      first principal coordinate; for points on an invariant circle it is the rotation number of the
      section map folded to ``[0, 1/2]``.

    Neither test needs the curve to be convex or star-shaped.
    """
    P = np.asarray(points, dtype=float)
    k = P.shape[0]
    if P.ndim != 2 or k < 2 * neighbours:
        raise ValueError(f"curve_test needs at least {2 * neighbours} points of shape (k, d)")
    Y = P - P.mean(axis=0)
    _, idx = cKDTree(Y).query(Y, k=neighbours + 1)
    local = Y[idx] - Y[idx].mean(axis=1, keepdims=True)  # (k, neighbours + 1, d)
    sv = np.linalg.svd(local, compute_uv=False)
    thickness = float(np.median(sv[:, 1] / np.where(sv[:, 0] > 0, sv[:, 0], 1.0)))
    u = Y @ np.linalg.svd(Y, full_matrices=False)[2][0]
    freq, _ = spectrum_peaks(np.arange(k, dtype=float), u, n_peaks=1)
    return {"thickness": thickness, "rotation": float(freq[0]) if freq.size else math.nan}


# --------------------------------------------------------------------------- classification
@dataclass(frozen=True)
class ClassifySettings(Checked):
    """Numerical settings of :func:`classify_attractor` (times in the system's time unit).

    Attributes
    ----------
    t_transient, t_record, t_lyap : float
        Transient discarded; record length (repeated up to ``max_extensions`` times while the
        motion still contracts); length of the Lyapunov estimate.
    t_renorm : float
        Renormalisation interval of the tangent vector.
    lyap_rtol, lyap_atol : float
        Solver tolerances of the Lyapunov run (the exponent needs far less accuracy than the
        section points).
    dt_sample : float
        Uniform sampling step of the record (spectrum, amplitude).
    max_extensions : int
        How many times a contracting record is repeated before giving up (0 or more).
    method, rtol, atol : solver settings.
    max_seconds : float
        Wall-clock budget of the whole classification (s).
    max_steps : int
        Step budget of each integration.
    bound : float
        Escape box ``|x|_inf <= bound`` (may be infinite); leaving it means divergence.
    eq_tol : float
        Equilibrium: recorded states within ``eq_tol * max(1, |x_end|_inf)`` of the end state.
    periodic_tol : float
        Periodicity: ``|P_{j+k} - P_j|_inf <= periodic_tol * scale`` (scale: largest recorded range).
    max_returns : int
        Longest period tried, in section returns.
    min_points : int
        Fewest section points needed for a quasiperiodic or chaotic verdict (at least 16: the curve
        test needs them).
    contraction : float
        A record whose last quarter spans less than ``contraction`` times its first quarter still
        contracts.
    lyap_tol : float
        ``|lambda_1| T_return`` below this counts as zero, above it as positive.
    curve_tol : float
        Largest :func:`curve_test` thickness accepted for points on a curve.
    min_turns : float
        A torus verdict needs the section points to go round their curve at least this often
        (rotation number times number of points): fewer turns cannot tell recurrence on a closed
        curve from a slow drift along an arc.
    seed : int
        Seed of the tangent vector.
    """

    t_transient: float = setting(POSITIVE, 200.0)
    t_record: float = setting(POSITIVE, 200.0)
    t_lyap: float = setting(POSITIVE, 200.0)
    t_renorm: float = setting(POSITIVE, 1.0)
    lyap_rtol: float = 1e-6
    lyap_atol: float = 1e-8
    dt_sample: float = setting(POSITIVE, 0.02)
    max_extensions: int = setting(integer(0, math.inf), 3)
    method: str = "DOP853"
    rtol: float = 1e-8
    atol: float = 1e-10
    bound: float = setting(positive(finite=False), 1e3)
    eq_tol: float = 1e-6
    periodic_tol: float = 1e-5
    max_returns: int = setting(integer(1, math.inf), 8)
    min_points: int = setting(integer(16), 32)
    contraction: float = 0.95
    lyap_tol: float = 0.02
    curve_tol: float = 0.25
    min_turns: float = 2.0
    seed: int = 0
    max_seconds: float = setting(POSITIVE, 600.0)
    max_steps: int = setting(integer(1, math.inf), 1_000_000)

    def __post_init__(self) -> None:
        """Each field's rule (naming it), then: ``t_record`` holds at least 16 samples of ``dt_sample``."""
        super().__post_init__()
        if self.dt_sample * 16 > self.t_record:
            raise ValueError("t_record must hold at least 16 samples of dt_sample")

    def replace(self, **changes) -> "ClassifySettings":
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Attractor:
    """What a trajectory settles on.

    Attributes
    ----------
    kind : Kind
        One of :class:`Kind` (a string enum).
    amplitude : float
        Largest ``|x[observable]|`` on the recorded attractor (NaN if divergent).
    period : float
        Period for ``kind == 'periodic'``, else NaN.
    frequencies : tuple of float
        ``(1/period,)`` if periodic; ``(f_return, rho f_return)`` if quasiperiodic; the mean return
        frequency if chaotic; empty otherwise.
    reason : str
        Why this verdict, in words, with the deciding numbers.
    lyapunov : float
        Largest Lyapunov exponent estimate (NaN when not needed for the verdict).
    x_end : ndarray (n,)
        Last state, to start the next run of a sweep from.
    section : ndarray (n, k)
        Section points of the last record.
    t_settled : float
        Time integrated before the last record (transient plus extensions).
    evidence : dict
        The numbers behind the verdict (section spread, mismatches, curve fit, spectrum peaks, ...).
    status : Status
        Verdict of the integration that decided (COMPLETED for a normal classification; DIVERGED,
        BUDGET_EXCEEDED or SOLVER_FAILURE when a run stopped early).
    """

    kind: Kind
    amplitude: float
    period: float
    frequencies: tuple
    reason: str
    lyapunov: float
    x_end: np.ndarray
    section: np.ndarray
    t_settled: float
    evidence: dict = field(default_factory=dict)
    status: Status = Status.COMPLETED


def classify_attractor(flow: Flow, x0: ArrayLike, section: Section, settings: ClassifySettings | None = None,
                       observable: str | None = None) -> Attractor:
    """Classify the attractor reached from ``x0`` (see the module docstring for the rules).

    Parameters
    ----------
    flow : Flow
        The system; its Jacobian is needed only when a Lyapunov exponent is.
    x0 : array_like (n,)
        Initial state.
    section : Section
        Poincaré section used for returns, periodicity and the closed-curve test.
    settings : ClassifySettings, optional
    observable : str, optional
        The name of the state whose largest absolute value is the amplitude (default: the first state).

    Returns
    -------
    Attractor
    """
    s = settings or ClassifySettings()
    observable = observed(flow, observable)
    section.position(flow)  # a section state the flow lacks is refused before integrating
    opts = dict(method=s.method, rtol=s.rtol, atol=s.atol, bound=s.bound,
                budget=Budget.shared(s.max_seconds, s.max_steps))
    traj = integrate(flow, x0, (0.0, s.t_transient), t_eval=[s.t_transient], **opts)
    t_settled = s.t_transient
    for extension in range(s.max_extensions + 1):
        if traj.status is not Status.COMPLETED:
            return _failed(traj, t_settled, flow.n)
        rec = _record(flow, traj.x_last, t_settled, s, section, observable, opts)
        if rec["traj"].status is not Status.COMPLETED:
            return _failed(rec["traj"], t_settled + s.t_record, flow.n)
        verdict = _periodic_or_equilibrium(rec, s)
        if verdict is not None or not rec["contracting"]:
            break
        traj, t_settled = rec["traj"], t_settled + s.t_record
    rec["evidence"]["extensions"] = extension
    if verdict is not None:
        return verdict
    if rec["contracting"]:
        return _attractor(rec, Kind.UNDECIDED, t_settled,
                          f"still contracting after {t_settled + s.t_record:g} time units "
                          f"(last/first quarter spread {rec['evidence']['contraction']:.3g}); "
                          "a weakly attracting equilibrium or cycle is likely")
    return _recurrent(flow, rec, s, t_settled, opts)


def _failed(traj: Trajectory, t_settled: float, n: int) -> Attractor:
    """Verdict of a run that escaped, ran out of budget or whose solver failed."""
    kind = Kind.DIVERGENT if traj.diverged else Kind.UNDECIDED
    reason = f"{traj.status.value} at t = {traj.t_last:.6g}: {traj.message}"
    return Attractor(kind, math.nan, math.nan, (), reason, math.nan, traj.x_last, np.empty((n, 0)), t_settled,
                     status=traj.status)


def _record(flow: Flow, x0: np.ndarray, t0: float, s: ClassifySettings, section: Section,
            observable: int, opts: dict) -> dict:
    """One record: samples, section points, extrema of the observable, and the contraction test."""
    def extremum(t: float, x: np.ndarray) -> float:
        return flow.fun(t, x)[observable]

    t_eval = t0 + np.arange(int(math.floor(s.t_record / s.dt_sample)) + 1) * s.dt_sample
    traj = integrate(flow, x0, (t0, t_eval[-1]), t_eval=t_eval, events=[section.event(flow), extremum], **opts)
    ts, P = traj.t_events[0], traj.x_events[0]
    x = traj.x
    scale = float(np.max(np.ptp(x, axis=1))) if x.size else 0.0
    extrema = traj.x_events[1][:, observable] if traj.x_events[1].size else np.empty(0)
    amplitude = float(np.max(np.abs(np.concatenate([x[observable], extrema])))) if x.size else math.nan
    points = P if P.shape[0] >= 8 else x.T
    quarter = points.shape[0] // 4
    spread = [float(np.max(np.ptp(part, axis=0))) for part in (points[:quarter], points[-quarter:])]
    ratio = spread[1] / spread[0] if spread[0] > 0 else 1.0
    evidence = {"n_section": int(P.shape[0]), "scale": scale, "contraction": ratio,
                "section_spread": spread[1] / scale if scale > 0 else 0.0}
    return {"traj": traj, "t_sec": ts, "P": P, "scale": scale, "amplitude": amplitude,
            "contracting": ratio < s.contraction, "evidence": evidence, "observable": observable}


def _attractor(rec: dict, kind: Kind, t_settled: float, reason: str, *, period: float = math.nan,
               frequencies: tuple = (), lyapunov: float = math.nan) -> Attractor:
    return Attractor(kind, rec["amplitude"], period, tuple(float(f) for f in frequencies), reason, lyapunov,
                     rec["traj"].x_last.copy(), rec["P"].T.copy(), t_settled, dict(rec["evidence"]))


def _periodic_or_equilibrium(rec: dict, s: ClassifySettings) -> Attractor | None:
    x = rec["traj"].x
    x_end = x[:, -1]
    distance = float(np.max(np.abs(x - x_end[:, None])))
    rec["evidence"]["equilibrium_distance"] = distance
    t_settled = rec["traj"].t[0]
    if distance <= s.eq_tol * max(1.0, float(np.max(np.abs(x_end)))):
        rec["amplitude"] = float(abs(x_end[rec["observable"]]))
        return _attractor(rec, Kind.EQUILIBRIUM, t_settled,
                          f"the record stays within {distance:.2g} of its end state")
    P, ts = rec["P"], rec["t_sec"]
    mismatch = []
    for k in range(1, s.max_returns + 1):
        if P.shape[0] < 2 * k + 2:
            break
        mismatch.append(float(np.max(np.abs(P[k:] - P[:-k]))) / rec["scale"])
        if mismatch[-1] <= s.periodic_tol:
            m = (P.shape[0] - 1) // k
            period = (ts[m * k] - ts[0]) / m
            rec["evidence"]["mismatch"] = mismatch
            return _attractor(rec, Kind.PERIODIC, t_settled,
                              f"section points repeat after {k} return(s) to {mismatch[-1]:.2g} "
                              f"of the attractor size", period=period, frequencies=(1.0 / period,))
    rec["evidence"]["mismatch"] = mismatch
    return None


def _recurrent(flow: Flow, rec: dict, s: ClassifySettings, t_settled: float, opts: dict) -> Attractor:
    """Quasiperiodic, chaotic or undecided, from the Lyapunov exponent and the section's shape."""
    P, ts = rec["P"], rec["t_sec"]
    ev = rec["evidence"]
    if P.shape[0] < s.min_points:
        return _attractor(rec, Kind.UNDECIDED, t_settled,
                          f"only {P.shape[0]} section crossings in the record (need {s.min_points}); "
                          "the section may miss the attractor or the record is too short")
    T_ret = float(np.mean(np.diff(ts)))
    freqs, amps = spectrum_peaks(rec["traj"].t, rec["traj"].x[rec["observable"]])
    ev.update(return_time=T_ret, spectrum_frequencies=freqs.tolist(), spectrum_amplitudes=amps.tolist())
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        estimate = largest_lyapunov(flow, rec["traj"].x_last, s.t_lyap, t_renorm=s.t_renorm, seed=s.seed,
                                    method=s.method, rtol=s.lyap_rtol, atol=s.lyap_atol, bound=s.bound,
                                    budget=opts["budget"])
    lam, err = estimate.exponent, estimate.stderr
    curve = curve_test(P)
    ev.update(lyapunov_stderr=err, lyapunov_per_return=lam * T_ret, curve=curve)
    lam_ret = lam * T_ret
    if estimate.status is not Status.COMPLETED:
        verdict = _attractor(rec, Kind.UNDECIDED, t_settled, f"the Lyapunov run stopped: {estimate.status.value}, "
                             f"{estimate.message}")
        return dataclasses.replace(verdict, status=estimate.status)
    if lam_ret > s.lyap_tol and lam > 3 * err:
        return _attractor(rec, Kind.CHAOTIC, t_settled,
                          f"largest Lyapunov exponent {lam:.4g} +- {err:.2g} is positive "
                          f"({lam_ret:.3g} per return)", frequencies=(1.0 / T_ret,), lyapunov=lam)
    turns = curve["rotation"] * P.shape[0]
    ev["turns"] = turns
    if abs(lam_ret) <= s.lyap_tol and curve["thickness"] <= s.curve_tol and turns >= s.min_turns:
        f1 = 1.0 / T_ret
        return _attractor(rec, Kind.QUASIPERIODIC, t_settled,
                          f"largest Lyapunov exponent {lam:.3g} +- {err:.2g} is zero within "
                          f"{s.lyap_tol:g} per return and the {P.shape[0]} section points lie on a curve "
                          f"(thickness {curve['thickness']:.2g}, rotation number {curve['rotation']:.4f})",
                          frequencies=(f1, curve["rotation"] * f1), lyapunov=lam)
    return _attractor(rec, Kind.UNDECIDED, t_settled,
                      f"conflicting evidence: Lyapunov exponent {lam:.3g} +- {err:.2g} "
                      f"({lam_ret:.3g} per return), curve thickness {curve['thickness']:.2g}, "
                      f"{turns:.3g} turns round the curve; "
                      f"not periodic up to {s.max_returns} returns", lyapunov=lam)
