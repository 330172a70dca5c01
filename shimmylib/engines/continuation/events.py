"""Special points on a branch: detection by test functions and location by bracketing on the arclength.

Between two accepted points ``u_k`` (arclength 0) and ``u_{k+1}`` (arclength ``ds``) every test
function of the problem is compared; a strict sign change means a zero in between. The zero is found
by the Illinois variant of regula falsi in the arclength ``s``: each trial corrects the prediction
``u_k + s t_k`` back onto the branch, so the located point solves the full system to Newton tolerance
and the test function vanishes there to the bracketing tolerance. The problem's ``classify`` then
names it (or discards it, e.g. a neutral saddle, which zeros the Neimark-Sacker test as well).

Test functions used by the periodic-orbit problems (``m_i`` the nontrivial Floquet multipliers):

=======  =====================================================  ========================
``LPC``  ``t_mu``, the parameter component of the unit tangent  fold of cycles
``NS``   ``prod_{i<j} (m_i m_j - 1)``                           Neimark-Sacker (torus)
``PD``   ``prod_i (m_i + 1)``                                   period doubling
``BP``   sign of ``det [G_u; t^T]`` (from the LU factors)       branch point
=======  =====================================================  ========================

``NS`` and ``PD`` are evaluated as the product's sign times its smallest factor's modulus
(:func:`signed_smallest_factor`): the same signs and
zeros, without overflow or underflow for many multipliers.

The fold tests (``LP``, ``LPC``, ``TURN``: a component of the unit tangent) count a sign change only
where it is significant against the tangent's scale: one of the two values must exceed
:data:`FOLD_FLOOR`. On a branch along which the parameter is constant the component is round-off
(1e-27 on the line a = 0 of ``x' = a x (x - 1)``) and flips sign at random; next to a real fold it is
of the order of the step times the curvature.

A :class:`UserEvent` (``Settings(events=...)``) adds the test ``quantity - value`` of a monitored
quantity (a parameter, a field of the problem's record such as the period, or a function of
the point): its zeros are located by the same bracketing and reported as ``PointKind.USER`` points
named by the event (:attr:`SpecialPoint.label`); a ``stop`` event ends the branch there.

The branch point test is the sign of a determinant: it is bracketed by bisection, and the zero is
then placed by the secant of a continuous bordered test function across the final bracket (see
:func:`_secant_branch_point`), so that its location does not depend on the step size. The point
returned there is interpolated between the corrected ends of that bracket (within the bracket's width
squared of the branch), as no corrector converges at the branch point itself.

Trial points of the bracketing start from the tangent prediction ``u_k + s t_k``; where that does
not converge (next to a branch point the bordered Jacobian is nearly singular, and Newton's basin
shrinks with the distance to it) they start from the linear interpolation between the corrected
ends of the current bracket, whose error shrinks with the bracket.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import numbers
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from . import records
from .corrector import bordered_factors, correct_with_factors, tangent
from .problem import ClassifiesPoints, Discretised, HasNormalForm, implements, names_of

__all__ = ["FOLD_FLOOR", "Observation", "PointKind", "SpecialPoint", "UserEvent", "coordinate", "hopf_test",
           "locate", "observe", "sign_changes", "signed_smallest_factor"]


class PointKind(enum.StrEnum):
    """Kinds of special points (a :class:`~enum.StrEnum`: ``kind == "LPC"`` also works).

    Equilibria: ``LP`` (fold), ``HOPF``, ``BP`` (branch point); periodic orbits: ``LPC`` (fold of
    cycles), ``NS`` (Neimark-Sacker, torus), ``PD`` (period doubling), ``BP``, and ``HOPF`` where a
    cycle branch arrives at an equilibrium; two-parameter curves: ``TURN`` (the curve turns back in
    its continuation parameter), ``CUSP``, ``BT`` (Bogdanov-Takens); on Hopf curves also ``GH``
    (generalised Hopf, Bautin: ``l1 = 0``), ``ZH`` (zero-Hopf) and ``HH`` (double Hopf); on torus curves
    of cycles the strong resonances ``R1`` ... ``R4`` (critical multipliers ``exp(+- 2 pi i / k)``); any
    branch: ``USER`` (a :class:`UserEvent`: a monitored quantity reached a given value).
    """

    LP = "LP"
    HOPF = "Hopf"
    BP = "BP"
    LPC = "LPC"
    NS = "NS"
    PD = "PD"
    TURN = "turn"
    CUSP = "cusp"
    BT = "BT"
    USER = "user"
    GH = "GH"
    ZH = "ZH"
    HH = "HH"
    R1 = "R1"
    R2 = "R2"
    R3 = "R3"
    R4 = "R4"


def signed_smallest_factor(factors: np.ndarray) -> float:
    """The sign of ``Re prod(factors)`` times the smallest factor's modulus (``factors`` shape ``(k,)``,
    real or complex; 1 for ``k = 0``).

    A test function with the sign of the plain product that neither overflows nor underflows for
    many factors: the sign is taken from the product of the factors divided by their moduli (each of
    modulus one). It vanishes exactly where a factor does, and it is continuous where the product is
    real (factors closed under conjugation, as those of a real system's eigenvalues or multipliers):
    it changes sign only through zero, linearly where a single factor crosses zero. Not smooth where
    the smallest factor changes, which bracketing on the sign (:func:`.events.locate`) tolerates.
    """
    size = np.abs(factors)
    if size.size == 0:
        return 1.0
    if size.min() == 0.0:
        return 0.0
    sign = np.sign(np.real(np.prod(factors / size)))
    return float(sign * size.min())


def hopf_test(lam: np.ndarray) -> float:
    """Hopf test function of eigenvalues ``lam`` (shape ``(n,)``): the sign of
    ``prod_{i<j} (lambda_i + lambda_j)`` times its smallest factor's modulus.

    It changes sign exactly where the product does (a pair crosses the imaginary axis, or a neutral
    saddle), vanishes linearly there, and neither overflows nor underflows for large ``n`` (the plain
    product of ``n (n - 1) / 2`` factors does beyond a few tens of states).
    """
    i, j = np.triu_indices(lam.size, 1)
    return signed_smallest_factor(lam[i] + lam[j])


#: Fold tests whose value is a component of the unit tangent (see the module docstring).
FOLD_TESTS = frozenset({PointKind.LP, PointKind.LPC, PointKind.TURN})
#: A fold test's sign change counts only if one of its two values exceeds this in modulus. The
#: tangent is a unit vector in the problem's weighted norm: its round-off is of order 1e-16 (on a
#: branch of constant parameter the component comes out as 1e-27 or 0), while next to a real fold it
#: is of the order of the step times the curvature -- 1e-9 in the canard explosion of AUTO's ``fhn``
#: demo, where the parameter moves by 1e-10 over a whole family of orbits.
FOLD_FLOOR = 1e-12


@dataclass(frozen=True)
class UserEvent:
    """A point where a monitored quantity takes a given value (pass in :attr:`Settings.events`).

    Attributes
    ----------
    name : str
        Names the event; the located points carry it as :attr:`SpecialPoint.label`.
    quantity : str or callable
        ``"parameter"`` (the continuation parameter, the one the bounds apply to), the name of a
        free parameter of the problem (e.g. ``"a"`` on a curve in ``("a", "b")``), another string:
        that field of the problem's record (e.g. ``"period"``, ``"amplitude"`` of a periodic
        orbit, :mod:`~.continuation.records`; it must be a real number), or a callable ``quantity(u, record) -> float``
        of the unknown vector and the record.
    value : float
        The value of the quantity at the event (same units as the quantity).
    stop : bool
        End the branch at the located event (status :attr:`~.arclength.StopReason.USER_EVENT`,
        the event's point the branch's last); otherwise it is only recorded in ``branch.special``.
    """

    name: str
    quantity: str | Callable[[np.ndarray, Any], float]
    value: float
    stop: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise TypeError(f"name must be a non-empty string, got {self.name!r}")
        if not (isinstance(self.quantity, str) or callable(self.quantity)):
            raise TypeError(f"quantity must be 'parameter', a record's field or a callable, got {self.quantity!r}")
        if (not isinstance(self.value, numbers.Real) or isinstance(self.value, bool)
                or not math.isfinite(self.value)):
            raise ValueError(f"value must be a finite real number, got {self.value!r}")
        if not isinstance(self.stop, bool):
            raise TypeError(f"stop must be a bool, got {self.stop!r}")

    def measure(self, problem, u: np.ndarray, record: Any) -> float:
        """The monitored quantity at the point ``u`` with the problem's ``record`` there."""
        if callable(self.quantity):
            return float(self.quantity(u, record))
        if self.quantity == "parameter":
            return float(u[problem.mu_index])
        coordinates = names_of(problem)[0]
        if self.quantity in coordinates:
            return float(u[coordinates[self.quantity]])
        held = records.names(record)
        if self.quantity not in held:
            raise ValueError(f"quantity: {self.quantity!r} is neither a free parameter {sorted(coordinates)} "
                             f"nor a field of this problem's record (fields: {held})")
        return float(getattr(record, self.quantity))


@dataclass(frozen=True, eq=False)
class Observation:
    """The engine's view of one point: the problem's record and what the engine adds to it.

    Attributes
    ----------
    record : object
        What the problem's ``observe`` returned there (:mod:`~.continuation.records`; a dict wrapped by
        :func:`.records.as_record`).
    det_sign : int
        The branch point test: the sign of the bordered Jacobian's determinant.
    events : dict of str to float
        ``quantity - value`` of each user event, by name.
    """

    record: Any
    det_sign: int
    events: dict[str, float]


def observe(problem, u: np.ndarray, t: np.ndarray, lu, events: tuple[UserEvent, ...] = ()) -> Observation:
    """The problem's record at ``u`` with the branch point test's sign (from the LU of the bordered
    Jacobian ``lu``) and ``quantity - value`` of each user event."""
    record = records.as_record(problem.observe(u, t))
    return Observation(record, lu.det_sign(), {e.name: e.measure(problem, u, record) - e.value for e in events})


@dataclass
class SpecialPoint:
    """A special point: a zero of a test function between two points of a branch.

    Attributes
    ----------
    kind : PointKind
        What it is (after the problem's ``classify``).
    index : int
        Index of the branch point just before it (it lies between ``index`` and ``index + 1``).
    u, tangent : ndarray
        The solution and unit tangent there.
    record : object
        The problem's record there (:mod:`~.continuation.records`, e.g. a :class:`~.records.CycleRecord` with
        the multipliers).
    residual : float
        ``|test function|`` at the returned point (0 for the sign-valued BP test).
    located : bool
        True if the zero was bracketed to the tolerance (``u`` solves the system with the test
        function zero to that accuracy); False if it was only detected (the bracketing failed and
        ``u`` is the best iterate, possibly an end of the bracket).
    parameter_bracket : (float, float)
        The continuation parameter at the branch points ``index`` and ``index + 1``.
    label : str
        The :class:`UserEvent`'s name for a ``USER`` point, else empty.
    mesh : ndarray or None
        The problem's discretisation state where the point was located (a periodic orbit's mesh;
        None for equilibria): the mesh on which ``u`` is a solution.
    arclength : float
        Its arclength ``s`` from the branch point ``index`` (in the bracketing's parametrisation).
    coordinates : dict
        ``{parameter name: position in u}`` of the problem's free parameters: ``point[name]`` is
        that parameter's value here.
    test : str
        The test function whose zero it is (a :class:`PointKind` value before ``classify``, e.g.
        ``LPC`` for a cycle branch's arrival at a Hopf point; ``user:<name>`` for a user event).
    tests : dict of str to float
        Every test function's value here: the problem's, ``BP`` (the determinant's sign) and each
        user event's ``quantity - value`` under ``user:<name>``.
    normal_form : object or None
        The problem's normal-form data of the point (:class:`~.problem.HasNormalForm`; a Hopf point
        of equilibria: :class:`~shimmylib.engines.normal_form.LyapunovData` where the field has third
        derivatives), computed once it is located; None otherwise.
    """

    kind: PointKind
    index: int
    u: np.ndarray
    tangent: np.ndarray
    record: Any
    residual: float
    located: bool = True
    parameter_bracket: tuple[float, float] = (float("nan"), float("nan"))
    label: str = ""
    mesh: np.ndarray | None = None
    arclength: float = float("nan")
    coordinates: dict[str, int] = field(default_factory=dict)
    test: str = ""
    tests: dict[str, float] = field(default_factory=dict)
    normal_form: Any = None

    def __getitem__(self, name: str) -> float:
        """The value of the free parameter ``name`` at this point; :class:`ValueError` naming it if
        the problem has no such free parameter."""
        return float(self.u[coordinate(self.coordinates, name)])

    @property
    def bracket(self) -> tuple[int, int]:
        """The indices ``(index, index + 1)`` of the branch points between which it lies."""
        return self.index, self.index + 1


def coordinate(coordinates: dict[str, int], name: str) -> int:
    """``coordinates[name]``, or :class:`ValueError` naming ``name`` and the free parameters."""
    if not isinstance(name, str) or name not in coordinates:
        raise ValueError(f"{name!r} is not a free parameter of this problem (free: {sorted(coordinates)})")
    return coordinates[name]


_USER = "user:"  # prefix of a user event's test name
#: A branch point counts as located once its bracket is below ``BP_XTOL * ds`` where the corrector
#: stops converging (the bordered matrix of every corrector is singular at a branch point, and within
#: about 1e-7 of it Newton's updates stall at the round-off its condition allows): the secant of the
#: bordered test function across the bracket (:func:`_secant_branch_point`) is then accurate to the
#: bracket's width squared.
BP_XTOL = 1e-4


def _values(problem, obs: Observation, t: np.ndarray) -> dict[str, float]:
    values = dict(problem.tests(obs.record, t))
    values[PointKind.BP] = obs.det_sign
    values.update({_USER + name: g for name, g in obs.events.items()})
    return values


def sign_changes(before: dict[str, float], after: dict[str, float]) -> list[str]:
    """Names of test functions with a strict sign change between two points; a fold test's change
    counts only if it is significant (:data:`FOLD_FLOOR`)."""
    return [k for k in after if k in before and before[k] * after[k] < 0
            and (k not in FOLD_TESTS or max(abs(before[k]), abs(after[k])) > FOLD_FLOOR)]


def locate(problem, u0: np.ndarray, t0: np.ndarray, obs0: Observation, u1: np.ndarray, t1: np.ndarray,
           obs1: Observation, ds: float, settings, index: int = -1, xtol: float = 1e-11, max_iter: int = 60
           ) -> list[SpecialPoint]:
    """Locate every test-function zero between ``u0`` (``s = 0``) and ``u1`` (``s = ds``).

    ``obs0`` and ``obs1`` are the observations at the two points (from :func:`observe`, with the
    user events of ``settings.events``). A located point of a problem with normal forms
    (:class:`~.problem.HasNormalForm`) gets its ``normal_form`` there. The trial points are corrected to
    ``settings.locate_tol`` (or ``settings.tol`` if tighter). Returns the classified special points
    (possibly none) in the order of their arclength; a zero that cannot be bracketed to ``xtol * ds``
    within ``max_iter`` trials (or whose trial points do not converge) is still returned with
    ``located=False``, its ``residual`` telling how well.
    """
    before, after = _values(problem, obs0, t0), _values(problem, obs1, t1)
    changed = sign_changes(before, after)
    if changed and settings.locate_tol < settings.tol:
        settings = dataclasses.replace(settings, tol=settings.locate_tol)
    mesh = problem.mesh_state() if implements(problem, Discretised) else None
    mu = problem.mu_index
    found = []
    for name in changed:
        u, t, obs, res, located, s = _bracket(problem, name, u0, t0, before[name], u1, t1, obs1, after[name],
                                              ds, settings, xtol, max_iter)
        label = name[len(_USER):] if name.startswith(_USER) else ""
        kind = (PointKind.USER if label else problem.classify(name, u, t, obs.record)
                if implements(problem, ClassifiesPoints) else name)
        if kind is not None:
            kind = PointKind(kind)
            normal_form = (problem.normal_form(kind, u, obs.record)
                           if located and implements(problem, HasNormalForm) else None)
            found.append(SpecialPoint(kind, index, u, t, obs.record, float(res), located,
                                      (float(u0[mu]), float(u1[mu])), label, mesh, float(s),
                                      names_of(problem)[0], str(name), _values(problem, obs, t), normal_form))
    return sorted(found, key=lambda p: p.arclength)


def _bracket(problem, name, u0, t0, f0, u1, t1, obs1, f1, ds, settings, xtol, max_iter):
    """Illinois regula falsi (bisection for the sign-valued BP test) for the zero of test ``name`` on
    ``s`` in ``(0, ds)``; returns ``(u, t, obs, |test|, located, s)`` of the best trial point (a BP
    is located to ``xtol * ds``, or to :data:`BP_XTOL` ``* ds`` where the corrector stops converging)."""

    sign_only = name == PointKind.BP
    a, fa, b, fb = 0.0, f0, ds, f1
    ua, ub = u0, u1  # corrected points at the bracket's ends
    best = (u1, t1, obs1, abs(fb), ds)
    side = 0
    located = False
    for _ in range(max_iter):
        if b - a <= xtol * ds:
            located = True
            break
        s = 0.5 * (a + b) if sign_only else (a * fb - b * fa) / (fb - fa)
        if not a < s < b:
            s = 0.5 * (a + b)
        u = None
        for trial in (s, 0.5 * (a + b), s + 1e-3 * (b - a)):  # the exact zero may be singular
            s = trial
            interpolated = ua + (s - a) / (b - a) * (ub - ua)
            for guess in (u0 + s * t0, interpolated):  # both on the hyperplane <t0, u - u0> = s
                u, _it, _why, lu, _ = correct_with_factors(problem, guess, t0, settings)
                if u is not None:
                    break
            if u is not None:
                break
        if u is None:  # next to a branch point the corrector's bordered matrix is (nearly) singular
            located = sign_only and b - a <= BP_XTOL * ds
            break
        t, lu = tangent(problem, u, t0, lu)  # the corrector's last factors, as on the branch
        if sign_only:  # the observation (multipliers) is needed at the located point only
            obs, fs = lu, lu.det_sign()
        else:
            obs = observe(problem, u, t, lu, settings.events)
            fs = _values(problem, obs, t)[name]
        best = (u, t, obs, 0.0 if sign_only else abs(fs), s)
        if fs == 0.0:
            located = True
            break
        if np.sign(fs) == np.sign(fa):
            a, fa, ua = s, fs, u
            if side == -1 and not sign_only:
                fb /= 2
            side = -1
        else:
            b, fb, ub = s, fs, u
            if side == 1 and not sign_only:
                fa /= 2
            side = 1
    u, t, obs, res, s = best
    if sign_only:  # the secant if it applies (the determinant's sign is round-off within 1e-11 of the point)
        refined = _secant_branch_point(problem, t0, a, ua, b, ub)
        if refined is not None:
            s, u, obs = refined
        located = located and (refined is not None or b - a <= xtol * ds)
        # the bordered matrix is singular at a branch point, so a trial point's tangent next to it is
        # round-off in the kernel's second direction: the branch's tangent is interpolated between
        # the step's regular ends instead (an error of order ds^2)
        t = t0 + (s / ds) * (t1 - t0)
        t = t / math.sqrt(problem.weights @ t**2)
    if not isinstance(obs, Observation):  # a BP trial point (its factors kept): observe it now
        obs = observe(problem, u, t, obs, settings.events)
    return u, t, obs, res, located, s


def _secant_branch_point(problem, t0, a, ua, b, ub):
    """The branch point between the corrected bracket ends ``ua`` (``s = a``) and ``ub`` (``s = b``):
    ``(s, u, factors)`` at the secant zero of the bordered test ``g(s) = -1 / (c^T B(s)^{-1} b)``, or
    None if ``g`` does not change sign.

    ``B(s)`` is the bordered Jacobian ``[G_u; w t0^T]`` and ``b, c`` are fixed vectors (any not
    orthogonal to its singular vectors): ``g`` is continuous and linear in ``s`` near the point where
    ``B`` is singular, so the secant through the ends of a bracket of width ``w`` has an error of order
    ``w^2``; ``u`` is interpolated between the ends (no corrector: its matrix is singular there), with
    an error of the same order.
    """

    rng = np.random.default_rng(0)
    left, right = rng.standard_normal(ua.size), rng.standard_normal(ua.size)
    g, factors = [], None
    for u in (ua, ub):
        try:
            lu = bordered_factors(problem, u, problem.weights * t0)
            g.append(-1.0 / (right @ lu.solve(left)))
        except (RuntimeError, ArithmeticError):
            return None
        factors = factors or lu
    if not g[0] * g[1] < 0:
        return None
    s = a - g[0] * (b - a) / (g[1] - g[0])
    return s, ua + (s - a) / (b - a) * (ub - ua), factors
