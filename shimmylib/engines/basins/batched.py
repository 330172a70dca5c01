"""Many trajectories of an autonomous ODE at once: a Numba Dormand-Prince 5(4) integrator.

The integrator is generic over the vector field. A field is a Numba-compiled function
``rhs(x, q, out)`` that writes ``dx/dt`` for the state ``x`` (shape ``(n,)``) and the parameter
vector ``q`` (shape ``(k,)``) into ``out``; :func:`compile_field` generates one from SymPy
expressions, so that a model written once symbolically is also the model that is integrated
(:func:`shimmylib.models.towed_wheel.numba_field` is the wheel's).

:func:`integrate` advances ``m`` trajectories, each with its own initial state and parameters, in a
``prange`` loop. Every trajectory has its own adaptive step (Hairer's DOPRI5 with the RMS error norm)
and stops on its own as soon as one of these events happens after an accepted step:

* it leaves the escape box ``lower < x < upper`` (:data:`ESCAPED`);
* it enters the box ``|x - x_e| <= cell_half`` around the equilibrium ``x_e`` (:data:`CONVERGED`);
* it enters the sublevel set ``(x - x_e)^T P (x - x_e) <= level`` of a Lyapunov function, given
  per trajectory (:data:`CERTIFIED`);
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

import enum
import functools
import hashlib
import importlib.util
import math
import sys
from dataclasses import dataclass
from typing import Callable, Sequence

import numba
import numpy as np
import sympy as sp
from numba import types
from numpy.typing import ArrayLike
from sympy.printing.pycode import PythonCodePrinter

from ..rk import stage_state
from ..storage import atomic_write_text, cache_dir

__all__ = ["Outcome", "UNDECIDED", "CONVERGED", "CERTIFIED", "ESCAPED", "FAILED", "STATUS_NAMES",
           "FIELD_SIGNATURE", "StopRules", "BatchResult", "compile_field", "integrate"]


class Outcome(enum.IntEnum):
    """How a run of :func:`integrate` ended (``BatchResult.status`` holds these values as int8)."""

    UNDECIDED = 0  #: reached ``t_final`` without any other event
    CONVERGED = 1  #: entered the convergence box around ``x_e``
    CERTIFIED = 2  #: entered the certified Lyapunov sublevel set
    ESCAPED = 3    #: left the escape box
    FAILED = 4     #: non-finite state, step underflow or step budget exhausted


UNDECIDED, CONVERGED, CERTIFIED, ESCAPED, FAILED = (int(o) for o in Outcome)
STATUS_NAMES: tuple[str, ...] = tuple(o.name.lower() for o in Outcome)

#: Numba signature of every compiled field ``rhs(x, q, out)``.
FIELD_SIGNATURE = types.void(types.float64[::1], types.float64[::1], types.float64[::1])
_FIELD_TYPE = types.FunctionType(FIELD_SIGNATURE)


# --------------------------------------------------------------------------- code generation
def _source(exprs: Sequence[sp.Expr], states: Sequence[sp.Symbol], params: Sequence[sp.Symbol]) -> str:
    """Python source of ``rhs(x, q, out)`` for the expressions, with common subexpressions shared."""
    printer = PythonCodePrinter({"standard": "python3"})
    temps, reduced = sp.cse(list(exprs), symbols=sp.numbered_symbols("_t"))
    lines = ["import math", "", "", "def rhs(x, q, out):"]
    lines += [f"    {s.name} = x[{i}]" for i, s in enumerate(states)]
    lines += [f"    {s.name} = q[{i}]" for i, s in enumerate(params)]
    lines += [f"    {t} = {printer.doprint(e)}" for t, e in temps]
    lines += [f"    out[{i}] = {printer.doprint(e)}" for i, e in enumerate(reduced)]
    return "\n".join(lines) + "\n"


def compile_field(exprs: Sequence[sp.Expr], states: Sequence[sp.Symbol],
                  params: Sequence[sp.Symbol] = ()) -> Callable:
    """Compile SymPy expressions ``dx_i/dt = exprs[i]`` into a Numba field ``rhs(x, q, out)``.

    Parameters
    ----------
    exprs : sequence of sympy.Expr, length n
        Right-hand side, one expression per state.
    states : sequence of sympy.Symbol, length n
        State symbols, in the order of ``x``.
    params : sequence of sympy.Symbol, length k
        Parameter symbols, in the order of ``q``.

    Returns
    -------
    numba dispatcher
        ``rhs(x, q, out)`` with C-contiguous float64 arrays ``x`` (n,), ``q`` (k,), ``out`` (n,)
        (signature :data:`FIELD_SIGNATURE`).

    Notes
    -----
    The generated module is written once to ``<cache>/numba_fields/<hash>.py`` and compiled with
    ``cache=True``, so later processes (pool workers, notebook reruns) load the machine code from
    disk instead of compiling again.
    """
    if len(exprs) != len(states):
        raise ValueError(f"{len(exprs)} expressions for {len(states)} states")
    free = set().union(*(sp.sympify(e).free_symbols for e in exprs)) - set(states) - set(params)
    if free:
        raise ValueError(f"expressions use symbols that are neither states nor parameters: {sorted(map(str, free))}")
    source = _source(exprs, states, params)
    path = cache_dir() / "numba_fields" / f"field_{hashlib.sha256(source.encode()).hexdigest()[:20]}.py"
    if not path.exists():
        atomic_write_text(path, source)
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module  # Numba's disk cache re-imports the module by name
    spec.loader.exec_module(module)
    return numba.njit(FIELD_SIGNATURE, cache=True, fastmath=False)(module.rhs)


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


@dataclass(frozen=True)
class BatchResult:
    """Outcome of :func:`integrate` for ``m`` trajectories.

    Attributes
    ----------
    status : int8 array (m,)
        One of :data:`UNDECIDED`, :data:`CONVERGED`, :data:`CERTIFIED`, :data:`ESCAPED`, :data:`FAILED`.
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
        """True where the run entered the convergence box or the certified set."""
        return (self.status == CONVERGED) | (self.status == CERTIFIED)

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


# The field arrives as a first-class function of FIELD_SIGNATURE, so these are compiled once for all
# fields and cached on disk (a dispatcher-typed argument could not be cached).
@numba.njit(cache=True)
def _one(rhs, x0, q, t_final, rtol, atol, h_max, max_steps, x_e, w, lower, upper, cell_half, P, level,
         A, E, x_end, x_closest):
    """Integrate one trajectory; returns (status, t_end, d_min, n_steps, late_ratio), fills x_end, x_closest."""
    n = x0.shape[0]
    k = np.empty((7, n))
    y = x0.copy()
    y_new = np.empty(n)
    stage = np.empty(n)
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
            y[:] = y_new
            k[0, :] = k[6, :]
            fac = 10.0 if err == 0.0 else min(10.0, max(0.2, 0.9 * err ** -0.2))
            if rejected:
                fac = min(fac, 1.0)
            h = min(h * fac, h_max)
            rejected = False
            d2 = _wdist2(y, x_e, w)
            if d2 < d2_min:
                d2_min = d2
                x_closest[:] = y
            if t >= 0.5 * t_final:
                v = _quad(y, x_e, P)
                if t < 0.75 * t_final:
                    v_q3 = max(v_q3, v)
                else:
                    v_q4 = max(v_q4, v)
            code = _stop_code(y, x_e, lower, upper, cell_half, P, level)
            if code >= 0:
                status = code
                break
        else:
            h *= max(0.2, 0.9 * err ** -0.2)
            rejected = True
    x_end[:] = y
    late = v_q4 / v_q3 if (status == UNDECIDED and v_q3 > 0.0) else math.nan
    return status, t, math.sqrt(d2_min), steps, late


def _batch_py(rhs, x0, q, t_final, rtol, atol, h_max, max_steps, x_e, w, lower, upper, cell_half, P,
              level, A, E, status, t_end, x_end, d_min, x_closest, n_steps, late_ratio):
    for r in numba.prange(x0.shape[0]):
        s, te, dm, ns, lr = _one(rhs, x0[r], q[r], t_final, rtol, atol, h_max, max_steps, x_e, w, lower,
                             upper, cell_half, P[r], level[r], A, E, x_end[r], x_closest[r])
        status[r] = s
        t_end[r] = te
        d_min[r] = dm
        n_steps[r] = ns
        late_ratio[r] = lr


@functools.cache
def _batch():
    """The compiled batch kernel (compiled, or loaded from Numba's cache, on first use)."""
    f8, v1, v2, v3 = types.float64, types.float64[::1], types.float64[:, ::1], types.float64[:, :, ::1]
    signature = types.void(_FIELD_TYPE, v2, v2, f8, f8, f8, f8, types.int64, v1, v1, v1, v1, v1, v3, v1,
                           v2, v1, types.int8[::1], v1, v2, v1, v2, types.int64[::1], v1)
    return numba.njit(signature, parallel=True, cache=True)(_batch_py)


def integrate(rhs: Callable, x0: ArrayLike, q: ArrayLike, t_final: float, rules: StopRules, *,
              P: ArrayLike | None = None, level: ArrayLike = 0.0, rtol: float = 1e-6,
              atol: float = 1e-6, h_max: float = np.inf, max_steps: int = 10_000_000) -> BatchResult:
    """Integrate ``m`` trajectories of ``dx/dt = rhs(x, q)`` from ``t = 0`` to at most ``t_final``.

    Parameters
    ----------
    rhs : numba dispatcher
        Field ``rhs(x, q, out)`` compiled with :data:`FIELD_SIGNATURE` (see :func:`compile_field`).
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
    out = BatchResult(status=np.empty(m, np.int8), t_end=np.empty(m), x_end=np.empty((m, n)),
                      d_min=np.empty(m), x_closest=np.empty((m, n)), n_steps=np.empty(m, np.int64),
                      late_ratio=np.empty(m))
    if m:
        _batch()(rhs, x0, q, float(t_final), float(rtol), float(atol), float(h_max), int(max_steps),
               rules.x_e, rules.weights, rules.lower, rules.upper, rules.cell_half, P, level, _A, _E,
               out.status, out.t_end, out.x_end, out.d_min, out.x_closest, out.n_steps, out.late_ratio)
    return out
