"""The study's generic analyses against independent implementations and formulations."""

import dataclasses
import math

import numpy as np
import pytest

from shimmylib.analyses import delay_stability as ds
from shimmylib.analyses import hopf, stability, tyre_study as ts
from shimmylib.analyses.verdict import Verdict
from shimmylib.models import brush_tyre as bt
from shimmylib.models import wheels
from shimmylib.models.paper import FIG10_K_NL, FIG10_V, paper_params

P = paper_params()
V_GRID = ts.speed_grid(300)


def test_paper_model_ranges_are_the_hurwitz_intervals():
    """Eigenvalue scan + Brent against the Hurwitz polynomials of the stability analysis."""
    ours = ts.unstable_ranges(wheels.paper_model(), P, V_GRID)
    ref = stability.unstable_intervals(P)
    assert len(ours) == len(ref) == 2
    assert np.allclose(ours, [tuple(iv) for iv in ref], rtol=1e-8)


def test_string_model_ranges_approach_the_exact_delay_equation():
    """Second-order semi-discretisation (N = 20) against the characteristic function of the delay equation."""
    ours = ts.unstable_ranges(wheels.string_model(20), P, V_GRID)
    exact = ds.unstable_ranges(P, bt.BrushTyre.from_magic_formula(P), np.geomspace(1.0, 40.0, 60))
    assert len(ours) == len(exact) == 2
    assert np.allclose(ours, exact, rtol=1e-3)


def test_jacobian_is_affine_in_speed_and_the_shortcut_matches_the_system():
    m = wheels.rigid_model()
    V = np.array([0.3, 7.0, 41.0])
    shortcut = ts._jacobian_map(m, P)
    assert shortcut.__name__ == "<lambda>", "the affine shortcut was not taken"
    fast = shortcut(V)
    direct = np.moveaxis(m.system.jac(np.zeros((m.n, 3)), m.par(P, V)), -1, 0)
    assert np.allclose(fast, direct, rtol=1e-12, atol=1e-12)


def test_paper_criticality_matches_the_hopf_analysis():
    """l1 and the critical softening from the generic engine against analyses.hopf (towed-wheel code)."""
    ours = [ts.hopf_criticality(wheels.paper_model(), P, v) for iv in ts.unstable_ranges(wheels.paper_model(), P, V_GRID)
            for v in iv]
    ref = hopf.hopf_points(P)
    assert [c.V for c in ours] == pytest.approx([h.V for h in ref], rel=1e-8)
    assert [c.l1 for c in ours] == pytest.approx([h.l1 for h in ref], rel=1e-6)
    assert sorted(c.k_nl_critical for c in ours) == pytest.approx(sorted(c.k_nl for c in hopf.critical_k_nl(P)),
                                                                  rel=1e-6)


def test_l1_is_affine_in_k_nl():
    m = wheels.paper_model()
    c = ts.hopf_criticality(m, P, 5.483275764871)
    for k in (-0.3, 0.7):
        assert ts._l1(m, m.par(P.replace(k_nl=k), c.V)).l1 == pytest.approx(c.l1_at(k), rel=1e-9)
    # the zero of the affine fit is where the normal form itself changes sign
    assert ts._l1(m, m.par(P.replace(k_nl=c.k_nl_critical), c.V)).l1 == pytest.approx(0.0, abs=1e-9)


def test_third_derivative_by_hessian_differences_matches_the_exact_tensor():
    m = wheels.string_model(4)
    V = ts.unstable_ranges(m, P, V_GRID)[0][0]
    approx = ts.hopf_criticality(m, P, V)
    exact = ts.hopf_criticality(dataclasses.replace(m, exact_d3=True), P, V)
    assert approx.l1 == pytest.approx(exact.l1, rel=1e-7)
    assert approx.dl1_dk_nl == pytest.approx(exact.dl1_dk_nl, rel=1e-7)


def test_optimiser_finds_the_tuning_chapter_optimum_on_the_paper_model():
    """v_max optimum 5.4835 (tuning.optimise_absorber, jump-aware) within 1 %; the paper's tuning is it."""
    best = ts.optimise_tuning(wheels.paper_model(), P, "v_max", V_GRID, n_grid=8, max_evaluations=80)
    assert best.values["v_max"] == pytest.approx(5.4835, rel=1e-2)
    assert best.gamma == pytest.approx(1.2696, rel=3e-2)
    with pytest.raises(ValueError, match="objective"):
        ts.optimise_tuning(wheels.paper_model(), P, "speed", V_GRID)


def test_conclusion_rules_on_synthetic_results():
    own = {"x": [(0.2, 90.0)]}
    tunes = {"x": {"v_max": np.array([6.0, 5.0]), "v_min": np.array([1.0, 1.0])}}
    cyc = {"x": {"bistable": np.array([[0.0, 5.5, 13.0]]), "stops": np.array([[0.0, 5.0, 1.0]]),
                 "k_nl": np.array([0.0, 0.0, -0.1, -0.1]), "amplitude": np.array([0.1, 0.8, 0.1, 0.3]),
                 "stable": np.array([True, True, True, True]), "ns": np.zeros((0, 2)),
                 "unstable": np.array([[1.0, 5.0]])}}
    lims = {"x": {"k_nl": np.array([0.0, -0.05]), "radius": np.array([[0.1, 0.2], [0.3, 0.4]]),
                  "stable": np.ones((2, 2), bool)}}
    rows = ts.conclusions(own, tunes, cyc, lims, [0.0, -0.1])
    assert [r["verdict"] for r in rows] == [Verdict.HOLDS] * 3 + [Verdict.NOT_APPLICABLE, Verdict.HOLDS]
    assert rows[4]["numbers"].startswith("raises: yes")  # no NS point: nothing to test
    # the static equilibria inside the box bound the LIM: an estimate above their distance is estimator error
    far = {"x": {"k_nl": lims["x"]["k_nl"], "distance": np.array([np.inf, 0.5]), "box": np.array(0.46)}}
    near = {"x": far["x"] | {"distance": np.array([np.inf, 0.35])}}
    r = ts.conclusions(own, tunes, cyc, lims, [0.0, -0.1], far)[4]
    assert r["numbers"].endswith("within the grid")
    # nothing inside the box to cap the LIM: that half passes vacuously, so it is not applicable
    assert r["halves"][ts.LIM_HALVES[1]][0] is Verdict.NOT_APPLICABLE
    assert r["halves"][ts.LIM_HALVES[1]][1].startswith("not applicable (no static equilibrium inside the box")
    r = ts.conclusions(own, tunes, cyc, lims, [0.0, -0.1], near)[4]
    assert r["verdict"] is Verdict.UNDECIDED and "LIM / distance there 0.86-1.14" in r["numbers"] and "estimator error" in r["numbers"]
    # D2's quasiperiodicity verdict replaces rule (4) where given
    r = ts.conclusions(own, tunes, cyc, lims, [0.0, -0.1], quasi={"x": (Verdict.FAILS, "a torus over 3 < V < 5")})[3]
    assert r["verdict"] is Verdict.FAILS and r["cell"] == "does not hold" and r["numbers"] == "a torus over 3 < V < 5"
    cyc["x"]["bistable"] = np.array([[0.0, 5.5, 13.0], [-0.1, 6.0, 7.0]])
    cyc["x"]["ns"] = np.array([[0.0, 8.0]])
    v = {r["conclusion"]: r["verdict"] for r in ts.conclusions(own, tunes, cyc, lims, [0.0, -0.1])}
    assert v[ts.CONCLUSIONS[2]] is Verdict.FAILS and v[ts.CONCLUSIONS[3]] is Verdict.UNDECIDED
    # no bistable range at k_nl = 0 on a branch that ended beyond the validity limit: decided
    cyc["x"] |= {"bistable": np.zeros((0, 3)), "stops": np.array([[0.0, 5.0, 1.0]]),
                 "limit": np.array([[0.0, 5.0, 5.2, 0.04]])}
    r = {r["conclusion"]: r for r in ts.conclusions(own, tunes, cyc, lims, [0.0, -0.1])}[ts.CONCLUSIONS[1]]
    assert r["verdict"] is Verdict.FAILS and "limit exceeded from V = 5.2" in r["numbers"]
    # nothing to remove at any softening, every branch complete: not applicable (a decided verdict)
    r = {r["conclusion"]: r for r in ts.conclusions(own, tunes, cyc, lims, [0.0, -0.1])}[ts.CONCLUSIONS[2]]
    assert r["verdict"] is Verdict.NOT_APPLICABLE and r["verdict"].holds is None
    assert r["cell"] == "not applicable (no bistable range)"
    cyc["x"]["stops"] = np.array([[0.0, 5.0, 0.0]])  # a numerical failure leaves it open
    r = {r["conclusion"]: r for r in ts.conclusions(own, tunes, cyc, lims, [0.0, -0.1])}
    assert r[ts.CONCLUSIONS[1]]["verdict"] is r[ts.CONCLUSIONS[2]]["verdict"] is Verdict.UNDECIDED


def test_the_lim_rule_compares_row_by_row_with_margins_and_tests_the_static_cap():
    """Rule (5) on hand-made maps: k_nl = 0, a softening before the box (-0.05) and one past it (-0.1)."""
    own = {"x": [(0.2, 90.0)]}
    tunes = {"x": {"v_max": np.array([6.0, 5.0]), "v_min": np.array([1.0, 1.0])}}
    cyc = {"x": {"bistable": np.array([[0.0, 5.5, 13.0]]), "stops": np.array([[0.0, 5.0, 1.0]]),
                 "k_nl": np.array([0.0, -0.1]), "amplitude": np.array([0.8, 0.3]),
                 "stable": np.array([True, True]), "ns": np.zeros((0, 2)),
                 "unstable": np.array([[1.0, 5.0]])}}
    k = np.array([0.05, 0.0, -0.05, -0.1])
    L = {"k_nl": k, "radius": np.array([[0.1, 0.1], [0.1, 0.2], [0.3, 0.4], [0.05, 0.06]]),
         "stable": np.ones((4, 2), bool), "n_undecided": np.zeros((4, 2)), "runs": np.array(10)}
    st = {"k_nl": k, "distance": np.array([np.inf, np.inf, 0.5, 0.3]), "box": np.array(0.46)}

    def rule(L, st=st):
        r = ts.conclusions(own, tunes, cyc, {"x": L}, [0.0, -0.1], {"x": st})[4]
        return r["verdict"].holds, r["numbers"]

    holds, text = rule(L)  # raised before the box, but far below the equilibria past it: a dynamic fall
    assert holds is False and text.startswith("raises: yes") and "capped by static equilibria: no" in text
    # the table shows the two halves apart, each with its deciding number
    r = ts.conclusions(own, tunes, cyc, {"x": L}, [0.0, -0.1], {"x": st})
    halves = r[4]["halves"]
    assert halves[ts.LIM_HALVES[0]] == (Verdict.HOLDS, "holds (above LIM(0) at 2/2 speeds)")
    assert halves[ts.LIM_HALVES[1]] == (Verdict.FAILS, "does not hold (LIM / distance at least 0.17)")
    table = ts.conclusions_table(r)
    assert list(table) == [*ts.CONCLUSIONS[:4], *ts.LIM_HALVES]
    assert table[ts.LIM_HALVES[1]] == {"x": "does not hold (LIM / distance at least 0.17)"}
    assert table[ts.CONCLUSIONS[0]]["x"] == "holds ($v_\\max$ 90 → 5)"
    assert "LIM / distance there 0.17-0.20" in text
    L["radius"][3] = [0.28, 0.29]  # capped by the equilibria past the box
    assert rule(L)[0] is True
    rows = ts.lim_rows(L, st)
    assert rows["inside_box"].tolist() == [False, False, False, True]
    assert np.allclose(rows["largest_ratio"][3], 0.29 / 0.3) and np.isnan(rows["largest_ratio"][:3]).all()
    assert np.allclose(rows["median"], [0.1, 0.15, 0.35, 0.285]) and np.allclose(rows["undecided"], 0.0)
    L["radius"][2] = [0.104, 0.209]  # within the 5 % margin at both speeds: not raised
    holds, text = rule(L)
    assert holds is False and text.startswith("raises: no") and "at 0/2 speeds" in text
    L["radius"][2] = [0.3, 0.4]
    L["n_undecided"][1] = [3, 0]  # 3 of the 40 runs of the compared rows (0 and -0.05): 7.5 %, decided
    assert rule(L)[0] is True
    L["n_undecided"][2] = [2, 0]  # 5 of 40: 12.5 % > 10 %
    holds, text = rule(L)
    assert holds is None and "12 % of their runs" in text and "too many to decide" in text
    L["n_undecided"][:] = 0
    k_off = np.array([0.05, -0.05, -0.15, -0.2])  # no 0 on the grid: no linear baseline
    assert rule(L | {"k_nl": k_off}, st | {"k_nl": k_off})[0] is None


def test_rule_1_decides_on_the_stable_speed_set_and_an_na_quasi_verdict_is_shown():
    own = {"x": [(0.448, math.inf)]}
    cyc = {"x": {"bistable": np.zeros((0, 3)), "stops": np.array([[0.0, 5.0, 1.0]]), "k_nl": np.zeros(1),
                 "amplitude": np.array([0.1]), "stable": np.array([True]), "ns": np.zeros((0, 2)),
                 "unstable": np.array([[4.75, np.inf]])}}
    lims = {"x": {"k_nl": np.array([0.0, -0.05]), "radius": np.ones((2, 1)), "stable": np.ones((2, 1), bool)}}
    tunes = {"x": {"v_max": np.array([math.inf, math.inf]), "v_min": np.array([0.5, 4.75])}}
    quasi = {"x": (Verdict.NOT_APPLICABLE, "no Neimark-Sacker point on the branches computed at k_nl = 0")}
    rows = ts.conclusions(own, tunes, cyc, lims, [0.0], quasi=quasi)
    assert rows[0]["verdict"] is Verdict.HOLDS and "onset 0.448 -> 4.75, x10.6" in rows[0]["numbers"]
    assert rows[3]["verdict"] is Verdict.NOT_APPLICABLE and rows[3]["cell"] == "not applicable" and rows[3]["numbers"] == \
        "no Neimark-Sacker point on the branches computed at k_nl = 0"
    tunes["x"]["v_min"] = np.array([0.5, 0.8])  # the onset raised by less than a factor 2
    assert ts.conclusions(own, tunes, cyc, lims, [0.0])[0]["verdict"] is Verdict.FAILS
    tunes["x"]["v_max"] = np.array([math.inf, 5.0])  # stabilised for good above 5 m/s
    assert ts.conclusions(own, tunes, cyc, lims, [0.0])[0]["verdict"] is Verdict.HOLDS


def test_bistable_length_sums_the_intervals_of_one_softening_only():
    b = np.array([[0.0, 1.0, 2.0], [-0.1, 1.0, 1.25], [0.0, 3.0, 3.5]])
    assert ts.bistable_length(b, 0.0) == 1.5 and ts.bistable_length(b, -0.1) == 0.25
    assert ts.bistable_length(b, -0.05) == 0.0 and ts.bistable_length(np.zeros((0, 3)), 0.0) == 0.0


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="model name"):
        wheels.model("elastic")
    with pytest.raises(ValueError, match="V_grid"):
        ts.unstable_ranges(wheels.paper_model(), P, [1.0, 0.5])
    from shimmylib.engines.basins.lim import DynIn
    for bad, error in (({"workers": 0}, ValueError), ({"chunk": 1.5}, TypeError), ({"workers": 10**6}, ValueError)):
        with pytest.raises(error, match=next(iter(bad))):
            ts.lim_map("rigid", P, [0.0], [2.0], DynIn(n_runs=1), **bad)


def test_a_thin_interval_between_two_grid_speeds_is_found_at_its_abscissa_peak():
    """The paper's tuning leaves a thin unstable interval [8.883, 9.015]; on a grid 20 times coarser
    than its width only the located abscissa maximum shows it. Reference: the Hurwitz intervals."""
    coarse = np.concatenate([np.geomspace(0.3, 8.0, 15), np.geomspace(10.0, 100.0, 10)])
    ours = ts.unstable_ranges(wheels.paper_model(), P, coarse)
    ref = [tuple(iv) for iv in stability.unstable_intervals(P)]
    assert len(ours) == len(ref) == 2
    assert np.allclose(ours, ref, rtol=1e-8)


def test_track_modes_follows_crossing_real_parts():
    """Two real modes V and 2 - V cross at V = 1; per speed the eigenvalues come in either order."""
    V = np.linspace(0.5, 1.5, 11)
    lam = np.column_stack([V, 2 - V]).astype(complex)
    lam[::2] = lam[::2, ::-1]
    out = ts.track_modes(V, lam)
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
    g = ts.abscissa(m, q, coarse[18:22])
    assert np.all(np.diff(g) > 0) and g[2] < 0  # a rising flank: the abscissa-peak rule cannot see it
    ours = ts.unstable_ranges(m, q, coarse)
    fine = ts.abscissa(m, q, np.linspace(4.0, 5.0, 100001))
    crossings = np.linspace(4.0, 5.0, 100001)[np.flatnonzero(np.diff(np.sign(fine)))]
    assert len(ours) == 2 and ours[1][1] == math.inf
    assert np.allclose([ours[0][0], ours[0][1], ours[1][0]], crossings, atol=2e-5)


def test_static_equilibria_match_the_towed_wheel_analysis_and_are_the_absorber_zeros():
    """Engine Newton on the System against integrity.static_equilibria (SciPy's hybr on the wheel
    code); for every model the absorber torque vanishes there with the wheel at rest."""
    from shimmylib.analyses import integrity
    q = P.replace(k_nl=-0.1)
    x, d = ts.static_equilibria(wheels.paper_model(), q, 8.0)
    x_ref, d_ref = integrity.static_equilibria(q, 8.0)
    assert np.allclose(x, x_ref, atol=1e-10) and np.allclose(d, d_ref, rtol=1e-10)
    for m in (wheels.rigid_model(), wheels.string_model(4)):
        x, d = ts.static_equilibria(m, q, 3.0)
        phi = x[:, m.system.states.index("phi")]
        assert np.allclose(np.abs(phi), math.sqrt(-q.absorber.k_a / q.absorber.k_nl), rtol=1e-10)
        assert np.allclose(m.system.f(x.T, m.par(q, 3.0)), 0.0, atol=1e-10)
    assert ts.static_equilibria(wheels.rigid_model(), P, 3.0)[1].size == 0


def test_lim_map_cells_agree_with_single_estimates_and_skip_unstable_speeds():
    """The map's cells are the estimator's on the cell's problem with the grid seed; an unstable
    speed (the rigid wheel above its onset) is NaN."""
    from shimmylib.analyses import integrity
    from shimmylib.engines.basins.lim import DynIn
    q = P.replace(k_a=1.1109118836887812, c_a=0.03582273461382491)
    est = DynIn(n_runs=3, t_final=50.0)
    g = ts.lim_map("rigid", q, [-0.1, 0.0], [2.0, 6.0], est, workers=1)
    assert np.isnan(g["radius"][:, 1]).all() and not g["stable"][:, 1].any()
    one = ts.lim(wheels.rigid_model(), q.replace(k_nl=0.0), 2.0, est, seed=integrity.grid_seed(0, 1, 0, 2))
    assert g["radius"][1, 0] == one.radius


def test_the_paper_models_lim_problem_is_chapter_6s():
    """One problem for the paper's wheel: the study's model poses chapter 6's (same system, parameter
    vector and phase space, escape limits included), so one estimate with one seed is one number."""
    from shimmylib.analyses import integrity
    from shimmylib.engines.basins.lim import DynIn
    q = P.replace(k_nl=-0.1)
    ours, ref = ts._problem(wheels.paper_model(), q, 6.0), integrity.shimmy_problem(q, 6.0)
    assert ours.space == ref.space == wheels.SHIMMY_SPACE and ours.system is ref.system
    np.testing.assert_array_equal(ours.par, ref.par)
    est = DynIn(n_runs=4, t_final=50.0, slow_as_converging=True)
    assert ts.lim(wheels.paper_model(), q, 6.0, est, seed=3).radius == \
        integrity.local_integrity_measure(q, 6.0, est, seed=3).radius
    assert ts.box_radius(wheels.paper_model()) == pytest.approx(10 / math.sqrt(466), rel=1e-12)  # the phi_dot face


def test_lim_map_of_the_paper_model_is_chapter_6s_grid(tmp_path, monkeypatch):
    """lim_map (any model) and integrity.lim_grid (chapter 6) give the paper's wheel the same map cell
    by cell, at the same settings and seeds, with chapter 6's rule for slow transients (the study's
    estimator); an unstable speed (3.0) and a second seed included."""
    from shimmylib.analyses import integrity
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path))
    est = ts.lim_estimator("test").replace(n_runs=4, t_final=50.0)
    assert est.slow_as_converging
    args = ([-0.05, 0.0], [6.0, 3.0], est)
    ours = ts.lim_map("paper", P, *args, seeds=(0, 1), workers=1, chunk=3)
    ref = integrity.lim_grid(P, *args, seeds=(0, 1), workers=1, chunk=3, progress=False)
    assert ours["stable"][:, 0].all() and not ours["stable"][:, 1].any()
    for key in ("radius", "lower_bound", "limited_by_box", "n_undecided", "stable"):
        np.testing.assert_array_equal(ours[key], ref[key], err_msg=key)
    assert not np.array_equal(ref["radius_seeds"][..., 0], ref["radius_seeds"][..., 1], equal_nan=True)


def test_the_study_estimator_is_chapter_6s_for_its_lim_statements():
    """Chapter 6 decides its LIM statements on the DynIn estimator with slow transients returning."""
    from shimmylib.analyses import integrity
    for q in integrity.QUALITY:
        assert ts.lim_estimator(q) == integrity.QUALITY[q].dynin().replace(slow_as_converging=True)
    with pytest.raises(ValueError, match="quality"):
        ts.lim_estimator("fast")


def test_the_paper_wheel_lim_map_is_read_from_chapter_6s_grid(tmp_path, monkeypatch):
    """Chapter 6's call (its notebook's grid with slow transients returning, at quality test) fills the
    cache; the study's map of the paper's wheel at the paper's tuning then reads that entry
    (computing is made to fail) and is its right panel."""
    from shimmylib.analyses import integrity
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path))
    Q = integrity.QUALITY["test"]
    k_nl = np.linspace(*FIG10_K_NL, Q.n_k_nl)
    V_all = np.concatenate([np.linspace(*FIG10_V[0], Q.n_V), np.linspace(*FIG10_V[1], Q.n_V)])
    ch6 = integrity.lim_grid(P, k_nl, V_all, Q.dynin().replace(slow_as_converging=True),
                             seeds=list(range(Q.n_seeds)), workers=1, progress=False)

    def no_compute(*args, **kwargs):
        raise AssertionError("the grid was computed again")

    monkeypatch.setattr(integrity, "fan_out", no_compute)
    ours = ts.lim_study("paper", P, "test", workers=1)
    assert np.array_equal(ours["V"], V_all[Q.n_V:])
    assert np.array_equal(ours["radius"], ch6["radius"][:, Q.n_V:], equal_nan=True)


def test_answer_lines_count_each_models_verdicts_with_the_lim_halves():
    # the counts come from the verdicts, not from the cells' words (which here say otherwise)
    verdicts = [{"model": "a", "conclusion": ts.CONCLUSIONS[0], "verdict": Verdict.HOLDS, "cell": "x"},
                {"model": "a", "conclusion": ts.CONCLUSIONS[3], "verdict": Verdict.NOT_APPLICABLE, "cell": "holds"},
                {"model": "a", "conclusion": ts.CONCLUSIONS[4], "verdict": Verdict.FAILS, "cell": "does not hold",
                 "halves": {ts.LIM_HALVES[0]: (Verdict.HOLDS, "holds (above LIM(0) at 9/9 speeds)"),
                            ts.LIM_HALVES[1]: (Verdict.FAILS, "holds (LIM / distance at least 0.6)")}},
                {"model": "b", "conclusion": ts.CONCLUSIONS[0], "verdict": Verdict.UNDECIDED, "cell": "undecided"}]
    assert ts.answer_lines(verdicts, {"a": "A wheel"}) == [
        f"**A wheel**: 2 of 4 conclusions hold; does not hold: *{ts.LIM_HALVES[1]}*; "
        f"not applicable: *{ts.CONCLUSIONS[3]}*.",
        f"**b**: 0 of 1 conclusions hold; undecided: *{ts.CONCLUSIONS[0]}*."]


def test_undecided_runs_still_decaying_are_not_escapes_under_chapter_6s_rule():
    """With slow transients returning, the LIM rule's undecided share counts only the undecided runs
    the estimator took as escapes (n_undecided - n_slow); without it, every undecided run."""
    L = {"k_nl": np.array([0.0, -0.05]), "radius": np.array([[0.1, 0.2], [0.3, 0.4]]),
         "stable": np.ones((2, 2), bool), "runs": np.array(10), "n_undecided": np.array([[4, 2], [6, 0]]),
         "n_slow": np.array([[4, 1], [2, 0]])}
    np.testing.assert_array_equal(ts.escaping_undecided(L), L["n_undecided"])
    np.testing.assert_allclose(ts.lim_rows(L)["undecided"], [6 / 20, 6 / 20])
    slow = L | {"slow_returning": np.array(True)}
    np.testing.assert_array_equal(ts.escaping_undecided(slow), [[0, 1], [4, 0]])
    np.testing.assert_allclose(ts.lim_rows(slow)["undecided"], [1 / 20, 4 / 20])
    assert ts.escaping_undecided({"k_nl": L["k_nl"]}) is None
