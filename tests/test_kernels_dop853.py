"""KernelDOP853 (the compiled trial steps) step by step against SciPy's DOP853, through rejected steps."""

import numpy as np
import sympy as sp
from scipy.integrate import DOP853

from shimmylib.engines.dynamics import Flow
from shimmylib.engines.dynamics.kernels import KernelDOP853
from shimmylib.engines.system import from_sympy

X, Y, MU = sp.symbols("x y mu")
#: a van der Pol oscillator (mu = 5: fast jumps between slow arcs, so the step size keeps changing and
#: some sixty trial steps are rejected over its first cycle)
VDP = from_sympy([X, Y], [MU], [Y, MU * (1 - X**2) * Y - X], name="van der Pol")


def test_compiled_steps_follow_scipys_through_rejections_and_keep_each_state_apart():
    flow = Flow.from_system(VDP, [5.0])
    options = dict(rtol=1e-9, atol=1e-11, first_step=0.5)  # too large a first step: rejected at once
    ours = KernelDOP853(flow.fun, 0.0, np.array([2.0, 0.0]), 12.0, kernel=flow.kernel,
                        on_not_finite=RuntimeError, **options)
    theirs = DOP853(flow.fun, 0.0, np.array([2.0, 0.0]), 12.0, **options)
    states, rejections = [], 0
    while theirs.status == "running":
        nfev = ours.nfev
        ours.step()
        theirs.step()
        rejections += (ours.nfev - nfev) // 12 - 1  # twelve evaluations per trial step
        assert ours.status == theirs.status and ours.nfev == theirs.nfev
        # the error norms differ by rounding (sums in another order), and with them the step sizes:
        # the two runs drift apart along the cycle by about 1e-6 of a step and 1e-6 in x and y
        assert abs(ours.t - theirs.t) <= 1e-5 * (ours.t - ours.t_old)
        np.testing.assert_allclose(ours.y, theirs.y, rtol=0, atol=1e-5)
        assert ours.y is not ours.y_old and not np.shares_memory(ours.y, ours.y_old)
        tm = 0.5 * (ours.t_old + ours.t)
        np.testing.assert_allclose(ours.dense_output()(tm), theirs.dense_output()(tm), rtol=0, atol=1e-5)
        states.append((ours.y, ours.y.copy()))
    assert rejections > 20 and len(states) > 100
    # every accepted state is its own array, unchanged by the later steps (the work space is not handed out)
    assert len({id(y) for y, _ in states}) == len(states)
    assert all(np.array_equal(y, kept) for y, kept in states)
