"""Limit cycles of a wheel model (Sections 3.2 and 4.3): branches from Hopf points, folds, NS points.

Every function takes the wheel as a :class:`~shimmylib.models.wheel_model.WheelModel` (``model``;
None: the paper's wheel, :func:`shimmylib.models.wheels.paper_model`, with or without its absorber
as ``p`` has one), whose ``System`` enters the general engine of
:mod:`shimmylib.engines.continuation` unchanged; continuation parameters are picked from it by name
(``"V"``, and ``"k_nl"`` for the two-parameter curves). Chapter 4 (the paper's wheel) and chapter 8
(every model) call the same functions, so the paper's wheel gets the same branches and unsafe
ranges in both at the same settings.

* :func:`cycles_from_hopf` -- the branch of limit cycles born at a Hopf point, followed in ``V`` until
  it returns to the equilibrium at another Hopf point or leaves ``V_range``; with amplitude
  ``max |psi|``, period, Floquet multipliers, stability, the model's validity per cycle and the
  special points (LPC, NS, PD, BP, Hopf) as the engine located them (:class:`CycleBranch`, ended with
  a :class:`CycleStatus`).
* :func:`hopf_branches` -- the branches from every Hopf point in a V range, a point that an earlier
  branch returned to not started again.
* :func:`unsafe_ranges` -- the V ranges where the stable equilibrium coexists with a stable cycle,
  each stretch of stable cycles bounded by its located folds and torus points (:func:`stable_spans`);
  :func:`locus_spans_beyond` -- the k_nl spans over which a locus lies beyond a given V.
* :func:`fold_curve` and :func:`ns_curve` -- the loci of folds of cycles and of Neimark-Sacker points
  in the ``(V, k_nl)`` plane; :func:`crossings` locates where such a locus reaches a given V.
* :func:`paper_fold_loci` and :func:`paper_ns_locus` -- the loci of Fig. 8 with the settings every
  chapter uses, so that they share one cached computation.

Every result keeps the engine's discretised orbits (:class:`Orbit`), also when it comes from the
on-disk cache (:func:`cached_branch`, :func:`cached_locus`), so a cached branch seeds a locus and a
cached locus locates its crossings without recomputing anything. Numerical settings per notebook
quality are in :data:`PRESETS`.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import numbers
import warnings
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..engines.checks import choose
from ..runtime import cache
from ..engines.continuation import (Collocation, ConvergenceWarning, CycleRecord, FoldCurveProblem, NSCurveProblem,
                                    PeriodicOrbitProblem, PointKind, Settings, StopReason, continuation,
                                    continue_orbits, correct, is_stable, start_from_samples)
from ..engines import checks
from ..engines import normal_form as nf
from ..engines.continuation.arclength import Branch
from ..engines.continuation.branches import MAX_NCOL, MAX_NTST
from ..engines.intervals import IntervalSet
from ..engines.presets import POSITIVE, Checked, integer, positive, setting
from ..engines.system import System
from ..models.parameters import Params, check_params, check_velocity
from ..models.wheel_model import WheelModel, check_model_argument
from . import hopf, stability

__all__ = ["CyclePreset", "PRESETS", "MAX_AMPLITUDE0", "SWEEP_K_NL", "preset", "wheel_model",
           "engine_parameters", "Orbit", "CyclePoint", "CycleStatus", "CycleBranch", "HOPF_RTOL",
           "LOCUS_KINDS", "LocusCurve", "Crossing", "cycles_from_hopf", "hopf_branches", "fold_curve",
           "ns_curve", "unsafe_ranges", "stable_spans", "SPAN_ENDS", "crossings", "crossing",
           "crossing_k_nl", "locus_spans_beyond", "cached_branch", "cached_locus",
           "BRANCH_V_RANGE", "LOWEST_HOPF", "FOLD_K_NL_RANGE", "NS_START_K_NL", "NS_K_NL_RANGE",
           "paper_fold_loci", "paper_ns_locus"]

#: The largest ``amplitude0`` (max |psi| of the first cycle, rad): the normal form's small cycle.
MAX_AMPLITUDE0 = 0.1


@dataclass(frozen=True)
class CyclePreset(Checked):
    """Discretisation and step control of the cycle continuations for one notebook quality.

    Raises
    ------
    TypeError
        For a count that is not an integer, or a step that is not a real number, named.
    ValueError
        For a setting out of range, named: ``ntst`` and ``ncol`` as
        :func:`~shimmylib.engines.continuation.branches.check_mesh`, ``max_steps >= 1``,
        ``adapt_every >= 0``, ``ds``, ``ds_max`` and ``amplitude0`` finite and positive,
        ``ds <= ds_max``, ``amplitude0 <= MAX_AMPLITUDE0``.

    Attributes
    ----------
    ntst, ncol : int
        Mesh intervals and collocation points per interval.
    ds, ds_max : float
        First and largest arclength step.
    max_steps : int
        Steps of a branch at the most.
    amplitude0 : float
        Max ``|psi|`` (rad) of the first cycle next to the Hopf point (a small one, from its normal
        form).
    adapt_every : int
        Steps between mesh adaptations (0: never).
    """

    ntst: int = setting(integer(2, MAX_NTST))
    ncol: int = setting(integer(1, MAX_NCOL))
    ds: float = setting(POSITIVE)
    ds_max: float = setting(POSITIVE)
    max_steps: int = setting(integer(1, math.inf))
    amplitude0: float = setting(positive(maximum=MAX_AMPLITUDE0))
    adapt_every: int = setting(integer(0, math.inf))

    def __post_init__(self) -> None:
        """Each field's rule (naming it), then ``ds <= ds_max``."""
        super().__post_init__()
        if self.ds > self.ds_max:
            raise ValueError(f"ds ({self.ds}) must not exceed ds_max ({self.ds_max})")


#: The cycle continuations' settings per notebook quality.
PRESETS: dict[str, CyclePreset] = {
    "test": CyclePreset(ntst=30, ncol=4, ds=0.02, ds_max=0.4, max_steps=300, amplitude0=2e-3, adapt_every=5),
    "book": CyclePreset(ntst=60, ncol=4, ds=0.02, ds_max=0.3, max_steps=600, amplitude0=1e-3, adapt_every=5),
    "paper": CyclePreset(ntst=100, ncol=5, ds=0.01, ds_max=0.2, max_steps=1500, amplitude0=5e-4, adapt_every=5),
}

#: Extra k_nl values of the unsafe-range sweep per notebook quality (beyond the Fig. 8 values).
SWEEP_K_NL: dict[str, tuple[float, ...]] = {
    "test": (),
    "book": (-0.07, -0.065, -0.0574, -0.05, -0.035, -0.015, 0.01),
    "paper": tuple(np.round(np.arange(-0.075, 0.0301, 0.0025), 5)),
}

def preset(quality: str) -> CyclePreset:
    """The :class:`CyclePreset` of notebook ``quality`` (a key of :data:`PRESETS`); a
    :class:`ValueError` naming a bad one.

    >>> preset("book").ntst
    60
    """
    return choose(PRESETS, quality)


def _settings(quality: str, overrides: dict[str, Any]) -> CyclePreset:
    """:func:`preset` with ``overrides`` replacing single settings, checked as :class:`CyclePreset`
    checks them; a :class:`TypeError` names an override that is not a setting (a misspelt name)."""
    cfg = preset(quality)
    names = [f.name for f in dataclasses.fields(cfg)]
    unknown = sorted(set(overrides) - set(names))
    if unknown:
        raise TypeError(f"unknown setting(s) {unknown}; the settings are {sorted(names)}")
    return dataclasses.replace(cfg, **overrides)



def wheel_model(p: Params, model: WheelModel | None = None) -> WheelModel:
    """``model``, or where it is None the paper's wheel for ``p``: with its absorber where ``p`` has
    one (:func:`shimmylib.models.wheels.paper_model`), the wheel alone otherwise.

    Raises
    ------
    TypeError
        Naming ``p`` unless it is a :class:`Params`, naming ``model`` unless it is a WheelModel or None.
    """
    check_params(p)
    check_model_argument(model, optional=True)
    if model is None:
        from ..models import wheels  # imported where used: it imports the LIM's engine (and Numba)

        return wheels.paper_model(absorber=p.absorber is not None)
    return model


def engine_parameters(p: Params, V: float, model: WheelModel | None = None) -> tuple[System, np.ndarray]:
    """The wheel as the engine's system and its full parameter vector at speed ``V`` (``model.par``;
    for the paper's wheel ``(V, *p.values())``).

    The continuation parameters are chosen by name with ``system.param_index`` (e.g. ``"V"``,
    ``"k_nl"``).
    """
    m = wheel_model(p, model)
    return m.system, np.array(m.par(p, V), dtype=float)


# --------------------------------------------------------------------------- results
@dataclass(frozen=True, eq=False)
class Orbit:
    """A periodic orbit as the collocation engine holds it (enough to continue from it).

    Attributes
    ----------
    u : ndarray (N,)
        Unknowns ``(X, T, *free parameters)``: the ``ntst * ncol + 1`` node values (node-major, each
        of length n), the period (s) and the values of the parameters named in ``free``.
    mesh : ndarray (ntst + 1,)
        Mesh on ``[0, 1]``.
    ncol : int
        Collocation points per interval.
    free : tuple of str
        Names of the free parameters in ``u`` (``("V",)`` on a cycle branch, ``("V", "k_nl")`` on
        a fold curve).
    """

    u: np.ndarray
    mesh: np.ndarray
    ncol: int
    free: tuple[str, ...] = ("V",)

    def collocation(self, p: Params, free: Sequence[str] | None = None,
                    model: WheelModel | None = None) -> Collocation:
        """The :class:`~shimmylib.engines.continuation.Collocation` of this orbit for ``p`` and ``model``
        (None: the paper's wheel, :func:`wheel_model`).

        ``free`` (default :attr:`free`) names the free parameters of the returned system; the fixed
        ones take their values from ``u`` where ``u`` holds them and from ``p`` otherwise.
        """
        check_params(p)
        held = dict(zip(self.free, self.u[self.u.size - len(self.free):]))
        system, par = engine_parameters(p, float(held["V"]), model)
        for name, value in held.items():
            par[system.param_index(name)] = value
        free = self.free if free is None else tuple(free)
        return Collocation(system, par, free=list(free),
                           ntst=self.mesh.size - 1, ncol=self.ncol, mesh=self.mesh)


@dataclass(frozen=True)
class CyclePoint:
    """A special point of a cycle branch: ``kind`` a :class:`~shimmylib.engines.continuation.PointKind`.

    Its cycle's data is the engine's record (:attr:`record`); :attr:`amplitude`, :attr:`period`,
    :attr:`multipliers` and :attr:`stable` read it.

    Attributes
    ----------
    kind : PointKind
        LPC, NS, PD, BP or HOPF (compares equal to the strings 'LPC', 'NS', ...).
    V : float
        Towing velocity there.
    record : CycleRecord
        The engine's record of the cycle there
        (:class:`~shimmylib.engines.continuation.records.CycleRecord`: multipliers by decreasing
        modulus, ``max |psi|`` (rad) as amplitude, period (s), deviation, stability, RMS size); the
        Hopf point of origin's is the zero-amplitude orbit, multipliers ``exp(T lambda)``.
    index : int
        The branch point just before it (it lies between ``index`` and ``index + 1``).
    located : bool
        True where the engine bracketed the zero of its test function to tolerance; False where it
        only detected it (``V`` is then the best iterate, or the last cycle of a branch that stopped
        when its amplitude fell below the threshold, near but not at the Hopf point).
    V_bracket : (float, float)
        V at the branch points ``index`` and ``index + 1`` (equal for the Hopf point of origin).
    orbit : Orbit or None
        The engine's orbit there (None for the Hopf point of origin, which is the exact Hopf point
        the branch started from, not a computed cycle).
    """

    kind: PointKind
    V: float
    record: CycleRecord = field(repr=False, compare=False)
    index: int = 0
    located: bool = True
    V_bracket: tuple[float, float] = (math.nan, math.nan)
    orbit: Orbit | None = field(default=None, repr=False, compare=False)

    @property
    def amplitude(self) -> float:
        """``max |psi|`` over the cycle (rad)."""
        return self.record.amplitude

    @property
    def period(self) -> float:
        """The cycle's period (s)."""
        return self.record.period

    @property
    def multipliers(self) -> np.ndarray:
        """Floquet multipliers of the cycle, by decreasing modulus; complex, shape ``(n,)``."""
        return self.record.multipliers

    @property
    def stable(self) -> bool:
        """All nontrivial multipliers inside the unit circle."""
        return self.record.stable


class CycleStatus(enum.Enum):
    """How a cycle branch ended, for the analyses (:attr:`CycleBranch.outcome`); the value is the message.

    ``COMPLETE``: the engine ended it as planned (:attr:`StopReason.ok
    <shimmylib.engines.continuation.StopReason.ok>`: at a Hopf point, at the ends of the V range, at
    the step budget);
    ``BEYOND_VALIDITY``: the engine could not continue it and its last cycle lies beyond the model's
    validity limit (:attr:`~shimmylib.models.wheel_model.WheelModel.load` above 1): it is complete
    as far as the model describes the wheel; ``FAILED``: it stopped early for numerical reasons.
    """

    COMPLETE = "complete"
    BEYOND_VALIDITY = "ended beyond the model's validity limit"
    FAILED = "stopped early"

    @property
    def complete(self) -> bool:
        """Whether the branch is complete as far as the model reaches (not ``FAILED``)."""
        return self is not CycleStatus.FAILED


@dataclass
class CycleBranch:
    """A branch of limit cycles in V (plain arrays, one entry per computed cycle, all inside V_range).

    Attributes
    ----------
    V : ndarray (K,)
        Towing velocity.
    period : ndarray (K,)
        Period (s).
    amplitude : ndarray (K,)
        ``max |psi|`` over the cycle (rad).
    stable : ndarray of bool (K,)
        All nontrivial Floquet multipliers inside the unit circle.
    multipliers : ndarray complex (K, n)
        Floquet multipliers, by decreasing modulus.
    special_points : list of CyclePoint
        In branch order: first the Hopf point of origin (exact), then the engine's points; where the
        branch returned to the equilibrium the last one is the engine's Hopf arrival.
    status : StopReason
        Why the engine's branch ended (``REACHED_EQUILIBRIUM``: at a Hopf point; ``BOUNDS``: it left
        ``V_range``; failures have ``status.ok`` False); ``reason`` is the engine's message.
    k_nl : float
        The absorber's cubic stiffness (NaN without absorber).
    states : ndarray (K, N)
        The engine's unknowns ``(X, T, V)`` of every cycle, on the mesh ``meshes[k]``.
    meshes : ndarray (K, ntst + 1)
        The collocation mesh of each cycle (it moves when the mesh is adapted).
    ncol : int
        Collocation points per mesh interval.
    load : ndarray (K,) or None
        The model's :attr:`~shimmylib.models.wheel_model.WheelModel.load` on each cycle (the model
        holds where it is at most 1); None for a model without a validity limit.
    """

    V: np.ndarray
    period: np.ndarray
    amplitude: np.ndarray
    stable: np.ndarray
    multipliers: np.ndarray
    special_points: list[CyclePoint]
    status: StopReason
    reason: str
    k_nl: float
    states: np.ndarray = field(repr=False)
    meshes: np.ndarray = field(repr=False)
    ncol: int = 4
    load: np.ndarray | None = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        """Whether the branch ended as planned (``status.ok``)."""
        return self.status.ok

    @property
    def outcome(self) -> CycleStatus:
        """How the branch ended for the analyses (:class:`CycleStatus`)."""
        if self.status.ok:
            return CycleStatus.COMPLETE
        beyond = self.load is not None and self.load.size and self.load[-1] > 1.0
        return CycleStatus.BEYOND_VALIDITY if beyond else CycleStatus.FAILED

    @property
    def hopf_V(self) -> float:
        """V of the Hopf point the branch started from."""
        return self.special_points[0].V

    @property
    def valid(self) -> np.ndarray:
        """Per cycle: whether it lies within the model's validity (``load <= 1``; all for a model without one)."""
        return np.ones(self.V.size, dtype=bool) if self.load is None else self.load <= 1.0

    @property
    def first_invalid(self) -> int | None:
        """Index of the first cycle beyond the validity limit (None if there is none)."""
        out = np.flatnonzero(~self.valid)
        return int(out[0]) if out.size else None

    def points(self, kind: str) -> list[CyclePoint]:
        """The special points of one kind."""
        return [s for s in self.special_points if s.kind == kind]

    def arrival(self) -> CyclePoint | None:
        """The engine's Hopf point where the branch returned to the equilibrium (None if it did not)."""
        last = self.special_points[-1]
        return last if len(self.special_points) > 1 and last.kind == PointKind.HOPF else None

    def orbit(self, k: int) -> Orbit:
        """The engine's orbit of cycle ``k``."""
        return Orbit(self.states[k], self.meshes[k], self.ncol)


def _cycle_point(kind, record: CycleRecord, u: np.ndarray, iV: int, index: int, located: bool,
                 V_bracket: tuple[float, float], mesh: np.ndarray, ncol: int) -> CyclePoint:
    """The engine's cycle ``u`` (speed ``u[iV]``, on ``mesh``) with its record, as a CyclePoint."""
    return CyclePoint(PointKind(kind), float(u[iV]), record, int(index), bool(located),
                      (float(V_bracket[0]), float(V_bracket[1])), Orbit(u.copy(), np.asarray(mesh).copy(), ncol))


#: Largest ``|Re lambda| / |lambda|`` of the critical pair at a speed given to :func:`cycles_from_hopf`
#: as a Hopf point (the speeds of :func:`shimmylib.analyses.hopf.hopf_points` and of Brent's method
#: on the spectral abscissa are Hopf points to about 1e-10).
HOPF_RTOL = 1e-6


@dataclass(frozen=True)
class _HopfStart:
    """A Hopf point of a model as the first cycle needs it: speed, frequency, critical eigenvector
    ``q`` (n,), first Lyapunov coefficient and transversality ``d Re(lambda) / dV``."""

    V: float
    omega: float
    q: np.ndarray
    l1: float
    dRe_dV: float


def _hopf_start(model: WheelModel, p: Params, hopf_point: hopf.HopfPoint | float) -> _HopfStart:
    """The Hopf point at ``hopf_point`` (a HopfPoint or its speed) of ``model`` for ``p``, from the engine.

    The critical pair is the one with positive imaginary part nearest the imaginary axis; its normal
    form is :func:`shimmylib.analyses.hopf.straight_run_normal_form`'s (every model: exact third
    derivatives, or differences of the exact Hessian), so each branch starts on the normal-form cycle.

    Raises
    ------
    TypeError
        Naming ``hopf_point`` unless it is a HopfPoint or a real number.
    ValueError
        If the speed is not a Hopf point of ``p`` (no complex pair within :data:`HOPF_RTOL` of the
        imaginary axis), or a HopfPoint whose frequency or ``l1`` are not those of ``p`` there.
    """
    given = isinstance(hopf_point, hopf.HopfPoint)
    if not given and not isinstance(hopf_point, numbers.Real):
        raise TypeError(f"hopf_point must be a HopfPoint or a speed, got {type(hopf_point).__name__}")
    V = check_velocity(hopf_point.V if given else hopf_point)
    S, x = model.system, model.equilibrium
    par = model.par(p, V)
    lam = np.linalg.eigvals(np.asarray(S.jac(x, par), dtype=float))
    upper = np.flatnonzero(lam.imag > 0)
    k = int(upper[np.argmin(np.abs(lam[upper].real))]) if upper.size else -1
    if k < 0 or abs(lam[k].real) > HOPF_RTOL * abs(lam[k]):
        nearest = f"the complex pair nearest the imaginary axis there is {lam[k]:.6g}" if k >= 0 else "no complex pair"
        raise ValueError(f"hopf_point: V = {V:.10g} is not a Hopf point of p for the model {model.name!r} ({nearest}); "
                         "pass an end of its unstable speed ranges")
    L = hopf.straight_run_normal_form(model, par)
    dlam = nf.eigenvalue_derivative(S, x, par, "V", L)
    start = _HopfStart(V, float(L.omega), np.asarray(L.q), float(L.l1), float(np.real(dlam)))
    if given and not (math.isclose(hopf_point.omega, start.omega, rel_tol=1e-6)
                      and math.isclose(hopf_point.l1, start.l1, rel_tol=1e-6, abs_tol=1e-300)):
        raise ValueError(f"hopf_point (V = {V:.6g}, omega = {hopf_point.omega:.6g}, l1 = {hopf_point.l1:.4g}) is not a "
                         f"Hopf point of p, which has omega = {start.omega:.6g}, l1 = {start.l1:.4g} there: pass one "
                         "of hopf.hopf_points(p) for the same parameters")
    return start


def _start_samples(start: _HopfStart, i_psi: int, amplitude: float, dV_max: float, n_points: int = 101):
    """Normal-form cycle near the Hopf point ``start``: ``(tau, x, period, V, amplitude)``.

    ``x = 2 |z| Re(q exp(2 pi i tau))`` has ``max |psi| = amplitude`` (``psi`` the state ``i_psi``),
    reduced where needed so that the normal form ``|z|^2 = -dRe_dV (V - V_H) / (omega l1)`` puts it
    within ``dV_max`` of the Hopf speed (a weak transversality makes small cycles move far in V).
    Where ``l1`` is zero (a Bautin point) the normal form has no amplitude law: the
    linear cycle at the Hopf speed is the start (the corrector finds V).
    """
    z = amplitude / (2.0 * abs(start.q[i_psi]))
    dV = -z**2 * start.omega * start.l1 / start.dRe_dV if start.l1 != 0 else 0.0
    if abs(dV) > dV_max:
        z, dV = z * np.sqrt(dV_max / abs(dV)), dV_max * np.sign(dV)
    tau = np.linspace(0.0, 1.0, n_points)
    x = 2.0 * z * np.real(start.q[:, None] * np.exp(2j * np.pi * tau))
    return tau, x, 2 * np.pi / start.omega, check_velocity(start.V + dV), float(2 * z * abs(start.q[i_psi]))


def _check_range(name: str, bounds: Sequence[float]) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in bounds)
    except (TypeError, ValueError):
        raise TypeError(f"{name} must be a pair of numbers, got {bounds!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"{name} must be finite and increasing, got {bounds!r}")
    return lo, hi


def cycles_from_hopf(p: Params, hopf_point: hopf.HopfPoint | float, V_range: tuple[float, float] = (0.05, 150.0),
                     quality: str = "book", progress: bool = False, *, model: WheelModel | None = None,
                     others: Sequence[float] | None = None, **overrides) -> CycleBranch:
    """Continue the limit cycles born at ``hopf_point`` in V.

    Parameters
    ----------
    p : Params
        Wheel (and absorber) parameters; ``k_nl`` is taken from ``p``.
    hopf_point : HopfPoint or float
        A Hopf point of ``p``: one of :func:`shimmylib.analyses.hopf.hopf_points` (the paper's
        wheel), or its speed (any model: an end of its unstable speed ranges).
    V_range : (float, float)
        Positive, containing the Hopf point; only cycles inside it are returned (the first cycle is
        placed inside it, and the branch ends when V leaves it).
    quality : str
        Key of :data:`PRESETS`; ``overrides`` replace single settings (e.g. ``ntst=80``).
    progress : bool
        Show a progress bar.
    model : WheelModel or None
        The wheel (None: the paper's, :func:`wheel_model`).
    others : sequence of float or None
        The model's other Hopf speeds: the first cycle stays within 2 % of the distance to the
        nearest (a speed within ``HOPF_RTOL`` times ``V`` of the Hopf point is that point itself).
        None: for the paper's wheel (``model`` None) those of
        :func:`~shimmylib.analyses.hopf.hopf_points`, for another model none.

    Returns
    -------
    CycleBranch
        Ends at another Hopf point (``status`` REACHED_EQUILIBRIUM; the cycle shrinks to the
        equilibrium), at the ends of ``V_range`` (BOUNDS), after ``max_steps`` (MAX_STEPS), or with a
        failure (``ok`` False; a :class:`ConvergenceWarning` from the engine unless the branch ended
        beyond the model's validity limit, :attr:`CycleStatus.BEYOND_VALIDITY`). The first cycle
        comes from the normal form where the model has exact third derivatives, from the linear
        cycle otherwise.

    Raises
    ------
    TypeError
        An unknown override (e.g. a misspelt ``ntsst=80``), an integer setting given a non-integer,
        a ``model`` that is no WheelModel.
    ValueError
        A ``hopf_point`` that is not one of ``p`` (:data:`HOPF_RTOL`), a ``V_range`` not containing
        it, a setting out of range (see :data:`PRESETS`; ``ds``, ``ds_max``, ``amplitude0``
        positive and finite).
    """
    m = wheel_model(p, model)
    lo, hi = _check_range("V_range", V_range)
    cfg = _settings(quality, overrides)
    start = _hopf_start(m, p, hopf_point)
    if not 0 < lo < start.V < hi:
        raise ValueError(f"V_range {V_range} must be positive and contain the Hopf point V = {start.V:.6g}")
    if others is None:
        others = [h.V for h in hopf.hopf_points(p)] if model is None else []
    gaps = [abs(checks.real("others", v) - start.V) for v in others]
    gap = min([g for g in gaps if g > HOPF_RTOL * start.V] + [start.V])  # closer: the same Hopf point
    dV_max = min(0.02 * gap, 0.5 * (start.V - lo), 0.5 * (hi - start.V))
    S = m.system
    tau, x, T, V0, amp0 = _start_samples(start, S.states.index("psi"), cfg.amplitude0, dV_max)
    par = np.asarray(m.par(p, start.V), dtype=float)
    coll = Collocation(S, par, free=["V"], ntst=cfg.ntst, ncol=cfg.ncol)
    problem = PeriodicOrbitProblem(coll, component="psi", min_amplitude=0.5 * amp0)
    settings = Settings(ds=cfg.ds, ds_max=cfg.ds_max, max_steps=cfg.max_steps, bounds=(lo, hi),
                        adapt_every=cfg.adapt_every, progress=progress)
    par[S.param_index("V")] = V0
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ConvergenceWarning)
        u0, direction = start_from_samples(problem, tau, x, T, par, m.equilibrium, settings)
        br = continue_orbits(problem, u0, direction, settings)
    branch = _to_cycle_branch(m, p, start, br, coll, (lo, hi))
    for w in caught:  # a branch that ended beyond the model's validity is no numerical failure
        if branch.outcome is not CycleStatus.BEYOND_VALIDITY or not issubclass(w.category, ConvergenceWarning):
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return branch


def hopf_branches(p: Params, hopf_speeds: Sequence[float], V_range: tuple[float, float], quality: str = "book",
                  *, model: WheelModel | None = None, **overrides) -> list[CycleBranch]:
    """The cycle branches from the Hopf points of ``p`` in ``V_range``, one per connected branch.

    :func:`cycles_from_hopf` from each of ``hopf_speeds`` inside ``V_range``, in increasing order;
    where a branch returns to the equilibrium (:meth:`CycleBranch.arrival`), the Hopf speed nearest
    its arrival is not started again (its branch is this one, traversed the other way).

    Parameters
    ----------
    p : Params
    hopf_speeds : sequence of float
        Every Hopf speed of ``p`` (the finite ends of its unstable speed ranges); those outside
        ``V_range`` only keep the first cycles away from them (``others`` of :func:`cycles_from_hopf`).
    V_range : (float, float)
    quality : str
        Key of :data:`PRESETS`; ``overrides`` as :func:`cycles_from_hopf`.
    model : WheelModel or None
        As :func:`cycles_from_hopf`.

    Returns
    -------
    list of CycleBranch
        In the order of their Hopf points of origin.
    """
    check_params(p)
    lo, hi = _check_range("V_range", V_range)
    every = [checks.real("hopf_speeds", v) for v in hopf_speeds]
    inside = sorted(v for v in every if lo < v < hi)
    out: list[CycleBranch] = []
    reached: set[float] = set()
    for v in inside:
        if v in reached:
            continue
        b = cycles_from_hopf(p, v, V_range, quality, model=model, others=[w for w in every if w != v], **overrides)
        end = b.arrival()
        if end is not None:
            reached.add(min(inside, key=lambda w: abs(w - end.V)))
        out.append(b)
    return out


def _hopf_origin(model: WheelModel, p: Params, start: _HopfStart) -> CyclePoint:
    """The Hopf point of origin as the zero-amplitude orbit: multipliers ``exp(T lambda)`` at its speed."""
    T = 2 * np.pi / start.omega
    J = np.asarray(model.system.jac(model.equilibrium, model.par(p, start.V)), dtype=float)
    mu = np.exp(T * np.linalg.eigvals(J))
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    return CyclePoint(PointKind.HOPF, start.V, CycleRecord(mu, 0.0, T, 0.0, is_stable(mu), 0.0), 0, True,
                      (start.V, start.V))


def _to_cycle_branch(model: WheelModel, p: Params, start: _HopfStart, br: Branch, coll: Collocation,
                     V_range: tuple[float, float]) -> CycleBranch:
    """Plain arrays from the engine's branch: cut at the Hopf arrival and at the ends of ``V_range``."""
    iV, ncol = coll.coordinates["V"], coll.ncol
    V_all = br["V"] if br.points else np.zeros(0)
    specials = list(br.special)
    arrival_engine = next((s for s in specials if s.kind == PointKind.HOPF), None)
    end, arrival = len(br.points), None
    if arrival_engine is not None:
        end = arrival_engine.index + 1
        specials = specials[:specials.index(arrival_engine)]
        s = arrival_engine
        arrival = _cycle_point(s.kind, s.record, s.u, iV, s.index, s.located, s.parameter_bracket,
                               br.meshes[s.index], ncol)
    elif br.status is StopReason.REACHED_EQUILIBRIUM and end >= 2:
        # the last point is below the amplitude threshold: the equilibrium itself, detected, not located
        end -= 1
        arrival = _cycle_point(PointKind.HOPF, br.records[end], br.points[end], iV, end - 1, False,
                               (V_all[end - 1], V_all[end]), br.meshes[end], ncol)
    outside = np.flatnonzero((V_all[:end] < V_range[0]) | (V_all[:end] > V_range[1]))
    if outside.size:
        end, arrival = int(outside[0]), None
    inside = lambda s: s.index < end and V_range[0] <= s.u[iV] <= V_range[1]
    out = [_hopf_origin(model, p, start)]
    out += [_cycle_point(s.kind, s.record, s.u, iV, s.index, s.located, s.parameter_bracket,
                         br.meshes[s.index], ncol) for s in specials if inside(s)]
    out += [arrival] if arrival is not None else []
    points = br.points[:end]
    load = None if model.load is None else \
        np.array([model.load(p, coll.split(u)[0].T, float(u[iV])) for u in points], dtype=float)
    column = lambda name: br.observed(name)[:end]
    return CycleBranch(V=V_all[:end], period=column("period"),
                       amplitude=column("amplitude"), stable=column("stable").astype(bool),
                       multipliers=column("multipliers").reshape(end, model.n),
                       special_points=out, status=br.status, reason=br.reason,
                       k_nl=p.absorber.k_nl if p.absorber is not None else math.nan,
                       states=np.array(points).reshape(end, coll.n_unknowns),
                       meshes=np.array(br.meshes[:end]).reshape(end, coll.ntst + 1), ncol=ncol, load=load)


def unsafe_ranges(p: Params, branches: Sequence[CycleBranch],
                  unstable: IntervalSet | None = None) -> IntervalSet:
    """V intervals where the equilibrium is stable and a stable cycle of ``branches`` exists.

    The stable spans of each branch (:func:`stable_spans`, bounded by its located LPC, NS, PD or BP
    points), counting only the cycles within the model's validity (:attr:`CycleBranch.valid`), less
    the speeds where the equilibrium is unstable.

    Parameters
    ----------
    p : Params
    branches : sequence of CycleBranch
        E.g. :func:`hopf_branches`.
    unstable : IntervalSet or None
        The speeds where the equilibrium is unstable (e.g. the ``intervals`` of
        :func:`shimmylib.analyses.stability.unstable_speeds` for the branches' model); None: the
        paper's wheel's, exact (:func:`shimmylib.analyses.stability.unstable_intervals` of ``p``).

    Raises
    ------
    TypeError
        Naming ``unstable`` unless it is an IntervalSet or None.
    """
    check_params(p)
    if unstable is None:
        unstable = stability.unstable_intervals(p)
    elif not isinstance(unstable, IntervalSet):
        raise TypeError(f"unstable must be an IntervalSet or None, got {type(unstable).__name__}")
    pieces = [s for b in branches
              for s in stable_spans(b.V, b.stable & b.valid, {s.index: s.V for s in b.special_points
                                                               if s.kind in SPAN_ENDS})]
    return IntervalSet(pieces) - unstable


#: The special points that end a stretch of stable cycles (:func:`stable_spans`).
SPAN_ENDS = ("LPC", "NS", "PD", "BP")


def stable_spans(V: np.ndarray, stable: np.ndarray, ends: dict[int, float]) -> list[tuple[float, float]]:
    """The V interval of every maximal run of stable points of one cycle branch, out to its located ends.

    Parameters
    ----------
    V : array of shape (m,)
        The branch's speeds (non-dimensional), in continuation order.
    stable : bool array of shape (m,)
        Per point: whether the cycle is stable (and counts).
    ends : dict of int to float
        The located special points that can end a run (:data:`SPAN_ENDS`): the index ``i`` of the
        branch point just before each (it lies between points ``i`` and ``i + 1``) and its speed.

    Returns
    -------
    list of (float, float)
        One ``(low, high)`` per run: it spans the run's points and the special points that bound it
        (between the run's end points and their outer neighbours; the run's own end point where none
        was located). A run of one point with no located end has no length and is left out.
    """
    runs = np.flatnonzero(np.diff(np.concatenate([[0], np.asarray(stable).astype(int), [0]])))
    pieces = []
    for start, stop in zip(runs[::2], runs[1::2]):  # stable points start .. stop - 1
        first, last = V[start], V[stop - 1]
        bounds = [first, last, ends.get(start - 1, first), ends.get(stop - 1, last)]
        pieces.append((float(min(bounds)), float(max(bounds))))
    return [(lo, hi) for lo, hi in pieces if hi > lo]


# --------------------------------------------------------------------------- two-parameter loci
#: The kinds of special point a :class:`LocusCurve` follows in (V, k_nl).
LOCUS_KINDS = (PointKind.LPC, PointKind.NS)


@dataclass
class LocusCurve:
    """A curve of special points (``kind`` ``PointKind.LPC`` or ``PointKind.NS``) in the (V, k_nl) plane.

    Attributes
    ----------
    kind : PointKind
        ``LPC`` (folds of cycles) or ``NS`` (Neimark-Sacker points).
    V, k_nl, amplitude, period : ndarray (K,)
        Along the curve; amplitude is max ``|psi|`` of the cycle (rad), period in s.
    turns : list of (float, float)
        The located points ``(V, k_nl)`` where the curve turns back in k_nl.
    status : StopReason
        Why the continuation ended (``BAUTIN``: the fold merged into a Hopf point); ``reason`` is
        the engine's message.
    params : Params
        The parameters of the curve's start (k_nl varies along the curve).
    orbits : ndarray (K, N)
        The engine's orbit at each point: unknowns ``(X, T, V, k_nl)`` on a fold curve,
        ``(X, T, V)`` on an NS curve (its k_nl is ``k_nl[k]``), all on the fixed ``mesh``.
    mesh : ndarray (ntst + 1,)
    ncol : int
    model : WheelModel or None
        The wheel (None: the paper's, :func:`wheel_model`).
    """

    kind: PointKind
    V: np.ndarray
    k_nl: np.ndarray
    amplitude: np.ndarray
    period: np.ndarray
    turns: list[tuple[float, float]]
    status: StopReason
    reason: str
    params: Params = field(repr=False)
    orbits: np.ndarray = field(repr=False)
    mesh: np.ndarray = field(repr=False)
    ncol: int = 4
    model: WheelModel | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        check_params(self.params, "params")
        if not isinstance(self.kind, PointKind) or self.kind not in LOCUS_KINDS:
            raise TypeError(f"kind must be PointKind.LPC or PointKind.NS, got {self.kind!r}")

    @property
    def ok(self) -> bool:
        """Whether the curve ended as planned (``status.ok``)."""
        return self.status.ok

    def k_nl_extreme(self) -> float:
        """The k_nl of the located turning point (NaN if the curve does not turn)."""
        return self.turns[0][1] if self.turns else float("nan")

    def orbit(self, k: int) -> Orbit:
        """The engine's orbit at point ``k``."""
        return Orbit(self.orbits[k], self.mesh, self.ncol, ("V", "k_nl") if self.kind is PointKind.LPC else ("V",))


def _seed(point: CyclePoint, kind: PointKind) -> Orbit:
    if not isinstance(point, CyclePoint) or point.kind != kind or point.orbit is None:
        got = point.kind if isinstance(point, CyclePoint) else type(point).__name__
        raise ValueError(f"point must be a {kind} point of a CycleBranch, got {got!r}")
    return point.orbit


def _locus(kind: PointKind, br: Branch, p: Params, coll: Collocation, iV: int, ik: int,
           model: WheelModel | None) -> LocusCurve:
    """The engine's curve as a LocusCurve; an NS curve's orbits are its records' (its points are the
    two parameters only)."""
    orbits = br.observed("orbit") if kind is PointKind.NS else np.array(br.points)
    size = coll.n_unknowns
    return LocusCurve(kind=kind, V=br["V"], k_nl=br["k_nl"],
                      amplitude=br.observed("amplitude"), period=br.observed("period"),
                      turns=[(float(s.u[iV]), float(s.u[ik])) for s in br.special if s.kind == PointKind.TURN],
                      status=br.status, reason=br.reason, params=p,
                      orbits=orbits.reshape(len(orbits), size), mesh=coll.mesh.copy(), ncol=coll.ncol,
                      model=model)


def _direction(direction: int) -> int:
    if direction not in (-1, 1) or isinstance(direction, bool):
        raise ValueError(f"direction must be -1 or +1, got {direction!r}")
    return int(direction)


def fold_curve(p: Params, point: CyclePoint, k_nl_range: tuple[float, float], direction: int = -1,
               quality: str = "book", progress: bool = False, *, model: WheelModel | None = None,
               **overrides) -> LocusCurve:
    """Continue a fold of cycles (an 'LPC' point of :func:`cycles_from_hopf`) in (V, k_nl).

    Parameters
    ----------
    p : Params
        The parameters the branch was computed with (with absorber).
    point : CyclePoint
        An 'LPC' special point of a :class:`CycleBranch` of ``p`` (fresh or cached).
    k_nl_range : (float, float)
        The curve ends when k_nl leaves this interval.
    direction : {-1, +1}
        Initial direction in k_nl.
    quality : str
        Key of :data:`PRESETS`; ``overrides`` replace single settings.
    model : WheelModel or None
        The wheel the branch was computed for (None: the paper's, :func:`wheel_model`).

    Returns
    -------
    LocusCurve
        Ends at the bounds (BOUNDS), where the fold merges into a Hopf point (BAUTIN, the cycle
        shrinking below ``5 amplitude0``), or with a failure status (the start not converging is
        CORRECTOR_FAILURE, with no points).
    """
    check_params(p)
    if p.absorber is None:
        raise ValueError("fold curves in (V, k_nl) need a parameter set with an absorber")
    seed = _seed(point, PointKind.LPC)
    cfg = _settings(quality, overrides)
    bounds = _check_range("k_nl_range", k_nl_range)
    coll = seed.collocation(p, free=("V", "k_nl"), model=model)
    problem = FoldCurveProblem(coll, component="psi", min_amplitude=cfg.amplitude0 * 5)
    z0 = np.append(seed.u, p.absorber.k_nl)
    problem.initialise(z0)
    settings = Settings(ds=cfg.ds / 4, ds_max=cfg.ds_max / 2, max_steps=cfg.max_steps,
                        bounds=bounds, progress=progress)
    axis = np.zeros_like(z0)
    axis[coll.coordinates["k_nl"]] = float(_direction(direction))
    br = continuation(problem, z0, axis, settings)
    return _locus(PointKind.LPC, br, p, coll, coll.coordinates["V"], coll.coordinates["k_nl"], model)


def ns_curve(p: Params, point: CyclePoint, k_nl_range: tuple[float, float], direction: int = +1,
             quality: str = "book", progress: bool = False, *, model: WheelModel | None = None,
             **overrides) -> LocusCurve:
    """Continue a Neimark-Sacker point (an 'NS' point of :func:`cycles_from_hopf`) in (V, k_nl).

    Same parameters as :func:`fold_curve`; the curve is the zero set of ``|m|^2 - 1`` for the complex
    multiplier pair nearest the unit circle (see :mod:`shimmylib.engines.continuation.codim2`).
    """
    check_params(p)
    if p.absorber is None:
        raise ValueError("NS curves in (V, k_nl) need a parameter set with an absorber")
    seed = _seed(point, PointKind.NS)
    cfg = _settings(quality, overrides)
    bounds = _check_range("k_nl_range", k_nl_range)
    coll = seed.collocation(p, model=model)
    problem = NSCurveProblem(coll, seed.u, nu="k_nl", scale=(1.0, 0.01))
    settings = Settings(ds=cfg.ds, ds_max=cfg.ds_max, max_steps=cfg.max_steps, bounds=bounds,
                        progress=progress)
    br = continuation(problem, np.array([point.V, p.absorber.k_nl]),
                      np.array([0.0, float(_direction(direction))]), settings)
    return _locus(PointKind.NS, br, p, coll, 0, 1, model)


@dataclass(frozen=True)
class Crossing:
    """Where a locus reaches a given velocity, located on the curve.

    ``V`` and ``k_nl`` solve the locus's own system together with the condition ``V = V_target``
    (Newton's method from the interpolated point, see :func:`crossing`); ``located`` is False if
    that did not converge, and ``k_nl`` is then the linear interpolation between the bracketing
    points ``bracket`` (indices into the curve).
    """

    V: float
    k_nl: float
    amplitude: float
    period: float
    located: bool
    bracket: tuple[int, int]


def crossings(curve: LocusCurve, V: float) -> list[Crossing]:
    """Every place where ``curve`` reaches velocity ``V``, in curve order, each located on the curve.

    Each pair of consecutive curve points on either side of ``V`` brackets one crossing; from the
    linear interpolation between them, the locus's system (fold: collocation plus the minimally
    augmented fold condition; NS: the orbit at fixed parameters and ``|m|^2 = 1``) is solved by
    Newton's method with the extra equation ``V = V_target``, so the crossing is a point of the
    computed curve, located to Newton tolerance, as its folds and turns are.
    """
    V = check_velocity(V)
    d = curve.V - V
    return [_locate_crossing(curve, V, int(i)) for i in np.flatnonzero(d[:-1] * d[1:] <= 0)
            if i == 0 or d[i] != 0]  # a curve point exactly at V is one crossing, not two


def _locate_crossing(curve: LocusCurve, V: float, i: int) -> Crossing:
    d = curve.V - V
    w = d[i] / (d[i] - d[i + 1]) if d[i] != d[i + 1] else 0.0
    k_lin = float(curve.k_nl[i] + w * (curve.k_nl[i + 1] - curve.k_nl[i]))
    start = curve.orbit(i if w < 0.5 else i + 1)
    coll = start.collocation(curve.params.replace(k_nl=k_lin), model=curve.model)
    failed = Crossing(V, k_lin, math.nan, math.nan, False, (i, i + 1))
    if curve.kind is PointKind.LPC:
        problem = FoldCurveProblem(coll)
        z = (1 - w) * curve.orbits[i] + w * curve.orbits[i + 1]
        z[coll.coordinates["V"]] = V
        problem.initialise(z)
        axis = np.zeros_like(z)
        axis[coll.coordinates["V"]] = 1.0
        u, _, _ = correct(problem, z, axis, Settings(max_iter=30))
        if u is None:
            return failed
        return Crossing(float(u[coll.coordinates["V"]]), float(u[coll.coordinates["k_nl"]]),
                        coll.maximum(u, "psi"), float(u[coll.period_index]), True, (i, i + 1))
    problem = NSCurveProblem(coll, start.u, nu="k_nl", scale=(1.0, 0.01))
    u, _, _ = correct(problem, np.array([V, k_lin]), np.array([1.0, 0.0]), Settings(max_iter=30))
    if u is None:
        return failed
    record = problem.observe(u, None)
    return Crossing(float(u[0]), float(u[1]), record.amplitude, record.period, True, (i, i + 1))


def crossing(curve: LocusCurve, V: float) -> Crossing | None:
    """The first of :func:`crossings` (None if the curve never reaches ``V``)."""
    found = crossings(curve, V)
    return found[0] if found else None


def crossing_k_nl(curve: LocusCurve, V: float) -> float:
    """k_nl where the curve first reaches velocity ``V``, located on the curve (:func:`crossing`).

    NaN if the curve never reaches ``V`` or the crossing could not be located.
    """
    c = crossing(curve, V)
    return c.k_nl if c is not None and c.located else float("nan")


def locus_spans_beyond(locus: LocusCurve, V: float) -> list[tuple[float | None, float | None]]:
    """The k_nl spans of the pieces of ``locus`` that lie beyond (above) velocity ``V``.

    The :func:`crossings` of the locus with ``V`` (each located on the locus) cut it into pieces,
    each on one side of ``V``. For every piece at larger ``V`` the span is ``(low, high)``: the least
    and largest k_nl over its curve points and the crossings that bound it, so the locus has a point
    beyond ``V`` for every k_nl between them. A bound is None where the piece takes it at an end of
    the computed locus: the continuation stopped there (at its ``k_nl_range`` or for another
    ``status``), so the true locus may reach further. A crossing that could not be located
    contributes its linear interpolation (``Crossing.located`` False; check :func:`crossings` first
    where that matters).

    Parameters
    ----------
    locus : LocusCurve
        A fold or NS locus (fresh or cached).
    V : float
        Towing velocity (m/s), e.g. an upper stability boundary.

    Returns
    -------
    list of (float or None, float or None)
        In curve order; empty if no point of the locus lies beyond ``V``.
    """
    found = crossings(locus, V)
    d = locus.V - V
    last = locus.V.size - 1
    starts = [0] + [c.bracket[1] for c in found]  # piece j runs from starts[j] to stops[j]
    stops = [c.bracket[0] for c in found] + [last]
    k_cross: list[float | None] = [c.k_nl for c in found]
    spans = []
    for start, stop, k_in, k_out in zip(starts, stops, [None] + k_cross, k_cross + [None]):
        if not np.any(d[start:stop + 1] > 0):
            continue  # below V, or only a point on it
        k = [float(v) for v in locus.k_nl[start:stop + 1]] + [v for v in (k_in, k_out) if v is not None]
        low, high = min(k), max(k)
        at_end = [float(locus.k_nl[i]) for i in (0, last) if start <= i <= stop]
        spans.append((None if low in at_end else low, None if high in at_end else high))
    return spans



# --------------------------------------------------------------------------- cached results
def _hopf_point(p: Params, hopf_index: int) -> hopf.HopfPoint:
    if not isinstance(hopf_index, numbers.Integral) or isinstance(hopf_index, bool):
        raise TypeError(f"hopf_index must be an integer, got {hopf_index!r}")
    points = hopf.hopf_points(p)
    if not -len(points) <= hopf_index < len(points):
        raise ValueError(f"hopf_index {hopf_index} is out of range: p has {len(points)} Hopf point(s)"
                         + (f" at V = {[round(h.V, 6) for h in points]}" if points
                            else " (its equilibrium never changes stability)"))
    return points[hopf_index]


def cached_branch(p: Params, hopf_index: int, V_range: tuple[float, float], quality: str = "book",
                  **overrides) -> CycleBranch:
    """:func:`cycles_from_hopf` of the paper's wheel from the ``hopf_index``-th Hopf point of
    :func:`~shimmylib.analyses.hopf.hopf_points`, cached on disk.

    The cached branch is complete (stored as typed values by
    :func:`shimmylib.runtime.cache.cached_result`): its arrays, its special points with their
    engine records and orbits (so a cached LPC or NS point seeds :func:`fold_curve` and :func:`ns_curve`).

    Raises
    ------
    ValueError
        If ``p`` has no Hopf point of that index (e.g. none at all), or as :func:`cycles_from_hopf`.
    """
    check_params(p)
    hp = _hopf_point(p, hopf_index)
    cfg = _settings(quality, overrides)
    description = {"p": p, "hopf_index": hopf_index, "V_range": V_range, "settings": cfg}
    compute = lambda: cycles_from_hopf(p, hp, V_range, quality, **overrides)
    return cache.cached_result("limit_cycle_branch", description, compute)


def cached_locus(p: Params, kind: PointKind | str, hopf_index: int, point_index: int, k_nl_range: tuple[float, float],
                 direction: int, V_range: tuple[float, float], quality: str = "book", **overrides) -> LocusCurve:
    """:func:`fold_curve` (``kind='LPC'``) or :func:`ns_curve` (``'NS'``) of the paper's wheel, cached on
    disk as the LocusCurve it is (:func:`shimmylib.runtime.cache.cached_result`).

    The curve starts at the ``point_index``-th special point of that kind on the branch of
    :func:`cached_branch` ``(p, hopf_index, V_range, quality)`` (itself cached).
    """
    check_params(p)
    if kind not in LOCUS_KINDS:
        raise ValueError(f"kind must be 'LPC' or 'NS', got {kind!r}")
    kind = PointKind(kind)
    cfg = _settings(quality, overrides)
    description = {"p": p, "kind": kind.value, "hopf_index": hopf_index, "point_index": point_index,
                   "k_nl_range": k_nl_range, "direction": direction, "V_range": V_range, "settings": cfg}

    def compute():
        b = cached_branch(p, hopf_index, V_range, quality, **overrides)
        candidates = b.points(kind)
        if not -len(candidates) <= point_index < len(candidates):
            raise ValueError(f"point_index {point_index} is out of range: the branch has {len(candidates)} "
                             f"{kind} point(s)")
        follow = fold_curve if kind is PointKind.LPC else ns_curve
        curve = follow(p, candidates[point_index], k_nl_range, direction, quality, **overrides)
        return dataclasses.replace(curve, model=None)  # the paper's wheel

    return cache.cached_result("limit_cycle_locus", description, compute)


# --------------------------------------------------------------------------- the paper's loci (Fig. 8)
#: V range of the branches from the lowest Hopf point that the paper's loci start from (chapter 4's).
BRANCH_V_RANGE: tuple[float, float] = (0.05, 40.0)
#: Index of the lowest Hopf point (:func:`~shimmylib.analyses.hopf.hopf_points` are in V order), the
#: main unstable interval's lower end: the paper's branches (Figs. 7-8) and their loci start there.
LOWEST_HOPF: int = 0
#: k_nl interval of the fold-of-cycles loci, which start at the two folds of the linear absorber.
FOLD_K_NL_RANGE: tuple[float, float] = (-0.1, 0.03)
#: k_nl of the branch whose first NS point starts the Neimark-Sacker locus, and the locus's k_nl interval.
NS_START_K_NL: float = -0.1
NS_K_NL_RANGE: tuple[float, float] = (-0.12, 0.0)


def paper_fold_loci(p: Params, quality: str = "book",
                    V_range: tuple[float, float] = BRANCH_V_RANGE) -> list[LocusCurve]:
    """The four fold-of-cycles loci of Fig. 8, cached (:func:`cached_locus`).

    Each of the two folds on the branch from the lowest Hopf point of the linear absorber
    (``p`` with ``k_nl = 0``) is continued in (V, k_nl) over :data:`FOLD_K_NL_RANGE`, towards
    softer and towards harder absorbers. Chapters 4 to 6 call this one function, so they share the
    cached curves.

    Parameters
    ----------
    p : Params
        Wheel and absorber tuning; its ``k_nl`` is replaced by 0.
    quality : str
        Key of :data:`PRESETS`.
    V_range : (float, float)
        V range of the branch the folds are taken from (:func:`cached_branch`).

    Returns
    -------
    list of 4 LocusCurve
        In the order: left fold softening, left fold hardening, right fold softening (it turns in
        k_nl at the cusp of cycles, where the right fold ceases to exist), right fold hardening.
    """
    check_params(p)
    p0 = p.replace(k_nl=0.0)
    return [cached_locus(p0, PointKind.LPC, LOWEST_HOPF, fold, FOLD_K_NL_RANGE, direction, V_range, quality)
            for fold in (0, 1) for direction in (-1, +1)]


def paper_ns_locus(p: Params, quality: str = "book", direction: int = +1,
                   V_range: tuple[float, float] = BRANCH_V_RANGE) -> LocusCurve:
    """The Neimark-Sacker locus of Fig. 8, cached (:func:`cached_locus`).

    It starts at the first NS point on the branch from the lowest Hopf point at
    ``k_nl =`` :data:`NS_START_K_NL` and is continued in (V, k_nl) over :data:`NS_K_NL_RANGE`.

    Parameters
    ----------
    p : Params
        Wheel and absorber tuning; its ``k_nl`` is replaced by :data:`NS_START_K_NL`.
    quality : str
        Key of :data:`PRESETS`.
    direction : {+1, -1}
        Initial direction in k_nl: +1 towards harder absorbers (over the locus's top and back down
        through the branch's second NS point), -1 towards softer ones.
    V_range : (float, float)
        V range of the branch the NS point is taken from (:func:`cached_branch`).

    Returns
    -------
    LocusCurve
        The NS locus in (V, k_nl), with its orbits.
    """
    check_params(p)
    return cached_locus(p.replace(k_nl=NS_START_K_NL), PointKind.NS, LOWEST_HOPF, 0, NS_K_NL_RANGE, _direction(direction),
                        V_range, quality)
