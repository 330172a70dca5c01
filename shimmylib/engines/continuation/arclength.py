"""Pseudo-arclength continuation with step-size control and a status on every branch.

A branch of solutions of ``G(u) = 0``, ``G: R^{N+1} -> R^N``, is followed from a solution ``u_0`` with
unit tangent ``t_0`` (``G_u t_0 = 0``). Each step predicts ``u_pred = u_k + ds t_k`` and corrects with
Newton's method on the square system

    G(u) = 0,    <t_k, u - u_pred>_w = 0,

where ``<a, b>_w = sum w a b`` is a weighted inner product supplied by the problem (a periodic
orbit's profile enters with quadrature-like weights, its period and parameter with weight 1). The new
tangent solves ``[G_u; w t_k^T] t = [0; 1]``; normalising it keeps the orientation, so the parameter
component of ``t`` changes sign exactly at a fold. The step grows after quick convergence and is halved
after a failed corrector or a too sharp turn; below ``ds_min`` the branch ends with
:attr:`StopReason.STEP_TOO_SMALL`. A corrector that moved farther than the step from its prediction
counts as failed: it has left the branch for another solution on the same hyperplane (e.g. a cycle
branch next to its fold converging onto the constant orbit of the equilibrium). On a smooth branch the
correction is about the step times half the turn between consecutive tangents, which ``min_cos``
bounds (below half the step on every branch of the test suite).

A problem implements the protocols of :mod:`.problem`: :class:`~.problem.ContinuationProblem`
(``weights``, ``mu_index``, ``coordinates``, ``parameter``, ``residual``, ``accept``, ``observe``,
``tests``) with a ``jacobian``
(:class:`~.problem.HasJacobian`) or a structured solver's ``factor``
(:class:`~.problem.FactorsJacobian`), and optionally ``stop``, ``adapt``, ``max_step``, ``classify``
and a mesh (:class:`~.problem.Discretised`). :class:`.equilibria.EquilibriumProblem` is the
simplest such problem (``f(x, par) = 0``).
The branch and its special points are read by the names of ``coordinates`` (``branch["mu"]``,
``point["mu"]``); ``parameter`` names the one :attr:`Settings.bounds` apply to.

Failure convention: every branch carries a :class:`StopReason` (``Branch.status``); bad input raises
:class:`ValueError` or :class:`TypeError` naming the argument, non-convergence never raises.
"""

from __future__ import annotations

import enum
import math
import numbers
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from tqdm import tqdm

from . import events as _events
from . import records as _records
from .corrector import TIGHT_TOL, TOL, SolveFailure, correct, correct_with_factors, tangent
from .events import UserEvent
from .problem import (AdaptsMesh, ContinuationProblem, Discretised, LimitsStep, StopsBranch, check_problem, implements,
                      names_of)

__all__ = ["Settings", "Branch", "ProblemSummary", "ConvergenceWarning", "StopReason", "correct_at", "continuation"]


class ConvergenceWarning(RuntimeWarning):
    """A corrector, step control or mesh ended a computation early; the status is stored."""


class StopReason(enum.Enum):
    """Why a branch (or a curve of codimension-two points) ended.

    Planned ends (:attr:`ok` True): ``BOUNDS`` (the continuation parameter left
    :attr:`Settings.bounds`), ``MAX_STEPS`` (the step budget is used up), ``REACHED_EQUILIBRIUM``
    (a periodic orbit shrank to an equilibrium, i.e. the branch arrived at a Hopf point), ``BAUTIN``
    (a curve of folds of cycles merged into a Hopf point), ``BOGDANOV_TAKENS`` (a Hopf curve of
    equilibria reached zero frequency), ``USER_EVENT`` (a :class:`~.events.UserEvent` with
    ``stop=True`` was located; it is the branch's last point). Failures (:attr:`ok` False):
    ``STEP_TOO_SMALL`` (the step was halved below ``ds_min``: the corrector failed or the tangent
    turned too sharply),
    ``CORRECTOR_FAILURE`` (the starting point did not converge; the branch has no points),
    ``MESH_FAILURE`` (the discretisation error estimate exceeded the problem's tolerance).
    """

    BOUNDS = "bounds"
    MAX_STEPS = "max_steps"
    REACHED_EQUILIBRIUM = "reached_equilibrium"
    BAUTIN = "bautin"
    BOGDANOV_TAKENS = "bogdanov_takens"
    USER_EVENT = "user_event"
    STEP_TOO_SMALL = "step_too_small"
    CORRECTOR_FAILURE = "corrector_failure"
    MESH_FAILURE = "mesh_failure"

    @property
    def ok(self) -> bool:
        """True for a planned end, False for a numerical failure."""
        return self not in (StopReason.STEP_TOO_SMALL, StopReason.CORRECTOR_FAILURE, StopReason.MESH_FAILURE)


@dataclass(frozen=True)
class Settings:
    """Step control and stopping rules of :func:`continuation`.

    Attributes
    ----------
    ds, ds_min, ds_max : float
        Initial, minimal and maximal arclength step (in the weighted norm of the problem),
        ``0 < ds_min <= ds <= ds_max``; the direction comes from the tangent given to
        :func:`continuation`.
    max_steps : int
        Number of continuation steps before the branch ends with :attr:`StopReason.MAX_STEPS`.
    tol : float
        Newton tolerance on the update (relative to ``1 + |u|_inf``) of an ordinary step
        (:data:`.corrector.TOL`, as AUTO-07p's EPSU: the point then solves the system to about
        its square; its tangent and the values read off its Newton matrix are accurate to about it).
        The step control counts iterations as a corrector to ``TIGHT_TOL`` would have taken them, so
        the steps do not depend on it.
    locate_tol : float
        The same for the trial points that locate a special point (:data:`.corrector.TIGHT_TOL`):
        a test function read off the Newton matrix (Floquet multipliers) is then accurate to it, so
        that a Neimark-Sacker or period-doubling point is placed to it (a fold, an extremum of the
        parameter, is insensitive to it). The tighter of the two is used.
    max_iter : int
        Newton iterations per corrector; more means a failed step.
    bounds : (float, float)
        The branch ends when the continuation parameter leaves this interval.
    min_cos : float
        Smallest accepted cosine between consecutive tangents (larger turns halve the step).
    adapt_every : int
        Call the problem's ``adapt`` every this many accepted steps (0: never).
    progress : bool
        Show a tqdm progress bar.
    events : tuple of UserEvent
        User points to locate (a parameter, the period or any function of the point reaching a
        value), reported as ``PointKind.USER`` special points; a ``stop`` event ends the branch there.
        Names must be distinct.
    """

    ds: float = 0.02
    ds_min: float = 1e-7
    ds_max: float = 0.2
    max_steps: int = 400
    tol: float = TOL
    locate_tol: float = TIGHT_TOL
    max_iter: int = 8
    bounds: tuple[float, float] = (-np.inf, np.inf)
    min_cos: float = 0.9
    adapt_every: int = 0
    progress: bool = False
    events: tuple[UserEvent, ...] = ()

    def __post_init__(self) -> None:
        for name in ("ds", "ds_min", "ds_max", "tol", "locate_tol", "min_cos"):
            value = getattr(self, name)
            if not isinstance(value, numbers.Real) or isinstance(value, bool) or not math.isfinite(value):
                raise TypeError(f"{name} must be a finite real number, got {value!r}")
        for name, least in (("max_steps", 1), ("max_iter", 1), ("adapt_every", 0)):
            value = getattr(self, name)
            if not isinstance(value, numbers.Integral) or isinstance(value, bool):
                raise TypeError(f"{name} must be an integer, got {value!r}")
            if value < least:
                raise ValueError(f"{name} must be at least {least}, got {value}")
        if not self.ds_min > 0:
            raise ValueError(f"ds_min must be positive, got {self.ds_min}")
        if not self.ds_min <= self.ds_max:
            raise ValueError(f"ds_min ({self.ds_min}) must not exceed ds_max ({self.ds_max})")
        if not self.ds_min <= self.ds <= self.ds_max:
            raise ValueError(f"ds must lie in [ds_min, ds_max] = [{self.ds_min}, {self.ds_max}], got {self.ds}")
        for name in ("tol", "locate_tol"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if not -1 < self.min_cos <= 1:
            raise ValueError(f"min_cos must lie in (-1, 1], got {self.min_cos}")
        lo, hi = self.bounds
        if not lo < hi:  # also rejects NaN
            raise ValueError(f"bounds must be increasing, got {self.bounds}")
        if not isinstance(self.progress, bool):
            raise TypeError(f"progress must be a bool, got {self.progress!r}")
        if not isinstance(self.events, (tuple, list)) or not all(isinstance(e, UserEvent) for e in self.events):
            raise TypeError(f"events must be a sequence of UserEvent, got {self.events!r}")
        object.__setattr__(self, "events", tuple(self.events))
        names = [e.name for e in self.events]
        if len(set(names)) != len(names):
            raise ValueError(f"events must have distinct names, got {names}")


@dataclass(frozen=True)
class ProblemSummary:
    """The problem a branch was computed with, as a small description (cheap to keep and to pickle).

    Not the problem itself: a problem holds its field and compiled kernels, and a periodic orbit's
    mesh moves on with the branch, so a reference would keep them alive and show the problem as it
    is after the branch rather than at each point (``Branch.meshes`` holds those).

    Attributes
    ----------
    kind : str
        The problem's class, by its qualified name (e.g.
        ``"shimmylib.engines.continuation.periodic.PeriodicOrbitProblem"``).
    coordinates : dict of str to int
        ``{name: position in u}`` of its free parameters (:class:`~.problem.Named`).
    parameter : str or None
        The continuation parameter, the one :attr:`Settings.bounds` apply to (None where the problem
        names none).
    """

    kind: str
    coordinates: dict[str, int] = field(default_factory=dict)
    parameter: str | None = None

    @classmethod
    def of(cls, problem: object) -> "ProblemSummary":
        """The summary of ``problem``."""
        kind = type(problem)
        return cls(f"{kind.__module__}.{kind.__qualname__}", *names_of(problem))


@dataclass
class Branch:
    """A computed branch: points, tangents, per-point records, special points, why it ended.

    ``points[k]`` and ``tangents[k]`` are unknown vectors (their layout is the problem's);
    ``records[k]`` is the problem's record there (:mod:`~.continuation.records`, e.g. a
    :class:`~.records.CycleRecord`); ``meshes[k]`` is the problem's discretisation state at that
    point (None for equilibria); ``special`` holds :class:`.events.SpecialPoint` objects in branch
    order; ``status`` says why the branch ended (test it, not the message); ``reason`` is a
    human-readable message with details; ``problem`` describes the problem that computed it.
    ``branch[name]`` is the free parameter ``name`` at every point (``coordinates`` maps the names
    to positions in ``u``; ``parameter`` names the one the bounds applied to) and
    :meth:`observed` a field of the records (``"period"``, ``"amplitude"``, ...) at every point.
    Read it at a parameter value with :func:`.restart.point_at`, continue again from a stored point
    with :func:`.restart.restart`, and switch at a branch point with :func:`.switching.switch_direction`.
    """

    problem: ProblemSummary
    points: list[np.ndarray] = field(default_factory=list)
    tangents: list[np.ndarray] = field(default_factory=list)
    records: list[Any] = field(default_factory=list)
    meshes: list[Any] = field(default_factory=list)
    special: list[Any] = field(default_factory=list)
    status: StopReason = StopReason.MAX_STEPS
    reason: str = ""

    @property
    def ok(self) -> bool:
        """Whether the branch ended as planned (see :attr:`StopReason.ok`)."""
        return self.status.ok

    @property
    def coordinates(self) -> dict[str, int]:
        """``{name: position in u}`` of the problem's free parameters."""
        return self.problem.coordinates

    @property
    def parameter(self) -> str | None:
        """The continuation parameter's name (the one the bounds applied to)."""
        return self.problem.parameter

    def __getitem__(self, name: str) -> np.ndarray:
        """The free parameter ``name`` at every point, shape ``(len(points),)``; :class:`ValueError`
        naming it if the problem has no such free parameter."""
        k = _events.coordinate(self.coordinates, name)
        return np.array([u[k] for u in self.points])

    def observed(self, name: str) -> np.ndarray:
        """The records' field ``name`` (e.g. ``"period"``, ``"kappa"``) at every point, stacked:
        shape ``(len(points),)`` for a scalar field, ``(len(points), ...)`` for an array field;
        :class:`ValueError` naming it if the records have no such field."""
        lacking = [r for r in self.records if name not in _records.names(r)]
        if lacking:
            raise ValueError(f"name: {name!r} is not a field of this branch's records "
                             f"(fields: {_records.names(lacking[0])})")
        return np.array([getattr(r, name) for r in self.records])


def correct_at(problem, u: np.ndarray, value: float, settings: Settings = Settings()
               ) -> tuple[np.ndarray | None, int, str]:
    """The solution with the continuation parameter fixed at ``value``, by Newton's method from ``u``.

    ``u`` is a nearby solution (e.g. the last point of a branch that left its bounds); returns
    ``(solution, iterations, "")`` or ``(None, iterations, reason)`` like :func:`correct`.
    """
    if not np.isfinite(value):
        raise ValueError(f"value must be finite, got {value!r}")
    guess = np.array(u, dtype=float)
    guess[problem.mu_index] = value
    axis = np.zeros_like(guess)
    axis[problem.mu_index] = 1.0
    return correct(problem, guess, axis, settings)


def continuation(problem: ContinuationProblem, u0: np.ndarray, t0: np.ndarray, settings: Settings = Settings()
                 ) -> Branch:
    """Follow the branch through ``u0`` in the direction ``t0``; see the module docstring.

    ``u0`` is first corrected onto the branch by Newton's method on ``G(u) = 0,
    <t0, u - u0>_w = 0`` (one iteration when it is already a solution); ``t0`` also orients the first
    tangent. Special points are located by :func:`.events.locate` as soon as a test function changes
    sign; a located :class:`~.events.UserEvent` with ``stop`` set ends the branch at its point
    (:attr:`StopReason.USER_EVENT`; special points beyond it in that step are dropped). The
    returned branch's ``status`` says why it ended; a numerical failure (start not
    converged, step below ``ds_min``, a mesh that cannot resolve the solution) also issues a
    :class:`ConvergenceWarning`. A ``problem`` without a member the engine needs raises
    :class:`TypeError` naming it (:func:`.problem.check_problem`).
    """
    check_problem(problem)
    u0, t0 = np.asarray(u0, dtype=float), np.asarray(t0, dtype=float)
    if u0.shape != problem.weights.shape or t0.shape != u0.shape:
        raise ValueError(f"u0 and t0 must have shape {problem.weights.shape}, got {u0.shape} and {t0.shape}")
    if not (np.all(np.isfinite(u0)) and np.all(np.isfinite(t0))) or not np.any(t0):
        raise ValueError("u0 and t0 must be finite and t0 nonzero")
    branch = Branch(ProblemSummary.of(problem))
    u, _, why = correct(problem, u0, t0, settings)
    if u is None:
        return _end(branch, StopReason.CORRECTOR_FAILURE, f"the starting point did not converge: {why}")
    try:
        t, lu = tangent(problem, u, t0)
    except (RuntimeError, SolveFailure) as err:
        return _end(branch, StopReason.CORRECTOR_FAILURE, f"no tangent at the starting point ({err})")
    problem.accept(u, t)
    obs = _events.observe(problem, u, t, lu, settings.events)
    _append(problem, branch, u, t, obs.record)
    ds = settings.ds
    bar = tqdm(total=settings.max_steps, disable=not settings.progress, desc="continuation", leave=False)
    try:
        for step in range(1, settings.max_steps + 1):
            while True:
                u_pred = u + ds * t
                u_new, iters, why, lu, update = correct_with_factors(problem, u_pred, t, settings)
                if u_new is not None and math.sqrt(problem.weights @ (u_new - u_pred) ** 2) > ds:
                    u_new, why = None, "the corrector left the branch (it moved farther than the step)"
                if u_new is not None:
                    try:
                        t_new, lu = tangent(problem, u_new, t, lu)
                    except (RuntimeError, SolveFailure) as err:
                        t_new, why = None, f"tangent failed ({err})"
                    if t_new is not None and problem.weights @ (t * t_new) >= settings.min_cos:
                        break
                    why = why or "tangent turned too sharply"
                if ds / 2 < settings.ds_min:
                    return _end(branch, StopReason.STEP_TOO_SMALL,
                                f"step below ds_min at parameter {u[problem.mu_index]:.6g}: {why}")
                ds /= 2
            obs_new = _events.observe(problem, u_new, t_new, lu, settings.events)
            found = _events.locate(problem, u, t, obs, u_new, t_new, obs_new, ds, settings,
                                   index=len(branch.points) - 1)
            stop_at = _stop_event(found, settings)
            if stop_at is not None:
                branch.special += [p for p in found if p.arclength <= stop_at.arclength]
                problem.accept(stop_at.u, stop_at.tangent)
                _append(problem, branch, stop_at.u, stop_at.tangent, stop_at.record)
                return _end(branch, StopReason.USER_EVENT, f"user event {stop_at.label!r} reached")
            branch.special += found
            u, t, obs = u_new, t_new, obs_new
            problem.accept(u, t)
            _append(problem, branch, u, t, obs.record)  # with the mesh it solves, before any adaptation
            if settings.adapt_every and step % settings.adapt_every == 0 and implements(problem, AdaptsMesh):
                u, t = problem.adapt(u, t)  # interpolated onto the new mesh: the next step corrects it
            bar.update(1)
            bar.set_postfix(par=f"{u[problem.mu_index]:.5g}")
            mu = u[problem.mu_index]
            if not settings.bounds[0] <= mu <= settings.bounds[1]:
                return _end(branch, StopReason.BOUNDS, f"parameter left bounds {settings.bounds}")
            stop = problem.stop(u, obs.record) if implements(problem, StopsBranch) else None
            if stop is not None:
                return _end(branch, *stop)
            effort = _effort(iters, update)
            ds = min(settings.ds_max, ds * (1.5 if effort <= 3 else 1.0 if effort <= 5 else 0.6))
            if implements(problem, LimitsStep):
                ds = max(settings.ds_min, min(ds, problem.max_step(obs.record, t)))
        return _end(branch, StopReason.MAX_STEPS, f"max_steps ({settings.max_steps}) reached")
    finally:
        bar.close()


def _effort(iterations: int, update: float) -> int:
    """The iterations a corrector to :data:`.corrector.TIGHT_TOL` would have taken, which the step
    control counts (so that the steps do not depend on :attr:`Settings.tol`): one more than
    ``iterations`` where the last ``update`` (relative) was above it, one more Newton iteration
    taking such an update below it (quadratic convergence)."""
    return iterations + (update > TIGHT_TOL)


def _stop_event(found: list, settings: Settings):
    """The first located special point of a ``stop`` user event among ``found`` (in branch order)."""
    stops = {e.name for e in settings.events if e.stop}
    return next((p for p in found if p.kind == _events.PointKind.USER and p.label in stops and p.located), None)


def _append(problem, branch: Branch, u, t, record) -> None:
    branch.points.append(u), branch.tangents.append(t), branch.records.append(record)
    branch.meshes.append(problem.mesh_state() if implements(problem, Discretised) else None)


def _end(branch: Branch, status: StopReason, reason: str) -> Branch:
    branch.status, branch.reason = status, reason
    if not status.ok:
        warnings.warn(f"branch ended early ({status.name}): {reason}", ConvergenceWarning, stacklevel=3)
    return branch
