"""DOP853 steps in compiled code, for flows whose field is a Numba kernel.

SciPy's :class:`scipy.integrate.DOP853` spends most of its time outside the field: twelve small NumPy
operations per stage of every step. :class:`KernelDOP853` is the same solver (same tableau, error
estimate, step-size control, initial step and dense output: only ``_step_impl`` is replaced) whose
trial steps, the twelve stages, the new state and the error norm, run in one compiled function
(:func:`_attempt`, compiled once per kernel and process) that calls the field kernel
``rhs(x, q, out)`` directly (:data:`~shimmylib.engines.basins.batched.FIELD_SIGNATURE`, as
:attr:`~shimmylib.engines.system.System.numba_rhs`). The sums are taken in another order than
NumPy's, so results agree with SciPy's solver to rounding, not bit for bit.

No array is allocated per trial step: the stages' states go to a work array of the solver, and the
new state is one array per step (it becomes ``y``, the old one ``y_old`` of the dense output), reused
by the step's rejected trials (``benchmarks/bench_dop853.py`` times this against a baseline and checks
that the steps are the same to the bit).

:func:`~shimmylib.engines.dynamics.flows.integrate` uses it for ``method="DOP853"`` whenever the flow
carries a kernel (:attr:`~shimmylib.engines.dynamics.flows.Flow.kernel`).
"""

from __future__ import annotations

import functools
import math

import numba
import numpy as np
from scipy.integrate import DOP853
from scipy.integrate._ivp import dop853_coefficients as _dop
from scipy.integrate._ivp.rk import MAX_FACTOR as _MAX_FACTOR
from scipy.integrate._ivp.rk import MIN_FACTOR as _MIN_FACTOR
from scipy.integrate._ivp.rk import SAFETY as _SAFETY

from ..rk import stage_state

__all__ = ["KernelDOP853"]

_N_STAGES = _dop.N_STAGES
# the stage coefficients plus, as the last row, the weights B of the new state (A[12, :12] == B)
_A = np.ascontiguousarray(_dop.A[:_N_STAGES + 1, :_N_STAGES])
assert np.array_equal(_A[_N_STAGES], _dop.B)
_E3 = np.ascontiguousarray(_dop.E3)
_E5 = np.ascontiguousarray(_dop.E5)


def _attempt_py(rhs, q, y, f, h, A, E3, E5, K, y_new, stage, rtol, atol):
    """One trial step of size ``h`` from ``y`` (field ``f``): fills ``K`` (13, n) and ``y_new`` (n,);
    ``stage`` (n,) is work space (the stages' states).

    Returns ``(error_norm, finite)``: DOP853's combined 5th/3rd-order error norm (as SciPy's
    ``_estimate_error_norm``) and whether every stage and the new state are finite.
    """
    n = y.shape[0]
    stages = A.shape[1]
    K[0, :] = f
    for s in range(1, stages):
        stage_state(y, h, A, K, s, stage)
        rhs(stage, q, K[s])
    stage_state(y, h, A, K, stages, y_new)  # the last row of A holds the weights B
    rhs(y_new, q, K[stages])
    finite = True
    err5, err3 = 0.0, 0.0
    for i in range(n):
        e5, e3 = 0.0, 0.0
        for j in range(stages + 1):
            if not math.isfinite(K[j, i]):
                finite = False
            e5 += K[j, i] * E5[j]
            e3 += K[j, i] * E3[j]
        if not math.isfinite(y_new[i]):
            finite = False
        scale = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        err5 += (e5 / scale) ** 2
        err3 += (e3 / scale) ** 2
    if err5 == 0.0 and err3 == 0.0:
        return 0.0, finite
    return abs(h) * err5 / math.sqrt((err5 + 0.01 * err3) * n), finite


_attempt = numba.njit(_attempt_py)


@functools.lru_cache(maxsize=None)
def _trial(rhs):
    """:func:`_attempt` compiled for the kernel ``rhs`` (once per kernel and process).

    The kernel is bound at compile time: passed as a first-class function argument instead, each
    call from Python would spend some twenty microseconds converting it. Numba cannot cache such a
    binding on disk, so each process compiles it once (one to three seconds).
    """
    @numba.njit
    def trial(q, y, f, h, A, E3, E5, K, y_new, stage, rtol, atol):
        return _attempt(rhs, q, y, f, h, A, E3, E5, K, y_new, stage, rtol, atol)
    return trial


class KernelDOP853(DOP853):
    """:class:`scipy.integrate.DOP853` with its trial steps compiled (see the module docstring).

    Takes SciPy's arguments plus ``kernel = (rhs, q)``: the Numba field ``rhs(x, q, out)`` and its
    parameter vector ``q`` (k,), which must give the same field as ``fun``. ``rtol`` and ``atol``
    must be scalars. A non-finite stage raises ``on_not_finite(message)``.
    """

    def __init__(self, fun, t0, y0, t_bound, *, kernel, on_not_finite, **options) -> None:
        super().__init__(fun, t0, y0, t_bound, **options)
        if np.ndim(self.rtol) or np.ndim(self.atol):
            raise ValueError("KernelDOP853 needs scalar rtol and atol")
        self._rhs, self._q = kernel[0], np.ascontiguousarray(kernel[1], dtype=float)
        self._not_finite = on_not_finite
        self._trial = _trial(self._rhs)
        self._stage = np.empty(self.n)  # work space of every trial step
        self._tol = float(self.rtol), float(self.atol)

    def _step_impl(self):
        t, y = self.t, np.ascontiguousarray(self.y, dtype=float)
        min_step = 10 * abs(math.nextafter(t, self.direction * math.inf) - t)  # SciPy's, on floats
        h_abs = min(max(self.h_abs, min_step), self.max_step)
        rejected = False
        y_new = np.empty_like(y)  # the new state (a fresh array each step: y_old is kept for dense output)
        while True:
            if h_abs < min_step:
                return False, self.TOO_SMALL_STEP
            t_new = t + h_abs * self.direction
            if self.direction * (t_new - self.t_bound) > 0:
                t_new = self.t_bound
            h = t_new - t
            h_abs = abs(h)
            try:
                error_norm, finite = self._trial(self._q, y, self.f, h, _A, _E3, _E5, self.K, y_new, self._stage,
                                                 *self._tol)
            except ArithmeticError as err:  # a division by zero inside the field
                raise self._not_finite(f"the field is not finite near max |x| = {np.max(np.abs(y)):.3g} ({err})")
            self.nfev += _N_STAGES
            if not finite:
                raise self._not_finite(f"the field is not finite near max |x| = {np.max(np.abs(y)):.3g}")
            if error_norm < 1:
                factor = _MAX_FACTOR if error_norm == 0 else min(_MAX_FACTOR, _SAFETY * error_norm ** self.error_exponent)
                h_abs *= min(1.0, factor) if rejected else factor
                break
            h_abs *= max(_MIN_FACTOR, _SAFETY * error_norm ** self.error_exponent)
            rejected = True
        self.h_previous, self.y_old = h, y
        self.t, self.y, self.h_abs = t_new, y_new, h_abs
        self.f = self.K[_N_STAGES].copy()
        return True, None
