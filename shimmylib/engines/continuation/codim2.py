"""Curves of folds of cycles, period doublings and Neimark-Sacker points in two parameters.

Fold of cycles (LPC) and period doubling (PD) -- minimally augmented systems. With ``z = (X, T, mu, nu)``
and ``A(z)`` a square operator of the linearised collocation equations, the scalar ``g(z)`` is defined
by the bordered solve

.. math::

    \\begin{pmatrix} A & b \\\\ c^T & 0 \\end{pmatrix} \\begin{pmatrix} v \\\\ g \\end{pmatrix}
    = \\begin{pmatrix} 0 \\\\ 1 \\end{pmatrix},

and ``g = 0`` exactly where ``A`` is singular. For a fold of cycles ``A = G_{(X,T)}``, the Jacobian of
the collocation system with respect to the orbit and its period; for a period doubling ``A`` is the
linearised collocation operator ``v' - T f_x(x) v`` with the antiperiodic boundary condition
``v(0) + v(1) = 0`` (:meth:`.Collocation.floquet_factor`), singular exactly where -1 is a Floquet
multiplier. The curve ``G(z) = 0, g(z) = 0`` is followed by pseudo-arclength continuation; the
gradient ``g_z = -w^T A_z v`` (``w`` from the transposed bordered system) is assembled exactly from
the field's second derivatives and the parameter derivatives of its Jacobian. The borders ``b, c``
are refreshed with ``w, v`` after every step. :meth:`FoldCurveProblem.from_point` and
:meth:`PDCurveProblem.from_point` start a curve at a located ``LPC`` / ``PD`` point of any branch of
cycles, the second parameter named.

Neimark-Sacker (NS) -- the zero set of the smooth test function ``|m|^2 - 1`` of the complex pair of
Floquet multipliers nearest the unit circle, as a curve in the ``(mu, nu)`` plane. Away from folds
the orbit is a smooth function of ``(mu, nu)``: each evaluation corrects the orbit at fixed
parameters from a nearby one, and the gradient in the plane is taken by forward differences.
:meth:`NSCurveProblem.from_point` starts it at a located ``NS`` point.

References
----------
W. Govaerts, *Numerical Methods for Bifurcations of Dynamical Equilibria*, SIAM (2000), ch. 3-4
(minimally augmented systems); E. J. Doedel, W. Govaerts, Yu. A. Kuznetsov, "Computation of periodic
solution bifurcations in ODEs using bordered systems", SIAM J. Numer. Anal. 41 (2003) 401-435.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from . import floquet
from .arclength import Settings, StopReason
from .corrector import TIGHT_TOL, SolveFailure, correct
from .collocation import Collocation
from .events import PointKind, SpecialPoint
from .field import parameter_position, second_derivatives, state_position
from .memo import LastPoint
from .periodic import PeriodicOrbitProblem
from .records import CycleCurveRecord, NSCurveRecord

__all__ = ["BORDER_RTOL", "FoldCurveProblem", "NSCurveProblem", "PDCurveProblem", "checked_component",
           "pairing_gradient", "two_parameter_start"]


#: A minimally augmented curve takes its new borders at an accepted point from the last bordered
#: solve if that was made within this distance of the point (relative to ``1 + |z|_inf``: the
#: corrector's last iterate, one update below its tolerance away), else it solves at the point.
BORDER_RTOL = 1e-6


def checked_component(coll: Collocation, component: str | None) -> str | None:
    """``component`` if it names a state of ``coll``'s field (or is None: the first state), the
    state whose maximum modulus a curve reports as ``amplitude``; :class:`TypeError` /
    :class:`ValueError` naming ``component`` otherwise (a curve cannot report a callable's value)."""
    if component is not None:
        state_position(coll.field, component)
    return component


def two_parameter_start(problem: PeriodicOrbitProblem, point: SpecialPoint, kind: PointKind, nu: str,
                         mesh: np.ndarray | None) -> tuple[Collocation, np.ndarray, np.ndarray]:
    """The Collocation with the free parameters ``(mu, nu)`` (``nu`` a parameter's name) on ``mesh``
    (default: the mesh ``point`` was located on, else the branch problem's current one), the point's
    orbit in its layout, and the unit ``+nu`` direction; ``problem`` is not changed."""
    if not isinstance(point, SpecialPoint) or point.kind != kind:
        raise ValueError(f"point must be a {kind} point of a branch of cycles, got "
                         f"{getattr(point, 'kind', type(point).__name__)!r}")
    coll = problem.coll
    parameter_position(coll.field, nu, "nu")
    if nu == coll.free[0]:
        raise ValueError(f"nu must differ from the branch's parameter {coll.free[0]!r}")
    X, T, par = coll.split(point.u)
    two = Collocation(coll.field, par, (coll.free[0], nu), ntst=coll.ntst, ncol=coll.ncol,
                      mesh=_mesh_of(point, coll) if mesh is None else mesh, rotations=coll.rotations)
    z0 = two.join(X, T, par)
    t0 = np.zeros_like(z0)
    t0[two.coordinates[nu]] = 1.0
    return two, z0, t0


def _mesh_of(point: SpecialPoint, coll: Collocation) -> np.ndarray:
    """The mesh on which ``point.u`` solves the collocation equations: the one it was located on
    (``point.mesh``), or ``coll``'s for a point that carries none."""
    return coll.mesh if point.mesh is None else point.mesh


def pairing_gradient(coll: Collocation, hess: Callable, jac_dpar: Callable, z: np.ndarray, vc: np.ndarray,
                     wc: np.ndarray, vT: float) -> np.ndarray:
    """``d/dz (w^T A(z) v)`` for the collocation rows of ``A`` (``v' - T f_x(x) v - vT f(x)``), exact.

    ``vc``, ``wc`` (both ``(n, K)``): ``v`` at the collocation points and ``w``'s entries on the
    collocation rows; ``vT`` the period component of ``v`` (0 for a perturbation without one);
    ``hess``, ``jac_dpar``: the field's second derivatives. Shape ``(n_unknowns,)`` of ``coll``.
    """
    field = coll.field
    n, M = coll.n, coll.n_nodes
    X, T, par = coll.split(z)
    xc = coll.at_gauss(X)[0]
    flat = xc.reshape(-1, n).T
    J = np.moveaxis(coll.linearisation(z, 0)[0].reshape(-1, n, n), 0, -1)  # (n, n, K), as factorised
    H = hess(flat, par)
    dx = -T * np.einsum("aK,akbK,kK->bK", wc, H, vc) - vT * np.einsum("aK,abK->bK", wc, J)
    grad = np.zeros(coll.n_unknowns)
    dxi = dx.T.reshape(coll.ntst, coll.ncol, n)
    node_grad = np.einsum("cj,icb->ijb", coll.L, dxi)  # (ntst, ncol + 1, n)
    nodes = np.arange(coll.ntst)[:, None] * coll.ncol + np.arange(coll.ncol + 1)
    gX = np.zeros((M, n))
    np.add.at(gX, nodes, node_grad)
    grad[: n * M] = gX.ravel()
    grad[coll.period_index] = -np.sum(wc * np.einsum("abK,bK->aK", J, vc))
    for k, name in enumerate(coll.free):
        Jp = jac_dpar(flat, par, name)
        fp = field.dpar(flat, par, name)
        grad[coll.period_index + 1 + k] = np.sum(-T * wc * np.einsum("abK,bK->aK", Jp, vc) - vT * wc * fp)
    return grad


class _MinimallyAugmentedCurve:
    """Shared machinery of the minimally augmented curves of cycles (see the module docstring).

    Subclasses give ``n_null`` (the size of ``v``), :meth:`_bordered_factor` (the bordered ``A`` at
    ``z``) and :meth:`_period_part` (the period component of ``v``, 0 where ``v`` has none).
    """

    kind: PointKind
    n_null: int

    def __init__(self, coll: Collocation, component: str | None, what: str):
        if len(coll.free) != 2:
            raise ValueError(f"coll: {what} needs a Collocation with two free parameters, got {coll.free}")
        self.hess, self.jac_dpar = second_derivatives(coll.field, what)
        self.coll, self.component = coll, checked_component(coll, component)
        self.parameter, self.coordinates = coll.free[1], coll.coordinates
        self.mu_index = self.coordinates[self.parameter]
        self.b = self.c = None
        self._last = LastPoint()  # the bordered solves' (v, w, g) at the last z

    @classmethod
    def from_point(cls, problem: PeriodicOrbitProblem, point: SpecialPoint, nu: str,
                   mesh: np.ndarray | None = None, **options) -> tuple["_MinimallyAugmentedCurve", np.ndarray,
                                                                        np.ndarray]:
        """``(curve, z0, t0)`` at a located point of a branch of ``problem``, the second free
        parameter named ``nu`` (read the curve by name: ``branch[mu]``, ``branch[nu]``).

        The curve's Collocation has the free parameters ``(mu, nu)`` (``mu`` the branch's) and the
        branch's rotations, on ``mesh``: default the mesh ``point`` was located on (``point.mesh``:
        right even when the branch adapted its mesh after the point; the branch's problem is never
        re-meshed); ``options`` go to the constructor. ``t0`` points along ``+nu``
        (pass ``-t0`` to :func:`.arclength.continuation` for the other direction).
        """
        coll, z0, t0 = two_parameter_start(problem, point, cls.kind, nu, mesh)
        curve = cls(coll, problem.component, **options)
        curve.initialise(z0)
        return curve, z0, t0

    @property
    def weights(self) -> np.ndarray:
        return self.coll.weights

    def _bordered(self, z):
        """``(v, w, g)`` of the bordered system at ``z`` (kept for the last ``z``: the residual and the
        Jacobian of a Newton step share it)."""
        last = self._last.at(z, self.coll.par)
        if last is None:
            lu = self._bordered_factor(z)
            rhs = np.zeros(self.n_null + 1)
            rhs[-1] = 1.0
            vg, wg = lu.solve(rhs), lu.solve(rhs, trans="T")
            last = self._last.keep(z, self.coll.par, (vg[:-1], wg[:-1], vg[-1]))
        return last

    def residual(self, z) -> np.ndarray:
        return np.append(self.coll.residual(z), self._bordered(z)[2])

    def factor(self, z, rows):
        """The Jacobian of :meth:`residual` (the collocation system's, then the row ``g_z``) with
        ``rows`` appended, factorised by condensation (:meth:`.Collocation.factor`; the collocation
        blocks and their intervals' factors are those of the bordered solve at the same ``z``)."""
        v, w, _ = self._bordered(z)
        return self.coll.factor(z, rows=np.vstack([self.gradient(z, v, w), rows]))

    def gradient(self, z, v=None, w=None) -> np.ndarray:
        """``g_z = -d/dz (w^T A(z) v)``, exact (``v, w`` of the bordered solves at ``z``, by default
        made here); shape ``(n_unknowns,)``."""
        if v is None or w is None:
            v, w, _ = self._bordered(z)
        coll = self.coll
        n, M = coll.n, coll.n_nodes
        vc = coll.at_gauss(v[: n * M].reshape(M, n))[0].reshape(-1, n).T  # (n, K)
        wc = w[: n * coll.ntst * coll.ncol].reshape(-1, n).T  # collocation rows, (n, K)
        return -pairing_gradient(coll, self.hess, self.jac_dpar, z, vc, wc, self._period_part(v))

    def accept(self, z, t) -> None:
        """The phase reference moves to ``z``; the borders become the null vectors of the last
        bordered solve, that of the corrector's last iterate (one update, below its tolerance, from
        ``z``: borders need only not be orthogonal to the null vectors), else those at ``z``."""
        self.coll.set_reference(z)
        near = self._last.near(z, self.coll.par, BORDER_RTOL)
        v, w, _ = self._bordered(z) if near is None else near
        self.c, self.b = v / np.linalg.norm(v), w / np.linalg.norm(w)
        self._last.clear()

    def observe(self, z, t) -> CycleCurveRecord:
        mu = floquet.multipliers(floquet.monodromy_collocation(self.coll, z))
        return CycleCurveRecord(mu, self.coll.maximum(z, self.component), float(z[self.coll.period_index]))

    def tests(self, record, t) -> dict[str, float]:
        return {PointKind.TURN: float(t[self.mu_index])}


class FoldCurveProblem(_MinimallyAugmentedCurve):
    """Folds of cycles in the free parameters ``(mu, nu) = coll.free`` (a two-parameter Collocation).

    The continuation parameter (:attr:`parameter`, bounds of :class:`.Settings`) is ``nu``; the
    curve's points are read by name, ``branch[mu]`` and ``branch[nu]``. ``component`` names the
    state whose maximum modulus each point's ``amplitude`` is (None: the first state). Test function
    ``TURN`` (the ``nu`` component of the tangent) marks where the curve turns back in ``nu``, e.g. a
    cusp of cycles seen in the parameter plane. ``stop`` ends the curve with
    :attr:`~.arclength.StopReason.BAUTIN` when the orbit shrinks below ``min_amplitude`` (the fold of
    cycles merging into a Hopf point: a Bautin point). Start it with :meth:`initialise` at (or near)
    a fold, or with :meth:`from_point` at an ``LPC`` point of a branch.
    """

    kind = PointKind.LPC

    def __init__(self, coll: Collocation, component: str | None = None, min_amplitude: float = 0.0):
        super().__init__(coll, component, "a fold-of-cycles curve")
        self.min_amplitude = float(min_amplitude)
        self.n_null = coll.period_index + 1  # columns of A: nodes and period

    def initialise(self, z: np.ndarray) -> None:
        """Borders from approximate null vectors of ``A`` and ``A^T`` at (or near) a fold."""
        self.coll.set_reference(z)
        lu = self.coll.factor(z, parameters=False)
        rng = np.random.default_rng(0)
        r = rng.standard_normal(self.n_null)
        v = lu.solve(r)
        v = lu.solve(v / np.linalg.norm(v))
        w = lu.solve(r, trans="T")
        w = lu.solve(w / np.linalg.norm(w), trans="T")
        self.c, self.b = v / np.linalg.norm(v), w / np.linalg.norm(w)
        self._last.clear()

    def _bordered_factor(self, z):
        return self.coll.factor(z, rows=np.append(self.c, 0.0)[None, :], columns=self.b[:, None],
                                parameters=False)

    def _period_part(self, v: np.ndarray) -> float:
        return v[self.coll.n * self.coll.n_nodes]

    def stop(self, z, record) -> tuple[StopReason, str] | None:
        if record.amplitude < self.min_amplitude:
            return (StopReason.BAUTIN,
                    f"amplitude below {self.min_amplitude:g}: the fold merged into a Hopf point (Bautin point)")
        return None


class PDCurveProblem(_MinimallyAugmentedCurve):
    """Period-doubling points in the free parameters ``(mu, nu) = coll.free`` (a two-parameter
    Collocation), by the minimally augmented system of the antiperiodic operator.

    Unknowns ``z = (X, T, mu, nu)`` as for :class:`FoldCurveProblem`; the continuation parameter is
    ``nu`` (:attr:`parameter`); test function ``TURN``. Start it with :meth:`initialise` at (or near) a period doubling,
    or with :meth:`from_point` at a ``PD`` point of a branch. Each point's record
    (:class:`~.records.CycleCurveRecord`) has its ``multipliers`` (one of them -1 to the curve's
    accuracy), ``amplitude`` and ``period``.
    """

    kind = PointKind.PD

    def __init__(self, coll: Collocation, component: str | None = None):
        super().__init__(coll, component, "a period-doubling curve")
        self.n_null = coll.n * coll.n_nodes  # a perturbation's node values

    def initialise(self, z: np.ndarray, rounds: int = 3) -> None:
        """Borders from approximate null vectors of ``A`` and ``A^T`` at (or near) a period doubling:
        ``rounds`` bordered solves, each from the previous null vectors (the first from random
        borders)."""
        self.coll.set_reference(z)
        rng = np.random.default_rng(0)
        self.c, self.b = rng.standard_normal(self.n_null), rng.standard_normal(self.n_null)
        for _ in range(rounds):
            self._last.clear()
            v, w, _ = self._bordered(z)
            self.c, self.b = v / np.linalg.norm(v), w / np.linalg.norm(w)
        self._last.clear()

    def _bordered_factor(self, z):
        eye = np.eye(self.coll.n)
        return self.coll.floquet_factor(z, (eye, eye), self.b[:, None], np.append(self.c, 0.0)[None, :])

    def _period_part(self, v: np.ndarray) -> float:
        return 0.0


class NSCurveProblem:
    """Zero set of the NS test function in the plane of the parameters ``(mu, nu)``.

    ``mu = coll.free[0]`` and ``nu`` named.

    Unknowns ``u = (mu, nu)``, read by name (``branch[mu]``, ``branch[nu]``). ``coll`` has the single
    free parameter ``mu`` and holds the orbit ``z`` of the last accepted point; each evaluation
    fixes both parameters and corrects the orbit. The continuation parameter is ``nu``
    (:attr:`parameter`). ``scale`` gives the
    typical size of a unit step in each parameter (the arclength uses
    ``(d mu / scale_0)^2 + (d nu / scale_1)^2``). ``settings``: the Newton settings of the orbit's
    corrections (tight by default: its multipliers, read off the last Newton matrix, are differenced
    for the Jacobian). :meth:`from_point` starts it at an ``NS`` point. Each point's record
    (:class:`~.records.NSCurveRecord`) holds the corrected orbit with its multipliers, amplitude and
    period.
    """

    def __init__(self, coll: Collocation, z: np.ndarray, nu: str, component: str | None = None,
                 scale: tuple[float, float] = (1.0, 1.0),
                 settings: Settings = Settings(max_iter=12, tol=TIGHT_TOL)):
        if len(coll.free) != 1:
            raise ValueError("the NS curve needs a Collocation with one free parameter")
        self._nu = parameter_position(coll.field, nu, "nu")
        if nu == coll.free[0]:
            raise ValueError(f"nu must differ from coll's free parameter {nu!r}")
        self.coll, self.component, self.settings = coll, checked_component(coll, component), settings
        self.orbits = PeriodicOrbitProblem(coll, component)
        self.z = z.copy()
        self.coll.set_reference(z)
        self.parameter, self.coordinates = nu, {coll.free[0]: 0, nu: 1}
        self.mu_index = 1
        self.weights = 1.0 / np.asarray(scale, dtype=float) ** 2
        self.steps = 1e-6 * np.asarray(scale, dtype=float)
        self._cache: dict[tuple[float, float], tuple[np.ndarray, np.ndarray]] = {}

    @classmethod
    def from_point(cls, problem: PeriodicOrbitProblem, point: SpecialPoint, nu: str,
                   mesh: np.ndarray | None = None, **options) -> tuple["NSCurveProblem", np.ndarray, np.ndarray]:
        """``(curve, u0, t0)`` at a located ``NS`` point of a branch of ``problem``, the second
        parameter named ``nu``; ``u0 = (mu, nu)`` there and ``t0`` the unit ``+nu``
        direction. The curve's orbits live on a copy of the branch's Collocation on ``mesh`` (default
        the mesh ``point`` was located on); ``options`` (``scale``, ``settings``) go to the constructor."""
        two, z, _ = two_parameter_start(problem, point, PointKind.NS, nu, mesh)
        X, T, par = two.split(z)
        one = Collocation(two.field, par, two.free[:1], ntst=two.ntst, ncol=two.ncol, mesh=two.mesh,
                          rotations=two.rotations)
        curve = cls(one, one.join(X, T, par), nu, problem.component, **options)
        return curve, par[two.free_positions], np.array([0.0, 1.0]) / np.sqrt(curve.weights[1])

    def orbit(self, u, guess: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The corrected orbit and its multipliers at parameters ``u = (mu, nu)``.

        Newton starts from ``guess`` (an orbit at nearby parameters), by default the last accepted one.
        """
        key = (float(u[0]), float(u[1]))
        if key not in self._cache:
            coll = self.coll
            coll.par[self._nu] = u[1]
            guess = (self.z if guess is None else guess).copy()
            guess[self.orbits.mu_index] = u[0]
            direction = np.zeros_like(guess)
            direction[self.orbits.mu_index] = 1.0
            z, _, why = correct(self.orbits, guess, direction, self.settings)
            if z is None:
                raise SolveFailure(f"orbit did not converge at parameters {key}: {why}")
            self._cache[key] = (z, floquet.multipliers(floquet.monodromy_collocation(coll, z)))
        return self._cache[key]

    def test_value(self, u, guess: np.ndarray | None = None) -> float:
        """``|m|^2 - 1`` of the complex multiplier pair nearest the unit circle at ``u``."""
        m = floquet.nontrivial(self.orbit(u, guess)[1])
        complex_pairs = m[np.abs(m.imag) > 1e-9]
        if complex_pairs.size == 0:
            raise SolveFailure(f"no complex multiplier pair at parameters {tuple(u)}")
        k = int(np.argmin(np.abs(np.abs(complex_pairs) - 1.0)))
        return float(np.abs(complex_pairs[k]) ** 2 - 1.0)

    def residual(self, u) -> np.ndarray:
        return np.array([self.test_value(u)])

    def jacobian(self, u) -> np.ndarray:
        """Forward differences of the test function, each from the orbit at ``u``; dense ``(1, 2)``."""
        base = self.test_value(u)
        z = self.orbit(u)[0]
        grad = []
        for k in range(2):
            e = np.zeros(2)
            e[k] = self.steps[k] * (1 + abs(u[k]))
            grad.append((self.test_value(u + e, z) - base) / e[k])
        return np.array([grad])

    def accept(self, u, t) -> None:
        self.z = self.orbit(u)[0]
        self.coll.set_reference(self.z)
        self._cache.clear()

    def observe(self, u, t) -> NSCurveRecord:
        z, mu = self.orbit(u)
        return NSCurveRecord(mu, self.coll.maximum(z, self.component), float(z[self.coll.period_index]), z.copy())

    def tests(self, record, t) -> dict[str, float]:
        return {PointKind.TURN: float(t[1])}
