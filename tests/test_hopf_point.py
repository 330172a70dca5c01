"""Hopf criticality of any wheel model: analyses.hopf.hopf_point against the paper wheel's exact chain.

For the paper model the generic normal form at the ends of the unstable set agrees with
:func:`~shimmylib.analyses.hopf.hopf_points` (Hurwitz roots, batched) and with the closed-form
slope of :func:`~shimmylib.analyses.hopf.critical_k_nl`; ``l1`` is affine in ``k_nl`` and its zero
is where the normal form changes sign; the central differences of the Hessian that the large tyre
models use agree with the exact third-derivative tensor.
"""

import dataclasses

import numpy as np
import pytest

from shimmylib.analyses import hopf
from shimmylib.analyses.stability import unstable_speeds
from shimmylib.analyses.tyre_study import speed_grid
from shimmylib.engines import normal_form as nf
from shimmylib.models import wheels
from shimmylib.models.paper import paper_params

P = paper_params()
V_GRID = speed_grid(300)


def test_paper_criticality_matches_the_hopf_analysis():
    """l1, the slope in k_nl and the critical softening of the generic normal form against
    analyses.hopf's chain (towed-wheel code, closed-form slope)."""
    m = wheels.paper_model()
    ours = [hopf.hopf_point(m, P, v) for v in unstable_speeds(m, P, V_GRID).intervals.ends]
    ref = hopf.hopf_points(P)
    assert [c.V for c in ours] == pytest.approx([h.V for h in ref], rel=1e-12)
    assert [c.l1 for c in ours] == pytest.approx([h.l1 for h in ref], rel=1e-6)
    assert [c.dRe_dV for c in ours] == pytest.approx([h.dRe_dV for h in ref], rel=1e-6)
    assert [c.dl1_dk_nl for c in ours] == pytest.approx([h.dl1_dk_nl for h in ref], rel=1e-6)
    assert [c.k_nl_critical for c in ours] == pytest.approx([c.k_nl for c in hopf.critical_k_nl(P)], rel=1e-6)
    assert [h.k_nl_critical for h in ref] == pytest.approx([c.k_nl for c in hopf.critical_k_nl(P)], rel=1e-9)
    assert all(c.criticality is h.criticality and c.residual < 1e-12 for c, h in zip(ours, ref))


def test_l1_is_affine_in_k_nl():
    m = wheels.paper_model()
    c = hopf.hopf_point(m, P, 5.483275764871)
    for k in (-0.3, 0.7):
        assert hopf.hopf_point(m, P.replace(k_nl=k), c.V).l1 == pytest.approx(c.l1_at(k), rel=1e-9)
    # the zero of the affine fit is where the normal form itself changes sign
    assert hopf.hopf_point(m, P.replace(k_nl=c.k_nl_critical), c.V).l1 == pytest.approx(0.0, abs=1e-9)
    off = hopf.hopf_point(m, P.replace(k_nl=0.7), c.V)  # the same line seen from another k_nl
    assert off.k_nl_critical == pytest.approx(c.k_nl_critical, rel=1e-9) and off.k_nl == 0.7


def test_without_the_fact_the_slope_is_not_known():
    m = dataclasses.replace(wheels.paper_model(), l1_affine_in_k_nl=False)
    c = hopf.hopf_point(m, P, 5.483275764871)
    assert np.isnan(c.dl1_dk_nl) and np.isnan(c.k_nl_critical) and np.isnan(c.l1_at(-0.1))
    assert c.l1 == hopf.hopf_point(wheels.paper_model(), P, 5.483275764871).l1


def test_third_derivative_by_hessian_differences_matches_the_exact_tensor():
    m = wheels.string_model(4)
    V = unstable_speeds(m, P, V_GRID).intervals[0][0]
    approx = hopf.hopf_point(m, P, V)
    exact = hopf.hopf_point(dataclasses.replace(m, exact_d3=True), P, V)
    assert approx.l1 == pytest.approx(exact.l1, rel=1e-7)
    assert approx.dl1_dk_nl == pytest.approx(exact.dl1_dk_nl, rel=1e-7)
    x, par = m.equilibrium, m.par(P, V)
    C = nf.hessian_difference_form(m.system, x, par)
    u, v, w = (np.random.default_rng(k).normal(size=m.n) + 1j * np.random.default_rng(k + 3).normal(size=m.n)
               for k in range(3))
    exact_C = np.einsum("ijkl,j,k,l->i", m.system.d3(x, par), u, v, w)
    np.testing.assert_allclose(C(u, v, w), exact_C, rtol=1e-6, atol=1e-8 * np.abs(exact_C).max())
    with pytest.raises(ValueError, match="x must have shape"):
        nf.hessian_difference_form(m.system, np.zeros(3), par)


def test_bad_arguments_are_named():
    with pytest.raises(TypeError, match="model"):
        hopf.hopf_point(P, P, 1.0)
    with pytest.raises(ValueError, match="V"):
        hopf.hopf_point(wheels.paper_model(), P, -1.0)
