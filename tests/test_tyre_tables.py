"""Chapter 8's table builders and claim rows against hand-computed results on synthetic inputs."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from made_results import QUASI_PER_SOFTENING, cycle_rows, one_series, quasi_rows, tuning_rows
from shimmylib.analyses import tyre_study as ts
from shimmylib.analyses.verdict import Verdict
from shimmylib.engines.continuation import StopReason
from shimmylib.compendium import tyre_tables as tt
from shimmylib.models.paper import paper_params


def _tunes(objectives=("given", "v_max"), **changed):
    rows = dict(k_a=[0.4, 0.5], c_a=[0.01, 0.02], gamma=[1.2, 1.5], zeta_a=[0.1, 0.2], v_min=[0.6, 0.7],
                v_max=[6.0, 5.0], width=[5.4, 4.3], ranges=[[[0.6, 6.0], [np.nan, np.nan]], [[0.7, 5.0], [np.nan, np.nan]]])
    return tuning_rows(objectives, **rows | changed)


def test_tuning_distance_and_the_loss_table():
    t = _tunes()
    assert t.tuning_distance == pytest.approx(math.hypot(1.2 / 1.5 - 1, math.log(0.5)), rel=1e-14)
    assert _tunes(gamma=[1.3, 1.3], zeta_a=[0.2, 0.2]).tuning_distance == 0.0
    tunes = {"paper": t, "string": t, "rigid": _tunes(("given", "v_min"))}
    table = tt.loss_table(tunes)
    assert list(table["criterion"]) == ["v_max", "v_max", "v_min"]
    assert table.loc["rigid", "paper's tuning"] == 0.6 and table.loc["rigid", "model's optimum"] == 0.7
    assert table.loc["paper", "model's optimum"] == 5.0


def test_design_tunings_take_each_models_criterion_row():
    p = paper_params()
    tunes = {"paper": _tunes(), "string": _tunes(), "rigid": _tunes(("given", "v_min"))}
    design = ts.design_tunings(p, tunes)
    assert design["rigid"].absorber.k_a == 0.5 and design["rigid"].absorber.c_a == 0.02
    assert design["paper"].absorber.k_nl == p.absorber.k_nl and design["paper"].I_z == p.I_z


def test_bistable_table_reads_each_softening():
    c = cycle_rows(k_nl=[0.0, 0.0, -0.1], amplitude=[0.2, 0.9, 0.1], valid=[True, False, True],
                   bistable=[[0.0, 1.0, 2.0], [0.0, 3.0, 3.5]], stops=[[0.0, 1.0, 1.0], [-0.1, 1.0, 0.0]])
    table = tt.bistable_table({"x": c}, [0.0, -0.1])
    row = table.loc[("x", 0.0)]
    assert row["bistable ranges"] == "1-2, 3-3.5" and row["length"] == pytest.approx(1.5)
    assert row["largest stable amplitude"] == 0.2  # the invalid orbit's 0.9 does not count
    assert row["branches complete"] == "1/1" and row["friction limit"] == "-"
    assert table.loc[("x", -0.1), "bistable ranges"] == "none"
    assert table.loc[("x", -0.1), "branches complete"] == "0/1"


def test_rigid_ends_table_pairs_each_branch_with_its_first_orbit_beyond_the_limit_and_its_stop():
    c = cycle_rows(ends=[[0.0, 4.75, 0.13, 1.57, 14000.0], [-0.1, 4.75, 0.25, 1.5, 185.0]],
                   stop_reasons=[StopReason.MAX_STEPS, StopReason.MESH_FAILURE],
                   limit=[[-0.1, 4.75, 4.72, 0.047], [0.0, 4.75, 4.78, 0.036]])
    table = tt.rigid_ends_table(c)
    assert table.loc[0.0, "friction limit at V"] == 4.78 and table.loc[-0.1, "max |psi| there"] == 0.047
    assert table["stopped by"].tolist() == ["max steps", "mesh failure"]
    assert table.loc[-0.1, "force / limit at end"] == 185.0


def test_convergence_table_and_study_error():
    conv = {s: ts.ConvergenceStudy(exact=np.array([2.0, 10.0]), N=np.array([5, 10]),
                                   error=np.array([[0.2, 0.5], [0.02, 0.3]]) * (1 if s == "upwind2" else 2),
                                   order=np.array([2.0, 1.9])) for s in ("upwind1", "upwind2")}
    table = tt.convergence_table(conv, 10)
    np.testing.assert_allclose(table["rel. error N=10, upwind2"], [0.01, 0.03])
    np.testing.assert_allclose(table["rel. error N=10, upwind1"], [0.02, 0.06])
    assert ts.study_error(conv, 10) == pytest.approx(0.03)
    assert ts.convergence_order(conv) == 1.95
    assert ts.orders_hold(conv) is False  # upwind1's orders are not near 1


def test_cost_table_compares_per_state_and_per_cell():
    sec = lambda **v: {m: SimpleNamespace(seconds=s) for m, s in v.items()}
    lims = {m: one_series([0.0, -0.1], np.ones((2, n))) for m, n in (("paper", 2), ("string", 3), ("rigid", 1))}
    table = tt.cost_table({"cycles": sec(paper=2.0, string=30.0, rigid=4.0),
                           "lim": sec(paper=0.1, string=60.0, rigid=5.0)}, lims, 10)
    assert table.loc["cycles", "string / 5-state per state"] == pytest.approx(30 / 2 * 5 / 15)
    # per computed cell, against the rigid wheel (the paper's map is chapter 6's)
    assert table.loc["lim", "string / 5-state per state"] == pytest.approx((60 / 6) / (5 / 2) * 5 / 15)
    assert tt.cost_ratio_text(table) == "cycles 5, lim 1.3"


def test_claim_rows_record_the_lim_conclusion_as_its_two_halves():
    verdicts = [{"model": "paper", "conclusion": ts.CONCLUSIONS[0], "verdict": Verdict.HOLDS, "numbers": "v 9 -> 5"},
                {"model": "paper", "conclusion": ts.CONCLUSIONS[3], "verdict": Verdict.NOT_APPLICABLE,
                 "numbers": "no NS"},
                {"model": "paper", "conclusion": ts.CONCLUSIONS[4], "verdict": Verdict.FAILS, "numbers": "all numbers",
                 "halves": {ts.LIM_HALVES[0]: (Verdict.HOLDS, "holds (above LIM(0) at 9/9 speeds)"),
                            ts.LIM_HALVES[1]: (Verdict.FAILS, "does not hold (LIM / distance at least 0.6)")}}]
    rows = tt.claim_rows(verdicts)
    assert [r["quantity"] for r in rows] == [f"paper: {c}" for c in (*ts.CONCLUSIONS[:1], ts.CONCLUSIONS[3],
                                                                        *ts.LIM_HALVES)]
    assert [r["agrees"] for r in rows] == [True, None, True, False]
    assert rows[1]["note"].endswith("; not applicable")
    assert [r["cause"] for r in rows] == ["", "", "", "global-stability"]
    assert rows[3]["ours"].startswith("does not hold (LIM / distance at least 0.6); all numbers")
    assert all(r["beyond_paper"] and r["paper"] is None for r in rows)


def test_hopf_speeds_use_each_lim_maps_tuning():
    tunes = {"paper": _tunes(), "rigid": _tunes(ranges=[[[0.5, np.inf]], [[4.0, np.inf]]])}
    assert tt.hopf_speeds(tunes) == {"paper": [0.6, 6.0], "rigid": [4.0]}


def test_quasi_table_gives_the_widths_as_fractions_of_the_unstable_width():
    two = {k: v * 2 for k, v in QUASI_PER_SOFTENING.items()}  # two softenings, each with the defaults
    runs = {"paper": quasi_rows(unstable_width=2.0, **two | dict(
        softenings=[0.0, -0.1], torus_width=[1.0, 0.5], stable_width=[0.2, 0.0], resolution=[0.05, 0.1],
        refined=[3, 0], retried=[1, 0], is_open=[False, True]))}
    table = tt.quasi_table(runs)
    assert table.loc[("paper", 0.0), "torus width / unstable"] == 0.5
    assert table.loc[("paper", 0.0), "beside stable run / unstable"] == 0.1
    assert table.loc[("paper", -0.1), "resolution / unstable"] == 0.05
    assert table.loc[("paper", 0.0), "runs added"] == 3 and table.loc[("paper", 0.0), "runs retried"] == 1
    assert list(table["open at the sweep's edge"]) == [False, True]
