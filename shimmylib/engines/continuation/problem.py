"""The continuation problem: what :func:`.arclength.continuation` and its helpers ask of a problem.

A problem describes ``G(u) = 0``, ``G: R^{N+1} -> R^N``, whose solution set is the branch; ``u``
holds the unknowns with the continuation parameter at ``u[mu_index]``. To add a problem type,
implement :class:`ContinuationProblem` (the required members) and, for the solver, either
:class:`HasJacobian` or :class:`FactorsJacobian`; the other protocols are optional capabilities that
the engine uses where a problem has them:

================================  ====================================================================
protocol                          used by
================================  ====================================================================
:class:`ContinuationProblem`      every step (required)
:class:`HasJacobian`              the corrector and tangent (one of these two is required), branch
                                  switching (:func:`.switching.switch_direction`, required there)
:class:`FactorsJacobian`          the corrector and tangent, in place of the Jacobian
:class:`StopsBranch`              ending a branch with a status (e.g. a cycle that shrank to an
                                  equilibrium)
:class:`AdaptsMesh`               mesh adaptation every ``Settings.adapt_every`` steps
:class:`LimitsStep`               a problem-specific limit on the arclength step
:class:`ClassifiesPoints`         naming (or dropping) a zero of a test function
:class:`HasNormalForm`            normal-form data of a located special point
                                  (:attr:`.events.SpecialPoint.normal_form`)
:class:`Discretised`              storing each point's mesh (:class:`.arclength.Branch` ``meshes``),
                                  restarting and switching from a stored point
================================  ====================================================================

Each accepted point's ``observe`` result is its *record*: a frozen dataclass of :mod:`~.continuation.records`
for the package's problems, stored on the branch (:attr:`.arclength.Branch.records`) and handed
back to the problem's ``tests``, ``stop``, ``max_step``, ``classify`` and ``normal_form``. A user
problem may return its own frozen dataclass or a plain dict: a dict is wrapped into a
:class:`~.records.MappingRecord`, read by key (``record["x"]``, as the dict was) and by attribute
(``record.x``, as :meth:`.arclength.Branch.observed` reads it).

The engine asks :func:`implements` whether a problem's class has a capability's methods (once per
class: ``isinstance`` with a runtime-checkable protocol costs tens of microseconds, a small Newton
step about as much); the protocols are also :func:`typing.runtime_checkable` for ``isinstance``, and
:func:`check_problem` names what a problem lacks.
:class:`.equilibria.EquilibriumProblem` is the simplest implementation (``f(x, par) = 0``);
:class:`.periodic.PeriodicOrbitProblem` implements every protocol.
"""

from __future__ import annotations

import functools
from typing import Any, Protocol, runtime_checkable

import numpy as np

__all__ = ["ContinuationProblem", "HasJacobian", "Factors", "FactorsJacobian", "StopsBranch", "AdaptsMesh",
           "LimitsStep", "ClassifiesPoints", "HasNormalForm", "Discretised", "Named", "names_of", "implements",
           "check_problem"]


@runtime_checkable
class ContinuationProblem(Protocol):
    """The required members of a continuation problem.

    Attributes
    ----------
    weights : ndarray, shape (N + 1,)
        Weights of the inner product ``<a, b>_w = sum(w a b)`` of the arclength condition and of the
        tangent's normalisation (a periodic orbit's profile enters with quadrature-like weights).
    mu_index : int
        Position of the continuation parameter in ``u``.
    """

    weights: np.ndarray
    mu_index: int

    def residual(self, u: np.ndarray) -> np.ndarray:
        """``G(u)``, shape ``(N,)``, for ``u`` of shape ``(N + 1,)``."""

    def accept(self, u: np.ndarray, t: np.ndarray) -> None:
        """Called once the point ``u`` with unit tangent ``t`` is accepted (a periodic orbit moves
        its phase reference to it); may do nothing."""

    def observe(self, u: np.ndarray, t: np.ndarray) -> Any:
        """The point's record, stored on the branch: a frozen dataclass (e.g.
        :class:`~.records.CycleRecord` with the multipliers) or a dict (wrapped into a
        :class:`~.records.MappingRecord`). Called once per accepted or located point."""

    def tests(self, record: Any, t: np.ndarray) -> dict[str, float]:
        """Test-function values from a point's record: ``name -> value``; a sign change between two
        points is located as a special point named ``name`` (a :class:`~.events.PointKind` value,
        unless :class:`ClassifiesPoints` renames it)."""


@runtime_checkable
class HasJacobian(Protocol):
    """A problem whose solver uses its Jacobian (sparse or, for small problems, dense)."""

    def jacobian(self, u: np.ndarray) -> Any:
        """``G_u(u)``, shape ``(N, N + 1)``: an array or a :mod:`scipy.sparse` matrix."""


class Factors(Protocol):
    """LU factors of a square matrix."""

    def solve(self, b: np.ndarray) -> np.ndarray:
        """The solution ``x`` of ``A x = b``."""

    def det_sign(self) -> int:
        """The sign of ``det(A)`` (+1 or -1), for the branch point test."""


@runtime_checkable
class FactorsJacobian(Protocol):
    """A problem with a structured solver, used in place of its Jacobian."""

    def factor(self, u: np.ndarray, rows: np.ndarray) -> Factors:
        """The factors of ``G_u(u)`` with the rows ``rows`` (shape ``(k, N + 1)``) appended below."""


@runtime_checkable
class StopsBranch(Protocol):
    """A problem that can end its branch at an accepted point."""

    def stop(self, u: np.ndarray, record: Any) -> tuple[Any, str] | None:
        """``(status, message)`` to end the branch at ``u`` (a :class:`~.arclength.StopReason` and
        words), or ``None`` to go on."""


@runtime_checkable
class AdaptsMesh(Protocol):
    """A discretised problem that redistributes its mesh."""

    def adapt(self, u: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The point and tangent on the adapted mesh (the problem now uses that mesh)."""


@runtime_checkable
class LimitsStep(Protocol):
    """A problem with its own limit on the arclength step."""

    def max_step(self, record: Any, t: np.ndarray) -> float:
        """The largest next step (in the weighted norm) after a point with record ``record``."""


@runtime_checkable
class ClassifiesPoints(Protocol):
    """A problem that names the zeros of its test functions."""

    def classify(self, kind: str, u: np.ndarray, t: np.ndarray, record: Any) -> str | None:
        """The kind of the zero of test ``kind`` at ``u`` (a :class:`~.events.PointKind` value), or
        ``None`` to drop it (e.g. a neutral saddle mistaken for a Hopf point)."""


@runtime_checkable
class HasNormalForm(Protocol):
    """A problem that describes its located special points by their normal form."""

    def normal_form(self, kind: str, u: np.ndarray, record: Any) -> Any:
        """Normal-form data of the located point ``u`` of kind ``kind`` (e.g. the first Lyapunov
        coefficient of a Hopf point), or None; called once per located point, never on the branch."""


@runtime_checkable
class Discretised(Protocol):
    """A problem on a mesh that changes along the branch."""

    def mesh_state(self) -> Any:
        """The current mesh (stored with each point of the branch)."""

    def on_mesh(self, mesh: Any) -> Discretised:
        """The problem on ``mesh``: itself if it is the current mesh, else a copy (never re-meshed in place)."""


class Named(Protocol):
    """Optional attributes naming a problem's free parameters, so that results are read by name.

    Attributes
    ----------
    coordinates : dict of str to int
        ``{name: position in u}`` of the free parameters: the branch and its special points are read
        by these names (``branch["mu"]``, ``point["mu"]``).
    parameter : str
        The name of the continuation parameter, the one :attr:`~.arclength.Settings.bounds` apply to.
    """

    coordinates: dict[str, int]
    parameter: str


def names_of(problem: object) -> tuple[dict[str, int], str | None]:
    """``(coordinates, parameter)`` of a problem (:class:`Named`); ``({}, None)`` where it names none."""
    return dict(getattr(problem, "coordinates", {})), getattr(problem, "parameter", None)


_REQUIRED = ("weights", "mu_index", "residual", "accept", "observe", "tests")


@functools.cache
def _class_implements(cls: type, protocol: type) -> bool:
    methods = [name for name, member in vars(protocol).items() if callable(member) and not name.startswith("_")]
    return all(callable(getattr(cls, name, None)) for name in methods)


def implements(problem: object, protocol: type) -> bool:
    """Whether the class of ``problem`` defines every method of ``protocol`` (one of this module's
    capabilities), e.g. ``implements(problem, AdaptsMesh)``; answered once per class."""
    return _class_implements(type(problem), protocol)


def check_problem(problem: object) -> None:
    """Raise :class:`TypeError` naming the required members ``problem`` lacks (:class:`ContinuationProblem`,
    and a ``jacobian`` or a ``factor``)."""
    missing = [name for name in _REQUIRED if getattr(problem, name, None) is None]
    if not (implements(problem, HasJacobian) or implements(problem, FactorsJacobian)):
        missing.append("jacobian (or factor)")
    if missing:
        raise TypeError(f"problem ({type(problem).__name__}) lacks the continuation problem's "
                        f"{', '.join(missing)}; see shimmylib.engines.continuation.problem")
