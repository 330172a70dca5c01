"""Robust absorber design: the searches against closed forms, chapter 3's optimum and a planted error; the command."""

import dataclasses
import json
import math
import shutil
import tomllib
from pathlib import Path

import pytest

from shimmylib import Params
from shimmylib.__main__ import main
from shimmylib.analyses import robust, robust_file, robust_search as rs, tuning
from shimmylib.analyses.robust_problem import DesignProblem, LIMConstraint, Resolution
from shimmylib.models.paper import paper_params
from shimmylib.models import wheels

from toy_wheel import window_wheel, worst_v_max

ROOT = Path(__file__).resolve().parents[1]
TOY = paper_params()  # Table 1 (c_psi = 0.08, sigma0 = 1.2) with the paper's absorber
FAST = Resolution(n_V=120, n_inner=4, n_local=6, n_grid=8, max_evaluations=80)


@pytest.fixture(autouse=True)
def own_cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path / "cache"))
    monkeypatch.chdir(tmp_path)


def test_degenerate_box_returns_chapter_3_optimum():
    """Every range a point: the robust design is the nominal one, chapter 3's v_max optimum (exact Hurwitz)."""
    k_range, c_range = tuning.search_box(Params(), 0.025, (0.9, 1.67), (0.014, 0.19))
    chapter3 = tuning.optimise_absorber(Params(), "v_max", I_a=0.025, k_a=k_range, c_a=c_range, n_k=40, n_c=40)
    problem = DesignProblem(wheels.paper_model(), paper_params(), {"e": (1.0, 1.0)}, V_max=30.0,
                            gamma=(0.9, 1.67), zeta_a=(0.014, 0.19))
    r = robust.solve(problem, "test", resolution=FAST, progress=False)
    assert r.robust.worst.status is rs.SearchStatus.POINT
    assert r.robust.worst.value == pytest.approx(chapter3.value, rel=1e-3)
    assert r.robust.k_a == pytest.approx(chapter3.k_a, rel=1e-3)
    assert r.robust.c_a == pytest.approx(chapter3.c_a, rel=1e-2)  # the optimum is flat along the jump in c_a
    assert r.robust.certificate.status is rs.CertificateStatus.CERTIFIED
    v_exact, agrees = robust.hurwitz_worst(problem, r.robust)  # chapter 3's exact intervals agree ...
    assert agrees and v_exact == pytest.approx(chapter3.value, rel=1e-3)
    planted = dataclasses.replace(r.robust, worst=dataclasses.replace(r.robust.worst, value=v_exact + 0.01))
    assert not robust.hurwitz_worst(problem, planted)[1]  # ... and see a worst case off by 0.01
    assert r.on_edge == (robust.on_edge(r.gamma, problem.gamma) or robust.on_edge(r.zeta_a, problem.zeta_a))


def test_on_edge_is_within_one_percent_of_an_end():
    assert robust.on_edge(1.0, (1.0, 2.0)) and robust.on_edge(1.995, (1.0, 2.0))
    assert robust.on_edge(1.0 + 0.0099, (1.0, 2.0)) and not robust.on_edge(1.0 + 0.0101, (1.0, 2.0))
    assert not robust.on_edge(1.5, (1.0, 2.0))


def test_hurwitz_check_refuses_another_model():
    r = robust.solve(_toy_problem({"e": (1.0, 1.0)}), "test", resolution=FAST, progress=False)
    with pytest.raises(ValueError, match="problem"):
        robust.hurwitz_worst(_toy_problem({"e": (1.0, 1.0)}), r.robust)


def _toy_problem(box, **kw):
    return DesignProblem(window_wheel(), TOY, box, V_max=5.0, **kw)


def test_inner_search_finds_the_closed_form_interior_worst_case():
    box = {"e": (0.5, 2.0), "sigma0": (1.0, 1.2)}
    e_star, v_star = worst_v_max(TOY.c_psi, 1.2, box["e"])
    assert 0.5 < e_star < 2.0  # interior in e, at the upper vertex in sigma0
    w = rs.worst_case(_toy_problem(box), 0.4, 0.01, n_V=120, n_inner=8, n_local=40)
    assert w.value == pytest.approx(v_star, rel=1e-4)
    assert w.theta == pytest.approx((e_star, 1.2), abs=2e-2)
    assert not w.at_vertex


def test_vertex_worst_case_is_found_and_said_monotone():
    box = {"e": (0.5, 1.2), "sigma0": (1.0, 1.2)}  # v_max grows in e below e* = 1.75 and in sigma0
    p = _toy_problem(box)
    w = rs.worst_case(p, 0.4, 0.01, n_V=120, n_inner=4, n_local=6)
    assert w.at_vertex and w.theta == (1.2, 1.2)
    assert w.value == pytest.approx(worst_v_max(TOY.c_psi, 1.2, box["e"])[1], rel=1e-9)
    c = rs.certify(p, 0.4, 0.01, w, n_V=120, n_inner=4)
    assert c.monotone == (True, True) and c.status is rs.CertificateStatus.CERTIFIED
    assert c.n_per_axis >= 4 * 3 and c.n_V == 4 * 120


def test_certificate_catches_a_planted_wrong_worst_case():
    box = {"e": (0.5, 2.0), "sigma0": (1.0, 1.2)}
    p = _toy_problem(box)
    true = rs.worst_case(p, 0.4, 0.01, n_V=120, n_inner=8, n_local=40)
    # planted: a point that is not the worst, reported as such
    e0 = 1.0
    planted = rs.WorstCase((e0, 1.0), e0 + math.sqrt(1.0 - TOY.c_psi), 1, rs.SearchStatus.CONVERGED, False)
    c = rs.certify(p, 0.4, 0.01, planted, n_V=120, n_inner=8)
    assert c.status is rs.CertificateStatus.VIOLATED
    # the fine grid's best is at most the true worst case, and within its spacing of it
    assert 0.99 * (true.value - planted.value) <= c.violation <= true.value - planted.value + 1e-9
    # planted: the right point with a wrong value; the eigenvalues disagree
    wrong = rs.WorstCase(true.theta, true.value + 0.5, 1, rs.SearchStatus.CONVERGED, False)
    c = rs.certify(p, 0.4, 0.01, wrong, n_V=120, n_inner=8)
    assert c.violation == 0.0 and c.status is rs.CertificateStatus.DISAGREES
    assert c.eigen_value == pytest.approx(true.value, abs=c.eigen_resolution)


def test_certificate_needs_a_grid_four_times_finer():
    p = _toy_problem({"e": (0.5, 1.2)})
    w = rs.worst_case(p, 0.4, 0.01, n_V=60, n_inner=4, n_local=4)
    with pytest.raises(ValueError, match="refine"):
        rs.certify(p, 0.4, 0.01, w, n_V=60, n_inner=4, refine=2)


@pytest.mark.parametrize("change, match", [
    ({"box": {"k_a": (0.3, 0.5)}}, "box: unknown uncertain parameter 'k_a'"),
    ({"box": {"e": (1.2, 0.8)}}, "box.e"),
    ({"box": {"sigma0": (-1.0, 1.0)}}, "box.sigma0"),
    ({"objective": "speed"}, "objective"),
    ({"V_max": -1.0}, "V_max"),
    ({"I_a": 0.0}, "I_a"),
    ({"gamma": (2.0, 1.0)}, "gamma"),
    ({"front": (0.01, -1.0)}, "front"),
])
def test_bad_problems_name_the_field(change, match):
    with pytest.raises(ValueError, match=match):
        DesignProblem(**({"model": wheels.paper_model(), "nominal": paper_params()} | change))


def test_lim_constraint_is_validated():
    with pytest.raises(ValueError, match="lim.minimum"):
        LIMConstraint((25.0,), 0.0)
    with pytest.raises(ValueError, match="lim.speeds"):
        LIMConstraint((), 0.1)


def _example(tmp_path, name, **replace):
    """A copy of an example design file in ``tmp_path`` writing its outputs there."""
    text = (ROOT / "examples" / name).read_text()
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    text = text.replace("../_build/design/", "")
    shutil.copy(ROOT / "examples" / "my_wheel.py", tmp_path)
    path = tmp_path / name
    path.write_text(text)
    return path


def test_command_on_the_paper_example(tmp_path):
    path = _example(tmp_path, "paper_wheel.toml")
    assert main(["design", str(path), "--quality", "test", "--no-progress"]) in (0, 1)
    report = json.loads((tmp_path / "paper_wheel_report.json").read_text())
    assert (tmp_path / "paper_wheel_report.png").stat().st_size > 0
    robust_, ref = report["robust"], report["reference"]
    for d in (robust_, ref):
        assert d["certificate"]["status"] == rs.CertificateStatus.CERTIFIED.value
        assert d["certificate"]["n_V"] == 4 * robust.PRESETS["test"].n_V
    # the done-when check: the robust worst case is at most the paper's tuning's, on the fine grid
    assert robust_["certificate"]["fine_worst"] <= ref["certificate"]["fine_worst"]
    assert report["status"] == "OK"
    assert len(report["front"]["I_a"]) == 3 and "nonlinear" in robust_


def test_command_on_a_user_sympy_model(tmp_path):
    (tmp_path / "toy_wheel.py").write_text((ROOT / "tests" / "toy_wheel.py").read_text())
    path = tmp_path / "toy.toml"
    path.write_text('[model]\nname = "toy_wheel.py:window_wheel"\n[uncertainty]\ne = [0.5, 1.2]\n'
                    'sigma0 = [1.0, 1.2]\n[design]\nV_max = 5.0\nquality = "test"\n'
                    '[output]\nreport = "toy.toml.out.toml"\n')
    assert main(["design", str(path), "--no-progress"]) == 0
    text = (tmp_path / "toy.toml.out.toml").read_text()
    cache = tmp_path / "cache"
    assert list(cache.glob("robust_optimum/*.npz")) and list(cache.glob("robust_certificate/*.npz"))
    # resumable: a second run reads every part back and writes the same report
    assert main(["design", str(path), "--no-progress"]) == 0
    assert (tmp_path / "toy.toml.out.toml").read_text() == text
    report = tomllib.loads(text)
    # the absorber cannot change the toy's yaw mode: both tunings share the closed-form worst case
    v_star = worst_v_max(TOY.c_psi, 1.2, (0.5, 1.2))[1]
    assert report["robust"]["worst_case"] == pytest.approx(v_star, rel=1e-9)
    assert report["robust"]["certificate"]["status"] == rs.CertificateStatus.CERTIFIED.value
    assert "window wheel (toy_wheel.py:window_wheel" in report["model"]


@pytest.mark.parametrize("text, key", [
    ('[model]\nname = "paper"\n[design]\nobjectiv = "v_max"\n', "design.objectiv"),
    ('[model]\nname = "paper"\n[desing]\n', r"\[desing\]"),
    ('[model]\nname = "paper"\n[uncertainty]\ne = [1.2]\n', "uncertainty.e"),
    ('[model]\nname = "paper"\n[uncertainty]\nk_a = [0.3, 0.5]\n', "uncertainty.k_a"),
    ('[model]\nname = "paper"\n[design]\nobjective = "speed"\n', "design.objective"),
    ('[model]\nname = "paper"\n[design]\nV_max = "fast"\n', "design.V_max"),
    ('[model]\nname = "paper"\n[design]\nquality = "best"\n', "design.quality"),
    ('[model]\nname = "paper"\n[nominal]\nsigma0 = -1.0\n', "nominal.sigma0"),
    ('[model]\nname = "paper"\n[lim]\nspeeds = [25.0]\n', "lim.minimum"),
    ('[model]\nname = "wheel.py"\n', "model.name"),
    ('[model]\nname = "nothere.py:f"\n', "model.name"),
    ('[model]\nname = "string"\nN = 1\n', "model.N"),
    ('[design]\nV_max = 30.0\n', "model.name"),
    ('[model]\nname = "paper"\n[output]\nreport = "r.csv"\n', "output.report"),
])
def test_bad_design_files_name_the_key(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises((ValueError, TypeError), match=key):
        robust_file.load(path)
    assert main(["design", str(path), "--no-progress"]) == 2


def test_outer_search_is_never_worse_than_its_start():
    """A plateau the grid cannot see into: Nelder-Mead starts from the known point and improves on it."""
    well = lambda g, z: min(1.0, 10 * (abs(g - 1.234) + abs(math.log(z / 0.0567))))
    g, z, grid = rs.minimise_over_ratios(well, (0.6, 2.0), (0.01, 0.5), 4, 60, start=(1.25, 0.06))
    assert grid["score"].min() == 1.0  # the grid is all plateau
    assert well(g, z) < well(1.25, 0.06) < 1.0


@pytest.mark.parametrize("name", ["string_tyre.toml", "rigid_wheel.toml", "my_wheel.toml"])
def test_command_on_the_other_examples(tmp_path, name):
    path = _example(tmp_path, name)
    assert main(["design", str(path), "--quality", "test", "--no-progress"]) == 0
    out = next(tmp_path.glob(f"{path.stem}_report.*[nl]"))  # .json or .toml
    text = out.read_text()
    report = json.loads(text) if out.suffix == ".json" else tomllib.loads(text)
    assert report["status"] == "OK"
    assert report["robust"]["certificate"]["fine_worst"] <= report["reference"]["certificate"]["fine_worst"]


def test_a_worst_case_is_read_by_the_names_of_the_uncertain_parameters():
    problem = DesignProblem(wheels.paper_model(), paper_params(), {"e": (0.8, 1.2), "c_psi": (0.3, 0.3)},
                            V_max=30.0)
    assert problem.names == ("e",)  # a range that is a point fixes its parameter
    assert problem.named((0.9,)) == {"e": 0.9}
    with pytest.raises(ValueError, match="theta has 2 values"):
        problem.named((0.9, 1.0))


def test_minimise_over_ratios_finds_a_smooth_minimum_and_respects_its_start():
    bowl = lambda g, z: (g - 1.3) ** 2 + math.log(z / 0.05) ** 2
    g, z, grid = rs.minimise_over_ratios(bowl, (0.6, 2.0), (0.01, 0.5), 6, 200)
    assert (g, z) == pytest.approx((1.3, 0.05), rel=1e-4) and grid["score"].shape == (6, 6)
    flat = lambda g, z: 0.0 if (g, z) == (1.0, 0.1) else 1.0  # only the start scores 0
    assert rs.minimise_over_ratios(flat, (0.6, 2.0), (0.01, 0.5), 4, 10, start=(1.0, 0.1))[:2] == \
        pytest.approx((1.0, 0.1), rel=1e-14)
    for bad, word in (({"gamma": (2.0, 0.6)}, "gamma"), ({"zeta": (0.0, 0.5)}, "zeta"), ({"n_grid": 1}, "n_grid")):
        kwargs = dict(gamma=(0.6, 2.0), zeta=(0.01, 0.5), n_grid=4, max_evaluations=10) | bad
        with pytest.raises(ValueError, match=word):
            rs.minimise_over_ratios(bowl, **kwargs)
