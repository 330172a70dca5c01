"""Time simulation, Poincaré sections and attractor classification, checked on systems with known answers."""

import math
from dataclasses import dataclass

import numpy as np
import pytest

from scipy.integrate import solve_ivp

from shimmylib import Params
from shimmylib.models import towed_wheel as model
from shimmylib.models.paper import paper_params
from shimmylib.engines.dynamics import (Budget, ClassifySettings, Flow, Kind, Section, ShootingStatus, Status,
                                        classify_attractor, curve_test, largest_lyapunov, section_crossings,
                                        shoot_periodic_orbit, spectrum_peaks)
from shimmylib.analyses.simulate import (MAX_SAMPLES, PRESETS, SectionWindows, SweepRun, branch_amplitude, classify,
                                         cycle_branch, neighbour_cycle_ratios, neimark_sacker_velocities,
                                         poincare_section, restarts, section_windows, shimmy_flow, simulate,
                                         sweep_table, sweep_verdicts, system_sweep, torus_amplitude,
                                         torus_velocities, unstable_cycle_amplitude, velocity_sweep)
from shimmylib.runtime.fanout import fan_out
from made_results import shooting_branch, sweep_run
from toy_models import TwoFrequencies

#: The array fields of a SweepRun (its others compare with ==).
ARRAYS = ("V", "amplitude", "period", "f_1", "f_2", "lyapunov", "x_end")

FAST = ClassifySettings(t_transient=50.0, t_record=300.0, t_lyap=300.0, t_renorm=1.0, dt_sample=0.02)


# --------------------------------------------------------------------------- textbook systems
def hopf(mu: float = 1.0, omega: float = 1.0, b: float = 0.5) -> Flow:
    """Hopf normal form r' = r (mu - r^2), theta' = omega + b r^2: cycle r = sqrt(mu), period 2 pi / (omega + b mu)."""
    def fun(t, x):
        r2 = x[0] ** 2 + x[1] ** 2
        w = omega + b * r2
        return np.array([(mu - r2) * x[0] - w * x[1], w * x[0] + (mu - r2) * x[1]])

    def jac(t, x):
        X, Y = x
        r2, w = X * X + Y * Y, omega + b * (X * X + Y * Y)
        return np.array([[mu - r2 - 2 * X * X - 2 * b * X * Y, -w - 2 * X * Y - 2 * b * Y * Y],
                         [w + 2 * b * X * X - 2 * X * Y, mu - r2 - 2 * Y * Y + 2 * b * X * Y]])
    return Flow(fun, 2, jac, names=("x", "y"))


def two_oscillators(omega_1: float = 1.0, omega_2: float = math.sqrt(2.0)) -> Flow:
    """Two uncoupled unit limit cycles: a torus with frequencies omega_1, omega_2 (rad per time)."""
    a, b = hopf(omega=omega_1, b=0.0), hopf(omega=omega_2, b=0.0)
    zero = np.zeros((2, 2))
    return Flow(lambda t, x: np.concatenate([a.fun(t, x[:2]), b.fun(t, x[2:])]), 4,
                lambda t, x: np.block([[a.jac(t, x[:2]), zero], [zero, b.jac(t, x[2:])]]), names=("x1", "y1", "x2", "y2"))


def lorenz(sigma: float = 10.0, rho: float = 28.0, beta: float = 8.0 / 3.0) -> Flow:
    return Flow(lambda t, x: np.array([sigma * (x[1] - x[0]), x[0] * (rho - x[2]) - x[1], x[0] * x[1] - beta * x[2]]),
                3, lambda t, x: np.array([[-sigma, sigma, 0.0], [rho - x[2], -1.0, -x[0]], [x[1], x[0], -beta]]), names=("x", "y", "z"))


DAMPED = Flow(lambda t, x: np.array([x[1], -x[0] - 0.2 * x[1]]), 2, lambda t, x: np.array([[0.0, 1.0], [-1.0, -0.2]]), names=("x", "y"))
SPIRAL_OUT = Flow(lambda t, x: np.array([0.1 * x[0] - x[1], x[0] + 0.1 * x[1]]), 2, names=("x", "y"))


# --------------------------------------------------------------------------- generic machinery
def test_section_points_of_the_hopf_cycle_lie_on_the_unit_circle_one_period_apart():
    t, P = section_crossings(hopf(), [0.0, -1.0], (0.0, 60.0), Section("y", level=0.0, direction=1))
    assert P.shape == (2, t.size) and t.size == 15  # a quarter turn, then 14 periods of 4 pi / 3
    assert abs(t[0] - math.pi / 3) < 1e-8
    np.testing.assert_allclose(P[0], 1.0, atol=1e-7)
    np.testing.assert_allclose(P[1], 0.0, atol=1e-10)
    np.testing.assert_allclose(np.diff(t), 2 * math.pi / 1.5, rtol=1e-7)


def test_section_direction_selects_the_crossings():
    t_up, P_up = section_crossings(hopf(), [1.0, 0.0], (0.0, 30.0), Section("y", 0.0, +1))
    t_dn, P_dn = section_crossings(hopf(), [1.0, 0.0], (0.0, 30.0), Section("y", 0.0, -1))
    np.testing.assert_allclose(P_dn[0], -1.0, atol=1e-7)
    assert np.all(P_up[0] > 0) and abs(t_dn[0] - math.pi / 1.5) < 1e-7
    with pytest.raises(ValueError, match="direction"):
        Section("y", 0.0, 2)


def test_lyapunov_exponent_of_a_linear_focus_is_its_real_part():
    estimate = largest_lyapunov(DAMPED, [1.0, 0.0], 200.0, t_renorm=1.0)
    assert abs(estimate.exponent + 0.1) < 2e-3 and estimate.stderr < 0.01


def test_lyapunov_needs_a_jacobian():
    with pytest.raises(ValueError, match="Jacobian"):
        largest_lyapunov(SPIRAL_OUT, [1.0, 0.0], 10.0)


def test_spectrum_peak_of_a_sampled_sine():
    t = np.arange(0, 200, 0.05)
    f, a = spectrum_peaks(t, np.sin(2 * math.pi * 0.3183 * t) + 0.1 * np.sin(2 * math.pi * 0.9 * t))
    assert abs(f[0] - 0.3183) < 1e-3 and abs(f[1] - 0.9) < 1e-3 and a[0] == 1.0
    with pytest.raises(ValueError, match="uniformly"):
        spectrum_peaks(t[:10], t[:10])


def test_curve_test_separates_a_circle_from_a_cloud_and_finds_the_rotation():
    angle = 2 * math.pi * math.sqrt(2.0) * np.arange(60)
    circle = curve_test(np.c_[np.cos(angle), 2 * np.sin(angle), np.ones(60)])
    cloud = curve_test(np.random.default_rng(1).standard_normal((60, 3)))
    assert circle["thickness"] < 0.1 < 0.4 < cloud["thickness"]
    assert abs(circle["rotation"] - (math.sqrt(2.0) - 1.0)) < 3e-3


def test_shooting_finds_the_stable_hopf_cycle_with_its_floquet_multiplier():
    orbit = shoot_periodic_orbit(hopf(), [1.3, 0.0], Section("y", 0.0, 1), t_min=1.0, t_max=10.0)
    T = 2 * math.pi / 1.5
    assert orbit.converged and abs(orbit.period - T) < 1e-8 and abs(orbit.amplitude - 1.0) < 1e-8
    # radial multiplier of r' = r (1 - r^2) over one period: exp(-2 T)
    np.testing.assert_allclose(orbit.multipliers, [1.0, math.exp(-2 * T)], rtol=1e-6, atol=1e-9)


def test_shooting_finds_an_unstable_cycle_too():
    reverse = Flow(lambda t, x: -hopf().fun(t, x), 2, lambda t, x: -hopf().jac(t, x), names=("x", "y"))
    orbit = shoot_periodic_orbit(reverse, [1.05, 0.0], Section("y", 0.0, -1), t_min=1.0, t_max=10.0)
    assert orbit.converged and abs(orbit.x[0] - 1.0) < 1e-9
    assert orbit.multipliers[0] == pytest.approx(math.exp(2 * 2 * math.pi / 1.5), rel=1e-5)


def test_shooting_reports_failure_instead_of_raising():
    orbit = shoot_periodic_orbit(DAMPED, [1.0, 0.0], Section("y", 0.0, 1), t_min=1.0, t_max=3.0)
    assert not orbit.converged and orbit.status is ShootingStatus.NO_RETURN


def test_neimark_sacker_velocities_interpolate_the_unit_crossing():
    branch = shooting_branch([1.0, 2.0, 3.0, 4.0], [0.9, 1.1, 1.2, 0.8], [True, True, True, False])
    np.testing.assert_allclose(neimark_sacker_velocities(branch), [1.5])  # 3 -> 4 is a real multiplier


# --------------------------------------------------------------------------- classification
def test_damped_oscillator_settles_on_its_equilibrium():
    att = classify_attractor(DAMPED, [1.0, 0.0], Section("x", 0.0, 1), FAST)
    assert att.kind == "equilibrium" and att.amplitude < 1e-8 and att.frequencies == ()


def test_hopf_normal_form_gives_its_cycle_radius_and_period():
    att = classify_attractor(hopf(), [0.1, 0.0], Section("y", 0.0, 1), FAST)
    assert att.kind == "periodic"
    assert abs(att.amplitude - 1.0) < 1e-6
    assert abs(att.period - 2 * math.pi / 1.5) < 1e-6
    assert abs(att.frequencies[0] - 1.5 / (2 * math.pi)) < 1e-6


def test_two_incommensurate_oscillators_give_a_torus():
    att = classify_attractor(two_oscillators(), [0.1, 0.0, 0.1, 0.0], Section("y1", 0.0, 1), FAST)
    assert att.kind == "quasiperiodic", att.reason
    f_return, f_rot = att.frequencies
    assert abs(f_return - 1 / (2 * math.pi)) < 1e-7
    # per return the second oscillator turns by sqrt(2) cycles: rotation number sqrt(2) - 1
    assert abs(f_rot / f_return - (math.sqrt(2.0) - 1.0)) < 5e-3
    assert abs(att.lyapunov) < 1e-3


def test_lorenz_attractor_is_chaotic_with_its_known_exponent():
    settings = FAST.replace(t_record=100.0, t_lyap=300.0)
    att = classify_attractor(lorenz(), [1.0, 1.0, 1.0], Section("z", 27.0, -1), settings)
    assert att.kind == "chaotic", att.reason
    assert abs(att.lyapunov - 0.9056) < 0.05  # 0.9056: Sprott (2003), Chaos and Time-Series Analysis


def test_unstable_focus_is_divergent():
    att = classify_attractor(SPIRAL_OUT, [1.0, 0.0], Section("y", 0.0, 1), FAST)
    assert att.kind == "divergent" and math.isnan(att.amplitude)
    assert np.max(np.abs(att.x_end)) == pytest.approx(FAST.bound, rel=1e-6)


def test_slowly_decaying_motion_is_reported_undecided_not_guessed():
    slow = Flow(lambda t, x: np.array([-1e-3 * x[0] - x[1], x[0] - 1e-3 * x[1]]), 2,
                lambda t, x: np.array([[-1e-3, -1.0], [1.0, -1e-3]]), names=("x", "y"))
    att = classify_attractor(slow, [1.0, 0.0], Section("y", 0.0, 1), FAST.replace(max_extensions=1))
    assert att.kind == "undecided" and "contracting" in att.reason


def test_settings_are_validated():
    with pytest.raises(ValueError, match="t_record"):
        ClassifySettings(t_record=-1.0)
    with pytest.raises(ValueError, match="observable"):
        classify_attractor(DAMPED, [1.0, 0.0], Section("x"), FAST, observable="w")


# --------------------------------------------------------------------------- the towed wheel
P5 = paper_params(k_nl=-0.04421)


@pytest.mark.parametrize("p", [Params(), P5])
def test_shimmy_flow_is_the_exact_model(p):
    x = np.random.default_rng(2).normal(scale=0.3, size=p.n_states)
    flow = shimmy_flow(p, 3.0)
    np.testing.assert_allclose(flow.fun(0.0, x), model.vector_field(x, 3.0, p), rtol=1e-13, atol=1e-14)
    np.testing.assert_allclose(flow.jac(0.0, x), model.jacobian(x, 3.0, p), rtol=1e-13, atol=1e-14)


def test_simulate_shapes_and_input_checks():
    traj = simulate(P5, 3.0, [0.05, 0, 0, 0, 0], 10.0, dt=0.1)
    assert traj.t.shape == (101,) and traj.x.shape == (5, 101)
    with pytest.raises(ValueError, match="shape"):
        simulate(P5, 3.0, [0.05, 0, 0], 10.0)
    with pytest.raises(ValueError, match="velocity"):
        simulate(P5, -1.0, [0.05, 0, 0, 0, 0], 10.0)


def test_wheel_poincare_points_sit_on_psi_zero_with_psi_increasing():
    t, P = poincare_section(P5, 3.0, [0.05, 0, 0, 0, 0], 60.0, t_transient=10.0)
    assert P.shape == (5, t.size) and t.size > 10 and np.all(t > 10.0)
    assert np.max(np.abs(P[0])) < 1e-9 and np.all(P[1] > 0)


def test_stable_wheel_returns_to_rest():
    # V = 0.3 lies below the unstable interval [0.7467, 5.4833] of this tuning
    att = classify(P5, 0.3, [0.01, 0, 0, 0, 0], FAST.replace(t_transient=300.0, t_record=30.0))
    assert att.kind == "equilibrium", att.reason


def test_velocity_sweep_continues_from_the_last_state_and_is_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path))
    wheel, settings = Params(), FAST.replace(t_transient=60.0, t_record=60.0)
    first = velocity_sweep(wheel, [1.0, 1.1], [0.05, 0, 0], settings, progress=False)
    assert first.kind == (Kind.PERIODIC, Kind.PERIODIC) and first.x_end.shape == (2, 3)
    assert first.status == (Status.COMPLETED, Status.COMPLETED)
    again = velocity_sweep(wheel, [1.0, 1.1], [0.05, 0, 0], settings, progress=False)
    assert len(list(tmp_path.glob("velocity_sweep/*.npz"))) == 1
    assert isinstance(again, SweepRun) and (again.kind, again.status) == (first.kind, first.status)
    for field in ARRAYS:  # read back from the cache as it was computed
        np.testing.assert_array_equal(getattr(again, field), getattr(first, field), err_msg=field)
    single = classify(wheel, 1.1, first.x_end[0], settings.replace(t_transient=settings.t_transient / 3))
    assert single.amplitude == pytest.approx(first.amplitude[1], rel=1e-12)


def test_cycle_branch_of_the_wheel_loses_stability_through_a_complex_pair():
    # k_nl = -0.04421: the sweeps find a torus at V = 1.6 and a stable cycle at V = 1.2
    settled = simulate(P5, 1.2, [0.05, 0, 0, 0, 0], 300.0).x_last
    branch = cycle_branch(P5, [1.2, 1.6], settled, progress=False, use_cache=False)
    assert branch.converged.all() and list(branch.stable) == [True, False]
    assert branch.mu_complex.all() and neimark_sacker_velocities(branch).size == 1


# --------------------------------------------------------------------------- issue 14: hangs and bad input
P14 = paper_params(k_nl=-0.05)


def test_a_stiff_wheel_run_switches_to_bdf_and_agrees_with_radau():
    """Issue 14 item 3: alpha' reaches -4 rad, sigma falls to ~1e-8 and the explicit solver used to crawl."""
    traj = simulate(P14, 2.0, [1.5, 0, 0, 0, 0], 1.0, bound=20.0)
    assert traj.status is Status.COMPLETED and traj.t_stiff is not None and traj.n_steps < 5000
    flow = shimmy_flow(P14, 2.0)
    ref = solve_ivp(flow.fun, (0.0, 1.0), [1.5, 0, 0, 0, 0], method="Radau", jac=flow.jac, rtol=1e-9, atol=1e-11)
    np.testing.assert_allclose(traj.x_last, ref.y[:, -1], rtol=1e-5, atol=1e-6)


def test_a_blow_up_of_the_tyre_lag_is_divergent_within_the_budget():
    att = classify(P14, 2.0, [3, 0, 0, 0, 0], "test")  # used to run past 60 s
    assert att.kind == Kind.DIVERGENT and att.status is Status.DIVERGED
    assert PRESETS["test"].classify.max_seconds < math.inf


def test_end_time_is_finite_or_the_run_is_budgeted():
    for t_end in (math.inf, math.nan, 0.0, -1.0):
        with pytest.raises(ValueError, match="t_end"):
            simulate(P14, 2.0, [0.05, 0, 0, 0, 0], t_end)
    long = simulate(P14, 2.0, [0.05, 0, 0, 0, 0], 1e300, budget=Budget(max_steps=200))
    assert long.status is Status.BUDGET_EXCEEDED and long.n_steps == 200 and not long.success


@pytest.mark.parametrize("dt, match", [(100.0, "dt"), (0.0, "dt"), (-0.1, "dt"), (1e-9, "MAX_SAMPLES")])
def test_output_step_is_checked_before_anything_is_allocated(dt, match):
    with pytest.raises(ValueError, match=match):
        simulate(P14, 2.0, [0.05, 0, 0, 0, 0], 10.0, dt=dt)
    assert 10.0 / 1e-9 > MAX_SAMPLES


def test_a_start_outside_the_escape_box_is_divergent_at_t0():
    traj = simulate(P14, 2.0, [30.0, 0, 0, 0, 0], 1.0, bound=20.0, dt=0.1)
    assert traj.diverged and traj.status is Status.DIVERGED and traj.t.tolist() == [0.0]


def test_a_failed_poincare_run_says_so():
    crossings = poincare_section(P14, 2.0, [1e6, 0, 0, 0, 0], 10.0)
    assert crossings.status is not Status.COMPLETED and not crossings.status is Status.EVENT
    t, P = crossings  # unpacks as before
    assert P.shape == (5, t.size)


def test_classifier_settings_refuse_a_negative_number_of_extensions():
    with pytest.raises(ValueError, match="max_extensions"):
        classify(P14, 2.0, [0.05, 0, 0, 0, 0], PRESETS["test"].classify.replace(max_extensions=-1))


def test_torus_bookkeeping_of_sweeps():
    """Tori, their amplitudes and the neighbouring-cycle ratios read off synthetic sweep records."""
    kinds = ["equilibrium", "periodic", "quasiperiodic", "quasiperiodic", "periodic"]
    up = sweep_run([1.0, 2.0, 3.0, 4.0, 5.0], kinds, [0, 0.2, 0.3, 0.5, 0.4])
    down = sweep_run(up.V[::-1], kinds[::-1], up.amplitude[::-1] * 1.1)
    assert torus_velocities([up, down]).tolist() == [3.0, 4.0]
    assert torus_amplitude([up, down], 4.0) == pytest.approx(0.55)  # the larger of the two sweeps
    assert np.isnan(torus_amplitude([up], 1.0))
    assert neighbour_cycle_ratios(up) == [(pytest.approx(1.5), 3.0, 2.0), (pytest.approx(1.25), 4.0, 5.0)]
    branch = shooting_branch([2.0, 3.0, 4.0], amplitude=[0.1, 0.2, 0.4], converged=[True, True, False])
    assert branch_amplitude(branch, 2.5) == pytest.approx(0.15)
    assert np.isnan(branch_amplitude(branch, 3.5)) and np.isnan(branch_amplitude(None, 2.0))


def test_velocity_sweeps_fanned_out_give_the_serial_results_in_order(tmp_path, monkeypatch):
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path))
    settings = FAST.replace(t_transient=40.0, t_record=40.0)
    calls = [dict(p=Params(), V=V, x0=[0.05, 0, 0], settings=settings, use_cache=False, progress=False)
             for V in ([1.0, 1.1], [1.3])]
    parallel = fan_out(velocity_sweep, calls, jobs=2)
    for call, ours in zip(calls, parallel):
        serial = velocity_sweep(**call)
        assert list(ours.V) == list(call["V"]) and ours.kind == serial.kind
        np.testing.assert_array_equal(ours.amplitude, serial.amplitude)


# --------------------------------------------------------------------------- chapter 5's torus tools, any system
def two_oscillators_on(mu_2: float, omega_2: float = math.sqrt(2.0)) -> Flow:
    """The unit cycle (period 2 pi) next to a second oscillator r' = r (mu_2 - r^2) centred at
    (x_2, x_3) = (2, 0): a torus for mu_2 > 0, the cycle alone (the second one dying out) for mu_2 < 0."""
    a, b, centre = hopf(omega=1.0, b=0.0), hopf(mu=mu_2, omega=omega_2, b=0.0), np.array([2.0, 0.0])
    zero = np.zeros((2, 2))
    return Flow(lambda t, x: np.concatenate([a.fun(t, x[:2]), b.fun(t, x[2:] - centre)]), 4,
                lambda t, x: np.block([[a.jac(t, x[:2]), zero], [zero, b.jac(t, x[2:] - centre)]]),
                names=("x1", "y1", "x2", "y2"))


def test_section_windows_keep_the_spread_of_a_torus_and_lose_that_of_a_dying_second_frequency():
    # on the torus (mu_2 = 0.25) each return to the section x_1 = 0 samples the second cycle, of radius
    # 1/2, at an irrational angle: the spread of x_2 is nearly its diameter 1 and never more
    flow_at = lambda V: two_oscillators_on(V - 1.0)
    torus = section_windows(flow_at, [1.25], [0.5, 0.0, 2.1, 0.0], 60.0, 200.0, section=Section("y1", 0.0, 1),
                            coordinate="x2")
    assert torus.completed and torus.spread.shape == (3,)
    assert np.all((torus.spread > 0.97) & (torus.spread < 1.0 + 1e-6)), torus.spread
    assert torus.torus() and 0.97 < torus.limit() < 1.0 + 1e-6
    # a path: the torus reached at V = 1.25, then followed to V = 0.9, where the second frequency dies
    dying = section_windows(flow_at, [1.25, 0.9], [0.5, 0.0, 2.1, 0.0], 60.0, 200.0, section=Section("y1", 0.0, 1),
                            coordinate="x2")
    assert dying.completed and dying.spread[-1] < 1e-3 and not dying.torus()
    with pytest.raises(ValueError, match="V_path"):
        section_windows(flow_at, [], [0.5, 0, 0, 0], 1.0, 1.0)
    with pytest.raises(ValueError, match="t_window"):
        section_windows(flow_at, [1.2], [0.5, 0, 0, 0], 1.0, -1.0)


def test_window_limit_sums_geometrically_shrinking_changes():
    """Aitken's extrapolation is exact on L + c r^j: the limit L, whatever c and 0 < r < 1."""
    spread = 0.3 + 0.2 * 0.5 ** np.arange(3)
    w = SectionWindows(spread, np.ones(3), True)
    assert w.limit() == pytest.approx(0.3) and w.torus()
    decaying = SectionWindows(0.2 * 0.5 ** np.arange(3), np.ones(3), True)  # limit 0: no torus
    assert decaying.limit() == pytest.approx(0.0, abs=1e-12) and not decaying.torus()
    assert not SectionWindows(spread, np.array([1.0, 0.6, 0.2]), True).torus()  # drifting towards rest
    assert not SectionWindows(spread, np.ones(3), False).torus()


def test_unstable_cycle_amplitude_reads_the_branch_up_to_its_first_fold():
    @dataclass
    class Branch:
        V: np.ndarray
        amplitude: np.ndarray

    b = Branch(np.array([1.0, 2.0, 3.0, 2.5, 2.0]), np.array([0.0, 0.2, 0.4, 0.6, 0.8]))
    assert unstable_cycle_amplitude(b, 2.5) == pytest.approx(0.3)  # rising part, not the 0.6 after the fold
    assert math.isnan(unstable_cycle_amplitude(b, 3.5)) and math.isnan(unstable_cycle_amplitude(b, 0.5))


def test_sweep_table_marks_disagreements_between_the_sweeps():
    up = sweep_run([1.0, 2.0], ["periodic", "quasiperiodic"])
    down = sweep_run([2.0, 1.0], ["quasiperiodic", "equilibrium"])
    assert sweep_verdicts([up, down], 1.0) == "P / E" and sweep_verdicts([up, down], 2.0) == "**Q**"
    assert sweep_verdicts([up], 3.0) == "-"
    table = sweep_table({-0.1: [up, down]}, [1.0, 2.0]).splitlines()
    assert table == ["| $V$ | $k_\\mathrm{nl} = -0.1$ |", "|---|---|", "| 1.00 | P / E |", "| 2.00 | **Q** |"]


def test_a_sweep_restarts_from_its_seed_after_rest_divergence_or_a_bad_state():
    seed = 0.05
    assert restarts("periodic", np.array([0.5, 0.0]), seed) is False
    assert restarts("equilibrium", np.array([1e-6, 0.0]), seed)  # closer to rest than the seed
    assert restarts("divergent", np.array([5.0, 0.0]), seed)
    assert restarts("periodic", np.array([np.nan, 1.0]), seed)


def test_system_sweep_checks_its_inputs():
    S = TwoFrequencies().system
    with pytest.raises(ValueError, match="par"):
        system_sweep(S, [[2.5]], [2.5, 2.6], [0.1, 0, 0, 0])
    with pytest.raises(ValueError, match="observable"):
        system_sweep(S, [[2.5]], [2.5], [0.1, 0, 0, 0], observable="w")


def test_system_sweep_of_the_wheel_system_is_the_wheel_sweep():
    """The same sweep through the generic path (the model's System and parameter vector, the section and
    amplitude on psi = state 0) and through the wheel's: identical runs, kinds and end states."""
    wheel, settings = Params(), FAST.replace(t_transient=60.0, t_record=60.0)
    V, x0 = np.array([1.0, 1.1]), [0.05, 0.0, 0.0]
    ours = velocity_sweep(wheel, V, x0, settings, progress=False, use_cache=False)
    par = [[v, *model.parameter_values(wheel).values()] for v in V]
    generic = system_sweep(model.system(3), par, V, x0, settings, progress=False, use_cache=False)
    assert ours.kind == (Kind.PERIODIC, Kind.PERIODIC) and generic.kind == ours.kind
    for key in ("amplitude", "period", "x_end"):
        np.testing.assert_array_equal(getattr(ours, key), getattr(generic, key), err_msg=key)
