"""Claims about shimmylib.analyses.tuning: exact objectives agree with eigenvalue scans, the optimiser beats the grid."""

import dataclasses
import math

import numpy as np
import pytest

from shimmylib import Params
from shimmylib.analyses import stability, tuning
from shimmylib.analyses.stability import Certificate
from shimmylib.engines.intervals import IntervalSet
from shimmylib.models.paper import TUNING_V_MAX, TUNING_V_MIN, paper_params

WHEEL = Params()
V_SCAN = np.geomspace(0.01, 300.0, 40001)  # relative spacing 2.6e-4


def scan_unstable(p: Params) -> np.ndarray:
    """Independent reference: True where some eigenvalue has a positive real part, on V_SCAN."""
    return np.max(stability.eigenvalues(p, V_SCAN).real, axis=-1) > 0


def random_tunings(n: int, seed: int) -> list[Params]:
    rng = np.random.default_rng(seed)
    k = np.exp(rng.uniform(np.log(0.1), np.log(1.0), n))
    c = np.exp(rng.uniform(np.log(0.003), np.log(0.1), n))
    return [tuning.with_absorber(WHEEL, float(a), float(b)) for a, b in zip(k, c)]


def test_lienard_chipart_verdicts_equal_the_full_hurwitz_test():
    K, C = np.geomspace(0.1, 1.0, 37)[:, None], np.geomspace(0.003, 0.1, 41)[None, :]
    p = tuning.with_absorber(WHEEL, 0.4, 0.01)
    lo, hi, bad = stability.unstable_segments(p, {"k_a": K, "c_a": C})
    finite = np.where(np.isinf(hi), lo + 1.0, hi)
    mid = np.where(np.isfinite(lo), 0.5 * (lo + finite), 1.0)
    full = ~stability.is_stable(p, mid, {"k_a": K[..., None], "c_a": C[..., None]})
    piece = np.isfinite(lo) & (hi > lo)
    np.testing.assert_array_equal(bad[piece], full[piece])


@pytest.mark.parametrize("p", random_tunings(8, seed=3) + [tuning.with_absorber(WHEEL, *TUNING_V_MAX), WHEEL])
def test_unstable_set_matches_a_dense_eigenvalue_scan(p):
    U = stability.UnstableSet.of(p)
    exact = np.zeros(V_SCAN.shape, bool)
    for a, b in U.intervals:
        exact |= (V_SCAN > a) & (V_SCAN < b)
    near = np.zeros(V_SCAN.shape, bool)  # one scan step either side of an exact boundary
    for end in (e for iv in U.intervals for e in iv if math.isfinite(e)):
        near |= np.abs(V_SCAN - end) <= 3e-4 * end
    assert np.array_equal(exact[~near], scan_unstable(p)[~near])


def test_objective_maps_match_per_point_unstable_sets():
    K = np.array([0.15, TUNING_V_MIN[0], TUNING_V_MAX[0], 0.8])
    C = np.array([0.005, TUNING_V_MIN[1], TUNING_V_MAX[1], 0.06])
    ds = tuning.objective_maps(WHEEL, K, C)
    for i, k in enumerate(K):
        for j, c in enumerate(C):
            U = stability.UnstableSet.of(tuning.with_absorber(WHEEL, k, c))
            for name in tuning.OBJECTIVES:
                assert float(ds[name][i, j]) == pytest.approx(U.objective(name), rel=1e-12)
            assert int(ds["n_intervals"][i, j]) == len(U.intervals)
    assert float(ds["gamma"][2]) == pytest.approx(tuning.with_absorber(WHEEL, K[2], 0.01).gamma, rel=1e-14)
    assert float(ds["zeta_a"][1, 3]) == pytest.approx(tuning.with_absorber(WHEEL, K[1], C[3]).zeta_a, rel=1e-14)


def test_printed_tuning_has_a_thin_second_interval_near_V_9():
    U = stability.UnstableSet.of(tuning.with_absorber(WHEEL, *TUNING_V_MAX))
    assert len(U.intervals) == 2 and U.status is Certificate.CERTIFIED
    assert U.intervals[0][1] == pytest.approx(5.4833, abs=1e-4)
    assert U.intervals[1] == pytest.approx((8.8828, 9.0149), abs=1e-4)
    assert U.v_max == U.intervals[1][1] and U.measure < U.width


def test_empty_set_conventions_rank_it_best():
    U = stability.UnstableSet(IntervalSet())
    assert U.empty and (U.v_max, U.v_min, U.width, U.measure) == (0.0, math.inf, 0.0, 0.0)
    assert "stable for every V" in str(U)
    with pytest.raises(ValueError, match="unknown objective"):
        U.objective("v_mean")


def test_a_heavier_absorber_can_make_the_wheel_stable_at_every_V():
    p = tuning.with_absorber(WHEEL, 0.7257, 0.04294, I_a=0.05)
    assert stability.UnstableSet.of(p).empty
    assert not scan_unstable(p).any()
    best = tuning.optimise_absorber(WHEEL, "v_min", I_a=0.05, k_a=(0.3, 2.0), c_a=(0.005, 0.2), n_k=40, n_c=40)
    assert best.kind is tuning.OptimumKind.STABLE_EVERYWHERE and best.unstable.empty and best.value == math.inf
    assert stability.UnstableSet.of(best.params(WHEEL)).empty


@pytest.mark.parametrize("objective, ranges", [("v_max", ((0.3, 0.5), (0.008, 0.03))),
                                               ("v_min", ((0.3, 0.45), (0.008, 0.03)))])
def test_optimum_beats_a_fine_grid_and_sits_at_a_jump(objective, ranges):
    best = tuning.optimise_absorber(WHEEL, objective, k_a=ranges[0], c_a=ranges[1], n_k=50, n_c=50)
    sense = tuning.OBJECTIVES[objective]
    assert best.kind is tuning.OptimumKind.JUMP and len(best.unstable.intervals) == 1 and not best.on_edge
    assert best.value == stability.UnstableSet.of(best.params(WHEEL)).objective(objective)
    # a 301 x 301 grid over +-1 % around the optimum never does better
    K = best.k_a * np.linspace(0.99, 1.01, 301)
    C = best.c_a * np.linspace(0.99, 1.01, 301)
    fine = tuning.objective_maps(WHEEL, K, C)[objective].values
    assert sense * best.value <= np.min(sense * fine) + 1e-9
    # and the objective jumps a relative 1e-6 across: a thin interval appears
    assert sense * (best.jump_to - best.value) > 1.0
    assert max(best.sharpness.values()) > 1.0 and best.tolerance < 1e-8


def test_profiles_and_charts_agree_with_the_hurwitz_test():
    p = tuning.with_absorber(WHEEL, *TUNING_V_MAX)
    prof = tuning.objective_profile(p, "gamma", p.gamma * np.array([0.9, 1.0, 1.1]))
    assert float(prof["v_max"][1]) == pytest.approx(stability.UnstableSet.of(p).v_max, rel=1e-9)  # k_a round trip
    k_up = p.k_a_from_gamma(1.1 * p.gamma)
    assert float(prof["v_max"][2]) == pytest.approx(stability.UnstableSet.of(p.replace(k_a=k_up)).v_max, rel=1e-12)
    e, V = np.linspace(0.3, 1.8, 23), np.geomspace(0.05, 150.0, 211)
    chart = tuning.stability_chart(p, "e", e, V)
    reference = stability.is_stable(p, V[None, :], {"e": e[:, None]})
    assert np.array_equal(chart["stable"].values, reference)
    for row in (0, 11, 22):  # the drawn boundaries are exactly the ends of U, nothing else
        ends = [x for iv in stability.UnstableSet.of(p.replace(e=float(e[row]))).intervals for x in iv]
        drawn = chart["boundary"].values[row]
        np.testing.assert_allclose(np.sort(drawn[np.isfinite(drawn)]), ends, rtol=1e-12)


def test_bad_input_raises_clear_errors():
    with pytest.raises(ValueError, match="unknown objective"):
        tuning.optimise_absorber(WHEEL, "speed")
    with pytest.raises(ValueError, match="ranges"):
        tuning.optimise_absorber(WHEEL, k_a=(0.5, 0.2))
    with pytest.raises(ValueError, match="positive"):
        tuning.objective_maps(WHEEL, [0.0, 0.1], [0.01])
    with pytest.raises(ValueError, match="absorber"):
        tuning.objective_profile(WHEEL, "gamma", [1.0])
    with pytest.raises(ValueError, match="V must"):
        tuning.stability_chart(WHEEL, "e", [1.0], [-1.0, 2.0])
    with pytest.raises(ValueError, match="both"):
        tuning.optimise_absorber(WHEEL, k_a=(0.2, 0.7))
    with pytest.raises(ValueError, match="gamma"):
        tuning.search_box(WHEEL, gamma=(2.0, 1.0))


def test_search_box_is_the_gamma_zeta_box_for_each_inertia():
    for I_a in (0.0125, 0.05):
        (k_lo, k_hi), (c_lo, c_hi) = tuning.search_box(WHEEL, I_a)
        corners = [tuning.with_absorber(WHEEL, k, c, I_a) for k, c in ((k_lo, c_lo), (k_hi, c_hi))]
        assert [q.gamma for q in corners] == pytest.approx(tuning.SEARCH_BOX["gamma"], rel=1e-14)
        assert [q.zeta_a for q in corners] == pytest.approx(tuning.SEARCH_BOX["zeta_a"], rel=1e-14)


def test_default_box_follows_the_absorber_inertia_and_edges_are_flagged():
    """Issue 14, item 12: with I_a = 0.05 the old absolute box ends on its edge; the default box does not."""
    old = tuning.optimise_absorber(WHEEL, "v_max", I_a=0.05, k_a=(0.2, 0.7), c_a=(0.002, 0.05), n_k=30, n_c=30)
    assert old.on_edge and old.value > 5.0
    new = tuning.optimise_absorber(WHEEL, "v_max", I_a=0.05, n_k=30, n_c=30)
    assert new.value < old.value and new.kind is tuning.OptimumKind.STABLE_EVERYWHERE
    assert not scan_unstable(new.params(WHEEL)).any()
    light = tuning.optimise_absorber(WHEEL, "v_max", I_a=0.0125, n_k=40, n_c=40)
    assert not light.on_edge and light.kind in (tuning.OptimumKind.JUMP, tuning.OptimumKind.INTERIOR, tuning.OptimumKind.KINK)
    K = light.k_a * np.linspace(0.985, 1.015, 41)  # chapter 3's check: no cell of a zoomed map is better
    C = light.c_a * np.linspace(0.97, 1.03, 41)
    assert light.value <= float(tuning.objective_maps(WHEEL, K, C, I_a=0.0125)["v_max"].min()) + 1e-9


def test_refinement_crosses_into_a_stable_region_that_the_grid_missed():
    wheel = Params(c_psi=0.3)
    best = tuning.optimise_absorber(wheel, "v_max", k_a=(0.05, 1.5), c_a=(0.001, 0.1), n_k=40, n_c=40)
    assert best.grid_value > 1.0  # no grid cell is stable everywhere...
    assert best.kind is tuning.OptimumKind.STABLE_EVERYWHERE and best.value == 0.0  # ...but the refinement finds such a tuning
    assert not scan_unstable(best.params(wheel)).any()


def test_optimum_on_the_range_edge_is_smooth_along_the_edge():
    best = tuning.optimise_absorber(WHEEL, "v_max", k_a=(0.2, 0.39), c_a=(0.002, 0.05), n_k=30, n_c=30)
    assert best.kind is tuning.OptimumKind.EDGE and best.on_edge and best.k_a == pytest.approx(0.39, rel=1e-12)
    up, down = best.sharpness["c_a+"], best.sharpness["c_a-"]
    assert 0 < up < 1e-3 and 0 < down < 1e-3 and up == pytest.approx(down, rel=0.05)  # a quadratic minimum in c_a


# --------------------------------------------------------------------------- helpers of chapter 3
def test_preset_is_validated_and_names_a_bad_quality():
    assert tuning.preset("book").n_chart == 1920
    with pytest.raises(ValueError, match="quality"):
        tuning.preset("best")
    with pytest.raises(ValueError, match="n_zoom"):
        tuning.TuningPreset(n_k=10, n_c=10, n_zoom=1, n_V=10, n_chart=10)


def test_scaled_objective_is_the_profile_at_the_scaled_parameter():
    p = tuning.with_absorber(WHEEL, *TUNING_V_MAX)
    k_up = p.k_a_from_gamma(1.1 * p.gamma)
    assert tuning.scaled_objective(p, "gamma", 1.1) == pytest.approx(
        stability.UnstableSet.of(p.replace(k_a=k_up)).v_max, rel=1e-12)
    assert tuning.scaled_objective(p, "c_a", 0.9, "v_min") == stability.UnstableSet.of(
        p.replace(c_a=0.9 * p.absorber.c_a)).v_min
    with pytest.raises(ValueError, match="unknown parameter"):
        tuning.scaled_objective(p, "k_b", 1.1)
    with pytest.raises(ValueError, match="gamma needs"):
        tuning.scaled_objective(WHEEL, "gamma", 1.1)


def test_interval_count_changes_where_the_thin_interval_closes():
    """At the printed c_a the thin interval near V = 9 closes between two k_a one step apart."""
    p = tuning.with_absorber(WHEEL, *TUNING_V_MAX)
    k = np.linspace(0.4029, 0.4032, 301)
    k_jump = tuning.interval_count_changes_at(p, "k_a", k)
    step = k[1] - k[0]
    assert k[0] < k_jump <= k[-1]
    assert len(stability.UnstableSet.of(p.replace(k_a=k_jump)).intervals) == 1
    assert len(stability.UnstableSet.of(p.replace(k_a=k_jump - step)).intervals) == 2
    assert math.isnan(tuning.interval_count_changes_at(p, "k_a", [0.41, 0.42]))


def test_near_instability_compares_growth_on_a_band_with_decay_elsewhere():
    p = tuning.with_absorber(WHEEL, *TUNING_V_MAX)  # unstable on a thin interval near V = 9
    near = tuning.near_instability(p, (8.5, 9.5), (6.0, 20.0), n=401)
    assert near.growth > 0 and near.decay > 0 and near.within(1.0)
    far = tuning.near_instability(p, (15.0, 20.0), (6.0, 20.0), n=401)
    assert far.growth < 0 and not far.within(100.0) and far.within(200.0)  # decays faster than the median
    assert tuning.NearInstability(growth=-1.0, decay=200.0).within(1.0) is True
    with pytest.raises(ValueError, match="band"):
        tuning.near_instability(p, (9.5, 8.5), (6.0, 20.0))


def test_optimum_is_best_of_its_zoomed_map_and_distance_is_relative():
    best = tuning.optimise_absorber(WHEEL, "v_max", n_k=30, n_c=30)
    zoom = tuning.zoom_maps(WHEEL, best, 11)
    assert zoom["v_max"].shape == (11, 11)
    assert np.isclose(float(zoom["k_a"][5]), best.k_a, rtol=1e-12)
    assert best.is_best_of(zoom["v_max"]) and not best.is_best_of([best.value - 1e-6])
    other = dataclasses.replace(best, k_a=1.01 * best.k_a, c_a=0.98 * best.c_a)
    assert best.distance(other) == pytest.approx(0.02, rel=1e-9)
    with pytest.raises(ValueError, match="span"):
        tuning.zoom_maps(WHEEL, best, 11, span=(0.0, 0.1))


# --------------------------------------------------------------------------- any wheel model
def test_the_paper_model_takes_the_vectorised_path_and_a_general_model_finds_the_same_jump():
    """The paper model given as a WheelModel is the default (the same exact, vectorised evaluator, the
    same optimum to the bit); the same wheel as a user's model (another System, so each tuning goes
    through unstable_speeds one at a time, still the Hurwitz route) finds the same jump optimum
    5.4835 to the pointwise resolution."""
    from shimmylib.analyses.tyre_study import ZETA_BOX
    from shimmylib.models import towed_wheel, wheels

    P, box = paper_params(), dict(gamma=(1.2, 1.35), zeta_a=(0.05, 0.09), n_k=8, n_c=8)
    default = tuning.optimise_absorber(P, "v_max", **box)
    given = tuning.optimise_absorber(P, "v_max", model=wheels.paper_model(), V_grid=[1.0, 2.0], **box)
    assert given == default and default.kind is tuning.OptimumKind.JUMP
    S = towed_wheel.system(5)
    twin = dataclasses.replace(wheels.paper_model(), system=dataclasses.replace(S))
    assert not stability.is_paper_wheel(twin) and twin.system is not S
    general = tuning.optimise_absorber(P, "v_max", model=twin, **box)
    assert general.kind is tuning.OptimumKind.JUMP and general.unstable.method is stability.StabilityMethod.HURWITZ
    assert general.value == pytest.approx(default.value, rel=1e-6) and general.distance(default) < 1e-4
    with pytest.raises(ValueError, match="objective"):
        tuning.optimise_absorber(P, "speed", model=twin, gamma=(0.6, 2.0), zeta_a=ZETA_BOX)
    with pytest.raises(TypeError, match="^model must be a WheelModel or None"):
        tuning.optimise_absorber(P, "v_max", model="paper")
