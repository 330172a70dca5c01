"""The stability of the straight run of any wheel model: one entry point, two methods, one result.

:func:`shimmylib.analyses.stability.unstable_speeds` takes the exact Hurwitz route where a model's
Jacobian is affine in V and the eigenvalue-abscissa method of :mod:`shimmylib.analyses.abscissa`
otherwise. Each is checked by the other and by independent references: the paper wheel's Hurwitz
intervals of chapters 1-3 (exactly the same numbers for the paper model), the closed form of
Eqs. (8)-(9) for the wheel alone written in SymPy, the exact delay equation for the string tyre and
dense scans for the thin intervals the abscissa method must not miss.
"""

import math

import numpy as np
import pytest

from shimmylib.analyses import abscissa
from shimmylib.analyses import delay_stability as ds
from shimmylib.analyses import stability
from shimmylib.analyses.stability import Certificate, StabilityMethod, UnstableSet, unstable_speeds
from shimmylib.analyses.tyre_study import speed_grid
from shimmylib.engines.intervals import IntervalSet
from shimmylib.models import brush_tyre as bt
from shimmylib.models import towed_wheel, wheels
from shimmylib.models.paper import TUNING_V_MIN, paper_params
from shimmylib.models.wheel_model import WheelModel

P = paper_params()
V_GRID = speed_grid(300)


def _in_sympy(n: int) -> WheelModel:
    """The paper wheel with ``n`` states (3: alone, 5: with the absorber) as a user's SymPy model:
    its own expressions through :meth:`WheelModel.from_sympy` (the facts found, not declared)."""
    S = towed_wheel.system(n)
    x, theta = S.symbols
    return WheelModel.from_sympy(f"paper ({n} states) in SymPy", x, theta, S.exprs, weights=(1.0,) * n, box=(1.0,) * n)


# --------------------------------------------------------------------------- the Hurwitz route
@pytest.mark.parametrize("p", [P, paper_params(tuning=TUNING_V_MIN), P.replace(e=0.6)], ids=["v_max", "v_min", "e0.6"])
def test_the_paper_model_gets_chapter_1_to_3s_exact_intervals(p):
    U = unstable_speeds(wheels.paper_model(), p, V_GRID)
    assert U == UnstableSet.of(p) and U.method is StabilityMethod.HURWITZ and U.status is Certificate.CERTIFIED


@pytest.mark.parametrize("e", [0.3, 0.7, 1.0, 1.5])
def test_a_sympy_wheel_affine_in_V_gets_the_closed_form_boundaries_of_eqs_8_9(e):
    """The wheel alone, written in SymPy: its characteristic polynomial is generated from the field
    (no V grid), and its ends are Eqs. (8)-(9) to rounding."""
    m = _in_sympy(3)
    assert m.jacobian_affine_in_V
    U = unstable_speeds(m, P.replace(e=e))
    lo, hi = stability.wheel_boundaries_closed_form(P.replace(e=e, absorber=None))
    assert U.method is StabilityMethod.HURWITZ and U.status is Certificate.CERTIFIED
    assert list(U.intervals) == [pytest.approx((max(float(lo), 0.0), float(hi)), rel=1e-10)]


@pytest.mark.parametrize("p", [P, paper_params(tuning=TUNING_V_MIN), P.replace(k_a=0.2, c_a=0.004)],
                         ids=["v_max", "v_min", "soft"])
def test_the_paper_wheel_in_sympy_gets_the_same_intervals_by_the_generated_polynomial(p):
    """Two constructions of the coefficients (the paper wheel's in ``e - a``, the generic one from
    the expressions): the same intervals, to the conditioning of the thin interval's ends."""
    U, ref = unstable_speeds(_in_sympy(5), p), UnstableSet.of(p)
    assert U.method is StabilityMethod.HURWITZ and U.status is ref.status
    assert len(U.intervals) == len(ref.intervals)
    np.testing.assert_allclose(np.asarray(U.intervals), np.asarray(ref.intervals), rtol=1e-9)


def test_the_hurwitz_route_needs_a_jacobian_affine_in_V_and_the_abscissa_a_grid():
    string = wheels.string_model(4)
    assert unstable_speeds(string, P, V_GRID).method is StabilityMethod.ABSCISSA
    with pytest.raises(ValueError, match="method HURWITZ needs a Jacobian affine in V"):
        unstable_speeds(string, P, V_GRID, method=StabilityMethod.HURWITZ)
    with pytest.raises(ValueError, match="V_grid"):
        unstable_speeds(string, P)
    with pytest.raises(ValueError, match="V_grid"):
        unstable_speeds(wheels.paper_model(), P, [1.0, 0.5], method=StabilityMethod.ABSCISSA)
    with pytest.raises(TypeError, match="method"):
        unstable_speeds(string, P, V_GRID, method="hurwitz")
    with pytest.raises(TypeError, match="model"):
        unstable_speeds(P, P, V_GRID)


# --------------------------------------------------------------------------- the abscissa method
def test_the_abscissa_method_is_certified_by_eigenvalues_between_the_grid_speeds():
    """The probes inside each piece and the solved ends confirm the abscissa method's verdict (the
    rules of :func:`~shimmylib.analyses.stability.certify_segments`, which tests/test_stability.py
    shows catching a wrong verdict)."""
    for m in (wheels.paper_model(), wheels.string_model(4), wheels.rigid_model()):
        U = unstable_speeds(m, P, V_GRID, method=StabilityMethod.ABSCISSA)
        assert U.method is StabilityMethod.ABSCISSA and U.status is Certificate.CERTIFIED, m.name
        assert U.intervals == abscissa.unstable_on_grid(m, P, V_GRID)
    assert str(UnstableSet(IntervalSet(), StabilityMethod.ABSCISSA)) == "empty (stable on the speed grid)"


def test_paper_model_ranges_are_the_hurwitz_intervals():
    """Eigenvalue scan + Brent against the Hurwitz polynomials of the stability analysis."""
    ours = abscissa.unstable_on_grid(wheels.paper_model(), P, V_GRID)
    ref = stability.unstable_intervals(P)
    assert len(ours) == len(ref) == 2
    assert np.allclose(ours, ref, rtol=1e-8)


def test_string_model_ranges_approach_the_exact_delay_equation():
    """Second-order semi-discretisation (N = 20) against the characteristic function of the delay equation."""
    ours = abscissa.unstable_on_grid(wheels.string_model(20), P, V_GRID)
    exact = ds.unstable_ranges(P, bt.BrushTyre.from_magic_formula(P), np.geomspace(1.0, 40.0, 60))
    assert len(ours) == len(exact) == 2
    assert np.allclose(ours, exact, rtol=1e-3)


def test_jacobian_is_affine_in_speed_and_the_shortcut_matches_the_system():
    m = wheels.rigid_model()
    V = np.array([0.3, 7.0, 41.0])
    shortcut = abscissa.jacobians(m, P)
    assert shortcut.__name__ == "<lambda>", "the affine shortcut was not taken"
    fast = shortcut(V)
    direct = np.moveaxis(m.system.jac(np.zeros((m.n, 3)), m.par(P, V)), -1, 0)
    assert np.allclose(fast, direct, rtol=1e-12, atol=1e-12)


def test_a_thin_interval_between_two_grid_speeds_is_found_at_its_abscissa_peak():
    """The paper's tuning leaves a thin unstable interval [8.883, 9.015]; on a grid 20 times coarser
    than its width only the located abscissa maximum shows it. Reference: the Hurwitz intervals."""
    coarse = np.concatenate([np.geomspace(0.3, 8.0, 15), np.geomspace(10.0, 100.0, 10)])
    ours = abscissa.unstable_on_grid(wheels.paper_model(), P, coarse)
    ref = stability.unstable_intervals(P)
    assert len(ours) == len(ref) == 2
    assert np.allclose(ours, ref, rtol=1e-8)


def test_track_modes_follows_crossing_real_parts():
    """Two real modes V and 2 - V cross at V = 1; per speed the eigenvalues come in either order."""
    V = np.linspace(0.5, 1.5, 11)
    lam = np.column_stack([V, 2 - V]).astype(complex)
    lam[::2] = lam[::2, ::-1]
    out = abscissa.track_modes(V, lam)
    assert np.allclose(np.sort(out[0].real), [0.5, 1.5])
    assert np.all(np.diff(out.real, axis=0) * np.sign(np.diff(out.real, axis=0)[0]) > 0)  # each column monotone


def test_a_thin_interval_on_a_rising_flank_of_the_abscissa_is_found():
    """The rigid wheel near its best-onset tuning has a thin interval [4.428, 4.481] below its onset
    4.754. On a grid with no speed between 4.2 and 4.75 the abscissa rises from one grid speed to
    the next over it (no local maximum of the abscissa): the mode that crosses has one at 4.2.
    Reference: the sign changes on a grid of 10^5 speeds."""
    m = wheels.rigid_model()
    q = P.replace(k_a=1.1109118836887812, c_a=0.03582273461382491 * 0.9995)
    coarse = np.concatenate([np.geomspace(0.3, 4.2, 20), [4.75], np.geomspace(4.9, 100.0, 10)])
    g = abscissa.abscissa(m, q, coarse[18:22])
    assert np.all(np.diff(g) > 0) and g[2] < 0  # a rising flank: the abscissa-peak rule cannot see it
    ours = abscissa.unstable_on_grid(m, q, coarse)
    fine = abscissa.abscissa(m, q, np.linspace(4.0, 5.0, 100001))
    crossings = np.linspace(4.0, 5.0, 100001)[np.flatnonzero(np.diff(np.sign(fine)))]
    assert len(ours) == 2 and ours[1][1] == math.inf
    assert np.allclose([ours[0][0], ours[0][1], ours[1][0]], crossings, atol=2e-5)
