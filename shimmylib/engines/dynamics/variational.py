"""The one variational propagator: a state and tangent vectors carried along by the exact Jacobian.

Along the solution ``x(t)`` of ``dx/dt = f(x)``, tangent vectors obey ``dV/dt = J(x(t)) V``, so
``V(t) = Phi(t) V(0)`` with ``Phi`` the fundamental matrix (``V(0) = I`` gives ``Phi`` itself; over
one period of a cycle, the monodromy matrix). :func:`propagate` integrates the state and ``k``
tangent vectors together with :func:`~shimmylib.engines.dynamics.flows.integrate`, so it inherits the
step and wall-clock budget, the escape box (applied to the state only), the stiffness switch (the
implicit method gets the block-diagonal Jacobian ``diag(J, J, ..., J)`` of the augmented system, which
is exact for the tangent part) and the :class:`~shimmylib.engines.dynamics.flows.Status` verdict.

Every variational computation of the library goes through it: Floquet multipliers
(:func:`monodromy`, :func:`monodromy_variational`), Newton
shooting (:mod:`.shooting`) and the largest Lyapunov exponent (:mod:`.lyapunov`), with the same
default accuracy :data:`RTOL` / :data:`ATOL`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from ..continuation.field import Field
from ..system import System, from_source
from .flows import Budget, Flow, Status, Trajectory, integrate, kernel_field

__all__ = ["RTOL", "ATOL", "Propagation", "variational_flow", "tangent_system", "propagate", "monodromy",
           "monodromy_variational", "PropagationError"]

#: Default relative and absolute tolerance of every variational integration.
RTOL: float = 1e-10
ATOL: float = 1e-12


@dataclass(frozen=True)
class Propagation:
    """Result of :func:`propagate`.

    Attributes
    ----------
    t : float
        Time reached (the end time, a terminal event, or where the run stopped).
    x : ndarray (n,)
        State at ``t``.
    V : ndarray (n, k)
        Tangent vectors at ``t``: ``Phi(t, t0) V0``.
    status : Status
        Verdict of the integration.
    message : str
        Details for people.
    trajectory : Trajectory
        The augmented run (its states are ``(x, vec V)``, shape ``(n + n k,)``, ``V`` row-major).
    """

    t: float
    x: np.ndarray
    V: np.ndarray
    status: Status
    message: str
    trajectory: Trajectory


class PropagationError(RuntimeError):
    """A variational integration that had to succeed did not; ``status`` says how it ended."""

    def __init__(self, propagation: Propagation) -> None:
        super().__init__(f"variational equations: {propagation.status.value}: {propagation.message}")
        self.status = propagation.status
        self.propagation = propagation


def variational_flow(flow: Flow, k: int) -> Flow:
    """The augmented flow of ``z = (x, vec V)``, ``V`` of shape ``(n, k)``: ``(f(x), J(x) V)``.

    Its Jacobian is the block-diagonal ``diag(J, ..., J)`` (the term ``d(J V)/dx`` is left out: it only
    slows the Newton iterations of an implicit method, never changes the solution); its decay rate is
    the state's. For a flow bound from a :class:`~shimmylib.engines.system.System`
    (:attr:`Flow.bound`) the augmented field is the Numba kernel of the variational system
    (:func:`tangent_system`), compiled once per system and ``k``, and the augmented flow is bound to
    ``(tangent_system(system, k), par)``; otherwise it is assembled from ``flow.fun`` and ``flow.jac``
    at every call.
    """
    if flow.jac is None:
        raise ValueError("variational equations need the flow's Jacobian (Flow.jac)")
    if not (isinstance(k, (int, np.integer)) and k >= 1):
        raise ValueError(f"number of tangent vectors k must be a positive integer, got {k!r}")
    n = flow.n

    bound = None
    if flow.bound is not None:
        system, par = flow.bound
        bound = (tangent_system(system, int(k)), par)
        fun = kernel_field(bound[0].numba_rhs, n + n * k, par)
    else:
        def fun(t: float, z: np.ndarray) -> np.ndarray:
            x = z[:n]
            return np.concatenate([flow.fun(t, x), (flow.jac(t, x) @ z[n:].reshape(n, k)).ravel()])

    def jac(t: float, z: np.ndarray) -> np.ndarray:
        return _block(flow.jac(t, z[:n]), k)

    return Flow(fun, n + n * k, jac, decay_rate=lambda t, z: flow.rate(t, z[:n]),
                rate_above=lambda t, z, level: flow.rate_exceeds(t, z[:n], level), bound=bound)


def tangent_system(system: System, k: int) -> System:
    """The variational equations of ``system`` with ``k`` tangent vectors, as a :class:`System`.

    States ``(x, vec V)`` (``n + n k``, ``V`` of shape ``(n, k)`` row-major, its entries named
    ``_v<i>_<l>``), the same parameters, and the field ``(f(x), J(x) V)`` with the exact symbolic
    Jacobian ``J``. Built once per system, its current key (a stale model entry replaced since gives
    a new one) and ``k`` in a process; its Numba kernel is cached on disk.
    """
    if not (isinstance(k, int) and k >= 1):
        raise ValueError(f"number of tangent vectors k must be a positive integer, got {k!r}")
    return _tangent_system(system, system.key, k)


@functools.lru_cache(maxsize=None)
def _tangent_system(system: System, key: str, k: int) -> System:
    """:func:`tangent_system` of ``system`` whose key is ``key`` (the cache's key, with ``system``)."""
    vectors = tuple(f"_v{i}_{j}" for i in range(system.n) for j in range(k))
    return from_source(system.states + vectors, system.params, functools.partial(_tangent_equations, system, k),
                       sources=[__file__], label=f"tangent_system({key}, {k})",
                       name=f"{system.name} with {k} tangent vector(s)")


def _tangent_equations(system: System, k: int) -> tuple:
    """States ``(x, V)``, parameters and field ``(f(x), J(x) V)`` of :func:`tangent_system`, symbolically."""
    import sympy as sp

    x, q = system.symbols
    n = system.n
    V = sp.Matrix(n, k, sp.symbols(f"_v0:{n}_0:{k}"))
    JV = sp.Matrix(system.exprs).jacobian(x) * V
    return (*x, *V), q, [*system.exprs, *JV]


def _block(J: np.ndarray, k: int) -> np.ndarray:
    """``diag(J, J ⊗ I_k)`` in the ordering of ``(x, vec V)`` (``V`` row-major, shape ``(n, k)``)."""
    return np.block([[J, np.zeros((J.shape[0], J.shape[0] * k))],
                     [np.zeros((J.shape[0] * k, J.shape[0])), np.kron(J, np.eye(k))]])


def propagate(flow: Flow, x0: ArrayLike, t_span: tuple[float, float], V0: ArrayLike | None = None, *,
              events: Sequence[Callable] = (), bound: float = np.inf, method: str = "DOP853",
              rtol: float = RTOL, atol: float = ATOL, budget: Budget | None = None) -> Propagation:
    """Integrate the state and the tangent vectors ``V0`` (default the identity) over ``t_span``.

    Parameters
    ----------
    flow : Flow
        The system, with its exact Jacobian.
    x0 : array_like (n,)
        Initial state.
    t_span : (float, float)
        Start and end time.
    V0 : array_like (n, k), optional
        Initial tangent vectors; default ``I`` (the result is then the fundamental matrix).
    events : sequence of callables
        Event functions of the *state*, ``g(t, x)`` with ``x`` of shape ``(n,)`` (attributes
        ``direction`` and ``terminal`` as for :func:`integrate`).
    bound, method, rtol, atol, budget :
        As for :func:`~shimmylib.engines.dynamics.flows.integrate`; the escape box applies to the state.

    Returns
    -------
    Propagation
        Never raises on a failed run: see ``status``.
    """
    x0 = flow.check_state(x0)
    n = flow.n
    V0 = np.eye(n) if V0 is None else np.asarray(V0, dtype=float)
    if V0.ndim == 1:
        V0 = V0[:, None]
    if V0.ndim != 2 or V0.shape[0] != n or not np.all(np.isfinite(V0)):
        raise ValueError(f"tangent vectors V0 must be a finite array of shape ({n}, k), got {V0.shape}")
    k = V0.shape[1]
    on_state = [_on_state(g, n) for g in events]
    traj = integrate(variational_flow(flow, k), np.concatenate([x0, V0.ravel()]), t_span, t_eval=[], events=on_state,
                     bound=bound, method=method, rtol=rtol, atol=atol, budget=budget, bounded=n)
    z = traj.x_last
    return Propagation(t=traj.t_last, x=z[:n].copy(), V=z[n:].reshape(n, k).copy(), status=traj.status,
                       message=traj.message, trajectory=traj)


def _on_state(g: Callable, n: int) -> Callable:
    def event(t: float, z: np.ndarray) -> float:
        return g(t, z[:n])
    event.direction = getattr(g, "direction", 0)
    event.terminal = getattr(g, "terminal", False)
    return event


def monodromy(flow: Flow, x0: ArrayLike, T: float, *, rtol: float = RTOL, atol: float = ATOL,
              method: str = "DOP853", budget: Budget | None = None) -> Propagation:
    """The monodromy matrix ``Phi(T)`` of the orbit through ``x0`` with period ``T``: ``propagate(...).V``.

    Its eigenvalues are the Floquet multipliers (one of them 1 for an autonomous orbit).
    """
    if not (np.isfinite(T) and T > 0):
        raise ValueError(f"period T must be finite and positive, got {T!r}")
    return propagate(flow, x0, (0.0, float(T)), rtol=rtol, atol=atol, method=method, budget=budget)


def monodromy_variational(field: Field, x0: np.ndarray, T: float, par: np.ndarray,
                          rtol: float = 1e-11, atol: float = 1e-12) -> np.ndarray:
    """Monodromy matrix ``(n, n)`` from the variational equations integrated over ``[0, T]``.

    ``x0`` (shape ``(n,)``) is a point on the orbit of period ``T`` (in the field's time units) and
    ``par`` the field's parameter vector (``field`` a :class:`~shimmylib.engines.system.System` or
    any continuation :class:`~shimmylib.engines.continuation.field.Field`). The integration is
    :func:`monodromy` (exact Jacobian, step and wall-clock budget, stiffness switch).

    Raises
    ------
    ValueError
        If ``x0`` does not have shape ``(n,)`` or ``T`` is not finite and positive.
    PropagationError
        If the integration does not complete; its ``status`` says how it ended.
    """
    result = monodromy(Flow.from_system(field, par), x0, T, rtol=rtol, atol=atol)
    if result.status is not Status.COMPLETED:
        raise PropagationError(result)
    return result.V
