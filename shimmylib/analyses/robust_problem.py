"""The robust absorber design problem: a wheel model, an uncertainty box, the objective and constraints.

A :class:`DesignProblem` states what :mod:`shimmylib.analyses.robust` solves: choose the absorber's
``(k_a, c_a)`` (at the inertia ``I_a``) so that the *worst case* over the box of uncertain wheel
parameters of a linear objective is as small as possible,

    min over (k_a, c_a) of  max over theta in box of  J(k_a, c_a, theta),

with ``J`` either ``v_max`` (the sup of the unstable speeds within ``[0, V_max]``: the paper's own
objective, made robust; ``V_max`` where the wheel is still unstable at ``V_max``) or
``unstable_measure`` (their total length within ``[0, V_max]``). :func:`objective_value` evaluates
``J`` of one wheel's unstable speeds (:meth:`DesignProblem.unstable`: the eigenvalue-abscissa method
on every model, so that the paper wheel's exact Hurwitz intervals stay an independent check,
:func:`shimmylib.analyses.robust.hurwitz_worst`).

:data:`PRESETS` maps a notebook's ``quality`` to resolutions (:class:`Resolution`).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field, fields
from typing import Mapping

import numpy as np

from ..engines.intervals import IntervalSet
from ..models.parameters import ABSORBER_NAMES, WHEEL_NAMES, Params, check_params, damping_ratio, frequency_ratio
from ..models.wheel_model import WheelModel, check_model_argument
from . import tyre_study as ts
from .stability import StabilityMethod, unstable_speeds
from .tuning import tuned_absorber

__all__ = ["Objective", "LIMConstraint", "DesignProblem", "Resolution", "PRESETS", "OTHER_MODELS", "speed_grid",
           "objective_value"]

#: Lowest speed of the linear scans (the library's): the state there stands for ``[0, V_floor]``.
V_FLOOR = 0.05


class Objective(str, enum.Enum):
    """The linear objective whose worst case is minimised."""

    V_MAX = "v_max"
    UNSTABLE_MEASURE = "unstable_measure"


@dataclass(frozen=True)
class LIMConstraint:
    """The integrity constraint: the LIM of the straight run at least ``minimum`` at each of ``speeds``.

    Attributes
    ----------
    speeds : tuple of float
        Towing speeds (non-dimensional, positive) at which the LIM is estimated.
    minimum : float
        The smallest acceptable LIM (the weighted norm of :attr:`WheelModel.weights`), positive.
    """

    speeds: tuple[float, ...]
    minimum: float

    def __post_init__(self) -> None:
        speeds = tuple(float(v) for v in np.atleast_1d(np.asarray(self.speeds, dtype=float)))
        if not speeds or not all(math.isfinite(v) and v > 0 for v in speeds):
            raise ValueError(f"lim.speeds must be a non-empty list of positive speeds, got {self.speeds!r}")
        if not (math.isfinite(self.minimum) and self.minimum > 0):
            raise ValueError(f"lim.minimum must be a positive number, got {self.minimum!r}")
        object.__setattr__(self, "speeds", speeds)
        object.__setattr__(self, "minimum", float(self.minimum))


@dataclass(frozen=True, eq=False)
class DesignProblem:
    """A robust absorber design problem.

    Attributes
    ----------
    model : WheelModel
        The wheel (:func:`~shimmylib.models.wheels.paper_model`, ``string_model(N)``,
        ``rigid_model()`` or a user's model).
    nominal : Params
        The nominal wheel with an absorber; its ``k_a, c_a`` are the reference tuning the design is
        compared with, its ``k_nl`` the softening of the LIM constraint.
    box : mapping str -> (lo, hi)
        The uncertain parameters (any :class:`Params` field but the absorber's) and their ranges;
        ``lo == hi`` fixes a parameter; an empty box is the nominal design problem.
    V_max : float
        The operating speeds are ``[0, V_max]`` (non-dimensional).
    I_a : float or None
        The absorber inertia budget (None: the nominal absorber's).
    objective : Objective or str
        ``"v_max"`` or ``"unstable_measure"``.
    gamma, zeta_a : (float, float)
        The outer search box: frequency ratio and damping ratio of the absorber (at the nominal wheel).
    k_nl : tuple of float or None
        Candidate softenings of the nonlinear study (None: no nonlinear study).
    lim : LIMConstraint or None
        The integrity constraint (None: none).
    front : tuple of float
        Absorber inertias of the front of the best worst case against ``I_a`` (empty: no front).
    """

    model: WheelModel
    nominal: Params
    box: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    V_max: float = 30.0
    I_a: float | None = None
    objective: Objective | str = Objective.V_MAX
    gamma: tuple[float, float] = (0.6, 2.0)
    zeta_a: tuple[float, float] = (0.01, 0.5)
    k_nl: tuple[float, ...] | None = None
    lim: LIMConstraint | None = None
    front: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        check_params(self.nominal, "nominal", absorber=True)
        check_model_argument(self.model)
        box = {}
        for name, rng in dict(self.box).items():
            if name not in WHEEL_NAMES:
                why = " (absorber parameters are the design variables)" if name in ABSORBER_NAMES else ""
                raise ValueError(f"box: unknown uncertain parameter {name!r}{why}; choose from {sorted(WHEEL_NAMES)}")
            try:
                lo, hi = (float(v) for v in rng)
            except (TypeError, ValueError):
                raise ValueError(f"box.{name} must be a pair (lo, hi) of numbers, got {rng!r}") from None
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"box.{name} must be finite with lo <= hi, got ({lo!r}, {hi!r})")
            for v in (lo, hi):  # each corner must be a valid wheel (Params checks signs)
                try:
                    self.nominal.replace(**{name: v})
                except (TypeError, ValueError) as exc:
                    raise ValueError(f"box.{name}: {exc}") from None
            box[name] = (lo, hi)
        object.__setattr__(self, "box", box)
        if not (isinstance(self.V_max, (int, float)) and math.isfinite(self.V_max) and self.V_max > V_FLOOR):
            raise ValueError(f"V_max must be a finite speed above {V_FLOOR}, got {self.V_max!r}")
        object.__setattr__(self, "V_max", float(self.V_max))
        I_a = self.nominal.absorber.I_a if self.I_a is None else self.I_a
        if not (isinstance(I_a, (int, float)) and math.isfinite(I_a) and I_a > 0):
            raise ValueError(f"I_a must be a positive inertia, got {self.I_a!r}")
        object.__setattr__(self, "I_a", float(I_a))
        try:
            object.__setattr__(self, "objective", Objective(self.objective))
        except ValueError:
            raise ValueError(
                f"objective must be one of {[o.value for o in Objective]}, got {self.objective!r}") from None
        for name in ("gamma", "zeta_a"):
            lo, hi = getattr(self, name)
            if not (0 < lo < hi and math.isfinite(hi)):
                raise ValueError(f"{name} must be a range (lo, hi) with 0 < lo < hi, got {getattr(self, name)!r}")
            object.__setattr__(self, name, (float(lo), float(hi)))
        if self.k_nl is not None:
            k = tuple(float(v) for v in self.k_nl)
            if not k or not all(math.isfinite(v) for v in k):
                raise ValueError(f"k_nl must be a non-empty list of finite softenings or None, got {self.k_nl!r}")
            object.__setattr__(self, "k_nl", k)
        if self.lim is not None and not isinstance(self.lim, LIMConstraint):
            raise TypeError(f"lim must be a LIMConstraint or None, got {type(self.lim).__name__}")
        front = tuple(float(v) for v in self.front)
        if not all(math.isfinite(v) and v > 0 for v in front):
            raise ValueError(f"front must hold positive inertias, got {self.front!r}")
        object.__setattr__(self, "front", front)

    @property
    def names(self) -> tuple[str, ...]:
        """The uncertain parameters whose range is not a point, in the box's order."""
        return tuple(n for n, (lo, hi) in self.box.items() if hi > lo)

    @property
    def lower(self) -> np.ndarray:
        """Lower ends of :attr:`names`' ranges, shape ``(d,)``."""
        return np.array([self.box[n][0] for n in self.names])

    @property
    def upper(self) -> np.ndarray:
        """Upper ends of :attr:`names`' ranges, shape ``(d,)``."""
        return np.array([self.box[n][1] for n in self.names])

    def named(self, theta: np.ndarray | tuple) -> dict[str, float]:
        """``theta`` (values of :attr:`names`, shape ``(d,)``, e.g. a worst case's) by name."""
        if len(theta) != len(self.names):
            raise ValueError(f"theta has {len(theta)} values, the problem {len(self.names)} uncertain parameters")
        return dict(zip(self.names, map(float, theta)))

    def wheel(self, theta: np.ndarray | tuple = ()) -> Params:
        """The nominal wheel with the fixed box values and ``theta`` (values of :attr:`names`), at ``I_a``."""
        fixed = {n: lo for n, (lo, hi) in self.box.items() if hi == lo}
        return self.nominal.replace(I_a=self.I_a, **fixed, **dict(zip(self.names, map(float, theta))))

    def tuned(self, k_a: float, c_a: float, theta: np.ndarray | tuple = ()) -> Params:
        """:meth:`wheel` with the absorber ``(k_a, c_a)``."""
        return self.wheel(theta).replace(k_a=float(k_a), c_a=float(c_a))

    def unstable(self, p: Params, V: np.ndarray) -> IntervalSet:
        """The unstable speeds of the wheel ``p`` on the model, by the eigenvalue-abscissa method on
        the speeds ``V`` (:func:`~shimmylib.analyses.stability.unstable_speeds`)."""
        check_params(p)
        return unstable_speeds(self.model, p, V, method=StabilityMethod.ABSCISSA).intervals

    def ratios_to_tuning(self, gamma: float, zeta_a: float) -> tuple[float, float]:
        """``(k_a, c_a)`` of the frequency and damping ratios at the nominal wheel (inertia ``I_a``)."""
        q = tuned_absorber(self.nominal.replace(I_a=self.I_a), gamma, zeta_a)
        return q.absorber.k_a, q.absorber.c_a

    def tuning_to_ratios(self, k_a: float, c_a: float) -> tuple[float, float]:
        """The frequency and damping ratios ``(gamma, zeta_a)`` of ``(k_a, c_a)`` at the nominal wheel."""
        p = self.nominal
        return (float(frequency_ratio(k_a, self.I_a, p.I_t, p.k_psi)), float(damping_ratio(c_a, k_a, self.I_a)))

    def description(self) -> dict:
        """Every input as JSON-serialisable data (the cache key; the model by name and System key)."""
        out = {f.name: getattr(self, f.name) for f in fields(self) if f.name != "model"}
        out["objective"] = self.objective.value
        return out | {"model": self.model.name, "system": self.model.system.key}


@dataclass(frozen=True)
class Resolution:
    """Resolutions of the robust design for one ``quality``.

    Attributes
    ----------
    n_V : int
        Speeds of the linear scans (log-spaced over ``[V_FLOOR, V_max]``).
    n_inner : int
        Space-filling (scrambled Sobol) points of the inner worst-case search (a power of 2).
    n_local : int
        Budget of the inner search's local refinement (objective evaluations).
    n_grid, max_evaluations : int
        The outer search's ratio grid (cells per side) and Nelder-Mead budget.
    refine : int
        The certificate's grid is ``refine`` times finer than the search, per uncertain parameter and in V.
    cycle_steps, ntst : int
        Continuation steps and mesh intervals of the cycle branches of the nonlinear study.
    front_grid : int
        Cells per side of the outer grid for each point of the inertia front (with half of
        ``max_evaluations`` for its Nelder-Mead).
    n_chart : int
        Values of the uncertain parameter in a worst-case stability chart.
    cycle_wheels : int
        How many of the worst-case wheels (the worst case first, then the box's vertices) the cycle
        branches of the nonlinear study are continued at (0: Hopf criticality only).
    """

    n_V: int
    n_inner: int
    n_local: int
    n_grid: int
    max_evaluations: int
    refine: int = 4
    cycle_steps: int = 60
    ntst: int = 20
    front_grid: int = 6
    n_chart: int = 60
    cycle_wheels: int = 1


#: The notebooks' ``quality`` -> resolution.
PRESETS: dict[str, Resolution] = {
    "test": Resolution(n_V=120, n_inner=2, n_local=4, n_grid=4, max_evaluations=12, cycle_steps=30, ntst=16,
                       front_grid=3, n_chart=30, cycle_wheels=0),
    "book": Resolution(n_V=200, n_inner=8, n_local=10, n_grid=12, max_evaluations=60, cycle_steps=80, ntst=20,
                       front_grid=7),
    "paper": Resolution(n_V=400, n_inner=16, n_local=16, n_grid=14, max_evaluations=120, cycle_steps=150, ntst=30,
                        front_grid=10, n_chart=120, cycle_wheels=2),
}

#: Cheaper resolutions for chapter 8's other models in chapter 9 (the string tyre's scan costs about
#: five times the paper wheel's): per ``quality``, the outer grid and inner budget of the comparison.
OTHER_MODELS: dict[str, Resolution] = {
    "test": Resolution(n_V=100, n_inner=2, n_local=4, n_grid=4, max_evaluations=10, n_chart=20, cycle_wheels=0),
    "book": Resolution(n_V=160, n_inner=4, n_local=6, n_grid=7, max_evaluations=30, n_chart=40),
    "paper": Resolution(n_V=300, n_inner=8, n_local=10, n_grid=10, max_evaluations=60, n_chart=80),
}


def speed_grid(V_max: float, n_V: int) -> np.ndarray:
    """The log-spaced speeds ``[V_FLOOR, V_max]`` of the linear scans (shape ``(n_V,)``)."""
    return ts.speed_grid(n_V, (V_FLOOR, V_max))


def objective_value(objective: Objective, unstable: IntervalSet, V_max: float) -> float:
    """``J`` of the unstable speeds ``unstable`` cut at ``V_max`` (an interval open at the top ends
    there): their sup (0 if none) or their total length."""
    cut = unstable & IntervalSet([(-math.inf, V_max)])
    if objective is Objective.V_MAX:
        return cut.upper if cut else 0.0
    return cut.measure
