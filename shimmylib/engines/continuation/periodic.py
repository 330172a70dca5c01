"""Branches of periodic orbits: the continuation problem on top of collocation, Floquet and events.

:class:`PeriodicOrbitProblem` makes a :class:`.collocation.Collocation` system a continuation problem
(see :mod:`.arclength`): its phase reference follows the branch, every point carries its Floquet
multipliers and amplitude (a :class:`~.records.CycleRecord`), the LPC / NS / PD / BP test functions of :mod:`.events` are evaluated, the
mesh is adapted on request, and the branch stops when the orbit shrinks to an equilibrium (a Hopf
point) or when the mesh can no longer resolve it.

:func:`start_from_samples` turns an approximate orbit (e.g. the normal-form cycle near a Hopf point,
or the linear one of :func:`hopf_guess`) into the first point and direction of a branch: Newton's
method with the period and the parameter free and the projection of the orbit's deviation from the
equilibrium held fixed, which is well posed arbitrarily close to the Hopf point, whatever its
criticality. :func:`double_period` starts the period-doubled branch at a period-doubling point.
"""

from __future__ import annotations

import copy
import functools
import math
from typing import Callable

import numpy as np

from . import floquet
from .arclength import Branch, Settings, StopReason, continuation
from .corrector import correct
from .collocation import Collocation
from .events import signed_smallest_factor
from .events import PointKind, SpecialPoint
from .field import Field, state_position
from .records import CycleRecord

__all__ = ["PeriodicOrbitProblem", "continue_orbits", "double_period", "hopf_guess", "start_from_samples"]


class PeriodicOrbitProblem:
    """A branch of periodic orbits in the first free parameter of ``coll``.

    Parameters
    ----------
    coll : Collocation
        The discretisation (its mesh changes when the branch adapts it).
    component : str, callable or None
        What is reported as ``amplitude``: a state, by name (one of the field's ``states``; None:
        the first state), whose maximum modulus over the orbit
        it is (and whose largest deviation from its mean is reported as ``deviation``; the two
        agree for an orbit symmetric about an equilibrium at the origin), or a callable
        ``component(x) -> float`` of the orbit sampled densely, ``x`` of shape ``(n, K)`` (then
        ``deviation`` is the largest deviation of any state from its mean).
    min_amplitude : float
        Orbits whose ``deviation`` is smaller than this count as the equilibrium: the branch stops with
        :attr:`~.arclength.StopReason.REACHED_EQUILIBRIUM` when the deviation falls below it, or when
        a zero of the fold or branch point test is located at an orbit of at most twice this
        deviation (the branch passing through the equilibrium, where it folds back onto itself
        shifted by half a period); that point is reported as ``PointKind.HOPF``. Steps are limited
        so that the orbit's RMS size changes by at most half of itself (:meth:`max_step`): the
        branch cannot jump across the equilibrium.
    mesh_tol : float
        The branch ends with :attr:`~.arclength.StopReason.MESH_FAILURE` when the estimated
        discretisation error, relative to the orbit's size, exceeds this value.
    min_size : float
        The same test as ``min_amplitude`` on the whole orbit: its RMS size ``size`` (:meth:`size`,
        all states together), so that a state that barely takes part in the oscillation cannot end
        the branch (:func:`.branches.cycles_from_hopf` uses this one, at half the starting size).

    Attributes
    ----------
    parameter : str
        The continuation parameter, ``coll.free[0]`` (the one :class:`.arclength.Settings` bounds).
    coordinates : dict
        ``{name: position in u}`` of ``coll``'s free parameters: ``branch[parameter]`` and
        ``point[parameter]`` read it.
    """

    def __init__(self, coll: Collocation, component: str | Callable[[np.ndarray], float] | None = None,
                 min_amplitude: float = 0.0, mesh_tol: float = 1e-3, *, min_size: float = 0.0):
        self.coll = coll
        self.component = component
        self._state = _component(coll.field, component)
        self.min_amplitude, self.mesh_tol = float(min_amplitude), float(mesh_tol)
        self.min_size = float(min_size)
        self.parameter = coll.free[0]
        self.coordinates = coll.coordinates
        self.mu_index = self.coordinates[self.parameter]
        self.at_equilibrium = False

    @property
    def weights(self) -> np.ndarray:
        return self.coll.weights

    def residual(self, u):
        return self.coll.residual(u)

    def jacobian(self, u):
        """The sparse Jacobian of :meth:`residual` (:meth:`.Collocation.jacobian`), e.g. for branch
        switching."""
        return self.coll.jacobian(u)

    def on_mesh(self, mesh: np.ndarray) -> "PeriodicOrbitProblem":
        """This problem on ``mesh`` (e.g. a branch point's ``meshes[k]``): ``self`` if it already has
        that mesh, else a copy with its own copy of the collocation (this problem is not changed)."""
        mesh = np.asarray(mesh, dtype=float)
        if np.array_equal(mesh, self.coll.mesh):
            return self
        other = copy.copy(self)
        other.coll = copy.copy(self.coll)
        other.coll.set_mesh(mesh)
        other.at_equilibrium = False
        return other

    def size(self, u: np.ndarray) -> float:
        """The orbit's RMS size: the root mean square over the nodes of ``|x - mean x|`` (all states)."""
        X = self.coll.split(u)[0]
        return float(np.sqrt(np.mean(np.sum((X - X.mean(axis=0)) ** 2, axis=1))))

    def factor(self, u, rows):
        """The bordered Jacobian ``[G_u; rows]`` factorised by condensation
        (:meth:`.Collocation.factor`)."""
        return self.coll.factor(u, rows=rows)

    def accept(self, u, t):
        self.coll.set_reference(u)

    def mesh_state(self) -> np.ndarray:
        return self.coll.mesh.copy()

    def observe(self, u, t) -> CycleRecord:
        """Multipliers (from condensation of the collocation blocks), amplitude, deviation, period,
        stability and RMS size."""
        coll = self.coll
        mu = floquet.multipliers(floquet.monodromy_collocation(coll, u))
        x = coll.dense(u)[1]
        if callable(self._state):
            means = np.einsum("i,c,icn->n", coll.h, coll.gw, coll.gauss_values(u)[0])
            amplitude = float(self._state(x.copy()))  # the samples are shared
            deviation = float(np.max(np.abs(x - means[:, None])))
        else:
            mean = np.einsum("i,c,ic->", coll.h, coll.gw, coll.gauss_values(u)[0][:, :, self._state])
            amplitude = coll.maximum(u, self.component)
            deviation = float(np.max(np.abs(x[self._state] - mean)))
        return CycleRecord(mu, amplitude, float(u[coll.period_index]), deviation, floquet.is_stable(mu), self.size(u))

    def max_step(self, record, t) -> float:
        """The step that changes the orbit's RMS size by at most half of it (along the tangent ``t``),
        so that a step cannot jump across the equilibrium (zero size)."""
        k = self.coll.period_index
        rate = np.sqrt(self.coll.weights[:k] @ t[:k] ** 2) + 1e-300
        return 0.5 * record.size / rate

    def tests(self, record, t) -> dict[str, float]:
        """The LPC, NS and PD test functions of :mod:`.events` at a point with unit tangent ``t``.

        NS and PD are the signs of ``Re prod_{i<j} (m_i m_j - 1)`` and ``Re prod_i (m_i + 1)`` over
        the nontrivial multipliers ``m`` times the smallest factor's modulus
        (:func:`.events.signed_smallest_factor`): the plain products' signs and zeros without
        their overflow or underflow for many strongly unstable or contracting multipliers.
        """
        m = floquet.nontrivial(record.multipliers)
        i, j = _pairs(m.size)
        return {PointKind.LPC: float(t[self.mu_index]),
                PointKind.NS: signed_smallest_factor(m[i] * m[j] - 1.0),
                PointKind.PD: signed_smallest_factor(m + 1.0)}

    def classify(self, kind, u, t, record) -> str | None:
        """Keep a zero of the NS test only for a complex pair on the unit circle (not a neutral
        saddle), and of the PD test only for a real multiplier at -1."""
        m = floquet.nontrivial(record.multipliers)
        if kind in (PointKind.LPC, PointKind.BP) and self._small(record, 2.0):
            self.at_equilibrium = True
            return PointKind.HOPF
        if kind == PointKind.NS:
            k = int(np.argmin(np.abs(np.abs(m) - 1.0)))
            return kind if abs(m[k].imag) > 1e-6 and abs(abs(m[k]) - 1.0) < 1e-3 else None
        if kind == PointKind.PD:
            return kind if np.min(np.abs(m + 1.0)) < 1e-3 else None
        return kind

    def _small(self, record: CycleRecord, factor: float, strict: bool = False) -> bool:
        """Whether the orbit counts as the equilibrium: its deviation or size below ``factor`` times
        ``min_amplitude`` or ``min_size`` (``strict``: below, else at most)."""
        if strict:
            return record.deviation < factor * self.min_amplitude or record.size < factor * self.min_size
        return record.deviation <= factor * self.min_amplitude or record.size <= factor * self.min_size

    def error_estimate(self, u) -> float:
        """Estimated interpolation error ``h^(m+1) |x^(m+1)| / (m+1)!`` relative to the orbit's size.

        An upper estimate: the collocation solution is more accurate still at the mesh points.
        """
        m = self.coll.ncol
        dens = self.coll.monitor(u)
        X = self.coll.split(u)[0]
        size = float((X.max(axis=0) - X.min(axis=0)).max()) + 1e-300  # the largest state's range
        return float(np.max((dens * self.coll.h) ** (m + 1)) / math.factorial(m + 1) / size)

    def stop(self, u, record) -> tuple[StopReason, str] | None:
        if self._small(record, 1.0, strict=True) or self.at_equilibrium:
            self.at_equilibrium = False  # the next branch of this problem starts afresh
            return (StopReason.REACHED_EQUILIBRIUM,
                    f"deviation below {self.min_amplitude:g} or size below {self.min_size:g}: "
                    "the orbit shrank to an equilibrium (Hopf point)")
        err = self.error_estimate(u)
        if err > self.mesh_tol:
            return (StopReason.MESH_FAILURE,
                    f"mesh cannot resolve the orbit (error estimate {err:.2g} > {self.mesh_tol:g})")
        return None

    def adapt(self, u, t):
        """Move the point and its tangent onto a mesh that equidistributes the error estimate.

        Both are interpolated from the old mesh's piecewise polynomials, without a correction (as
        AUTO-07p adapts): the moved point solves the new mesh's equations to the discretisation
        error, and the next step's corrector brings the branch onto them. The moved point becomes the
        phase reference; the tangent keeps unit length.
        """
        coll = self.coll
        old = coll.mesh.copy()
        k = coll.period_index
        u_new = coll.remesh(u, coll.adapted_mesh(u))
        t_new = np.concatenate([coll.interpolate(t[:k].reshape(coll.n_nodes, coll.n), old).ravel(), t[k:]])
        coll.set_reference(u_new)  # the phase reference on the new mesh's collocation points
        return u_new, t_new / math.sqrt(coll.weights @ t_new**2)


def _component(field: Field, component) -> int | Callable[[np.ndarray], float]:
    """The position of the state named ``component`` (0 for None) or the callable itself;
    :class:`TypeError` / :class:`ValueError` naming ``component`` otherwise."""
    if callable(component):
        return component
    return 0 if component is None else state_position(field, component)


@functools.cache
def _pairs(size: int) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs ``i < j`` of ``size`` multipliers (for the NS test's products)."""
    return np.triu_indices(size, 1)


def start_from_samples(problem: PeriodicOrbitProblem, tau: np.ndarray, x: np.ndarray, T: float,
                       par: np.ndarray, x_eq: np.ndarray | None, settings: Settings = Settings()
                       ) -> tuple[np.ndarray, np.ndarray]:
    """First point and direction of a branch from a sampled approximate orbit.

    Parameters
    ----------
    problem : PeriodicOrbitProblem
    tau : array, shape (K,)
        Sample times scaled to ``[0, 1]``.
    x : array, shape (n, K)
        Approximate orbit (e.g. the normal-form cycle, or :func:`hopf_guess`).
    T : float
        Approximate period.
    par : array
        Full parameter vector (the free parameter's value is the initial guess).
    x_eq : array, shape (n,), or None
        The equilibrium the orbit surrounds; the direction of the branch is the deviation
        ``x - x_eq`` (with zero period and parameter components), held fixed by the correction
        while the parameter moves (a start next to a Hopf point). None: the orbit is corrected at
        the fixed parameter and the direction is the parameter axis (e.g. an orbit from a
        simulation; pass ``-direction`` to continue towards smaller parameters).
    settings : Settings
        Newton tolerance and iterations of the correction.

    Returns
    -------
    u0, direction : ndarray
        The orbit corrected with ``<direction, u - guess>_w = 0`` and the direction. If Newton's
        method does not converge, ``u0`` is the uncorrected guess: :func:`continue_orbits` then
        returns a branch with status :attr:`~.arclength.StopReason.CORRECTOR_FAILURE` and no points.
    """
    coll = problem.coll
    if not (np.isfinite(T) and T > 0):
        raise ValueError(f"T must be a positive period, got {T!r}")
    guess = coll.from_samples(tau, x, T, par)
    if not np.all(np.isfinite(guess)):
        raise ValueError("tau, x and par must be finite")
    direction = np.zeros_like(guess)
    if x_eq is None:
        direction[problem.mu_index] = 1.0
        coll.set_reference(guess)
    else:
        x_eq = np.asarray(x_eq, dtype=float)
        if x_eq.shape != (coll.n,) or not np.all(np.isfinite(x_eq)):
            raise ValueError(f"x_eq must be a finite state of shape ({coll.n},), got {x_eq!r}")
        X = guess[: coll.period_index].reshape(coll.n_nodes, coll.n) - x_eq[None, :]
        direction[: coll.period_index] = X.ravel()
        norm = np.sqrt(coll.weights @ direction**2)
        if norm == 0:
            raise ValueError("x must differ from x_eq (the orbit's deviation sets the direction)")
        direction /= norm
        coll.set_reference_derivative(X)
    u0 = correct(problem, guess, direction, settings)[0]
    return (guess if u0 is None else u0), direction


def hopf_guess(field: Field, x_eq: np.ndarray, par: np.ndarray, amplitude: float, n_samples: int = 64
               ) -> tuple[np.ndarray, np.ndarray, float]:
    """The linear approximation of the small cycles born at a Hopf point.

    ``x(tau) = x_eq + amplitude Re(q exp(2 pi i tau))`` with ``q`` the eigenvector of the eigenvalue
    ``lambda`` with positive imaginary part nearest the imaginary axis (scaled to unit maximum
    modulus), period ``2 pi / Im lambda``.

    Returns
    -------
    tau : array, shape (n_samples,)
    x : array, shape (n, n_samples)
    T : float
    """
    x_eq = np.asarray(x_eq, dtype=float)
    par = np.asarray(par, dtype=float)
    if x_eq.shape != (field.n,) or not np.all(np.isfinite(x_eq)):
        raise ValueError(f"x_eq must be a finite state of shape ({field.n},), got {x_eq!r}")
    if not amplitude > 0:
        raise ValueError(f"amplitude must be positive, got {amplitude!r}")
    lam, vec = np.linalg.eig(field.jac(x_eq[:, None], par)[:, :, 0])
    pair = np.flatnonzero(lam.imag > 0)
    if pair.size == 0:
        raise ValueError(f"x_eq: no complex eigenvalue pair there (eigenvalues {lam})")
    k = int(pair[np.argmin(np.abs(lam[pair].real))])
    q = vec[:, k] / np.max(np.abs(vec[:, k]))
    tau = np.linspace(0.0, 1.0, int(n_samples), endpoint=False)
    x = x_eq[:, None] + amplitude * np.real(q[:, None] * np.exp(2j * np.pi * tau))
    return tau, x, float(2 * np.pi / lam[k].imag)


def double_period(problem: PeriodicOrbitProblem, point: SpecialPoint | np.ndarray, amplitude: float,
                  mesh: np.ndarray | None = None) -> tuple[PeriodicOrbitProblem, np.ndarray, np.ndarray]:
    """Start of the period-doubled branch at a period-doubling point of ``problem``'s branch.

    The orbit traversed twice (period ``2 T``, on the mesh of the point repeated: ``2 ntst``
    intervals) is also a solution of the doubled problem; the new branch leaves it along the Floquet
    eigenfunction ``phi`` of the multiplier -1, which is antiperiodic (``phi(t + T) = -phi(t)``), so
    ``(phi, -phi)`` is periodic with period ``2 T``. ``phi`` is the multiplier's eigenvector
    propagated through the linearised collocation equations, interval by interval.

    Parameters
    ----------
    problem : PeriodicOrbitProblem
        The problem of the branch (its mesh is not changed).
    point : SpecialPoint or ndarray
        The ``PD`` point (its orbit ``u`` and the mesh it was located on), or the orbit ``u`` itself.
    amplitude : float
        Size of the initial step along ``phi`` (``phi`` is scaled to unit maximum modulus).
    mesh : ndarray, optional
        The mesh on which ``u`` solves the collocation equations when ``point`` is an array
        (default: ``problem``'s current mesh); a SpecialPoint brings its own.

    Returns
    -------
    doubled, u0, direction
        The doubled problem (same settings as ``problem``) and the predicted point and direction to
        pass to :func:`continue_orbits` (which corrects ``u0`` holding its projection on ``phi``).
    """
    if isinstance(point, SpecialPoint):
        u, mesh = point.u, point.mesh
    else:
        u = np.asarray(point, dtype=float)
    if mesh is not None:
        problem = problem.on_mesh(mesh)
    if not amplitude > 0:
        raise ValueError(f"amplitude must be positive, got {amplitude!r}")
    coll = problem.coll
    X, T, par = coll.split(u)
    nodes = floquet.fundamental_nodes(coll, u)
    mu, vec = np.linalg.eig(nodes[-1])
    k = int(np.argmin(np.abs(mu + 1.0)))
    if abs(mu[k] + 1.0) > 1e-2:
        raise ValueError(f"u: no multiplier near -1 (multipliers {mu})")
    phi = np.real(nodes @ vec[:, k])  # (n_nodes, n)
    phi /= np.max(np.abs(phi))
    mesh = np.concatenate([coll.mesh[:-1] / 2, 0.5 + coll.mesh / 2])
    twice = Collocation(coll.field, par, coll.free, ntst=2 * coll.ntst, ncol=coll.ncol, mesh=mesh,
                        rotations={k: 2 * rho for k, rho in coll.rotations.items()})
    doubled = PeriodicOrbitProblem(twice, problem.component, problem.min_amplitude, problem.mesh_tol,
                                   min_size=problem.min_size)
    orbit = twice.join(np.vstack([X[:-1], X + coll.rotation]), 2 * T, par)
    direction = np.zeros_like(orbit)
    direction[: twice.period_index] = np.vstack([phi[:-1], -phi]).ravel()
    direction /= np.sqrt(twice.weights @ direction**2)
    twice.set_reference(orbit)
    return doubled, orbit + amplitude * direction, direction


def continue_orbits(problem: PeriodicOrbitProblem, u0: np.ndarray, direction: np.ndarray,
                    settings: Settings) -> Branch:
    """:func:`.arclength.continuation` of periodic orbits from :func:`start_from_samples` (the one
    entry point for cycle branches; ``u0`` is corrected first)."""
    return continuation(problem, u0, direction, settings)
