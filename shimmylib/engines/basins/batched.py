"""Many trajectories of an autonomous ODE at once: a Numba Dormand-Prince 5(4) integrator.

The integrator is generic over the vector field. A field is a Numba-compiled function
``rhs(x, q, out)`` that writes ``dx/dt`` for the state ``x`` (shape ``(n,)``) and the parameter
vector ``q`` (shape ``(k,)``) into ``out``; :func:`shimmylib.engines.codegen.compile_field` generates
one from SymPy expressions, so that a model written once symbolically is also the model that is
integrated (:func:`shimmylib.models.towed_wheel.numba_field` is the wheel's).

:func:`integrate` advances ``m`` trajectories, each with its own initial state and parameters, in a
``prange`` loop. Every trajectory has its own adaptive step (Hairer's DOPRI5 with the RMS error norm)
and stops on its own as soon as one of these events happens after an accepted step:

* it leaves the escape box ``lower < x < upper`` (:data:`ESCAPED`);
* it enters the box ``|x - x_e| <= cell_half`` around the equilibrium ``x_e`` (:data:`CONVERGED`);
* it enters the sublevel set ``(x - x_e)^T P (x - x_e) <= level`` of a Lyapunov function, given
  per trajectory (:data:`CERTIFIED`);
* optionally (``linear`` given, :class:`LinearRegime`), it is found in the linear regime of ``x_e`` from
  which the linearised flow enters the convergence box well before ``t_final`` (:data:`PREDICTED`);
* the state or the step becomes non-finite or the step underflows (:data:`FAILED`).

A trajectory that reaches ``t_final`` without any of these is :data:`UNDECIDED`. Along the way the
smallest weighted distance ``sqrt(sum_i w_i (x_i - x_e,i)^2)`` of the accepted points from ``x_e``
and the point where it occurred are kept; they are what the integrity estimators need
(:mod:`shimmylib.engines.basins.lim`).

Compiled code is cached on disk: the field is compiled with an explicit signature and the integrator
takes it as a first-class function of that signature, so neither depends on the particular field and a
fresh process (a pool worker, a notebook rerun) loads both from Numba's cache instead of compiling.
"""

from __future__ import annotations

import dataclasses
import enum
import functools
import math
from dataclasses import dataclass
from typing import Callable

import numba
import numpy as np
from numba import types
from numpy.typing import ArrayLike

from ..codegen import field_signature
from ..rk import stage_state

__all__ = ["Outcome", "UNDECIDED", "CONVERGED", "CERTIFIED", "ESCAPED", "FAILED", "PREDICTED", "STATUS_NAMES",
           "FIELD_SIGNATURE", "StopRules", "LinearRegime", "BatchResult", "integrate"]


class Outcome(enum.IntEnum):
    """How a run of :func:`integrate` ended (``BatchResult.status`` holds these values as int8)."""

    UNDECIDED = 0  #: reached ``t_final`` without any other event
    CONVERGED = 1  #: entered the convergence box around ``x_e``
    CERTIFIED = 2  #: entered the certified Lyapunov sublevel set
    ESCAPED = 3    #: left the escape box
    FAILED = 4     #: non-finite state, step underflow or step budget exhausted
    PREDICTED = 5  #: in the linear regime, from which the linear flow enters the box before ``t_final``


UNDECIDED, CONVERGED, CERTIFIED, ESCAPED, FAILED, PREDICTED = (int(o) for o in Outcome)
STATUS_NAMES: tuple[str, ...] = tuple(o.name.lower() for o in Outcome)

#: Numba signature of every compiled field ``rhs(x, q, out)`` (:func:`shimmylib.engines.codegen.field_signature`).
FIELD_SIGNATURE = field_signature()
_FIELD_TYPE = types.FunctionType(FIELD_SIGNATURE)


# --------------------------------------------------------------------------- the integrator
@dataclass(frozen=True)
class StopRules:
    """When a trajectory stops, and around which point distances are measured.

    Attributes
    ----------
    x_e : array (n,)
        The equilibrium (centre of the distance, the cell box and the Lyapunov set).
    weights : array (n,)
        Weights ``w_i`` of the distance ``sqrt(sum w_i (x_i - x_e,i)^2)``.
    lower, upper : array (n,)
        Escape box: a trajectory with some ``x_i <= lower_i`` or ``x_i >= upper_i`` has escaped.
        Use ``-inf`` / ``inf`` for no bound.
    cell_half : array (n,)
        Half-widths of the convergence box around ``x_e``; zeros disable it.
    """

    x_e: np.ndarray
    weights: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    cell_half: np.ndarray

    @classmethod
    def make(cls, n: int, *, x_e: ArrayLike | None = None, weights: ArrayLike | None = None,
             lower: ArrayLike | None = None, upper: ArrayLike | None = None,
             cell_half: ArrayLike | None = None) -> "StopRules":
        """Build validated rules for an ``n``-dimensional system; omitted fields are inactive."""
        def vec(value, default):
            return np.array(np.broadcast_to(np.asarray(default if value is None else value, float), (n,)))

        rules = cls(x_e=vec(x_e, 0.0), weights=vec(weights, 1.0), lower=vec(lower, -np.inf),
                    upper=vec(upper, np.inf), cell_half=vec(cell_half, 0.0))
        if np.any(rules.weights <= 0):
            raise ValueError("distance weights must be positive")
        if np.any(rules.cell_half < 0):
            raise ValueError("cell half-widths must be non-negative")
        if not np.all((rules.lower < rules.x_e) & (rules.x_e < rules.upper)):
            raise ValueError("the equilibrium must lie strictly inside the escape box")
        return rules


#: Condition number of the eigenvector matrix from which a Jacobian counts as not diagonalisable.
_MAX_MODE_CONDITION = 1e8


@dataclass(frozen=True)
class LinearRegime:
    """The linearisation ``A = J(x_e)`` of each trajectory's system in modal form, for the :data:`PREDICTED` stop.

    With ``A = M diag(lambda) M^{-1}``, the linear flow from ``x`` is
    ``x_e + sum_m c_m v_m exp(lambda_m s)``, ``c = M^{-1} (x - x_e)``, so every component obeys
    ``|x_i(s) - x_e,i| <= sum_m |M_im| |c_m| exp(Re(lambda_m) s)``, a bound that falls monotonically.
    Every ``interval`` seconds the integrator compares the modal amplitudes ``|c_m|`` with those of the
    previous check carried forward by the linear flow. A check passes when

    * the weighted sum of the differences is at most ``drift * sigma * dt`` times the weighted size
      ``sum_m |c_m| ||v_m||`` (``sigma = -max Re(lambda)``, ``dt`` the time since the last check): the
      nonlinear terms changed the decay rates by at most the fraction ``drift`` of the slowest one;
    * the nonlinear part of the field here is small: ``||f(x) - A (x - x_e)|| <= remainder *
      ||A (x - x_e)||`` (weighted norms); and
    * the bound above, with the decay rates lowered by the fraction ``drift``, lies inside ``shrink``
      times the convergence box at ``s = (t_final - t) / slack``;

    the run stops as :data:`PREDICTED` after ``checks`` passes in a row.

    This is a numerical judgement, not a proof (the nonlinear terms are measured along the run, not
    bounded); ``slack`` and ``shrink`` leave the room the measurement needs, and a run stopped this way
    would, integrated on, enter the convergence box before ``t_final``
    (``tests/test_batched.py`` and ``tests/test_integrity.py`` check this against full runs).

    Attributes
    ----------
    jacobian : array (m, n, n)
        ``A`` per trajectory.
    modes_inv : complex array (m, n, n)
        ``M^{-1}`` per trajectory.
    modes_abs : array (m, n, n)
        ``|M_im|`` per trajectory.
    mode_norm : array (m, n)
        Weighted norms ``||v_m||`` of the eigenvectors (the stop rules' weights).
    rates : array (m, n)
        ``Re(lambda_m)`` (1/s), all negative.
    interval : array (m,)
        Time between two checks (s).
    drift, remainder, shrink, slack : float
        The tolerances above.
    checks : int
        Passes in a row that stop a run.
    """

    jacobian: np.ndarray
    modes_inv: np.ndarray
    modes_abs: np.ndarray
    mode_norm: np.ndarray
    rates: np.ndarray
    interval: np.ndarray
    drift: float = 0.25
    remainder: float = 0.05
    shrink: float = 0.9
    slack: float = 1.25
    checks: int = 3

    def __post_init__(self) -> None:
        if np.ndim(self.rates) != 2:
            raise ValueError(f"LinearRegime.rates must have shape (m, n), got {np.shape(self.rates)}")
        m, n = np.shape(self.rates)
        for name, shape in (("jacobian", (m, n, n)), ("modes_inv", (m, n, n)), ("modes_abs", (m, n, n)),
                            ("mode_norm", (m, n)), ("interval", (m,))):
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"LinearRegime.{name} must have shape {shape} (rates: {(m, n)}), "
                                 f"got {np.shape(getattr(self, name))}")

    @classmethod
    def make(cls, A: ArrayLike, weights: ArrayLike, t_final: float, **tolerances: float) -> "LinearRegime":
        """The modal form of the Jacobians ``A`` (shape ``(n, n)`` or ``(m, n, n)``, 1/s) at the equilibrium;
        ``weights`` (n,) those of the stop rules' norms, ``t_final`` (s) the runs' end time, ``tolerances``
        any of ``drift, remainder, shrink, slack, checks``.

        The check interval is a tenth of the slowest decay time ``1 / sigma``, at least four periods
        of the slowest oscillation and at most ``t_final / 16``.

        A trajectory whose ``A`` is not diagonalisable to working precision (condition number of
        ``M`` of at least :data:`_MAX_MODE_CONDITION`: nearly coalescing modes) gets interval 0, no
        linear-regime stop; it runs to its other stops as without this regime.

        Raises
        ------
        ValueError
            If ``A`` or ``weights`` has the wrong shape or some ``A`` has an eigenvalue with
            non-negative real part.
        """
        A = np.asarray(A, dtype=float)
        A = A[None] if A.ndim == 2 else A
        if A.ndim != 3 or A.shape[1] != A.shape[2]:
            raise ValueError(f"A must have shape (n, n) or (m, n, n), got {np.shape(A)}")
        if np.shape(weights) != (A.shape[1],):
            raise ValueError(f"weights must have shape ({A.shape[1]},), got {np.shape(weights)}")
        lam, M = np.linalg.eig(A)
        if not np.all(lam.real < 0):
            raise ValueError("A must be the Jacobians of linearly asymptotically stable equilibria "
                             f"(largest real part of an eigenvalue: {lam.real.max():.3g})")
        # nearly coalescing modes: no stop for those trajectories (their placeholder modes are unused)
        defective = ~(np.linalg.cond(M) < _MAX_MODE_CONDITION)
        M = np.where(defective[:, None, None], np.eye(A.shape[1]), M)
        slowest = np.argmax(lam.real, axis=1)
        sigma = -lam.real.max(axis=1)
        omega = np.abs(lam.imag[np.arange(len(lam)), slowest])
        periods = np.where(omega > 0, 8 * np.pi / np.where(omega > 0, omega, 1.0), 0.0)  # four of them
        interval = np.where(defective, 0.0, np.minimum(np.maximum(0.1 / sigma, periods), t_final / 16))
        w = np.sqrt(np.asarray(weights, dtype=float))
        return cls(jacobian=np.ascontiguousarray(A),
                   modes_inv=np.ascontiguousarray(np.linalg.inv(M), dtype=complex),
                   modes_abs=np.ascontiguousarray(np.abs(M)),
                   mode_norm=np.ascontiguousarray(np.linalg.norm(w[None, :, None] * M, axis=1)),
                   rates=np.ascontiguousarray(lam.real), interval=np.ascontiguousarray(interval), **tolerances)

    def take(self, index: ArrayLike) -> "LinearRegime":
        """The entries ``index`` (any NumPy index on the trajectory axis)."""
        return dataclasses.replace(self, **{f.name: np.ascontiguousarray(getattr(self, f.name)[index])
                                            for f in dataclasses.fields(self)
                                            if f.default is dataclasses.MISSING})  # the per-trajectory arrays


@dataclass(frozen=True)
class BatchResult:
    """Outcome of :func:`integrate` for ``m`` trajectories.

    Attributes
    ----------
    status : int8 array (m,)
        One of :data:`UNDECIDED`, :data:`CONVERGED`, :data:`CERTIFIED`, :data:`ESCAPED`, :data:`FAILED`,
        :data:`PREDICTED`.
    t_end : array (m,)
        Time at which each run stopped (``t_final`` for undecided runs).
    x_end : array (m, n)
        Last accepted state.
    d_min : array (m,)
        Smallest weighted distance from ``x_e`` over the accepted points, the initial one included.
    x_closest : array (m, n)
        The point where ``d_min`` was attained.
    n_steps : int array (m,)
        Accepted steps.
    late_ratio : array (m,)
        Undecided runs: largest ``(x - x_e)^T P (x - x_e)`` over the last quarter of
        ``[0, t_final]`` divided by the largest over the third quarter. Well below 1: the run is
        still decaying towards ``x_e`` (slow convergence); near or above 1: it stays away (another
        attractor). NaN for decided runs.
    """

    status: np.ndarray
    t_end: np.ndarray
    x_end: np.ndarray
    d_min: np.ndarray
    x_closest: np.ndarray
    n_steps: np.ndarray
    late_ratio: np.ndarray

    @property
    def converged(self) -> np.ndarray:
        """True where the run entered the convergence box or the certified set, or was predicted to."""
        return (self.status == CONVERGED) | (self.status == CERTIFIED) | (self.status == PREDICTED)

    def take(self, index: ArrayLike) -> "BatchResult":
        """The results of the trajectories ``index`` (any NumPy index on the first axis)."""
        return BatchResult(**{f: getattr(self, f)[index] for f in self.__dataclass_fields__})


# Dormand-Prince 5(4) tableau (Hairer, Norsett & Wanner, Solving ODEs I, Table 5.2).
_A = np.zeros((7, 7))
_A[1, :1] = [1 / 5]
_A[2, :2] = [3 / 40, 9 / 40]
_A[3, :3] = [44 / 45, -56 / 15, 32 / 9]
_A[4, :4] = [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729]
_A[5, :5] = [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]
_A[6, :6] = [35 / 384, 0.0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]
_E = np.array([71 / 57600, 0.0, -71 / 16695, 71 / 1920, -17253 / 339200, 22 / 525, -1 / 40])


@numba.njit(cache=True)
def _quad(x, x_e, P):
    v = 0.0
    for i in range(x.shape[0]):
        for j in range(x.shape[0]):
            v += (x[i] - x_e[i]) * P[i, j] * (x[j] - x_e[j])
    return v


@numba.njit(cache=True)
def _stop_code(x, x_e, lower, upper, cell_half, P, level):
    n = x.shape[0]
    inside_cells = True
    for i in range(n):
        if not math.isfinite(x[i]):
            return FAILED
        if x[i] <= lower[i] or x[i] >= upper[i]:
            return ESCAPED
        if abs(x[i] - x_e[i]) > cell_half[i]:
            inside_cells = False
    if inside_cells:
        return CONVERGED
    if level > 0.0 and _quad(x, x_e, P) <= level:
        return CERTIFIED
    return -1


@numba.njit(cache=True)
def _wdist2(x, x_e, w):
    s = 0.0
    for i in range(x.shape[0]):
        s += w[i] * (x[i] - x_e[i]) ** 2
    return s


@numba.njit(cache=True)
def _linear_stop(y, fy, x_e, w, cell_half, t, t_final, A, Minv, Mabs, mnorm, rates, sigma, tol, amp, amp_prev, dt):
    """One :class:`LinearRegime` check at ``y`` (field ``fy``): fills ``amp`` with ``|c_m|``; True if it passes.

    ``amp_prev`` holds the amplitudes ``dt`` seconds earlier (``dt <= 0``: no earlier check);
    ``tol = (drift, remainder, shrink, slack, checks)``.
    """
    n = y.shape[0]
    drift, remainder, shrink, slack = tol[0], tol[1], tol[2], tol[3]
    for m in range(n):
        c = 0j
        for i in range(n):
            c += Minv[m, i] * (y[i] - x_e[i])
        amp[m] = abs(c)
    if dt <= 0.0:
        return False
    change = 0.0
    size = 0.0
    for m in range(n):
        change += abs(amp[m] - amp_prev[m] * math.exp(rates[m] * dt)) * mnorm[m]
        size += amp[m] * mnorm[m]
    if change > drift * sigma * dt * size:
        return False
    linear_part = 0.0
    rest = 0.0
    for i in range(n):
        a = 0.0
        for j in range(n):
            a += A[i, j] * (y[j] - x_e[j])
        linear_part += w[i] * a * a
        rest += w[i] * (fy[i] - a) ** 2
    if rest > remainder**2 * linear_part:
        return False
    s = (t_final - t) * (1.0 - drift) / slack  # each mode decays at least at (1 - drift) times its rate
    for i in range(n):
        bound = 0.0
        for m in range(n):
            bound += Mabs[i, m] * amp[m] * math.exp(rates[m] * s)
        if bound > shrink * cell_half[i]:
            return False
    return True


# The field arrives as a first-class function of FIELD_SIGNATURE, so these are compiled once for all
# fields and cached on disk (a dispatcher-typed argument could not be cached).
@numba.njit(cache=True)
def _one(rhs, x0, q, t_final, rtol, atol, h_max, max_steps, x_e, w, lower, upper, cell_half, P, level,
         A, E, J, Minv, Mabs, mnorm, rates, interval, tol, x_end, x_closest):
    """Integrate one trajectory; returns (status, t_end, d_min, n_steps, late_ratio), fills x_end, x_closest.

    ``J, Minv, Mabs, mnorm, rates, interval`` are the trajectory's :class:`LinearRegime` entries
    (``interval <= 0``: no linear-regime stop) and ``tol`` its ``(drift, remainder, shrink, slack, checks)``.
    """
    n = x0.shape[0]
    k = np.empty((7, n))
    y = x0.copy()
    y_new = np.empty(n)
    stage = np.empty(n)
    amp = np.empty(n)
    amp_prev = np.empty(n)
    x_closest[:] = y
    d2_min = _wdist2(y, x_e, w)
    code = _stop_code(y, x_e, lower, upper, cell_half, P, level)
    if code >= 0:
        x_end[:] = y
        return code, 0.0, math.sqrt(d2_min), 0, math.nan
    rhs(y, q, k[0])
    # initial step (Hairer's first guess)
    d0 = 0.0
    d1 = 0.0
    for i in range(n):
        sc = atol + rtol * abs(y[i])
        d0 += (y[i] / sc) ** 2
        d1 += (k[0, i] / sc) ** 2
    d0 = math.sqrt(d0 / n)
    d1 = math.sqrt(d1 / n)
    h = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h = min(h, h_max, t_final)
    t = 0.0
    steps = 0
    rejected = False
    status = UNDECIDED
    v_q3 = 0.0  # largest (x - x_e)^T P (x - x_e) over the third and the last quarter of [0, t_final]
    v_q4 = 0.0
    t_half, t_q4 = 0.5 * t_final, 0.75 * t_final
    sigma = math.inf  # the slowest decay rate of the linearisation
    for m in range(n):
        sigma = min(sigma, -rates[m])
    t_check = 0.0 if interval > 0.0 else math.inf
    t_prev = -1.0
    passes = 0
    while t < t_final:
        if steps >= max_steps or h < 1e-12 * max(1.0, t):
            status = FAILED
            break
        if t + h > t_final:
            h = t_final - t
        for s in range(1, 7):
            stage_state(y, h, A, k, s, stage)
            rhs(stage, q, k[s])
        # stage 7 is the new solution (FSAL)
        err = 0.0
        finite = True
        for i in range(n):
            y_new[i] = stage[i]
            e = 0.0
            for j in range(7):
                e += E[j] * k[j, i]
            sc = atol + rtol * max(abs(y[i]), abs(y_new[i]))
            err += (h * e / sc) ** 2
            if not math.isfinite(y_new[i]):
                finite = False
        err = math.sqrt(err / n)
        if not finite or not math.isfinite(err):
            h *= 0.2
            rejected = True
            continue
        if err <= 1.0:
            t += h
            steps += 1
            for i in range(n):
                y[i] = y_new[i]
                k[0, i] = k[6, i]
            fac = 10.0 if err == 0.0 else min(10.0, max(0.2, 0.9 * err ** -0.2))
            if rejected:
                fac = min(fac, 1.0)
            h = min(h * fac, h_max)
            rejected = False
            d2 = _wdist2(y, x_e, w)
            if d2 < d2_min:
                d2_min = d2
                for i in range(n):
                    x_closest[i] = y[i]
            if t >= t_half:
                v = _quad(y, x_e, P)
                if t < t_q4:
                    v_q3 = max(v_q3, v)
                else:
                    v_q4 = max(v_q4, v)
            code = _stop_code(y, x_e, lower, upper, cell_half, P, level)
            if code >= 0:
                status = code
                break
            if t >= t_check:
                if _linear_stop(y, k[0], x_e, w, cell_half, t, t_final, J, Minv, Mabs, mnorm, rates, sigma, tol, amp,
                                amp_prev, t - t_prev if t_prev >= 0.0 else -1.0):
                    passes += 1
                    if passes >= tol[4]:
                        status = PREDICTED
                        break
                else:
                    passes = 0
                for m in range(n):
                    amp_prev[m] = amp[m]
                t_prev = t
                t_check = t + interval
        else:
            h *= max(0.2, 0.9 * err ** -0.2)
            rejected = True
    x_end[:] = y
    late = v_q4 / v_q3 if (status == UNDECIDED and v_q3 > 0.0) else math.nan
    return status, t, math.sqrt(d2_min), steps, late


def _batch_py(rhs, x0, q, t_final, rtol, atol, h_max, max_steps, x_e, w, lower, upper, cell_half, P,
              level, A, E, J, Minv, Mabs, mnorm, rates, interval, tol, status, t_end, x_end, d_min, x_closest,
              n_steps, late_ratio):
    for r in numba.prange(x0.shape[0]):
        s, te, dm, ns, lr = _one(rhs, x0[r], q[r], t_final, rtol, atol, h_max, max_steps, x_e, w, lower,
                                 upper, cell_half, P[r], level[r], A, E, J[r], Minv[r], Mabs[r], mnorm[r], rates[r],
                                 interval[r], tol, x_end[r], x_closest[r])
        status[r] = s
        t_end[r] = te
        d_min[r] = dm
        n_steps[r] = ns
        late_ratio[r] = lr


@functools.cache
def _batch():
    """The compiled batch kernel (compiled, or loaded from Numba's cache, on first use)."""
    f8, v1, v2, v3 = types.float64, types.float64[::1], types.float64[:, ::1], types.float64[:, :, ::1]
    c3 = types.complex128[:, :, ::1]
    signature = types.void(_FIELD_TYPE, v2, v2, f8, f8, f8, f8, types.int64, v1, v1, v1, v1, v1, v3, v1,
                           v2, v1, v3, c3, v3, v2, v2, v1, v1, types.int8[::1], v1, v2, v1, v2, types.int64[::1], v1)
    return numba.njit(signature, parallel=True, cache=True)(_batch_py)


def integrate(rhs: Callable, x0: ArrayLike, q: ArrayLike, t_final: float, rules: StopRules, *,
              P: ArrayLike | None = None, level: ArrayLike = 0.0, rtol: float = 1e-6,
              atol: float = 1e-6, h_max: float = np.inf, max_steps: int = 10_000_000,
              linear: LinearRegime | None = None) -> BatchResult:
    """Integrate ``m`` trajectories of ``dx/dt = rhs(x, q)`` from ``t = 0`` to at most ``t_final``.

    Parameters
    ----------
    rhs : numba dispatcher
        Field ``rhs(x, q, out)`` compiled with :data:`FIELD_SIGNATURE` (see :func:`shimmylib.engines.codegen.compile_field`).
    x0 : array (m, n)
        Initial states.
    q : array (m, k) or (k,)
        Parameters per trajectory, or one vector shared by all.
    t_final : float
        Largest integration time (time units of the model, s).
    rules : StopRules
        Escape box, convergence box and distance weights.
    P : array (n, n) or (m, n, n), optional
        Symmetric positive definite matrices of the Lyapunov functions ``(x - x_e)^T P (x - x_e)``
        (default: identity), used for the certified set and for ``late_ratio``.
    level : float or array (m,)
        Certified levels: entering ``(x - x_e)^T P (x - x_e) <= level`` stops a run as
        :data:`CERTIFIED`; 0 (the default) disables the test.
    rtol, atol : float
        Relative and absolute tolerances of the local error (RMS norm over the components).
    h_max : float
        Largest step.
    max_steps : int
        Accepted steps after which a run is reported as :data:`FAILED`.
    linear : LinearRegime, optional
        Linearisations per trajectory (``m`` entries, or one for all): runs found in the linear regime,
        from which the linear flow enters the convergence box well before ``t_final``, stop as
        :data:`PREDICTED`. Omitted: no such stop.

    Returns
    -------
    BatchResult
    """
    x0 = np.array(np.atleast_2d(np.asarray(x0, dtype=float)), order="C")
    m, n = x0.shape
    q = np.asarray(q, dtype=float)
    q = np.array(np.broadcast_to(q, (m, q.shape[-1])) if q.ndim == 1 else q, order="C")
    if q.shape[0] != m:
        raise ValueError(f"{q.shape[0]} parameter vectors for {m} trajectories")
    if rules.x_e.shape != (n,):
        raise ValueError(f"stop rules are for {rules.x_e.shape[0]} states, the initial states have {n}")
    if not (t_final > 0 and math.isfinite(t_final)):
        raise ValueError(f"t_final must be finite and positive, got {t_final!r}")
    if not (rtol > 0 and atol > 0):
        raise ValueError("tolerances must be positive")
    P = np.array(np.broadcast_to(np.eye(n) if P is None else np.asarray(P, float), (m, n, n)), order="C")
    level = np.array(np.broadcast_to(np.asarray(level, float), (m,)), order="C")
    if np.any(level < 0):
        raise ValueError("Lyapunov levels must be non-negative")
    if linear is None:
        linear = LinearRegime(jacobian=np.zeros((1, n, n)), modes_inv=np.zeros((1, n, n), complex),
                              modes_abs=np.zeros((1, n, n)), mode_norm=np.zeros((1, n)), rates=-np.ones((1, n)),
                              interval=np.zeros(1))  # no check ever falls due
    if linear.rates.shape[1:] != (n,) or linear.rates.shape[0] not in (1, m):
        raise ValueError(f"the linear regime is given for {linear.rates.shape[0]} trajectories of "
                         f"{linear.rates.shape[1]} states, not {m} of {n}")
    if linear.rates.shape[0] == 1:
        linear = linear.take(np.zeros(m, int))
    out = BatchResult(status=np.empty(m, np.int8), t_end=np.empty(m), x_end=np.empty((m, n)),
                      d_min=np.empty(m), x_closest=np.empty((m, n)), n_steps=np.empty(m, np.int64),
                      late_ratio=np.empty(m))
    if m:
        _batch()(rhs, x0, q, float(t_final), float(rtol), float(atol), float(h_max), int(max_steps),
               rules.x_e, rules.weights, rules.lower, rules.upper, rules.cell_half, P, level, _A, _E,
               linear.jacobian, linear.modes_inv, linear.modes_abs, linear.mode_norm, linear.rates,
               linear.interval, np.array([linear.drift, linear.remainder, linear.shrink, linear.slack, linear.checks]),
               out.status, out.t_end, out.x_end, out.d_min, out.x_closest, out.n_steps, out.late_ratio)
    return out
