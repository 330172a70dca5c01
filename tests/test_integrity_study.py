"""Fig. 10's experiment and the statements of Sect. 4.3 (analyses.integrity_study), and chapter 6's
tables and texts (compendium.integrity_report), on maps whose answers are known by construction."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from made_results import one_series
from shimmylib.analyses import integrity, integrity_study as study
from shimmylib.compendium import integrity_report as report
from shimmylib.compendium.results import Recorder
from shimmylib.engines.basins import batched
from shimmylib.engines.basins.lim import DynIn
from shimmylib.models import wheels
from shimmylib.models.paper import FIG10_K_NL, FIG10_V, paper_params

BOX = 0.463


def synthetic_maps():
    """Three k_nl (soft, linear, hard) by two panels of two speeds; cell (hard, last V) unstable."""
    k_nl = np.array([-0.1, 0.0, 0.05])
    V = np.array([0.5, 0.6, 6.0, 7.0])
    radius = np.array([[0.30, 0.15, BOX, 0.2],
                       [0.20, 0.20, 0.20, 0.2],
                       [0.19, 0.20, 0.205, np.nan]])
    stable = ~np.isnan(radius)
    box = np.zeros_like(stable)
    box[0, 2] = True
    n_undecided = np.array([[3, 0, 0, 1], [0, 2, 0, 0], [0, 0, 0, np.nan]])
    n_slow = np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 0, np.nan]])
    g = one_series(k_nl, radius, V=V, limited_by_box=box, n_undecided=n_undecided, n_slow=n_slow)
    return study.Fig10Maps(k_nl=k_nl, V=V, n_V=2, grid=g, grid_slow=g)


def test_fig10_axes_span_the_paper_ranges_and_refuse_a_single_point():
    k_nl, left, right = study.fig10_axes(5, 3)
    assert (k_nl[0], k_nl[-1]) == FIG10_K_NL and len(k_nl) == 5
    assert (left[0], left[-1]) == FIG10_V[0] and (right[0], right[-1]) == FIG10_V[1] and len(right) == 3
    assert np.min(np.abs(k_nl)) < study.CRITERIA.zero_k_nl  # n - 1 a multiple of 4: the linear absorber
    with pytest.raises(ValueError, match="n_k_nl"):
        study.fig10_axes(1, 3)
    with pytest.raises(ValueError, match="n_V"):
        study.fig10_axes(5, 2.0)


def test_panels_split_the_columns_at_n_V():
    maps = synthetic_maps()
    left, right = maps.panels()
    np.testing.assert_array_equal(left.V, [0.5, 0.6])
    np.testing.assert_array_equal(right.radius[:, 0], [BOX, 0.2, 0.205])
    assert right.stable.shape == (3, 2) and left.k_nl is maps.grid.k_nl
    np.testing.assert_array_equal(right.n_slow, maps.grid.n_slow[:, 2:])


def test_findings_on_a_constructed_map():
    maps = synthetic_maps()
    p = paper_params()
    f = study.fig10_findings(p, maps, BOX)
    np.testing.assert_array_equal(f.V, [0.5, 0.6, 6.0])  # the column with an unstable cell is left out
    assert f.hard_ratio == pytest.approx(0.205 / 0.2)
    assert f.hardening_lowers  # 1.025 within the 5 % allowance
    assert f.soft_share == pytest.approx(2 / 3)  # 0.15 < 0.95 * 0.2 at V = 0.6
    assert not f.softening_raises
    np.testing.assert_array_equal(f.reached, [False, False, True])
    assert not f.box_reached
    # the most negative k_nl is the only softening: it is its own best value, so it never falls
    assert not f.fall.any() and not f.falls_again
    # static equilibria: phi = -+sqrt(-k_a/k_nl) up to the wheel's small deflection
    d = f.d_static[0]
    assert d == pytest.approx(math.sqrt(p.absorber.k_a / 0.1) / math.sqrt(26), rel=0.05)
    assert np.isnan(f.d_static[1:]).all() and f.inside.tolist() == [True, False, False]
    np.testing.assert_allclose(f.static_ratio, [[0.30 / d, 0.15 / d, BOX / d]])
    assert f.below_static == bool(BOX / d <= 1.05)
    assert f.sustained.tolist() == [2]  # 3 undecided, 1 still decaying, in the stable columns
    assert not f.no_other_attractor


def test_findings_refuse_an_axis_without_the_linear_absorber():
    maps = synthetic_maps()
    shifted = study.Fig10Maps(k_nl=maps.k_nl + 0.01, V=maps.V, n_V=2, grid=maps.grid, grid_slow=maps.grid_slow)
    with pytest.raises(ValueError, match="k_nl"):
        study.fig10_findings(paper_params(), shifted, BOX)


def test_weighted_distance_is_the_dynin_norm():
    x = np.zeros((5, 2))
    x[4, 0] = math.sqrt(466.0)
    x[1, 1] = math.sqrt(20.0) * 2
    np.testing.assert_allclose(study.weighted_distance(x), [1.0, 2.0])
    assert study.weighted_distance(np.array([1.0, 0, 0, 0, 0])) == pytest.approx(1.0)


def test_undecided_runs_away_compares_each_end_with_the_estimate():
    r = SimpleNamespace(status=np.array([batched.UNDECIDED, batched.UNDECIDED, batched.CONVERGED], dtype=np.int8),
                        d_end=np.array([2.0, 0.5, 0.0]), radius=0.1)
    assert not study.undecided_runs_away(r)  # 0.5 < 10 * 0.1
    r.d_end[1] = 1.01
    assert study.undecided_runs_away(r)


def test_final_time_study_repeats_the_series_at_each_fraction():
    p, est = paper_params(), DynIn(n_runs=3, t_final=40.0)
    out = study.final_time_study(p, 6.0, est, seed=1, fractions=(0.5, 1.0))
    assert list(out) == [20.0, 40.0]
    assert out[20.0] == integrity.local_integrity_measure(p, 6.0, est.replace(t_final=20.0), seed=1).radius
    assert out[40.0] == integrity.local_integrity_measure(p, 6.0, est, seed=1).radius


def test_report_tables_count_the_constructed_map():
    maps = synthetic_maps()
    table = report.undecided_table(maps).data
    # (a) below: 6 stable cells, 2 with undecided runs (5 runs, 2 decaying), 2 computed again
    assert "| cells | 6 | 5 |" in table
    assert "| cells with undecided runs | 2 | 1 |" in table
    assert "| of which still decaying | 2 | 0 |" in table
    assert "| cells computed again | 2 | 0 |" in table
    assert "| undecided runs | 5 | 1 |" in table
    median = report.median_table(maps).data
    assert "| -0.1 | 0.225 | 0.332 |\n| 0 | 0.2 | 0.2 |\n| 0.05 | 0.195 | 0.205 |" in median
    assert "no spread" in report.spread_table(maps, 1, "test").data


def test_report_texts():
    assert report.percent(0.05) == "5 %" and report.percent(0.1) == "10 %"
    md = report.phase_space_md(wheels.SHIMMY_SPACE, ["a", "b", "c", "d", "e"])
    assert md["weights"].data == "$w=(1, 1/20, 1, 1/26, 1/466)$"
    assert md["box"].data == r"$|a|,|c|\le \pi/4$, $|b|\le 1.25\pi$, $|d|,|e|\le 10$"
    texts = report.estimator_texts(DynIn())
    assert texts["dynin_rtol"].data == "$10^{-6}$" and texts["dynin_n_runs"] == "80"
    assert report.span_text([0.3, 0.1, 0.2], 1) == "0.1 to 0.3" and report.span_text([], 2) == "-"
    assert report.stability_text([(0.74671, 5.48333)], 0.46323).splitlines() == [
        "unstable V intervals: [(0.7467, 5.4833)]", "largest measurable LIM (box radius): 0.4632"]


def test_claims_carry_the_findings_verdicts(tmp_path):
    maps = synthetic_maps()
    f = study.fig10_findings(paper_params(), maps, BOX)
    rec = Recorder("t", tmp_path)
    report.record_map_claims(rec, maps, f, BOX)
    report.record_static_claims(rec, maps, f)
    verdicts = [c.agrees for c in rec.claims]
    assert verdicts == [True, False, False, False, f.below_static, False]
    assert rec.claims[2].note.startswith("not reached at V = 0.50 (best 0.30), 0.60 (best 0.15)")
    assert rec.claims[5].ours == "runs on a sustained oscillation: k_nl=-0.1: 2"


@pytest.mark.parametrize("change, name", [({"allowance": -0.05}, "allowance"), ({"fall_share": 1.5}, "fall_share"),
                                          ({"t_final_fractions": (0.5, 0.0)}, "t_final_fractions"),
                                          ({"dt": float("nan")}, "dt")])
def test_criteria_refuse_a_setting_out_of_range_by_name(change, name):
    with pytest.raises(ValueError, match=name):
        study.Criteria(**change)


def test_radii_in_box_accepts_positive_estimates_up_to_the_box_radius_only():
    box = 0.5
    assert study.radii_in_box(np.array([[0.1, box], [box * (1 + 1e-12), 0.3]]), box)  # rounding at the cap
    assert not study.radii_in_box(np.array([0.1, 0.0]), box)
    assert not study.radii_in_box(np.array([0.1, 1.01 * box]), box)
