"""Chapter 5's checks (analyses.torus_study) and texts (compendium.torus_report) on constructed sweeps,
branches and points whose answers are known by construction."""

from types import SimpleNamespace

import numpy as np
import pytest

from made_results import shooting_branch, sweep_run
from shimmylib.analyses import simulate as sim
from shimmylib.analyses import torus_study as study
from shimmylib.compendium import torus_report as report
from shimmylib.compendium.results import Recorder
from shimmylib.models import paper



def test_paper_values_of_chapter_5():
    assert paper.FIG9_K_NL in paper.TORUS_K_NL and all(k < 0 for k in paper.TORUS_K_NL)
    assert len(paper.TORUS_K_NL) == 5 and paper.NS_K_NL_THRESHOLD == -0.0306


def test_compare_ns_pairs_each_shooting_point_with_the_nearest_collocation_point():
    # modulus 1 crossed at V = 2.25 (0.9 -> 1.1 over 2..2.5) and at 3.25 (1.1 -> 0.9 over 3..3.5)
    b = shooting_branch([2.0, 2.5, 3.0, 3.5], [0.9, 1.1, 1.1, 0.9])
    ns = {-0.05: [SimpleNamespace(V=2.26), SimpleNamespace(V=3.3), SimpleNamespace(V=9.0)]}
    c = study.compare_ns(ns, {-0.05: b}, dV=0.5)
    assert [v for _, v, _ in c.pairs] == pytest.approx([2.25, 3.25])
    assert [w for _, _, w in c.pairs] == [2.26, 3.3]
    assert c.n_covered == 2  # 9.0 lies beyond the shooting span
    assert c.worst == pytest.approx(0.05) and c.tolerance == 0.125 and c.agrees
    tight = study.compare_ns(ns, {-0.05: b}, dV=0.1)  # tolerance 0.025 < 0.05
    assert not tight.agrees
    missing = study.compare_ns({-0.05: [SimpleNamespace(V=2.26), SimpleNamespace(V=2.4),
                                        SimpleNamespace(V=3.3)]}, {-0.05: b}, dV=0.5)
    assert missing.n_covered == 3 and not missing.agrees  # a collocation point shooting did not find
    none = study.compare_ns({-0.05: []}, {-0.05: shooting_branch([2.0, 2.5], [0.9, 0.8])}, dV=0.5)
    assert none.pairs == [] and np.isnan(none.worst) and not none.agrees


def test_first_stable_cycles_skip_sweeps_without_a_cycle():
    sweeps = {-0.1: (sweep_run([1, 2, 3], ["equilibrium", "periodic", "periodic"], [0, 1, 1]),),
              -0.02: (sweep_run([1, 2], ["equilibrium", "quasiperiodic"], [0, 1]),)}
    assert study.first_stable_cycles(sweeps) == {-0.1: 1}


def test_fig9_velocity_is_the_rounded_middle_and_refuses_no_torus():
    assert study.fig9_velocity([3.2, 3.9, 4.27]) == 3.7
    with pytest.raises(ValueError, match="torus_V"):
        study.fig9_velocity([])


def test_amplitude_ratios_against_the_unstable_and_the_neighbouring_cycle():
    up = sweep_run([1.0, 2.0, 3.0], ["periodic", "quasiperiodic", "quasiperiodic"], [0.1, 0.3, 0.5])
    down = sweep_run([3.0, 2.0, 1.0], ["quasiperiodic", "quasiperiodic", "periodic"], [0.45, 0.33, 0.1])
    branch = SimpleNamespace(V=np.array([0.5, 2.0, 4.0, 3.0]), amplitude=np.array([0.0, 0.2, 0.4, 0.5]))
    r = study.amplitude_ratios({-0.1: (up, down)}, {-0.1: branch}, [(-0.1, 2.0), (-0.1, 3.0)])
    # unstable cycle at 2.0: 0.2, at 3.0: 0.3 (rising part up to the fold at 4.0)
    assert r.worst == pytest.approx(0.5 / 0.3) and (r.k_worst, r.V_worst) == (-0.1, 3.0)
    assert (r.n_compared, r.n_tori) == (2, 2)
    # the torus at 2.0 next to the cycle at 1.0: 0.33 / 0.1 (down sweep) beats 0.3 / 0.1
    assert r.nearest == pytest.approx(3.3) and (r.V_torus, r.V_cycle) == (2.0, 1.0)


def test_report_tables_and_claims(tmp_path):
    b = shooting_branch([2.0, 2.5, 3.0, 3.5], [0.9, 1.1, 1.1, 0.9])
    ns = {-0.05: [SimpleNamespace(V=2.26), SimpleNamespace(V=3.3)], -0.02: []}
    table = report.ns_table([-0.05, -0.02], ns, {-0.05: b}, 0.5).data.splitlines()
    assert table[2] == "| -0.05 | 2.2600, 3.3000 | 2.250, 3.250 |"
    assert table[3] == "| -0.02 | none | no stable cycle to start from |"
    rec = Recorder("t", tmp_path)
    c = study.compare_ns(ns, {-0.05: b}, 0.5)
    claim = report.record_ns_claim(rec, c, 0.5)
    assert claim.agrees and claim.ours == "largest difference 0.050 in V over 2 points"
    r = study.AmplitudeRatios(worst=1.3, k_worst=-0.1, V_worst=3.0, n_compared=2, n_tori=2, nearest=2.0,
                              k_nearest=-0.1, V_torus=2.0, V_cycle=1.0)
    assert not report.record_amplitude_claim(rec, r, 1.25).agrees
    assert report.record_amplitude_claim(rec, r, 1.3).agrees
    found, expected = {-0.1: True, -0.02: True}, {-0.1: True, -0.02: False}
    threshold = report.record_threshold_claim(rec, -0.0306, found, expected, ns, 0.5)
    assert not threshold.agrees and threshold.quantity.endswith("k_nl <= -0.0306")
    assert threshold.ours == "-0.1: torus, -0.02: torus"


def test_report_texts():
    assert report.unstable_text([(0.746712, 5.48331)]) == "x = 0 is linearly unstable for V in [(0.7467, 5.4833)]"
    long = report.wrapped("word " * 30)
    assert max(map(len, long.splitlines())) <= report.COLUMN and long.splitlines()[1].startswith("    ")
    text = report.torus_ranges_text({-0.1: np.array([2.0, 3.5]), -0.02: np.array([])}, 10)
    assert text.splitlines() == ["k_nl = -0.10000: torus at  2 of 10 speeds, V in 2.00 .. 3.50",
                                 "k_nl = -0.02000: torus at  0 of 10 speeds, V in none"]
    md = report.resolution_md(sim.PRESETS, (0.8, 6.0)).data
    assert "10 velocities (step $0.58$)" in md and "40 velocities (step $0.13$)" in md
    glue = report.criteria_glue(-0.04421, -0.0306)
    assert glue["probe_enlarge"] == "2 %" and glue["fig9_rounding"] == "0.1" and glue["k_portrait"] == "-0.04421"


@pytest.mark.parametrize("change, name", [({"fig9_digits": -1}, "fig9_digits"),
                                          ({"probe_enlarge": 0.0}, "probe_enlarge"),
                                          ({"ns_tolerance": -0.25}, "ns_tolerance")])
def test_criteria_refuse_a_setting_out_of_range_by_name(change, name):
    with pytest.raises(ValueError, match=name):
        study.Criteria(**change)
    with pytest.raises(TypeError, match="fig9_digits"):
        study.Criteria(fig9_digits=1.0)
