"""Quasiperiodic motion near Neimark-Sacker points (:mod:`shimmylib.analyses.quasi`), on toy models
whose tori are known exactly."""

import dataclasses

import numpy as np
import pytest

from shimmylib import Absorber, Params
from shimmylib.analyses import quasi
from shimmylib.analyses.verdict import Verdict
from shimmylib.analyses.quasi import (QUASI_GRID, QUASI_THRESHOLD, QuasiStudy, edge_resolution, quasi_grid, quasi_study,
                                      quasi_verdict, quasi_windows)
from shimmylib.engines.dynamics import Kind
from shimmylib.engines.intervals import IntervalSet
from shimmylib.analyses.quasi import _cells, _extend  # the quasi_study rules, tested one by one
from shimmylib.analyses.simulate import PRESETS
from shimmylib.runtime import records
from made_results import QUASI_PER_SOFTENING, quasi_rows, sweep_run
from toy_models import TwoFrequencies


def test_quasi_study_follows_a_torus_beyond_its_first_window(tmp_path, monkeypatch):
    """The torus exists for every V > 2 up to the bound 10, about 7 W beside the stable run: the
    outward search must not stop at the first window and call it marginal."""
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path))
    # both directions at test quality (its preset sweeps upwards only)
    monkeypatch.setitem(PRESETS, "test", dataclasses.replace(PRESETS["test"], directions=("up", "down")))
    unstable, bounds, V_ns = [(1.0, 2.1), (np.nan, np.nan)], (0.1, 10.0), 2.03
    W = 1.1
    study = quasi_study(TwoFrequencies(), Params(absorber=Absorber(0.4, 0.01)), [[0.0, V_ns]], unstable, bounds,
                        "test", x0=[0.05, 0.0, 0.05, 0.0], jobs=1, k_nl=[0.0, -0.1])
    V, step = study.V, float(study.step[0])
    assert step == pytest.approx(2 * QUASI_THRESHOLD * W / 2)  # 3 samples per window at test quality
    # the first window [1.92, 2.14] ended on a torus, so it grew upwards (one round sufficed: the
    # tori beside the stable run then exceed the bound by more than a step)
    assert study.rounds[0] == 1 and V.max() > V_ns + 2 * QUASI_THRESHOLD * W
    # the downward sweep starts on the torus and follows it to V = 2; the upward one comes from the
    # cycle, where the second oscillation has died out and regrows too slowly to be seen near V = 2
    assert list(study.torus) == list(V > 2.0), (study.up, study.down)
    # the cells reach half a step beyond the last sample, not to the grid's end nor to the bound
    exact = bounds[1] - 2.0  # the torus' true extent within the bounds
    assert study.torus_width[0] == pytest.approx(V.max() + step / 2 - 2.0, abs=step / 2)
    assert study.torus_width[0] < exact and study.is_open[0]
    assert study.stable_width[0] == pytest.approx(V.max() + step / 2 - 2.1)
    assert study.unstable_width == pytest.approx(W)
    holds, numbers = quasi_verdict(study)
    assert holds is Verdict.FAILS and "k_nl = 0: tori over ≥" in numbers and "edge of the sweep" in numbers
    # the amplitude of the torus is that of the psi cycle, 1
    np.testing.assert_allclose(study.amplitude[V > 2.0], 1.0, rtol=1e-3)
    np.testing.assert_allclose(study.k_nl_grid, [0.0, -0.1])
    # the record survives the cache's codec field for field (kinds as Kind, None where not run)
    again = records.decode(records.encode(study))
    assert again.up == study.up and again.down == study.down and isinstance(study.up[0], Kind)
    for field in dataclasses.fields(QuasiStudy):
        if isinstance(getattr(study, field.name), np.ndarray):
            np.testing.assert_array_equal(getattr(again, field.name), getattr(study, field.name))


def test_refinement_decides_a_torus_that_ends_beside_the_stable_run(tmp_path, monkeypatch):
    """The torus lives on 2 < V < 2.28; the straight run counts as unstable on (1, 2.2): the tori beside
    the stable run cover 0.08 against the bound 0.12 (10 % of W = 1.2). The coarse grid (step 0.12)
    cannot tell (0.1 +- 0.06); refining at the torus' upper edge must decide it, within its resolution.
    (The weak coupling keeps the second oscillation from dying out to exactly zero below V = 2.)"""
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path))
    model, p = TwoFrequencies(V_end=2.28, coupling=1e-3), Params(absorber=Absorber(0.4, 0.01))
    args = (model, p, [[0.0, 2.0]], [(1.0, 2.2)], (0.1, 10.0), "test")
    kw = dict(x0=[0.05, 0.0, 0.05, 0.0], jobs=1)
    coarse = dict(QUASI_GRID["test"], refine=0)
    with monkeypatch.context() as m:
        m.setitem(QUASI_GRID, "test", coarse)
        before = quasi_study(*args, **kw)
    assert before.refined[0] == 0 and not before.is_open[0]  # the first window grew once
    assert before.resolution[0] == pytest.approx(0.06)
    assert quasi_verdict(before)[0] is Verdict.UNDECIDED
    study = quasi_study(*args, **kw)
    assert study.refined[0] >= 1 and study.resolution[0] < 0.06
    exact = 2.28 - 2.2
    assert abs(study.stable_width[0] - exact) <= study.resolution[0] + 1e-12
    V, torus = study.V, np.array([k is Kind.QUASIPERIODIC for k in study.up])
    clear = np.abs(V - 2.0) > 0.05  # at V = 2 the second oscillation decays only algebraically
    assert list(torus[clear]) == list(((V > 2.0) & (V < 2.28))[clear]), (V, study.up)
    holds, numbers = quasi_verdict(study)
    assert holds is Verdict.HOLDS, numbers
    # the same torus beside a stable run twice as wide as the bound allows: decided False
    wide = quasi_study(TwoFrequencies(V_end=2.6, coupling=1e-3), p, [[0.0, 2.0]], [(1.0, 2.2)], (0.1, 10.0), "test", **kw)
    assert quasi_verdict(wide)[0] is Verdict.FAILS


def test_edge_resolution_is_the_stable_part_of_the_half_gaps_at_each_edge():
    V, fine = np.array([1.0, 2.0, 3.0, 4.0]), np.ones(4, dtype=bool)
    cells = _cells(V, fine, 1.0, (0.0, 10.0))  # [0.5, 1.5], [1.5, 2.5], ...
    torus = np.array([True, True, False, False])  # one edge, between 2 and 3 (midpoint 2.5)
    assert edge_resolution(V, fine, cells, torus, IntervalSet([(0.0, 2.2)])) == pytest.approx(0.5)  # [2.5, 3] all stable
    assert edge_resolution(V, fine, cells, torus, IntervalSet([(0.0, 2.8)])) == pytest.approx(0.2)  # [2, 2.5] none, [2.5, 3] 0.2
    assert edge_resolution(V, fine, cells, torus, IntervalSet([(0.0, 3.5)])) == 0.0  # the edge lies where x = 0 is unstable
    # two edges, at 1|2 and 2|3: 0.2 ([1.8, 2]) + 0.5
    assert edge_resolution(V, fine, cells, np.array([False, True, False, False]), IntervalSet([(0.0, 1.8)])) == pytest.approx(0.7)
    # samples of two windows more than a step apart: no edge between them (the gap is not measured)
    V2 = np.array([1.0, 2.0, 5.0, 6.0])
    assert edge_resolution(V2, fine, _cells(V2, fine, 1.0, (0.0, 10.0)), torus, IntervalSet([])) == 0.0
    # nor between a window sample and a probe
    probe = np.array([True, True, False, True])
    assert edge_resolution(V, probe, _cells(V, probe, 1.0, (0.0, 10.0)), torus, IntervalSet([])) == 0.0


def test_quasi_windows_and_grid_sample_each_window_at_the_step_and_probe_between():
    assert quasi_windows([3.0, 1.0, 1.1], 0.2, (0.0, 10.0)) == IntervalSet([(0.8, 1.3), (2.8, 3.2)])  # overlapping: one
    assert quasi_windows([0.1, 20.0], 0.2, (0.0, 10.0)) == IntervalSet([(0.0, 0.30000000000000004)])  # clipped
    V, fine = quasi_grid([(0.8, 1.2), (2.8, 3.2)], 0.2, 1)
    np.testing.assert_allclose(V, [0.8, 1.0, 1.2, 2.0, 2.8, 3.0, 3.2])
    assert list(fine) == [True, True, True, False, True, True, True]
    V, fine = quasi_grid([(0.0, 0.5)], 0.2, 1)  # spacing at most the step: 0.5 / 3
    np.testing.assert_allclose(V, np.linspace(0.0, 0.5, 4))
    assert fine.all()
    assert quasi_grid([], 0.2, 3)[0].size == 0
    with pytest.raises(ValueError, match="step"):
        quasi_grid([(0.0, 1.0)], 0.0, 1)


def test_cells_of_a_window_edge_reach_half_a_step_and_probes_count_nothing():
    V, fine = quasi_grid([(1.0, 1.4), (3.0, 3.2)], 0.2, 1)  # 1.0 1.2 1.4 | probe 2.2 | 3.0 3.2
    cells = _cells(V, fine, 0.2, (1.1, 10.0))
    np.testing.assert_allclose(cells, [[1.1, 1.1], [1.1, 1.3], [1.3, 1.5], [2.2, 2.2], [2.9, 3.1], [3.1, 3.3]])


def test_extend_grows_windows_whose_edges_are_on_a_torus():
    def grows(windows, qp_of, grow, expected, is_open, between=0, bounds=(0.0, 3.0)):
        V, fine = quasi_grid(windows, 0.2, between)
        got, got_open = _extend(windows, V, fine, qp_of(V, fine), grow, bounds, 0.2)
        np.testing.assert_allclose(got, expected)
        assert got_open is is_open

    # the torus lost on both sides of the window: closed, unchanged
    grows([(1.0, 1.4)], lambda V, f: np.isclose(V, 1.2), 0.4, [(1.0, 1.4)], False)
    # still a torus at the top edge: grows upwards only, up to the bound at most
    grows([(1.0, 1.4)], lambda V, f: V > 1.1, 0.4, [(1.0, 1.8)], True)
    grows([(1.0, 1.4)], lambda V, f: V > 1.1, 2.0, [(1.0, 3.0)], True)
    grows([(1.0, 3.0)], lambda V, f: V > 2.0, 2.0, [(1.0, 3.0)], False)  # a torus up to the bound: closed
    # a probe at 1.5 on a torus gets a window of its own
    grows([(0.0, 0.4), (2.6, 3.0)], lambda V, f: ~f, 0.3, [(0.0, 0.4), (1.2, 1.8), (2.6, 3.0)], True, between=1)


def test_quasi_verdict_thresholds_steps_and_undecided_runs():
    """Bound 0.2 (10 % of 2), resolution 0.05: True below 0.15, False from 0.25, None within it."""
    change = quasi_rows  # W = 2, bound 0.1, resolution 0.05
    verdict = lambda stable, **extra: quasi_verdict(change(stable_width=[stable], **extra))[0]
    assert verdict(0.1) is Verdict.HOLDS and verdict(0.25) is Verdict.FAILS
    # within the resolution either side of the bound
    assert verdict(0.17) is Verdict.UNDECIDED and verdict(0.23) is Verdict.UNDECIDED
    assert verdict(0.1, undecided_stable_width=[0.06]) is Verdict.UNDECIDED  # the undecided runs decide
    assert verdict(0.1, is_open=[True]) is Verdict.UNDECIDED  # the torus may reach further
    assert verdict(0.3, is_open=[True]) is Verdict.FAILS  # ... which only adds to a width already too large
    holds, text = quasi_verdict(change(stable_width=[0.3], is_open=[True]))
    assert "≥ 50% of the unstable width, ≥ 15.0% ± 2.5% beside" in text
    none = change(**{k: [] for k in QUASI_PER_SOFTENING})
    assert quasi_verdict(dataclasses.replace(none, k_nl_grid=np.array([0.0, -0.05]))) == (
        Verdict.NOT_APPLICABLE, "no Neimark-Sacker point on the branches computed at k_nl = 0, -0.05")
    assert quasi_verdict(none)[1] == "no Neimark-Sacker point on the branches computed"
    # NS points but no torus at all, every run decided: a pass would be vacuous
    holds, text = quasi_verdict(change(torus_width=[0.0]))
    assert holds is Verdict.NOT_APPLICABLE and text.startswith("no attracting torus") and "k_nl = -0.1" in text
    # ... while an undecided run keeps the test applicable
    assert quasi_verdict(change(torus_width=[0.0], undecided_width=[0.1]))[1].startswith("k_nl = -0.1")
    with pytest.raises(ValueError, match="resolution must have one entry per softening"):
        change(resolution=[0.05, 0.05])
    with pytest.raises(ValueError, match="up must have one entry per grid speed"):
        dataclasses.replace(change(), up=(Kind.PERIODIC,))


def scripted_sweeps(monkeypatch, kind_at):
    """Replace the simulations of :func:`quasi_study` by ``kind_at(V, settings)``; every run ends at
    ``(V, 0, 1, 0)`` (so the next run starts there). Returns the list of calls ``(V, x0, settings)``."""
    calls = []

    def sweep(model, p, V, x0, settings, use_cache):
        calls.append((np.array(V), np.array(x0), settings))
        run = sweep_run(V, [kind_at(v, settings) for v in V], np.ones(len(V)))
        return dataclasses.replace(run, x_end=np.array([[v, 0.0, 1.0, 0.0] for v in V]))

    monkeypatch.setattr(quasi, "_model_sweep", sweep)
    return calls


@pytest.mark.parametrize("decides", [True, False])
def test_refinement_reruns_undecided_runs_with_patience_and_continues_from_the_neighbour(monkeypatch, decides):
    """Tori on 2 < V < 2.28 beside a run stable above 2.2, as above, but the run at V = 2.36 (stable
    side) is undecided at the preset's record: rerun with PATIENCE times the extensions it decides
    (periodic) or not; the midpoint 2.30 of the torus' edge starts where the run at 2.24 ended."""
    base = PRESETS["test"].classify.max_extensions

    def kind_at(v, s):
        if 2.0 < v < 2.28:
            return "quasiperiodic"
        if abs(v - 2.36) < 1e-9 and (s.max_extensions == base or not decides):
            return "undecided"
        return "periodic"

    calls = scripted_sweeps(monkeypatch, kind_at)
    study = quasi_study(TwoFrequencies(), Params(absorber=Absorber(0.4, 0.01)), [[0.0, 2.0]], [(1.0, 2.2)],
                        (0.1, 10.0), "test", x0=[0.05, 0.0, 0.05, 0.0], jobs=1)
    retried = [c for c in calls if c[2].max_extensions == quasi.PATIENCE * base]
    assert len(retried) == 1 and retried[0][0].tolist() == pytest.approx([2.36])
    assert retried[0][1][0] == pytest.approx(2.24)  # from where the sweep's run before it ended
    mid = [c for c in calls if c[0].size == 1 and abs(c[0][0] - 2.30) < 1e-9]
    assert len(mid) == 1 and mid[0][1][0] == pytest.approx(2.24)
    holds, numbers = quasi_verdict(study)
    if decides:
        assert study.undecided_width[0] == 0.0 and holds is Verdict.HOLDS, numbers
    else:
        assert study.undecided_stable_width[0] > 0 and holds is Verdict.UNDECIDED, numbers


def test_an_undecided_run_at_a_window_edge_keeps_the_window_open(monkeypatch):
    """A torus for every V > 2.05 (far beyond the bound beside the stable run), but the window's top
    sample 2.22 never decides: the window must grow past it, not be taken as closed (which would
    call the motion marginal)."""
    scripted_sweeps(monkeypatch, lambda v, s: "undecided" if abs(v - 2.22) < 1e-9
                    else "quasiperiodic" if v > 2.05 else "periodic")
    study = quasi_study(TwoFrequencies(), Params(absorber=Absorber(0.4, 0.01)), [[0.0, 2.1]], [(1.0, 2.2)],
                        (0.1, 10.0), "test", x0=[0.05, 0.0, 0.05, 0.0], jobs=1)
    assert study.rounds[0] >= 1 and study.V.max() > 2.3
    holds, numbers = quasi_verdict(study)
    assert holds is Verdict.FAILS, numbers


def test_no_ns_point_within_the_bounds_is_said_so(monkeypatch):
    calls = scripted_sweeps(monkeypatch, lambda v, s: "periodic")
    study = quasi_study(TwoFrequencies(), Params(absorber=Absorber(0.4, 0.01)), [[0.0, 20.0]], [(1.0, 2.2)],
                        (0.1, 10.0), "test", jobs=1)
    assert not calls and study.ns_outside == 1
    assert quasi_verdict(study) == (Verdict.NOT_APPLICABLE, "no Neimark-Sacker point on the branches computed "
                                                    "within the speed bounds (1 outside) at k_nl = 0")
