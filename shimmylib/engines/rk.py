"""The inner loop both compiled Runge-Kutta integrators share (basins.batched, dynamics.kernels).

An explicit Runge-Kutta stage's state is ``y + h * sum_j A[s, j] k_j``; written once here as a
Numba function that the two integrators' kernels inline (``inline="always"``, in Numba's IR: as a
call it cost about 8 % of a step of the batched integrator). Numba's on-disk cache does not track a
cached function's callees in other files: after changing this function, touch
``basins/batched.py`` so that its disk-cached kernel is recompiled (``dynamics/kernels.py``
compiles per process and is never stale).
"""

from __future__ import annotations

import numba

__all__ = ["stage_state"]


@numba.njit(cache=True, inline="always")
def stage_state(y, h, A, k, s, out):
    """Write ``y + h * sum_{j < s} A[s, j] * k[j]`` into ``out``.

    ``y`` (n,) the step's initial state, ``h`` the step, ``A`` (stages, stages) the tableau's
    coefficients, ``k`` (>= s, n) the stage derivatives so far, ``s`` the stage, ``out`` (n,).
    """
    for i in range(y.shape[0]):
        acc = 0.0
        for j in range(s):
            acc += A[s, j] * k[j, i]
        out[i] = y[i] + h * acc
