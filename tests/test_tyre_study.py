"""Chapter 8's cycles, LIM, static equilibria and verdict rules on every model, against independent
implementations and formulations (its linear questions: tests/test_stability_models.py,
tests/test_hopf_point.py and tests/test_tuning.py)."""

import dataclasses
import math

import numpy as np
import pytest

from made_results import cycle_rows, one_series, tuning_rows
from shimmylib.analyses import tyre_study as ts
from shimmylib.analyses.verdict import Verdict
from shimmylib.models import wheels
from shimmylib.models.paper import paper_params

P = paper_params()


def test_conclusion_rules_on_synthetic_results():
    own = {"x": [(0.2, 90.0)]}
    tunes = {"x": tuning_rows(v_max=[6.0, 5.0], v_min=[1.0, 1.0])}
    cyc = {"x": cycle_rows(k_nl=[0.0, 0.0, -0.1, -0.1], amplitude=[0.1, 0.8, 0.1, 0.3],
                           bistable=[[0.0, 5.5, 13.0]], stops=[[0.0, 5.0, 1.0]], unstable=[[1.0, 5.0]])}
    lims = {"x": one_series([0.0, -0.05], [[0.1, 0.2], [0.3, 0.4]])}
    rows = ts.conclusions(own, tunes, cyc, lims, [0.0, -0.1])
    assert [r["verdict"] for r in rows] == [Verdict.HOLDS] * 3 + [Verdict.NOT_APPLICABLE, Verdict.HOLDS]
    assert rows[4]["numbers"].startswith("raises: yes")  # no NS point: nothing to test
    # the static equilibria inside the box bound the LIM: an estimate above their distance is estimator error
    far = {"x": ts.StaticStudy(k_nl=lims["x"].k_nl, distance=np.array([np.inf, 0.5]), box=0.46, k_box=math.nan)}
    near = {"x": dataclasses.replace(far["x"], distance=np.array([np.inf, 0.35]))}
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
    cyc["x"] = dataclasses.replace(cyc["x"], bistable=np.array([[0.0, 5.5, 13.0], [-0.1, 6.0, 7.0]]),
                                   ns=np.array([[0.0, 8.0]]))
    v = {r["conclusion"]: r["verdict"] for r in ts.conclusions(own, tunes, cyc, lims, [0.0, -0.1])}
    assert v[ts.CONCLUSIONS[2]] is Verdict.FAILS and v[ts.CONCLUSIONS[3]] is Verdict.UNDECIDED
    # no bistable range at k_nl = 0 on a branch that ended beyond the validity limit: decided
    cyc["x"] = dataclasses.replace(cyc["x"], bistable=np.zeros((0, 3)), stops=np.array([[0.0, 5.0, 1.0]]),
                                   limit=np.array([[0.0, 5.0, 5.2, 0.04]]))
    r = {r["conclusion"]: r for r in ts.conclusions(own, tunes, cyc, lims, [0.0, -0.1])}[ts.CONCLUSIONS[1]]
    assert r["verdict"] is Verdict.FAILS and "limit exceeded from V = 5.2" in r["numbers"]
    # nothing to remove at any softening, every branch complete: not applicable (a decided verdict)
    r = {r["conclusion"]: r for r in ts.conclusions(own, tunes, cyc, lims, [0.0, -0.1])}[ts.CONCLUSIONS[2]]
    assert r["verdict"] is Verdict.NOT_APPLICABLE and r["verdict"].holds is None
    assert r["cell"] == "not applicable (no bistable range)"
    cyc["x"] = dataclasses.replace(cyc["x"], stops=np.array([[0.0, 5.0, 0.0]]))  # a numerical failure leaves it open
    r = {r["conclusion"]: r for r in ts.conclusions(own, tunes, cyc, lims, [0.0, -0.1])}
    assert r[ts.CONCLUSIONS[1]]["verdict"] is r[ts.CONCLUSIONS[2]]["verdict"] is Verdict.UNDECIDED


def test_the_lim_rule_compares_row_by_row_with_margins_and_tests_the_static_cap():
    """Rule (5) on hand-made maps: k_nl = 0, a softening before the box (-0.05) and one past it (-0.1)."""
    own = {"x": [(0.2, 90.0)]}
    tunes = {"x": tuning_rows(v_max=[6.0, 5.0], v_min=[1.0, 1.0])}
    cyc = {"x": cycle_rows(k_nl=[0.0, -0.1], amplitude=[0.8, 0.3], bistable=[[0.0, 5.5, 13.0]],
                           stops=[[0.0, 5.0, 1.0]], unstable=[[1.0, 5.0]])}
    k = np.array([0.05, 0.0, -0.05, -0.1])
    radius, n_undecided = np.array([[0.1, 0.1], [0.1, 0.2], [0.3, 0.4], [0.05, 0.06]]), np.zeros((4, 2))
    lim = lambda ks=k: one_series(ks, radius, n_undecided=n_undecided, runs=10)  # the map as changed below
    L = lim()
    st = ts.StaticStudy(k_nl=k, distance=np.array([np.inf, np.inf, 0.5, 0.3]), box=0.46, k_box=math.nan)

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
    radius[3] = [0.28, 0.29]  # capped by the equilibria past the box
    assert rule(lim())[0] is True
    rows = ts.lim_rows(lim(), st)
    assert rows["inside_box"].tolist() == [False, False, False, True]
    assert np.allclose(rows["largest_ratio"][3], 0.29 / 0.3) and np.isnan(rows["largest_ratio"][:3]).all()
    assert np.allclose(rows["median"], [0.1, 0.15, 0.35, 0.285]) and np.allclose(rows["undecided"], 0.0)
    radius[2] = [0.104, 0.209]  # within the 5 % margin at both speeds: not raised
    holds, text = rule(lim())
    assert holds is False and text.startswith("raises: no") and "at 0/2 speeds" in text
    radius[2] = [0.3, 0.4]
    n_undecided[1] = [3, 0]  # 3 of the 40 runs of the compared rows (0 and -0.05): 7.5 %, decided
    assert rule(lim())[0] is True
    n_undecided[2] = [2, 0]  # 5 of 40: 12.5 % > 10 %
    holds, text = rule(lim())
    assert holds is None and "12 % of their runs" in text and "too many to decide" in text
    n_undecided[:] = 0
    k_off = np.array([0.05, -0.05, -0.15, -0.2])  # no 0 on the grid: no linear baseline
    assert rule(lim(k_off), dataclasses.replace(st, k_nl=k_off))[0] is None


def test_rule_1_decides_on_the_stable_speed_set_and_an_na_quasi_verdict_is_shown():
    own = {"x": [(0.448, math.inf)]}
    cyc = {"x": cycle_rows(k_nl=[0.0], amplitude=[0.1], stops=[[0.0, 5.0, 1.0]], unstable=[[4.75, np.inf]])}
    lims = {"x": one_series([0.0, -0.05], np.ones((2, 1)))}
    tunes = {"x": tuning_rows(v_max=[math.inf, math.inf], v_min=[0.5, 4.75])}
    quasi = {"x": (Verdict.NOT_APPLICABLE, "no Neimark-Sacker point on the branches computed at k_nl = 0")}
    rows = ts.conclusions(own, tunes, cyc, lims, [0.0], quasi=quasi)
    assert rows[0]["verdict"] is Verdict.HOLDS and "onset 0.448 -> 4.75, x10.6" in rows[0]["numbers"]
    assert rows[3]["verdict"] is Verdict.NOT_APPLICABLE and rows[3]["cell"] == "not applicable" and rows[3]["numbers"] == \
        "no Neimark-Sacker point on the branches computed at k_nl = 0"
    tunes["x"] = dataclasses.replace(tunes["x"], v_min=np.array([0.5, 0.8]))  # the onset raised by less than 2 times
    assert ts.conclusions(own, tunes, cyc, lims, [0.0])[0]["verdict"] is Verdict.FAILS
    tunes["x"] = dataclasses.replace(tunes["x"], v_max=np.array([math.inf, 5.0]))  # stabilised for good above 5 m/s
    assert ts.conclusions(own, tunes, cyc, lims, [0.0])[0]["verdict"] is Verdict.HOLDS


def test_bistable_length_sums_the_intervals_of_one_softening_only():
    b = np.array([[0.0, 1.0, 2.0], [-0.1, 1.0, 1.25], [0.0, 3.0, 3.5]])
    assert ts.bistable_length(b, 0.0) == 1.5 and ts.bistable_length(b, -0.1) == 0.25
    assert ts.bistable_length(b, -0.05) == 0.0 and ts.bistable_length(np.zeros((0, 3)), 0.0) == 0.0


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="model name"):
        wheels.model("elastic")


def test_the_paper_wheels_lim_is_one_number_through_chapter_6s_call_and_chapter_8s(tmp_path, monkeypatch):
    """Chapter 6's maps (integrity_study.fig10_maps; its statements use the one with slow transients
    returning) and chapter 8's (tyre_study.lim_study) of the paper's wheel, each computed in its own
    empty cache at equal settings (a tiny quality "test": 2 x 2 cells per panel, 8 runs of at most
    t = 100), give every cell of the right panel the same LIM, (k_nl, V) = (-0.15, 14) among them.
    DynIn's own rule gives another number there, so the test sees which rule chapter 8 uses. In
    chapter 6's cache, chapter 8 then reads chapter 6's grid without computing it."""
    from shimmylib.analyses import integrity, integrity_study
    tiny = integrity.Quality(n_k_nl=2, n_V=2, n_runs=8, t_final=100.0, n_seeds=1, n_directions=8, n_bisect=2)
    monkeypatch.setitem(integrity.QUALITY, "test", tiny)
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path / "ch6"))
    maps = integrity_study.fig10_maps(P, tiny.n_k_nl, tiny.n_V, tiny.dynin(), list(range(tiny.n_seeds)), workers=1)
    right = maps.sides["(b) above"]
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path / "ch8"))
    ours = ts.lim_study("paper", P, "test", workers=1)
    np.testing.assert_array_equal(ours.k_nl, maps.k_nl)
    np.testing.assert_array_equal(ours.V, maps.V[right])
    assert (ours.k_nl[0], ours.V[-1]) == (-0.15, 14.0)
    chapter_6 = maps.grid_slow.radius[:, right]
    np.testing.assert_array_equal(ours.radius, chapter_6)
    assert maps.grid.radius[:, right][0, -1] < 0.5 * chapter_6[0, -1]  # DynIn's rule: another number
    for key in ("lower_bound", "limited_by_box", "n_undecided", "n_slow", "stable"):
        np.testing.assert_array_equal(getattr(ours, key), getattr(maps.grid_slow, key)[:, right], err_msg=key)

    def no_compute(*args, **kwargs):
        raise AssertionError("the grid was computed again")

    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path / "ch6"))
    monkeypatch.setattr(integrity, "fan_out", no_compute)
    np.testing.assert_array_equal(ts.lim_study("paper", P, "test", workers=1).radius, chapter_6)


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
    cells = dict(k_nl=[0.0, -0.05], radius=[[0.1, 0.2], [0.3, 0.4]], runs=10, n_undecided=[[4, 2], [6, 0]],
                 n_slow=[[4, 1], [2, 0]])
    L = one_series(**cells)
    np.testing.assert_array_equal(L.escaping_undecided, L.n_undecided)
    np.testing.assert_allclose(ts.lim_rows(L)["undecided"], [6 / 20, 6 / 20])
    slow = one_series(**cells, slow_returning=True)
    np.testing.assert_array_equal(slow.escaping_undecided, [[0, 1], [4, 0]])
    np.testing.assert_allclose(ts.lim_rows(slow)["undecided"], [1 / 20, 4 / 20])
    # without a count of runs (the ray estimator) the share is unknown
    assert np.isnan(ts.lim_rows(one_series(**cells | {"runs": math.nan}))["undecided"]).all()


def test_criterion_values_read_each_models_criterion_by_the_objective_rows():
    """The optimum is the row of the model's criterion, whatever the order of its objectives."""
    rows = ("given", "v_min", "v_max", "width")
    tunes = {m: tuning_rows(rows, v_max=[9.0, 7.0, 5.0, 6.0], v_min=[1.0, 3.0, 2.0, 2.5]) for m in ts.SETUPS}
    values = ts.criterion_values(tunes)
    assert set(values) == set(ts.SETUPS)
    for m, v in values.items():
        assert v.criterion == ts.SETUPS[m].criterion
        expected = {"v_max": (9.0, 5.0), "v_min": (1.0, 3.0)}[v.criterion]
        assert (v.paper_tuning, v.optimum) == expected
    with pytest.raises(ValueError, match="objective"):
        tunes["paper"].row("gamma")
