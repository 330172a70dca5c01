"""Chapter 4's experiment (analyses.continuation_study) and texts (compendium.continuation_report), on
constructed branches and loci and on the wheel without absorber."""

import dataclasses
from types import SimpleNamespace

import numpy as np
import pytest

from shimmylib import Params
from shimmylib.analyses import continuation_study as study
from shimmylib.analyses import hopf
from shimmylib.analyses import limit_cycles as lc
from shimmylib.compendium import continuation_report as report
from shimmylib.compendium.results import Recorder
from shimmylib.models import paper


def branch(lpc=(), end=None):
    """A stand-in for a CycleBranch: its LPC points at the velocities ``lpc`` and its arrival."""
    points = [SimpleNamespace(V=v) for v in lpc]
    return SimpleNamespace(points=lambda kind: points if kind == "LPC" else [],
                           arrival=lambda: None if end is None else SimpleNamespace(V=end))


def test_printed_unit_is_one_unit_of_the_last_printed_digit():
    assert [paper.printed_unit(v) for v in (0.68, 13.3, 8.81, -0.0574, -0.05926)] == [0.01, 0.1, 0.01, 1e-4, 1e-5]
    assert paper.printed_unit(13.0) == 1.0
    assert paper.printed_unit(1e-7) == 1e-7 and paper.printed_unit(130.0) == 1.0


def test_arrival_errors_measure_each_end_from_the_hopf_point():
    error, worst = study.arrival_errors({0.0: branch(end=5.4830), -0.1: branch(end=5.4837),
                                         0.025: branch()}, 5.4833)
    assert error[0.0] == pytest.approx(-3e-4) and error[-0.1] == pytest.approx(4e-4)
    assert np.isnan(error[0.025]) and worst == pytest.approx(4e-4)


def test_paper_numbers_from_constructed_branches_and_loci(monkeypatch, tmp_path):
    branches = {0.0: branch(lpc=(0.679, 13.31)), paper.BAUTIN_K_NL: branch(lpc=(0.9, 8.805))}
    fold = SimpleNamespace(V=np.array([5.0, 5.4, 5.6]), k_nl=np.array([-0.05, -0.056, -0.06]),
                           k_nl_extreme=lambda: -0.0593)
    ns = SimpleNamespace(k_nl_extreme=lambda: -0.03065)
    crossing = SimpleNamespace(located=True, k_nl=-0.05744, bracket=(1, 2))
    monkeypatch.setattr(study.lc, "crossing", lambda curve, V: crossing if curve is fold else None)
    n = study.paper_numbers(branches, fold, ns, 5.5, paper.BAUTIN_K_NL)
    assert (n.f_left, n.f_right, n.f_bautin) == (0.679, 13.31, 8.805)
    assert n.k_close == -0.05744 and n.k_interpolated == pytest.approx(-0.058)  # 0.1 of 0.2 from -0.056 to -0.06
    assert (n.k_cusp, n.k_ns) == (-0.0593, -0.03065)
    monkeypatch.setattr(study.lc, "crossing", lambda curve, V: SimpleNamespace(located=False))
    with pytest.raises(ValueError, match="right_fold_locus"):
        study.paper_numbers(branches, fold, ns, 5.5, paper.BAUTIN_K_NL)

    rec = Recorder("t", tmp_path)
    report.record_paper_claims(rec, n, 0.7467, 5.5, 3e-4, True)
    verdicts = {c.quantity: c.verdict() for c in rec.claims}
    assert verdicts["k_nl = 0: left fold of cycles V"]  # |0.679 - 0.68| <= 0.01
    assert verdicts["k_nl = 0: right fold of cycles V"]  # |13.31 - 13.3| <= 0.1
    assert verdicts[f"k_nl = {paper.BAUTIN_K_NL:g}: right fold of cycles V"]
    assert verdicts["k_nl below which the right fold disappears (cusp of the fold locus)"] is False  # 4e-5 > 1e-5
    assert verdicts["NS bifurcations exist for k_nl <= (top of the NS locus)"]  # 5e-5 within 1e-4
    assert report.numbers_text(n, paper.BAUTIN_K_NL).splitlines() == [
        "folds at k_nl = 0: V = 0.679, 13.31; at k_nl = -0.04421: V = 8.80",
        "right unsafe region closes at k_nl = -0.057;", "cusp at k_nl = -0.0593; NS for k_nl <= -0.0307"]


def test_hopf_curves_vanish_at_the_hopf_point_and_follow_the_normal_form():
    p = Params()
    points = hopf.hopf_points(p)
    (V, a, stable), = study.hopf_curves(p, points[:1], [(points[0].V, 1.0)], n=5)
    assert V[0] == points[0].V and V[-1] == 1.0 and a[0] == pytest.approx(0.0, abs=1e-12)
    np.testing.assert_allclose(a, hopf.predicted_amplitude(p, points[0], V))
    assert stable and points[0].l1 < 0  # the wheel's Hopf points are supercritical: stable small cycles


def test_the_wheel_alone_has_larger_cycles_at_low_speed(tmp_path):
    wheel = study.wheel_alone(Params(), "test")
    assert wheel.branch.ok and len(wheel.curves) == 2 and wheel.larger_at_low
    assert wheel.low > study.CRITERIA.low_over_high * wheel.high
    assert wheel.low == wheel.branch.amplitude[wheel.branch.V < study.CRITERIA.low_V].max()
    rec = Recorder("t", tmp_path)
    claim = report.record_wheel_claim(rec, wheel)
    assert claim.agrees and claim.quantity.endswith("(max psi, V < 5 vs V > 50)")


def test_report_texts():
    assert report.power(3.2e-5).data == r"$3 \times 10^{-5}$"
    assert report.power(4.56e-3, 1).data == r"$4.6 \times 10^{-3}$"
    table = report.unsafe_table({-0.1: [], 0.0: [(0.679, 0.7467), (5.4833, 8.8828)]}).data.splitlines()
    assert table[2:] == ["| -0.1 | none |", "| 0 | [0.679, 0.747], [5.483, 8.883] |"]
    assert "(this run)" in report.presets_table("book").data.splitlines()[3]
    book = lc.CyclePreset(ntst=60, ncol=4, ds=0.02, ds_max=0.3, max_steps=600, amplitude0=1e-3, adapt_every=5)
    paper_preset = dataclasses.replace(book, ntst=100, ncol=5, ds_max=0.2)
    md = report.resolution_md(book, paper_preset, 14, (-0.075, 0.0, 0.03)).data
    assert "60 mesh intervals with 4 points" in md and "3 values from $-0.075$ to $0.03$" in md


@pytest.mark.parametrize("change, name", [({"n_curve": 1}, "n_curve"), ({"low_V": 0.0}, "low_V"),
                                          ({"fig7_windows": ((0.95, 0.6), (4.0, 7.5))}, "fig7_windows"),
                                          ({"wheel_V_range": (0.0, 120.0)}, "wheel_V_range")])
def test_criteria_refuse_a_setting_out_of_range_by_name(change, name):
    with pytest.raises(ValueError, match=name):
        study.Criteria(**change)
