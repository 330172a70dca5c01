"""Chapter 4's experiment: the cycle branches of Figs. 3c, 7 and 8, their loci and the paper's numbers.

* :func:`wheel_alone`, the branch of the wheel without absorber between its Hopf points (Fig. 3c),
  with the normal-form curves at both ends (:class:`WheelAlone`);
* :func:`hopf_curves`, the normal-form amplitude next to Hopf points;
* :func:`arrival_errors`, how far each branch from the lower Hopf point ends from the upper one;
* :func:`paper_numbers`, the folds, the closing of the right unsafe region, the cusp of cycles and the
  top of the NS locus of Sect. 4.3 (:class:`PaperNumbers`);
* :func:`unsafe_sweep`, the unsafe velocity ranges over a set of k_nl;
* :data:`CRITERIA`, the experiment's settings that are not resolution (:class:`Criteria`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from ..engines.presets import INTERVAL, POSITIVE, Checked, each, integer, setting
from ..models.parameters import Params, check_params
from . import hopf
from . import limit_cycles as lc

__all__ = ["Criteria", "CRITERIA", "THIN_HOPF", "hopf_curves", "fig7_normal_forms", "WheelAlone", "wheel_alone", "arrival_errors",
           "PaperNumbers", "paper_numbers", "unsafe_sweep", "ns_loci"]


@dataclass(frozen=True)
class Criteria(Checked):
    """Settings of chapter 4's experiment that do not change with the quality.

    Raises
    ------
    ValueError
        For a setting out of range (intervals with ``0 < lo < hi``, ``n_curve >= 2``, the others
        positive), named.

    Attributes
    ----------
    wheel_V_range : (float, float)
        V range (m/s) of the wheel-alone branch.
    wheel_ds_max : float
        Its largest arclength step.
    wheel_low_end, wheel_high_start : float
        The normal-form curves of Fig. 3c run from the lower Hopf point to ``wheel_low_end`` and from
        ``wheel_high_start`` to the upper one (m/s).
    low_V, high_V : float
        "Low" and "high" towing speed of Fig. 3c's statement (m/s).
    low_over_high : float
        How many times larger the cycles at low speed must be.
    fig7_windows : ((float, float), (float, float))
        V windows (m/s) of Fig. 7 around the lower and the upper Hopf point.
    n_curve : int
        Points of a normal-form curve.
    arrival_tolerance : float
        Largest distance (m/s) of a branch's last cycle from the Hopf point it returns to.
    thin_amplitude : float
        Largest max ``|psi|`` (rad) of the thin interval's branch.
    """

    wheel_V_range: tuple[float, float] = setting(INTERVAL, (0.05, 120.0))
    wheel_ds_max: float = setting(POSITIVE, 2.0)
    wheel_low_end: float = setting(POSITIVE, 1.5)
    wheel_high_start: float = setting(POSITIVE, 40.0)
    low_V: float = setting(POSITIVE, 5.0)
    high_V: float = setting(POSITIVE, 50.0)
    low_over_high: float = setting(POSITIVE, 3.0)
    fig7_windows: tuple[tuple[float, float], tuple[float, float]] = setting(each(INTERVAL), ((0.6, 0.95), (4.0, 7.5)))
    n_curve: int = setting(integer(2), 300)
    arrival_tolerance: float = setting(POSITIVE, 1e-3)
    thin_amplitude: float = setting(POSITIVE, 5e-3)


#: The chapter's settings.
CRITERIA = Criteria()

#: Index of the thin unstable interval's lower end among the tuned wheel's Hopf points at the paper's
#: set-up (:func:`~shimmylib.analyses.hopf.hopf_points`, in V order: the main interval's two ends,
#: then the thin interval's): its branch of cycles starts there.
THIN_HOPF: int = 2


def hopf_curves(p: Params, points: Sequence[hopf.HopfPoint], spans: Sequence[tuple[float, float]],
                n: int = CRITERIA.n_curve) -> list[tuple[np.ndarray, np.ndarray, bool]]:
    """The normal-form amplitude (:func:`shimmylib.analyses.hopf.predicted_amplitude`) next to each
    Hopf point over its span ``(lo, hi)`` (m/s, ``n`` points): ``(V, max |psi|, stable)`` each, with
    ``stable`` true for a supercritical point (``l1 < 0``: its small cycles are stable)."""
    check_params(p)
    out = []
    for h, (lo, hi) in zip(points, spans):
        V = np.linspace(lo, hi, n)
        out.append((V, hopf.predicted_amplitude(p, h, V), bool(h.l1 < 0)))
    return out


@dataclass(frozen=True)
class WheelAlone:
    """The wheel without absorber (Fig. 3c).

    Attributes
    ----------
    hopf : list of shimmylib.analyses.hopf.HopfPoint
        Its two Hopf points, lower then upper.
    branch : CycleBranch
        The branch from the lower one.
    arrival : CyclePoint or None
        Where it returns to the equilibrium.
    curves : list of (V, amplitude, stable)
        The normal-form curves next to both Hopf points.
    low, high : float
        Largest max ``|psi|`` (rad) below ``criteria.low_V`` and above ``criteria.high_V``.
    larger_at_low : bool
        ``low > criteria.low_over_high * high``.
    """

    hopf: list
    branch: object = field(repr=False)
    arrival: object
    curves: list = field(repr=False)
    low: float
    high: float
    larger_at_low: bool


def wheel_alone(p: Params, quality: str, criteria: Criteria = CRITERIA) -> WheelAlone:
    """Fig. 3c for the wheel ``p`` (without absorber): its branch, end and normal forms."""
    points = hopf.hopf_points(p)
    branch = lc.cached_branch(p, lc.LOWEST_HOPF, criteria.wheel_V_range, quality, ds_max=criteria.wheel_ds_max)
    spans = [(points[0].V, criteria.wheel_low_end), (criteria.wheel_high_start, points[1].V)]
    curves = hopf_curves(p, points, spans, criteria.n_curve)
    low = float(branch.amplitude[branch.V < criteria.low_V].max())
    high = float(branch.amplitude[branch.V > criteria.high_V].max())
    return WheelAlone(hopf=points, branch=branch, arrival=branch.arrival(), curves=curves, low=low, high=high,
                      larger_at_low=bool(low > criteria.low_over_high * high))


def fig7_normal_forms(base: Params, k_nl: Sequence[float], criteria: Criteria = CRITERIA
                      ) -> list[dict[float, tuple[np.ndarray, np.ndarray, bool]]]:
    """Fig. 7's normal-form curves: for each window of ``criteria.fig7_windows`` (the i-th around the
    i-th Hopf point), k_nl -> ``(V, max |psi|, stable)`` of ``base`` with that cubic stiffness."""
    check_params(base, "base")
    out = []
    for i, window in enumerate(criteria.fig7_windows):
        curves = {}
        for k in k_nl:
            p = base.replace(k_nl=k)
            curves[k] = hopf_curves(p, [hopf.hopf_points(p)[i]], [window], criteria.n_curve)[0]
        out.append(curves)
    return out


def arrival_errors(branches: Mapping[float, object], V_hopf: float) -> tuple[dict[float, float], float]:
    """For each branch (k_nl -> CycleBranch) its last V minus ``V_hopf`` (NaN if it does not return),
    and the largest magnitude."""
    arrival = {k: b.arrival() for k, b in branches.items()}
    error = {k: e.V - V_hopf if e else np.nan for k, e in arrival.items()}
    return error, float(np.nanmax(np.abs(list(error.values()))))


@dataclass(frozen=True)
class PaperNumbers:
    """The numbers of Sect. 4.3.

    Attributes
    ----------
    f_left, f_right : float
        The folds of cycles of the linear absorber (m/s).
    f_bautin : float
        The right fold at the Bautin stiffness (m/s).
    close : Crossing
        The right fold locus' crossing of the upper Hopf velocity.
    k_close : float
        Its k_nl: where the right unsafe region closes.
    k_interpolated : float
        The linear interpolation between the curve points on either side of the crossing.
    k_cusp : float
        The turning point of the right fold locus (cusp of cycles).
    k_ns : float
        The top of the NS locus.
    """

    f_left: float
    f_right: float
    f_bautin: float
    close: object
    k_close: float
    k_interpolated: float
    k_cusp: float
    k_ns: float


def paper_numbers(branches: Mapping[float, object], right_fold_locus, ns_locus, V_up: float,
                  k_bautin: float) -> PaperNumbers:
    """The numbers of Sect. 4.3 from the branches (k_nl -> CycleBranch, with 0 and ``k_bautin``), the
    right fold locus of the linear absorber, the NS locus and the upper Hopf velocity ``V_up``.

    Raises
    ------
    ValueError
        If the fold locus does not cross ``V_up`` at a located point.
    """
    f_left, f_right = [s.V for s in branches[0.0].points("LPC")]
    f_bautin = max(s.V for s in branches[k_bautin].points("LPC"))
    close = lc.crossing(right_fold_locus, V_up)
    if close is None or not close.located:
        raise ValueError(f"right_fold_locus has no located crossing of V = {V_up}")
    i, j = close.bracket
    V_i, V_j = right_fold_locus.V[[i, j]]
    k_i, k_j = right_fold_locus.k_nl[[i, j]]
    return PaperNumbers(f_left=f_left, f_right=f_right, f_bautin=f_bautin, close=close, k_close=close.k_nl,
                        k_interpolated=k_i + (V_up - V_i) * (k_j - k_i) / (V_j - V_i),
                        k_cusp=right_fold_locus.k_nl_extreme(), k_ns=ns_locus.k_nl_extreme())


def unsafe_sweep(base: Params, k_nl: Sequence[float], main: Mapping[float, object], thin: Mapping[float, object],
                 V_range: tuple[float, float], quality: str) -> dict[float, list[tuple[float, float]]]:
    """The unsafe V ranges (:func:`shimmylib.analyses.limit_cycles.unsafe_ranges`) of ``base`` at each
    ``k_nl``, from its branch of the lower Hopf point (``main``, else computed) and, where computed,
    the thin interval's branch (``thin``)."""
    check_params(base, "base")
    out = {}
    for k in k_nl:
        branch = main.get(k) or lc.cached_branch(base.replace(k_nl=k), lc.LOWEST_HOPF, V_range, quality)
        out[k] = lc.unsafe_ranges(base.replace(k_nl=k), [branch] + ([thin[k]] if k in thin else []))
    return out


def ns_loci(p: Params, quality: str, V_range: tuple[float, float]) -> list:
    """Chapter 4's NS locus of ``p`` continued both ways from its start
    (:func:`shimmylib.analyses.limit_cycles.paper_ns_locus`, directions +1 then -1)."""
    return [lc.paper_ns_locus(p, quality, direction, V_range) for direction in (+1, -1)]
