"""Property-based fault campaign over the public entry points (issue 14, "make the campaign permanent").

Every call with valid input gives a finite, self-consistent result; every call with invalid input
raises :class:`TypeError` or :class:`ValueError` naming the argument; no integration runs past its
budget (checked on the step count and on the verdict a time budget gives, never on a clock).

* ``Params`` / ``Absorber``: valid fields construct and are stored as floats; each bad value of each
  field is refused naming the field.
* ``stability.unstable_intervals`` against a dense eigenvalue scan (an independent method), and
  ``stability.is_stable`` against the eigenvalues; bad velocities are refused naming V.
* ``hopf.hopf_points``: never refuses a valid set (undamped and nearly undamped absorbers included)
  unless the Jacobian at a Hopf speed has an eigenvalue at rounding level (a zero-Hopf point to double
  precision, checked on the eigenvalues);
  each point has an eigenvalue pair on the imaginary axis at ``+-i omega``, and is an end of an
  unstable interval when the rest of the spectrum is stable; every end of a certified interval set
  where a complex pair crosses is a Hopf point.
* ``simulate.simulate`` with small budgets, valid and invalid times, steps and initial states.
* ``tuning.optimise_absorber`` on a small grid: the result reproduces its own objective.
* ``limit_cycles.cycles_from_hopf`` from a Hopf point with tiny settings, and its misuse.
* Issue 22: every public entry point of ``shimmylib.models``, ``analyses.delay_stability``,
  ``analyses.tyre_study`` and ``analyses.integrity`` -- valid input against closed forms or an independent computation (the
  characteristic function's conjugate symmetry, exact stencils, Hurwitz speeds, a finite-difference
  Jacobian, the Hurwitz intervals, the field at the static equilibria), and each bad value of each
  checked argument (the table ``CALLS``) refused with an error whose message names the argument;
  a test finds those entry points by introspection and fails on one that no property covers.

Example budgets: the profile ``quick`` (default; what ``make test`` runs, derandomized, the whole
module in well under a minute) and ``fuzz`` (``HYPOTHESIS_PROFILE=fuzz``, ``make fuzz``): 10,000
examples for each cheap property; the properties that integrate or continue (one example costs
0.1-2 s) run 10,000 / ``COST`` examples, ``COST`` given at each test.
Failures found in another helper's area are recorded in ``/work/notes/fuzz_findings.md`` with the
smallest example and marked ``xfail(strict=False)`` until fixed.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, example, given, note, settings
from hypothesis import strategies as st

from shimmylib import Absorber, Params
from shimmylib.analyses import hopf, limit_cycles, simulate, stability, tuning
from shimmylib.engines.intervals import IntervalSet
from shimmylib.engines.dynamics import Budget, Status
from shimmylib.models import wheels as wheel_models
from shimmylib.models.paper import paper_params

settings.register_profile("quick", max_examples=25, deadline=None, derandomize=True, database=None,
                          suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("fuzz", max_examples=10_000, deadline=None, print_blob=True,
                          suppress_health_check=[HealthCheck.too_slow])
PROFILE = os.environ.get("HYPOTHESIS_PROFILE", "quick")
BASE = settings.get_profile(PROFILE if PROFILE in ("quick", "fuzz") else "quick")
FUZZ = PROFILE == "fuzz"


def examples(cost: int, quick: int) -> settings:
    """Settings for a property: ``quick`` examples normally, 10,000 / ``cost`` under ``fuzz``."""
    return settings(BASE, max_examples=max(10_000 // cost, 1) if FUZZ else quick)


# --------------------------------------------------------------------------- strategies
def positive(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Log-uniform floats in ``[lo, hi]``."""
    return st.floats(math.log(lo), math.log(hi)).map(math.exp)


def nonneg(lo: float, hi: float) -> st.SearchStrategy[float]:
    """Like :func:`positive`, or exactly zero a fifth of the time (undamped cases)."""
    return st.one_of(st.just(0.0), positive(lo, hi), positive(lo, hi), positive(lo, hi), positive(lo, hi))


absorbers = st.builds(Absorber, k_a=positive(1e-3, 10.0), c_a=nonneg(1e-5, 1.0), I_a=positive(1e-3, 1.0),
                      k_nl=st.floats(-1.0, 1.0))
wheels = st.builds(Params, I_z=positive(0.05, 5.0), m=positive(0.1, 10.0), c_psi=nonneg(1e-4, 1.0),
                   k_psi=nonneg(1e-2, 1e3), sigma0=positive(0.05, 5.0), e=positive(0.01, 3.0), a=nonneg(0.01, 1.0),
                   absorber=st.one_of(st.none(), absorbers, absorbers))

NUMERIC = {"I_z": "pos", "m": "pos", "c_psi": "nonneg", "k_psi": "nonneg", "sigma0": "pos", "e": "any", "a": "nonneg",
           "B": "any", "C": "any", "D": "any", "E": "any", "Bt": "any", "Ct": "any", "Dt": "any", "Et": "any"}
ABSORBER = {"k_a": "pos", "c_a": "nonneg", "I_a": "pos", "k_nl": "any"}
NOT_REAL = [None, "abc", "1.0", True, np.bool_(False), 1 + 2j, [1.0], np.array([1.0, 2.0]), object()]
NOT_FINITE = [math.nan, math.inf, -math.inf, np.float32("nan"), np.float64("inf")]


def bad_values(rule: str) -> st.SearchStrategy:
    """Values a field with sign ``rule`` must refuse."""
    options = [st.sampled_from(NOT_REAL), st.sampled_from(NOT_FINITE)]
    if rule == "pos":
        options.append(st.sampled_from([0.0, -0.0, -1.0, np.int64(-1), np.float32(-2.5), -1e-300]))
    if rule == "nonneg":
        options.append(st.sampled_from([-1.0, np.int64(-1), np.float32(-2.5), -1e-300]))
    return st.one_of(*options)


# --------------------------------------------------------------------------- construction
@examples(cost=1, quick=50)
@given(wheels)
def test_valid_parameters_construct_as_floats(p):
    for name in NUMERIC:
        assert type(getattr(p, name)) is float and math.isfinite(getattr(p, name))
    if p.absorber is not None:
        assert all(type(getattr(p.absorber, k)) is float for k in ABSORBER)
    assert p.replace(e=p.e) == p


@examples(cost=1, quick=60)
@given(st.data())
def test_invalid_fields_are_refused_naming_the_field(data):
    owner = data.draw(st.sampled_from(["Params", "Absorber"]))
    table = NUMERIC if owner == "Params" else ABSORBER
    name = data.draw(st.sampled_from(sorted(table)))
    value = data.draw(bad_values(table[name]))
    note(f"{owner}({name}={value!r})")
    with pytest.raises((TypeError, ValueError)) as err:
        if owner == "Params":
            Params(**{name: value})
        else:
            Absorber(**({"k_a": 0.4, "c_a": 0.01} | {name: value}))
    assert name in str(err.value)


# --------------------------------------------------------------------------- stability vs eigenvalues
V_SCAN = np.geomspace(1e-3, 1e4, 600)


def growth(p: Params, V: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Largest real part of the eigenvalues and the largest modulus, at each V (a dense scan)."""
    lam = stability.eigenvalues(p, V)
    return lam.real.max(axis=-1), np.abs(lam).max(axis=-1)


def inside(intervals, V: np.ndarray) -> np.ndarray:
    out = np.zeros(V.shape, bool)
    for lo, hi in intervals:
        out |= (V > lo) & (V < hi)
    return out


def near_an_end(intervals, V: np.ndarray, rtol: float = 1e-3) -> np.ndarray:
    ends = np.array([x for iv in intervals for x in iv if 0 < x < np.inf])
    if ends.size == 0:
        return np.zeros(V.shape, bool)
    return np.min(np.abs(np.log(V[:, None] / ends[None, :])), axis=1) < rtol


ISSUE_14_UNDAMPED = Params(c_psi=0.0003699161390179889, k_psi=0.07542434585283696, sigma0=0.08061417146598328,
                           e=0.13871159081489337, absorber=Absorber(k_a=0.06454640096125677, c_a=0.0,
                                                                    I_a=0.37619887941609564, k_nl=-0.38328287508855463))


@examples(cost=1, quick=40)
@given(wheels)
@example(ISSUE_14_UNDAMPED)
def test_unstable_intervals_agree_with_a_dense_eigenvalue_scan(p):
    certified = stability.UnstableSet.of(p)
    U = certified.intervals
    assert U == stability.unstable_intervals(p)
    note(f"{p!r} -> {list(U)} {certified.status!r}")
    assert all(0.0 <= lo < hi for lo, hi in U) and all(a[1] <= b[0] for a, b in zip(U, U[1:]))
    assert all(math.isfinite(lo) for lo, _ in U)
    if certified.status == stability.Certificate.FAILED:
        return  # the result says it is not to be trusted: that is the documented outcome
    rate, size = growth(p, V_SCAN)
    clear = np.abs(rate) > 1e-6 * size  # eigenvalues clear of rounding: the scan's verdict is sure
    check = clear & ~near_an_end(U, V_SCAN)
    np.testing.assert_array_equal(inside(U, V_SCAN)[check], (rate > 0)[check])


@examples(cost=1, quick=40)
@given(wheels, st.lists(positive(1e-3, 1e4), min_size=1, max_size=20))
def test_is_stable_agrees_with_the_eigenvalues(p, V):
    V = np.array(V)
    verdict = stability.is_stable(p, V)
    assert verdict.shape == V.shape and verdict.dtype == bool
    rate, size = growth(p, V)
    clear = np.abs(rate) > 1e-6 * size
    np.testing.assert_array_equal(verdict[clear], (rate < 0)[clear])


@examples(cost=1, quick=30)
@given(st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -1.0, -1e-300, None, "abc", True, 1j,
                        [1.0, math.nan], np.array([0.5, -2.0])]))
def test_bad_velocities_are_refused_naming_V(V):
    p = paper_params(k_nl=-0.05)
    for call in (stability.is_stable, stability.eigenvalues):
        with pytest.raises((TypeError, ValueError), match="V"):
            call(p, V)


# --------------------------------------------------------------------------- Hopf points
# undamped and nearly undamped absorbers as often as damped ones (issue 22: most c_a = 0 sets were refused)
undamped_absorbers = st.builds(Absorber, k_a=positive(1e-3, 10.0),
                               c_a=st.one_of(st.just(0.0), positive(1e-9, 1e-5), positive(1e-5, 1.0)),
                               I_a=positive(1e-3, 1.0), k_nl=st.floats(-1.0, 1.0))
hopf_wheels = st.builds(Params, I_z=positive(0.05, 5.0), m=positive(0.1, 10.0), c_psi=nonneg(1e-4, 1.0),
                        k_psi=nonneg(1e-2, 1e3), sigma0=positive(0.05, 5.0), e=positive(0.01, 3.0),
                        a=nonneg(0.01, 1.0), absorber=st.one_of(st.none(), undamped_absorbers, undamped_absorbers))
ISSUE_22_UNDAMPED = Params(c_psi=0.06495414142747136, k_psi=44.23139064757621, sigma0=0.9514682329137469,
                           e=1.2245579974160763, absorber=Absorber(k_a=0.07219780890659085, c_a=0.0,
                                                                   I_a=0.026362920375552365, k_nl=0.02826923684647631))
# no steering stiffness or damping: a Hopf point at V = 5.8e-13 beside a real eigenvalue of -1.2e-11, which
# has only five correct digits of its own (it was refused when every eigenvalue had to have six); with
# c_a below about 1e-11 that eigenvalue keeps fewer than three digits and the set is refused (test_hopf)
# two pairs crossing 7e-4 apart in V, each at its own root of Delta (the second was taken as a double Hopf
# point of the first root and refused for being off the axis there)
# c_psi = 0: a root of Delta at V = 8.5e-15 beside a real eigenvalue at 3e-15 of the spectral radius (refused)
ZERO_HOPF = Params(I_z=1.0, m=7.38905609893065, c_psi=0.0, k_psi=1.0, sigma0=1.0, e=1.0644944589178593, a=1.0,
                   absorber=Absorber(k_a=1.0, c_a=2.2603294069810542e-06, I_a=0.0024787521766663585, k_nl=0.0))
CLOSE_CROSSINGS = Params(I_z=1.2840254166877414, m=0.1353352832366127, c_psi=0.2450605392455259,
                         k_psi=5.0784190371800815, sigma0=1.0, e=1.0, a=1.0,
                         absorber=Absorber(k_a=math.e, c_a=5.829466373086881e-05, I_a=1.0, k_nl=0.0))
FREE_STEERING = Params(I_z=1.0, m=1.0, c_psi=0.0, k_psi=0.0, sigma0=1.0, e=math.exp(-3.0), a=0.0,
                       absorber=Absorber(k_a=1.0, c_a=math.exp(-19.0), I_a=1.0, k_nl=0.0))


def _singular_at_a_root(p: Params) -> bool:
    """Whether at some root V of Delta_{n-1} the Jacobian has an eigenvalue within 1e-9 of the spectral
    radius from zero: a zero-Hopf point to double precision (no steering stiffness at V ~ 1e-14), where
    the normal form's A^{-1} has no correct digits and hopf_points may refuse the set."""
    for V in stability.real_roots(stability.boundary_polynomials(p)[1]):
        if np.isfinite(V):
            lam = stability.eigenvalues(p, V)
            if np.abs(lam).min() <= 1e-9 * np.abs(lam).max():
                return True
    return False


@examples(cost=2, quick=25)
@given(hopf_wheels)
@example(ISSUE_22_UNDAMPED)
@example(FREE_STEERING)
@example(CLOSE_CROSSINGS)
@example(ZERO_HOPF)
def test_hopf_points_are_interval_ends_with_a_pair_on_the_axis(p):
    U = stability.UnstableSet.of(p)
    assume(U.status != stability.Certificate.FAILED)
    try:
        points = hopf.hopf_points(p)
    except ValueError as exc:  # warranted only where double precision cannot resolve the spectrum (below)
        assert _singular_at_a_root(p), f"hopf_points refused a valid parameter set {p!r} ({U.status!r}): {exc}"
        return
    ends = np.array([x for x in U.intervals.ends if x > 0])
    a0_roots = stability.real_roots(stability.boundary_polynomials(p)[0])
    for x in ends if U.status == stability.Certificate.CERTIFIED else ():  # each certified crossing of a pair
        note(f"{p!r}: interval end {x!r}; Hopf V {[h.V for h in points]}")
        assert np.any(np.isclose(x, a0_roots, rtol=1e-9)) or any(abs(h.V - x) <= 1e-9 * x for h in points)
    for h in points:
        note(f"{p!r}: Hopf V={h.V!r} omega={h.omega!r}; interval ends {ends}")
        assert math.isfinite(h.V) and h.V > 0 and math.isfinite(h.omega) and h.omega > 0
        assert math.isfinite(h.l1) and h.criticality is hopf.HopfCriticality.of(h.l1)
        lam = stability.eigenvalues(p, h.V)
        k = np.argmin(np.abs(lam - 1j * h.omega))
        assert abs(lam[k] - 1j * h.omega) < 1e-6 * np.abs(lam).max()
        others = np.delete(lam, [k, np.argmin(np.abs(lam + 1j * h.omega))])
        if np.all(others.real < -1e-6 * np.abs(lam).max()):  # the only critical pair: stability changes
            assert ends.size and np.min(np.abs(ends / h.V - 1.0)) < 1e-6
    assert [h.V for h in points] == sorted(h.V for h in points)


# --------------------------------------------------------------------------- simulation with budgets
PAPER = paper_params(k_nl=-0.05)


@examples(cost=50, quick=6)
@given(V=positive(0.1, 20.0), x0=st.lists(st.floats(-3.0, 3.0), min_size=5, max_size=5),
       t_end=st.one_of(positive(0.1, 10.0), st.sampled_from([1e300])),
       dt=st.one_of(st.none(), positive(1e-3, 1.0)), max_steps=st.integers(50, 3000),
       method=st.sampled_from(["DOP853", "RK45", "Radau", "BDF"]))
@example(V=1.0, x0=[0.0] * 5, t_end=1e300, dt=None, max_steps=621, method="DOP853")  # found by make fuzz
def test_simulate_returns_a_verdict_within_its_budget(V, x0, t_end, dt, max_steps, method):
    budget = Budget(max_steps=max_steps, max_seconds=5.0)
    note(f"simulate(PAPER, {V!r}, {x0!r}, {t_end!r}, dt={dt!r}, method={method!r}, budget={budget!r})")
    try:
        run = simulate.simulate(PAPER, V, x0, t_end, dt=dt, method=method, bound=20.0, budget=budget)
    except ValueError as exc:  # only a dt that does not fit t_end may be refused here
        assert dt is not None and "dt" in str(exc)
        return
    assert isinstance(run.status, Status)
    assert run.n_steps <= max_steps
    assert run.t.ndim == 1 and run.x.shape == (PAPER.n_states, run.t.size) and run.t.size >= 1
    assert np.all(np.isfinite(run.t)) and np.all(np.diff(run.t) > 0) and run.t[0] == 0.0
    assert np.all(np.isfinite(run.x)) and np.all(np.isfinite(run.x_last))
    assert run.t[-1] <= t_end and run.t_last <= t_end
    if run.status is Status.COMPLETED:
        assert run.t_last == pytest.approx(t_end, rel=1e-12)
    if run.status is Status.DIVERGED:  # left the box, or the field stopped being finite, before t_end
        assert run.t_last < t_end
    if t_end == 1e300 and run.status is Status.COMPLETED:
        # never a silent endless run: only a run at rest may step to the end of time -- from the straight
        # run x0 = 0 the exact solution is x = 0 for all t, and every method reaches 1e300 in a few
        # hundred growing steps (make fuzz found it; the property refused it)
        assert np.max(np.abs(tw.vector_field(run.x_last, V, PAPER))) <= 1e-9


BAD_SIMULATE = {"dt": [0.0, -0.1, math.nan, math.inf, 100.0, 1e-9],
                "t_end": [0.0, -1.0, math.nan, math.inf],
                "x0": [[0.1, 0.0], [math.nan, 0, 0, 0, 0], [0.0] * 6, [[0.0] * 5]],
                "V": [0.0, -1.0, math.nan, math.inf, None, "abc"]}
BAD_BUDGET = [dict(max_steps=0), dict(max_steps=-1), dict(max_steps=2.5), dict(max_seconds=0.0),
              dict(max_seconds=math.nan)]


def _refused(arg: str, value) -> None:
    kwargs = {"V": 2.0, "x0": [0.05, 0, 0, 0, 0], "t_end": 10.0}
    with pytest.raises((TypeError, ValueError)) as err:
        if arg in ("max_steps", "max_seconds"):
            Budget(**{arg: value})
        elif arg == "dt":
            simulate.simulate(PAPER, **kwargs, dt=value)
        else:
            simulate.simulate(PAPER, **(kwargs | {arg: value}))
    assert arg in str(err.value)


@examples(cost=1, quick=40)
@given(st.one_of(*(st.tuples(st.just(k), st.sampled_from(v)) for k, v in BAD_SIMULATE.items()),
                 st.sampled_from(BAD_BUDGET).map(lambda b: next(iter(b.items())))))
def test_simulate_refuses_bad_arguments_naming_them(bad):
    note(f"{bad[0]}={bad[1]!r}")
    _refused(*bad)


@pytest.mark.parametrize("arg, value", [("dt", "abc"), ("t_end", None), ("t_end", "abc"), ("x0", "abc"),
                                        ("max_steps", True), ("max_seconds", "1")])
def test_simulate_refuses_non_numeric_arguments_naming_them(arg, value):
    _refused(arg, value)


# --------------------------------------------------------------------------- tuning
@examples(cost=200, quick=2)
@given(I_a=positive(0.005, 0.2), e=positive(0.3, 2.0), objective=st.sampled_from(["v_max", "width"]))
def test_the_tuning_optimum_reproduces_its_own_objective(I_a, e, objective):
    p = Params(e=e)
    note(f"optimise_absorber(Params(e={e!r}), {objective!r}, I_a={I_a!r}, n_k=16, n_c=16)")
    best = tuning.optimise_absorber(p, objective, I_a=I_a, n_k=16, n_c=16)
    assert best.k_a > 0 and best.c_a > 0 and best.I_a == I_a
    assert isinstance(best.on_edge, bool)
    (k_lo, k_hi), (c_lo, c_hi) = best.box
    assert k_lo <= best.k_a <= k_hi and c_lo <= best.c_a <= c_hi
    again = stability.UnstableSet.of(best.params(p)).objective(objective)
    assert again == pytest.approx(best.value, rel=1e-6, abs=max(best.tolerance, 1e-9)) or best.kind is tuning.OptimumKind.JUMP
    assert best.value <= best.grid_value * (1 + 1e-9) + 1e-12


# --------------------------------------------------------------------------- continuation from a Hopf point
@examples(cost=100, quick=3)
@given(k_nl=st.floats(-0.2, 0.1), e=st.floats(0.6, 1.4), which=st.integers(0, 1))
def test_a_cycle_branch_starts_at_its_hopf_point(k_nl, e, which):
    p = paper_params(k_nl=k_nl, e=e)
    points = hopf.hopf_points(p)
    assume(len(points) > which)
    hp = points[which]
    note(f"cycles_from_hopf(Params(e={e!r}, k_nl={k_nl!r}), hopf #{which} at V={hp.V!r}, max_steps=6)")
    b = limit_cycles.cycles_from_hopf(p, hp, (0.5 * hp.V, 2.0 * hp.V), "test", max_steps=6)
    assert np.all(np.isfinite(b.V)) and np.all(np.isfinite(b.amplitude)) and np.all(b.amplitude >= 0)
    assert b.V.size >= 1 and np.all((b.V > 0.5 * hp.V * (1 - 1e-9)) & (b.V < 2.0 * hp.V * (1 + 1e-9)))
    assert abs(b.V[0] / hp.V - 1.0) < 0.05 and b.amplitude[0] < 0.1
    assert np.all(np.isfinite(b.period)) and np.all(b.period > 0)


@examples(cost=20, quick=12)
@given(misuse=st.sampled_from([dict(ntsst=80), dict(adapt_every=-1), dict(ds=-0.02), dict(amplitude0=-1e-3),
                               dict(amplitude0=math.nan), dict(amplitude0=0.0), dict(max_steps=2.5),
                               dict(max_steps=-3)]))
def test_cycles_from_hopf_refuses_bad_settings_naming_them(misuse):
    hp = hopf.hopf_points(PAPER)[0]
    name = next(iter(misuse))
    note(f"cycles_from_hopf(PAPER, hopf #0, (0.05, 10), 'test', **{misuse!r})")
    with pytest.raises((TypeError, ValueError), match=name):
        limit_cycles.cycles_from_hopf(PAPER, hp, (0.05, 10.0), "test", **misuse)


def test_cycles_from_hopf_refuses_a_hopf_point_of_another_parameter_set():
    other = hopf.hopf_points(paper_params(k_nl=-0.05, e=0.5))[0]
    with pytest.raises(ValueError, match="hopf_point"):
        limit_cycles.cycles_from_hopf(PAPER, other, (0.01, 10.0), "test", max_steps=3)


# =========================================================================== issue 22: the tyre models and analyses
# Every public entry point of ``shimmylib.models``, ``analyses.delay_stability`` and ``analyses.tyre_study``:
# valid input gives a finite result (or the documented status / NaN / inf), checked against a closed
# form or an independent computation where one is cheap; invalid input raises TypeError / ValueError
# whose message names the argument (a word of the message, not a substring); any other exception, and
# any refusal of a valid input, fails.
import re  # noqa: E402

from shimmylib.analyses import delay_stability as ds  # noqa: E402
from shimmylib.analyses import abscissa as ab  # noqa: E402
from shimmylib.analyses import integrity  # noqa: E402
from shimmylib.analyses import tyre_study as ts  # noqa: E402
from shimmylib.analyses import robust_search as rs  # noqa: E402
from shimmylib.engines.delay import RootStatus, central_derivative  # noqa: E402
from shimmylib.models import brush_tyre as bt  # noqa: E402
from shimmylib.models import parameters as prm  # noqa: E402
from shimmylib.models import rigid_wheel as rw  # noqa: E402
from shimmylib.models import towed_wheel as tw  # noqa: E402
from shimmylib.models import tyre as mf  # noqa: E402
from shimmylib.models.wheel_model import check_model, check_model_argument  # noqa: E402
from shimmylib.engines.basins.lim import DynIn  # noqa: E402
from shimmylib.engines.continuation import CycleRecord, PointKind, StopReason  # noqa: E402

tyres = st.builds(bt.BrushTyre, a=positive(0.05, 1.0), sigma=nonneg(0.05, 3.0), k=positive(0.5, 50.0),
                  mu_Fz=positive(0.1, 5.0))
struts = st.builds(rw.RigidStrut, k_y=positive(0.1, 100.0), c_y=nonneg(1e-3, 10.0), m_y=nonneg(1e-3, 1.0),
                   mu_Fz=positive(0.1, 5.0))
speeds = positive(1e-2, 1e3)
damped = st.builds(Absorber, k_a=positive(1e-2, 10.0), c_a=positive(1e-3, 1.0), I_a=positive(1e-2, 1.0),
                   k_nl=st.floats(-1.0, 1.0))
#: wheels with an absorber (every model of the tyre study carries the NLTVA), near Table 1's scales
tuned_wheels = st.builds(Params, c_psi=positive(1e-3, 1.0), k_psi=positive(1.0, 100.0), e=positive(0.3, 2.0),
                         absorber=damped)


def names_the_argument(err: BaseException, name: str) -> bool:
    return re.search(rf"(?<![A-Za-z0-9_]){re.escape(name)}(?![A-Za-z0-9_])", str(err)) is not None


def assert_finite(value) -> None:
    """Every number in ``value`` (arrays, sequences, dicts, dataclasses) is finite."""
    if isinstance(value, dict):
        for v in value.values():
            assert_finite(v)
    elif isinstance(value, (list, tuple)):
        for v in value:
            assert_finite(v)
    elif hasattr(value, "__dataclass_fields__"):
        for k in value.__dataclass_fields__:
            assert_finite(getattr(value, k))
    elif isinstance(value, (np.ndarray, float, int, complex, np.number)) and not isinstance(value, bool):
        arr = np.asarray(value)
        if arr.dtype.kind in "fc":
            assert np.all(np.isfinite(arr)), value


def n_linear(p: Params, tyre: bt.BrushTyre, size: int) -> int:
    """Size of the linear PDE-ODE matrices: wheel (and absorber) states plus the nodes, less q(0) of the brush."""
    return (2 if p.absorber is None else 4) + size + 1 - (0 if tyre.leading_edge else 1)


# --------------------------------------------------------------------------- models: valid input
@examples(cost=2, quick=25)
@given(p=wheels, tyre=tyres, V=speeds, N=st.integers(2, 40), m=st.integers(4, 48),
       scheme=st.sampled_from(bt.SCHEMES), z=st.tuples(st.floats(-1, 1), st.floats(0, 1)))
def test_the_finite_contact_tyre_gives_finite_exact_forms(p, tyre, V, N, m, scheme, z):
    note(f"{p!r}, {tyre!r}, V={V!r}, N={N}, m={m}, {scheme}")
    L = 2 * tyre.a
    s = complex(*z) * min(50.0, 100.0 * V / L)  # |s| L / V <= 100: exp(-s L / V) is representable
    D = bt.characteristic_function(np.array([s, s.conjugate()]), V, p, tyre)
    assert np.all(np.isfinite(D)) and D[1] == pytest.approx(D[0].conjugate(), rel=1e-12, abs=1e-300)  # real coefficients
    G = bt.generator(m, V, p, tyre)
    assert G.shape == (n_linear(p, tyre, m),) * 2 and np.all(np.isfinite(G))
    A = [bt.semidiscrete_matrix(N, v, p, tyre, scheme) for v in (1.0, 2.0, V)]
    assert A[0].shape == (n_linear(p, tyre, N),) * 2 and all(np.all(np.isfinite(a)) for a in A)
    assert np.allclose(A[2], A[0] + (V - 1.0) * (A[1] - A[0]), rtol=1e-9, atol=1e-9 * np.abs(A[1]).max())  # affine in V
    S, j = bt.transport_stencil(N, scheme), np.arange(N + 1.0)
    assert np.allclose(S @ j, 1.0, atol=1e-12) and (scheme == "upwind1" or np.allclose(S @ j**2, 2 * j[1:], atol=1e-9))
    assert sum(bt.pressure_average(N)) * 2 / N == sp_rational(4, 3)  # the cell averages integrate 1 - u^2 exactly
    names = bt.state_names(N, p.absorber is not None, tyre.leading_edge)
    assert len(names) == n_linear(p, tyre, N) and len(set(names)) == len(names)
    par = bt.parameters(p, tyre, V)
    assert len(par) == 9 + tyre.leading_edge + (4 if p.absorber is not None else 0) and par[0] == V
    for make in (bt.BrushTyre.from_magic_formula, bt.BrushTyre.brush):
        if p.a == 0:  # a Params without a contact patch: refused naming p.a
            with pytest.raises(ValueError, match=r"p\.a must be positive"):
                make(p)
        else:
            assert make(p).cornering_stiffness == pytest.approx(p.C_fa, rel=1e-12) and make(p).a == p.a
    assert bt.check_tyre(tyre) is tyre


def sp_rational(a: int, b: int):
    import sympy

    return sympy.Rational(a, b)


@examples(cost=2, quick=25)
@given(p=wheels, strut=struts, V=speeds)
def test_the_rigid_wheel_gives_its_hurwitz_speeds_and_no_force_when_straight(p, strut, V):
    note(f"{p!r}, {strut!r}, V={V!r}")
    a0, a1, a2, a3 = rw.characteristic_coefficients(p, strut, V)
    assert np.all(np.isfinite([a0, a1, a2, a3]))
    for Vc in rw.critical_speeds(p, strut):  # H(V) = a2 a1 - a3 a0 vanishes there, from the hand-derived cubic
        b0, b1, b2, b3 = rw.characteristic_coefficients(p, strut, Vc)
        assert Vc > 0 and abs(b2 * b1 - b3 * b0) <= 1e-8 * (abs(b2 * b1) + abs(b3 * b0))
    par = rw.parameters(p, strut, V)
    assert len(par) == 9 + (4 if p.absorber is not None else 0) and par[0] == V
    x = np.zeros((p.n_states, 2))
    assert np.all(rw.contact_force(x, par) == 0.0) and rw.friction_load(x, par, strut) == 0.0
    assert rw.RigidStrut.from_magic_formula(p).k_y == pytest.approx(p.C_fa / p.sigma0, rel=1e-15)
    assert rw.system(p.absorber is not None).n == p.n_states


@examples(cost=2, quick=25)
@given(p=wheels, V=speeds, x=st.lists(st.floats(-0.5, 0.5), min_size=5, max_size=5))
def test_the_towed_wheel_field_is_zero_straight_and_its_jacobian_its_derivative(p, V, x):
    n = p.n_states
    x = np.array(x[:n])
    note(f"{p!r}, V={V!r}, x={x!r}")
    zero = np.zeros(n)
    assert np.all(tw.vector_field(zero, V, p) == 0.0) and np.all(tw.dfdparam(zero, V, p, "V") == 0.0)
    J = tw.jacobian(x, V, p)
    h = 1e-6
    fd = np.array([(tw.vector_field(x + h * e, V, p) - tw.vector_field(x - h * e, V, p)) / (2 * h) for e in np.eye(n)]).T
    assert np.allclose(J, fd, rtol=1e-4, atol=1e-5 * (1.0 + np.abs(J).max()))
    assert tw.second_derivative(x, V, p).shape == (n,) * 3 and tw.third_derivative(x, V, p).shape == (n,) * 4
    assert list(tw.parameter_values(p)) == list(p.values())
    assert tw.system(n).n == n and len(tw.symbolic_model(n).x) == n and callable(tw.numba_field(n))


@examples(cost=1, quick=40)
@given(p=wheels, alpha=st.floats(-1.5, 1.5), gamma=positive(0.1, 10.0), zeta=positive(1e-3, 1.0), V=speeds)
def test_the_magic_formula_and_the_absorber_ratios_are_their_closed_forms(p, alpha, gamma, zeta, V):
    h = 1e-6
    slope = (mf.lateral_force(h, p) - mf.lateral_force(-h, p)) / (2 * h)
    assert slope == pytest.approx(p.C_fa, rel=1e-6) and mf.pneumatic_trail(0.0, p) == pytest.approx(p.Dt, rel=1e-15)
    assert mf.aligning_moment(alpha, p) == pytest.approx(-mf.pneumatic_trail(alpha, p) * mf.lateral_force(alpha, p))
    assert mf.relaxation_length(alpha, p.values()) == pytest.approx(p.sigma0 * math.exp(-alpha**2), rel=1e-15)
    assert prm.check_velocity(V) == V and prm.check_params(p) is p
    assert prm.check_speed_grid([V, 2 * V]).tolist() == [V, 2 * V]
    assume(p.k_psi > 0)  # without a yaw spring the frequency ratio is infinite
    k_a = prm.stiffness_for_ratio(gamma, 0.025, p.I_t, p.k_psi)
    assert prm.frequency_ratio(k_a, 0.025, p.I_t, p.k_psi) == pytest.approx(gamma, rel=1e-12)
    assert prm.damping_ratio(prm.damping_for_ratio(zeta, k_a, 0.025), k_a, 0.025) == pytest.approx(zeta, rel=1e-12)
    q = paper_params(k_nl=alpha, e=p.e)
    assert q.absorber.k_nl == alpha and q.e == p.e and q.gamma == pytest.approx(
        float(prm.frequency_ratio(q.absorber.k_a, q.absorber.I_a, q.I_t, q.k_psi)))
    assert q.k_a_from_gamma(q.gamma) == pytest.approx(q.absorber.k_a, rel=1e-12)
    assert p.k_a_from_gamma(gamma, 0.025) == pytest.approx(k_a, rel=1e-15)


# --------------------------------------------------------------------------- models, delay and tyre analyses: bad input
P_AB = paper_params(k_nl=-0.05)
TYRE = bt.BrushTyre.from_magic_formula(P_AB)
STRUT = rw.RigidStrut.from_magic_formula(P_AB)
X3 = np.zeros(3)
PAPER_MODEL = wheel_models.paper_model()

BAD = {
    "speed": [0.0, -1.0, math.nan, math.inf, -math.inf, None, "1.0", True, 1j],
    "count": [True, False, 0, -1, 2.5, 4.0, None, "4", 10**12],
    "real": [math.nan, math.inf, None, "1.0", True, 1j],
    "positive": [0.0, -1.0, math.nan, math.inf, None, "1.0", True],
    "params": [{}, None, Absorber(0.4, 0.01), "Params()", 1.0],
    "tyre": [{}, None, Params(), "string", STRUT],
    "strut": [{}, None, Params(), TYRE],
    "model": [None, "paper", Params(), TYRE],
    "flag": ["yes", None, 1, 0.0],
    "grid": [[1.0], [2.0, 1.0], [0.0, 1.0], [1.0, math.nan], "abc", None, [[1.0, 2.0]], [1.0, "2"]],
    "pair": [(1.0,), (2.0, 1.0), (1.0, math.nan), None, "ab", 1.0],
    "not a pair": [(1.0,), None, "abc", 1.0],
    "quality": ["fast", None, 1, ["test"]],
    "non-negative": [-1.0, -1e-300, math.nan, math.inf, None, "1.0", True],
    "callable": [None, 1.0, "score", (1.0, 2.0)],
}

#: name -> (callable, valid keyword arguments, {argument: kind of bad values}); each call with one
#: argument replaced by a bad value must raise naming that argument (``V`` for the speeds).
CALLS = {
    # models
    "Absorber": (Absorber, dict(k_a=0.4, c_a=0.01), {"k_a": "positive", "I_a": "positive", "k_nl": "real"}),
    "BrushTyre": (bt.BrushTyre, dict(a=0.4, sigma=1.2, k=3.0, mu_Fz=1.0), {"a": "positive", "k": "positive",
                                                                          "mu_Fz": "positive", "sigma": "real"}),
    "BrushTyre.from_magic_formula": (bt.BrushTyre.from_magic_formula, dict(p=P_AB), {"p": "params"}),
    "BrushTyre.brush": (bt.BrushTyre.brush, dict(p=P_AB), {"p": "params"}),
    "brush_tyre.check_tyre": (bt.check_tyre, dict(tyre=TYRE), {"tyre": "tyre"}),
    "brush_tyre.characteristic_function": (bt.characteristic_function, dict(s=1j, V=1.0, p=P_AB, tyre=TYRE),
                                           {"V": "speed", "p": "params", "tyre": "tyre"}),
    "brush_tyre.generator": (bt.generator, dict(m=8, V=1.0, p=P_AB, tyre=TYRE),
                             {"m": "count", "V": "speed", "p": "params", "tyre": "tyre"}),
    "brush_tyre.transport_stencil": (bt.transport_stencil, dict(N=4, scheme="upwind2"), {"N": "count"}),
    "brush_tyre.semidiscrete_matrix": (bt.semidiscrete_matrix, dict(N=4, V=1.0, p=P_AB, tyre=TYRE),
                                       {"N": "count", "V": "speed", "p": "params", "tyre": "tyre"}),
    "brush_tyre.system": (bt.system, dict(N=4), {"N": "count", "sharpness": "count", "absorber": "flag",
                                                 "leading_edge": "flag"}),
    "brush_tyre.parameters": (bt.parameters, dict(p=P_AB, tyre=TYRE, V=1.0), {"p": "params", "tyre": "tyre", "V": "speed"}),
    "brush_tyre.state_names": (bt.state_names, dict(N=4, absorber=True, leading_edge=True), {"N": "count"}),
    "brush_tyre.pressure_average": (bt.pressure_average, dict(N=4), {"N": "count"}),
    "RigidStrut": (rw.RigidStrut, dict(k_y=1.0), {"k_y": "positive", "mu_Fz": "positive", "c_y": "real", "m_y": "real"}),
    "RigidStrut.from_magic_formula": (rw.RigidStrut.from_magic_formula, dict(p=P_AB), {"p": "params"}),
    "rigid_wheel.system": (rw.system, dict(absorber=True), {"absorber": "flag"}),
    "rigid_wheel.parameters": (rw.parameters, dict(p=P_AB, strut=STRUT, V=1.0), {"p": "params", "strut": "strut", "V": "speed"}),
    "rigid_wheel.characteristic_coefficients": (rw.characteristic_coefficients, dict(p=P_AB, strut=STRUT, V=1.0),
                                                {"p": "params", "strut": "strut", "V": "speed"}),
    "rigid_wheel.critical_speeds": (rw.critical_speeds, dict(p=P_AB, strut=STRUT), {"p": "params", "strut": "strut"}),
    "rigid_wheel.friction_load": (rw.friction_load, dict(x=np.zeros((5, 1)), par=rw.parameters(P_AB, STRUT, 1.0),
                                                         strut=STRUT), {"strut": "strut"}),
    "towed_wheel.system": (tw.system, dict(n=5), {"n": "count"}),
    "towed_wheel.symbolic_model": (tw.symbolic_model, dict(n=5), {"n": "count"}),
    "towed_wheel.vector_field": (tw.vector_field, dict(x=np.zeros(5), V=1.0, p=P_AB), {"V": "speed", "p": "params"}),
    "towed_wheel.jacobian": (tw.jacobian, dict(x=np.zeros(5), V=1.0, p=P_AB), {"V": "speed", "p": "params"}),
    "towed_wheel.dfdparam": (tw.dfdparam, dict(x=np.zeros(5), V=1.0, p=P_AB), {"V": "speed", "p": "params"}),
    "towed_wheel.second_derivative": (tw.second_derivative, dict(x=np.zeros(5), V=1.0, p=P_AB), {"V": "speed", "p": "params"}),
    "towed_wheel.third_derivative": (tw.third_derivative, dict(x=np.zeros(5), V=1.0, p=P_AB), {"V": "speed", "p": "params"}),
    "towed_wheel.parameter_values": (tw.parameter_values, dict(p=P_AB), {"p": "params"}),
    "towed_wheel.numba_field": (tw.numba_field, dict(n=5), {"n": "count"}),
    "tyre.lateral_force": (mf.lateral_force, dict(alpha=0.1, p=P_AB), {"p": "params"}),
    "paper.paper_params": (paper_params, dict(k_nl=-0.05), {"k_nl": "real", "tuning": "not a pair"}),
    "parameters.check_velocity": (prm.check_velocity, dict(V=1.0), {"V": "speed"}),
    "parameters.check_velocities": (prm.check_velocities, dict(V=[1.0, 2.0]), {"V": "speed"}),
    "parameters.check_params": (prm.check_params, dict(p=P_AB), {"p": "params"}),
    "parameters.check_tyre_forces": (prm.check_tyre_forces, dict(p=P_AB), {"p": "params"}),
    "Params.replace": (P_AB.replace, dict(e=0.8), {"e": "real", "I_z": "positive", "c_psi": "non-negative",
                                                    "k_a": "positive", "c_a": "non-negative", "k_nl": "real"}),
    "Absorber.replace": (P_AB.absorber.replace, dict(k_nl=0.1), {"k_a": "positive", "c_a": "non-negative",
                                                                  "I_a": "positive", "k_nl": "real"}),
    "parameters.check_speed_grid": (prm.check_speed_grid, dict(V_grid=[1.0, 2.0]), {"V_grid": "grid"}),
    # delay analyses
    "delay_stability.chebyshev_size": (ds.chebyshev_size, dict(V=1.0, tyre=TYRE),
                                       {"V": "speed", "tyre": "tyre", "omega": "positive", "lo": "count", "hi": "count"}),
    "delay_stability.characteristic_roots": (ds.characteristic_roots, dict(p=P_AB, tyre=TYRE, V=1.0),
                                             {"p": "params", "tyre": "tyre", "V": "speed", "m": "count", "count": "count"}),
    "delay_stability.abscissa": (ds.abscissa, dict(p=P_AB, tyre=TYRE, V=[1.0]), {"p": "params", "tyre": "tyre", "V": "speed"}),
    "delay_stability.hopf_points": (ds.hopf_points, dict(p=P_AB, tyre=TYRE, V_grid=[1.0, 2.0]),
                                    {"p": "params", "tyre": "tyre", "V_grid": "grid"}),
    "delay_stability.unstable_ranges": (ds.unstable_ranges, dict(p=P_AB, tyre=TYRE, V_grid=[1.0, 2.0]),
                                        {"p": "params", "tyre": "tyre", "V_grid": "grid"}),
    "delay_stability.stability_chart": (ds.stability_chart, dict(p=P_AB, tyre=TYRE, e_values=[1.0], V_grid=[1.0, 2.0]),
                                        {"p": "params", "tyre": "tyre", "e_values": "real", "V_grid": "grid"}),
    "delay_stability.semidiscrete_hopf": (ds.semidiscrete_hopf, dict(matrix=lambda V: -np.eye(2), guesses=[(1.0, 1.0)]),
                                          {"tol": "positive", "max_steps": "count", "matrix": "tyre"}),
    "delay_stability.convergence": (ds.convergence, dict(p=P_AB, tyre=TYRE, N=[4], V_grid=[1.0, 2.0]),
                                    {"p": "params", "tyre": "tyre", "N": "count", "V_grid": "grid"}),
    # tyre study
    "wheels.model": (wheel_models.model, dict(name="string"), {"N": "count", "name": "quality"}),
    "wheels.string_model": (wheel_models.string_model, dict(N=4), {"N": "count"}),
    "wheels.brush_model": (wheel_models.brush_model, dict(N=4), {"N": "count"}),
    "tyre_study.speed_grid": (ts.speed_grid, dict(n_V=10), {"n_V": "count", "V_range": "pair"}),
    "wheel_model.check_model": (check_model, dict(model=PAPER_MODEL, p=P_AB), {"model": "model", "p": "params"}),
    "wheel_model.check_model_argument": (check_model_argument, dict(model=PAPER_MODEL), {"model": "model"}),
    "abscissa.jacobians": (ab.jacobians, dict(model=PAPER_MODEL, p=P_AB), {"model": "model", "p": "params"}),
    "abscissa.abscissa": (ab.abscissa, dict(model=PAPER_MODEL, p=P_AB, V=1.0), {"model": "model", "p": "params", "V": "speed"}),
    "abscissa.unstable_on_grid": (ab.unstable_on_grid, dict(model=PAPER_MODEL, p=P_AB, V_grid=[1.0, 2.0]),
                                  {"model": "model", "p": "params", "V_grid": "grid"}),
    "stability.unstable_speeds": (stability.unstable_speeds, dict(model=PAPER_MODEL, p=P_AB, V_grid=[1.0, 2.0]),
                                  {"model": "model", "p": "params"}),
    "tuning.tuned_absorber": (tuning.tuned_absorber, dict(p=P_AB, gamma=1.0, zeta=0.1),
                              {"p": "params", "gamma": "positive", "zeta": "non-negative"}),
    "robust_search.minimise_over_ratios": (rs.minimise_over_ratios, dict(score=lambda g, z: (g - 1) ** 2 + z, gamma=(0.5, 2.0),
                                                                      zeta=(0.01, 0.5), n_grid=3, max_evaluations=5),
                                    {"score": "callable", "gamma": "pair", "zeta": "pair", "n_grid": "count",
                                     "max_evaluations": "count", "start": "not a pair"}),
    "tuning.optimise_absorber": (tuning.optimise_absorber, dict(model=PAPER_MODEL, p=P_AB, objective="v_max",
                                                                V_grid=[1.0, 2.0], n_k=3, n_c=3),
                                 {"model": "model", "p": "params", "V_grid": "grid", "objective": "quality"}),
    "hopf.hopf_point": (hopf.hopf_point, dict(model=PAPER_MODEL, p=P_AB, V=1.0),
                        {"model": "model", "p": "params", "V": "speed"}),
    "integrity.shimmy_problem": (integrity.shimmy_problem, dict(p=P_AB, V=3.0, model=PAPER_MODEL),
                                 {"model": "model", "p": "params", "V": "speed"}),
    "integrity.local_integrity_measure": (integrity.local_integrity_measure, dict(p=P_AB, V=3.0, model=PAPER_MODEL),
                                          {"model": "model", "p": "params", "V": "speed", "estimator": "tyre",
                                           "seed": "count"}),
    "integrity.static_equilibria": (integrity.static_equilibria, dict(p=P_AB, V=1.0, model=PAPER_MODEL),
                                    {"model": "model", "p": "params", "V": "speed"}),
    "integrity.box_radius": (integrity.box_radius, dict(model=PAPER_MODEL), {"model": "model"}),
    "integrity.preset": (integrity.preset, dict(quality="test"), {"quality": "quality"}),
    "integrity.lim_estimator": (integrity.lim_estimator, dict(quality="test"), {"quality": "quality"}),
    "integrity.lim_grid": (integrity.lim_grid, dict(p=P_AB, k_nl=[-0.1], V=[3.0], estimator=DynIn(), model=PAPER_MODEL),
                           {"p": "params", "model": "model", "workers": "count", "chunk": "count", "estimator": "tyre",
                            "seeds": "grid"}),
    "abscissa.track_modes": (ab.track_modes, dict(V=[1.0, 2.0], lam=np.zeros((2, 3))), {"V": "grid"}),
    "tyre_study.tuning_study": (ts.tuning_study, dict(name="paper", p=P_AB, objectives=["v_max"]),
                                {"name": "quality", "p": "params", "quality": "quality"}),
    "tyre_study.criticality_study": (ts.criticality_study, dict(name="paper", p=P_AB), {"name": "quality", "p": "params",
                                                                                         "quality": "quality"}),
    "tyre_study.cycle_study": (ts.cycle_study, dict(name="paper", p=P_AB, bounds=(0.5, 2.0)),
                               {"name": "quality", "p": "params", "quality": "quality", "bounds": "pair"}),
    "tyre_study.lim_study": (ts.lim_study, dict(name="paper", p=P_AB), {"name": "quality", "p": "params", "quality": "quality"}),
    "tyre_study.static_study": (ts.static_study, dict(name="paper", p=P_AB, k_nl=[-0.1], V=1.0),
                                {"name": "quality", "p": "params", "quality": "quality", "V": "speed", "k_nl": "real"}),
}
#: bad values that are valid for a particular argument (a count of 0 seeds, a sigma of 0, ...)
VALID_EXCEPTIONS = {("delay_stability.characteristic_roots", "m", "None"), ("robust_search.minimise_over_ratios", "start", "None"),
                    ("tuning.optimise_absorber", "model", "None"), ("tuning.optimise_absorber", "V_grid", "None"),
                    ("integrity.local_integrity_measure", "seed", "0"),
                    ("integrity.local_integrity_measure", "seed", "1000000000000"),
                    *((f"integrity.{name}", "model", "None") for name in ("shimmy_problem", "local_integrity_measure",
                                                                           "static_equilibria", "box_radius", "lim_grid")),
                    *((f"integrity.{name}", "estimator", "None") for name in ("local_integrity_measure", "lim_grid"))}


@examples(cost=1, quick=120)
@given(st.data())
def test_bad_input_to_the_tyre_models_and_analyses_is_refused_naming_it(data):
    name = data.draw(st.sampled_from(sorted(CALLS)))
    fn, kwargs, checked = CALLS[name]
    arg = data.draw(st.sampled_from(sorted(checked)))
    bad = data.draw(st.sampled_from(BAD[checked[arg]]))
    assume((name, arg, repr(bad)) not in VALID_EXCEPTIONS)
    note(f"{name}(**{kwargs | {arg: bad}!r})")
    with pytest.raises((TypeError, ValueError)) as err:
        fn(**(kwargs | {arg: bad}))
    assert names_the_argument(err.value, arg) or (arg == "hopf_V" and names_the_argument(err.value, "V")), err.value


#: public entry points that no property here calls by name, and why they need none
NOT_FUZZED = {
    "parameters.check_real": "the field check behind every Params and Absorber field "
                             "(test_invalid_fields_are_refused_naming_the_field)",
    "wheel_model.named_parameters": "the parameter vector by name (tests/test_model_interface.py)",
    "wheel_model.WheelModel.from_sympy": "a user's SymPy wheel; bad input named (tests/test_model_interface.py)",
    "tyre_study.conclusions": "assembles chapter 8's study results into verdicts (tests/test_tyre_study.py)",
    "tyre_study.conclusions_table": "lays out those verdicts as a table (tests/test_tyre_study.py)",
    # chapter 8's drivers: each runs whole studies of the fuzzed entry points on the chapter's settings
    "tyre_study.convergence_study": "a chapter-8 driver over fuzzed entry points (nbval of chapter 8)",
    "tyre_study.own_ranges": "a chapter-8 driver over fuzzed entry points (nbval of chapter 8)",
    "tyre_study.tuning_studies": "a chapter-8 driver over fuzzed entry points (nbval of chapter 8)",
    "tyre_study.design_tunings": "a chapter-8 driver over fuzzed entry points (nbval of chapter 8)",
    "tyre_study.criticality_studies": "a chapter-8 driver over fuzzed entry points (nbval of chapter 8)",
    "tyre_study.cycle_studies": "a chapter-8 driver over fuzzed entry points (nbval of chapter 8)",
    "tyre_study.quasi_studies": "a chapter-8 driver over fuzzed entry points (nbval of chapter 8)",
    "tyre_study.nonlinear_tunings": "a chapter-8 driver over fuzzed entry points (nbval of chapter 8)",
    "tyre_study.lim_studies": "a chapter-8 driver over fuzzed entry points (nbval of chapter 8)",
    "tyre_study.static_studies": "a chapter-8 driver over fuzzed entry points (nbval of chapter 8)",
    "tyre_study.chapter_checks": "a chapter-8 driver over fuzzed entry points (nbval of chapter 8)",
    "tyre_study.convergence_order": "reduces chapter 8's study results (tests/test_tyre_study.py, test_tyre_tables.py)",
    "tyre_study.study_error": "reduces chapter 8's study results (tests/test_tyre_study.py, test_tyre_tables.py)",
    "tyre_study.orders_hold": "reduces chapter 8's study results (tests/test_tyre_study.py, test_tyre_tables.py)",
    "tyre_study.criterion_values": "reduces chapter 8's study results (tests/test_tyre_study.py)",
    "tyre_study.TuningStudy.row": "a tuning study's row of an objective (tests/test_tyre_study.py, test_tyre_tables.py)",
    "tyre_study.CycleStudy.largest_stable_amplitude": "reduces a cycle study (tests/test_tyre_tables.py)",
    "tyre_study.ConvergenceStudy.relative_error": "reduces a convergence study (tests/test_tyre_tables.py)",
    "integrity.LIMGrid.columns": "a LIM map at some of its speeds (test_integrity_study.py: the panels of Fig. 10)",
    "paper.printed_unit": "the resolution of a number the paper prints (its doctest and tests/test_continuation_study.py)",
    "abscissa.mode_peaks": "the peak search of abscissa.unstable_on_grid, fuzzed through it (its thin intervals: "
                           "tests/test_stability_models.py)",
    "integrity.grid_seed": "a cell's seed in a LIM grid (test_integrity.py: a grid's cell is the estimate with it)",
    "integrity.Quality.dynin": "a preset's estimator; its settings are checked by DynIn itself (test_integrity.py)",
    "integrity.Quality.rays": "a preset's estimator; its settings are checked by RayBisection itself (test_integrity.py)",
}
#: result records and enumerations the library builds (no input of a user's to check), and the model
#: record the tyre study's functions take (built by ``wheels.model`` and its kin; ``model`` in CALLS)
RECORDS = {"wheel_model.WheelModel", "integrity.Quality", "delay_stability.HopfPoint", "delay_stability.Convergence",
           "towed_wheel.SymbolicModel",
           "tyre_study.ModelSetup", "integrity.LIMGrid", "tyre_study.LIMStudy", "tyre_study.CriterionValues",
           "tyre_study.TuningStudy", "tyre_study.CriticalityStudy", "tyre_study.CycleStudy", "tyre_study.StaticStudy",
           "tyre_study.ConvergenceStudy"}


def _entry_points() -> list[str]:
    """``module.name`` (and ``module.Class.method``) of every public callable of the models and of the
    delay and tyre analyses, found by introspection over each module's ``__all__``."""
    import importlib
    import inspect
    import pkgutil

    import shimmylib.models

    modules = [importlib.import_module(f"shimmylib.models.{m.name}") for m in pkgutil.iter_modules(shimmylib.models.__path__)]
    names = []
    for module in [*modules, ds, ab, integrity, ts]:
        short = module.__name__.rsplit(".", 1)[-1]
        for name in module.__all__:
            obj = getattr(module, name)
            if inspect.isfunction(obj):
                names.append(f"{short}.{name}")
            elif inspect.isclass(obj):
                names.append(f"{short}.{name}")
                names += [f"{short}.{name}.{attr}" for attr, raw in vars(obj).items() if not attr.startswith("_")
                          and (inspect.isfunction(raw) or isinstance(raw, (classmethod, staticmethod)))]
    return names


def _called_by_properties() -> str:
    """The source of every hypothesis property of this module (what it calls)."""
    import inspect
    return "\n".join(inspect.getsource(f) for f in globals().values()
                     if callable(f) and getattr(f, "is_hypothesis_test", False))


def test_every_public_entry_point_of_the_models_and_the_delay_and_tyre_analyses_is_fuzzed():
    """Done-when of issue 22: a property covers each of them -- its bad input in ``CALLS``, or a valid-input
    property calling it (``name(`` in its source); a new entry point fails here until one does."""
    called = _called_by_properties()
    missing = []
    for entry in _entry_points():
        module, _, rest = entry.partition(".")
        if entry in RECORDS or entry in NOT_FUZZED or entry in CALLS or rest in CALLS:
            continue
        if not re.search(rf"(?<![A-Za-z0-9_]){re.escape(rest.rsplit('.', 1)[-1])}\(", called):
            missing.append(entry)
    assert not missing, f"public entry points no property covers: {missing}"
    assert len(_entry_points()) > 60 and not set(NOT_FUZZED) - set(_entry_points())


# --------------------------------------------------------------------------- delay analyses: valid input
@examples(cost=50, quick=6)
@given(p=wheels, tyre=tyres, V0=positive(0.05, 50.0), ratio=positive(1.5, 20.0))
def test_delay_analyses_give_roots_of_the_exact_equation_and_converged_hopf_points(p, tyre, V0, ratio):
    grid = np.geomspace(V0, V0 * ratio, 8)
    note(f"{p!r}, {tyre!r}, grid {V0!r} .. {V0 * ratio!r}")
    roots = ds.characteristic_roots(p, tyre, V0, count=3)
    char = central_derivative(lambda s: bt.characteristic_function(s, V0, p, tyre))
    for r, status in zip(roots.roots, roots.status):
        assert isinstance(status, RootStatus) and np.isfinite(r) and r.imag >= -1e-9 * (1 + abs(r))
        if status is RootStatus.CONVERGED:
            D, dD = char(np.array([r]))
            assert abs(D[0] / dD[0]) <= 1e-8 * (1.0 + abs(r))  # a root of the closed-form quasi-polynomial
    assert ds.abscissa(p, tyre, [V0]).tolist() == [roots.abscissa]
    assert ds.chebyshev_size(V0, tyre) <= 160
    points = ds.hopf_points(p, tyre, grid)
    for h in points:
        assert isinstance(h.status, RootStatus) and math.isfinite(h.V) and math.isfinite(h.omega)
        if h.status is RootStatus.CONVERGED:
            assert grid[0] <= h.V <= grid[-1] and h.residual < 1e-9
    ranges = ds.unstable_ranges(p, tyre, grid)
    ends = [x for iv in ranges for x in iv]
    assert ends == sorted(ends) and all(lo < hi for lo, hi in ranges) and all(math.isfinite(lo) for lo, _ in ranges)
    assert all(e == grid[0] or e == math.inf or any(e == h.V for h in points) for e in ends)
    chart = ds.stability_chart(p, tyre, [p.e], grid)
    assert [h.V for h in chart[0]] == [h.V for h in points]


@examples(cost=80, quick=3)
@given(p=wheels, tyre=tyres, N=st.lists(st.integers(4, 24), min_size=1, max_size=3, unique=True))
def test_semidiscrete_hopf_speeds_are_finite_or_nan_as_documented(p, tyre, N):
    grid = np.geomspace(0.5, 40.0, 10)
    note(f"{p!r}, {tyre!r}, N={N}")
    c = ds.convergence(p, tyre, sorted(N), grid)
    assert c.semidiscrete.shape == (len(N), c.exact.size) and np.all(np.isfinite(c.exact))
    finite = np.isfinite(c.semidiscrete)
    assert np.all(c.semidiscrete[finite] > 0)
    assert np.array_equal(np.isfinite(c.error), finite)
    for V in c.semidiscrete[finite][:2]:  # a crossing: an eigenvalue of the N-cell matrix on the axis there
        n = int(np.asarray(sorted(N))[np.argwhere(c.semidiscrete == V)[0][0]])
        lam = np.linalg.eigvals(bt.semidiscrete_matrix(n, float(V), p, tyre))
        assert np.min(np.abs(lam.real)) <= 1e-6 * np.abs(lam).max()


# --------------------------------------------------------------------------- tyre study: valid input
@examples(cost=10, quick=8)
@given(p=tuned_wheels, V0=positive(0.05, 5.0), ratio=positive(3.0, 100.0))
def test_tyre_study_ranges_lie_in_the_hurwitz_intervals_and_their_ends_have_finite_normal_forms(p, V0, ratio):
    grid = np.geomspace(V0, V0 * ratio, 60)
    note(f"{p!r}, grid {V0!r} .. {V0 * ratio!r}")
    ranges = ab.unstable_on_grid(PAPER_MODEL, p, grid)
    U = stability.UnstableSet.of(p)
    assume(U.status != stability.Certificate.FAILED)
    for lo, hi in ranges:  # no false instability: each found interval (within the grid) lies inside a certified one
        top = min(hi, grid[-1])
        assert grid[0] <= lo < hi and any(a <= lo * (1 + 1e-6) and top <= b * (1 + 1e-6) for a, b in U.intervals), \
            (ranges, U.intervals)
        assert hi == math.inf or hi < grid[-1]  # open at the top of the grid: inf
    g = ab.abscissa(PAPER_MODEL, p, grid)
    assert g.shape == grid.shape and np.all(np.isfinite(g))
    assert stability.unstable_speeds(PAPER_MODEL, p, grid) == stability.unstable_speeds(PAPER_MODEL, p) == U  # exact
    for V in [x for iv in ranges[:1] for x in iv if math.isfinite(x) and x > grid[0]]:
        c = hopf.hopf_point(PAPER_MODEL, p, V)
        assert math.isfinite(c.l1) and math.isfinite(c.dl1_dk_nl) and c.omega > 0
        assert c.l1_at(c.k_nl_critical) == pytest.approx(0.0, abs=1e-9 * (abs(c.l1) + 1))


@examples(cost=5, quick=10)
@given(p=tuned_wheels, V=positive(0.1, 20.0))
def test_static_equilibria_solve_the_field_and_the_box_radius_is_its_closed_form(p, V):
    note(f"{p!r}, V={V!r}")
    for m in (wheel_models.paper_model(), wheel_models.rigid_model()):
        assert integrity.box_radius(m) == pytest.approx(min(math.sqrt(w) * b for w, b in zip(m.weights, m.box)),
                                                        rel=1e-15)
        try:
            x, d = integrity.static_equilibria(p, V, m)
        except RuntimeError as exc:  # documented: Newton did not converge from the guess
            assert "no static equilibrium" in str(exc)
            continue
        assert x.shape == (0 if p.absorber.k_nl >= 0 else 2, m.n) and np.all(np.isfinite(d))
        for xi in x:
            assert np.max(np.abs(m.system.f(xi, m.par(p, V)))) < 1e-8 * (1.0 + np.max(np.abs(xi)))


@examples(cost=1, quick=30)
@given(a=st.lists(st.integers(-5, 5), min_size=2, max_size=6, unique=True), seed=st.integers(0, 2**32 - 1),
       n_V=st.integers(3, 30))
def test_track_modes_follows_straight_modes_through_any_shuffle(a, seed, n_V):
    """Modes lam_j(V) = 10 a_j + b_j V + i c_j (well apart, linear in V): the tracker recovers each column."""
    rng = np.random.default_rng(seed)
    V = np.sort(rng.uniform(0.0, 1.0, n_V)) + np.arange(n_V) * 1e-3
    b, c = rng.uniform(-1, 1, len(a)), rng.uniform(-1, 1, len(a))
    lam = 10.0 * np.array(a)[None, :] + b[None, :] * V[:, None] + 1j * c[None, :]
    shuffled = np.array([row[rng.permutation(len(a))] for row in lam])
    tracked = ab.track_modes(V, shuffled)
    order = [int(np.argmin(np.abs(lam[0] - t))) for t in tracked[0]]
    assert np.allclose(tracked, lam[:, order])


@examples(cost=1, quick=30)
@given(rows=st.lists(st.tuples(st.sampled_from([0.0, -0.05, -0.1]), st.floats(0, 10), st.floats(0, 5)), max_size=8),
       k_nl=st.sampled_from([0.0, -0.05, -0.1]))
def test_bistable_length_is_the_summed_length_of_its_rows(rows, k_nl):
    """Rows of one softening are disjoint intervals (as cycle_study writes them; row i starts past 20 i)."""
    arr = np.array([(k, 20 * i + lo, 20 * i + lo + w) for i, (k, lo, w) in enumerate(rows)]).reshape(-1, 3)
    assert ts.bistable_length(arr, k_nl) == pytest.approx(sum(w for k, _, w in rows if k == k_nl), abs=1e-12)


@examples(cost=1, quick=30)
@given(V=st.lists(st.floats(0.1, 50.0), min_size=2, max_size=12, unique=True),
       stable=st.lists(st.booleans(), min_size=12, max_size=12),
       unstable=st.lists(st.tuples(st.floats(0.1, 50.0), st.floats(0.0, 10.0)), max_size=3))
def test_unsafe_ranges_are_stable_valid_stretches_outside_the_unstable_ranges(V, stable, unstable):
    V = np.sort(V)
    st_ = np.array(stable[:V.size])
    n = V.size
    b = limit_cycles.CycleBranch(V=V, period=np.ones(n), amplitude=np.ones(n), stable=st_, multipliers=np.ones((n, 2)),
                                 special_points=[limit_cycles.CyclePoint(PointKind.HOPF, float(V[0]),
                                                                  CycleRecord(np.ones(2), 0.0, 1.0, 0.0, False, 0.0))],
                                 status=StopReason.BOUNDS, reason="", k_nl=0.0, states=np.zeros((n, 1)),
                                 meshes=np.zeros((n, 2)))
    U = IntervalSet((lo, lo + w) for lo, w in unstable)
    out = limit_cycles.unsafe_ranges(P_AB, [b], U)
    ends = [x for iv in out for x in iv]
    assert ends == sorted(ends)
    for lo, hi in out:
        mid = 0.5 * (lo + hi)
        assert mid not in U  # not where the straight run is unstable
        i = min(int(np.searchsorted(V, mid, side="right")) - 1, V.size - 2)  # in a segment between two stable points
        assert 0 <= i < V.size - 1 and st_[i] and st_[i + 1]


@examples(cost=500, quick=1)
@given(k_nl=st.floats(-0.2, 0.1), which=st.sampled_from(["paper", "rigid"]))
def test_a_cycle_branch_of_a_model_from_a_hopf_speed_is_finite_with_a_documented_status(k_nl, which):
    p = paper_params(k_nl=k_nl)
    m = PAPER_MODEL if which == "paper" else wheel_models.rigid_model()
    ends = [x for x in stability.unstable_speeds(m, p, ts.speed_grid(80)).intervals.ends if x > 0.05]
    assume(ends)
    note(f"cycles_from_hopf({which}, k_nl={k_nl!r}, hopf_point={ends[0]!r})")
    b = limit_cycles.cycles_from_hopf(p, ends[0], (0.5 * ends[0], 2.0 * ends[0]), "test", model=m, ntst=12,
                                      max_steps=4)
    assert isinstance(b.outcome, limit_cycles.CycleStatus) and b.hopf_V == ends[0]
    assert np.all(np.isfinite(b.V)) and np.all(np.isfinite(b.amplitude)) and np.all(np.isfinite(b.period))
    assert np.all((b.V >= 0.5 * ends[0]) & (b.V <= 2.0 * ends[0]))


@examples(cost=200, quick=1)
@given(objective=st.sampled_from(["v_max", "v_min", "width"]))
def test_an_optimised_tyre_study_tuning_reproduces_its_objective(objective):
    k_a, c_a = tuning.search_box(P_AB, gamma=(0.6, 2.0), zeta_a=ts.ZETA_BOX)
    t = tuning.optimise_absorber(P_AB, objective, n_k=3, n_c=3, gamma=(0.6, 2.0), zeta_a=ts.ZETA_BOX, model=PAPER_MODEL)
    again = stability.unstable_speeds(PAPER_MODEL, t.params(P_AB))
    assert again == t.unstable and again.objective(objective) == t.value
    assert k_a[0] * (1 - 1e-9) <= t.k_a <= k_a[1] * (1 + 1e-9) and c_a[0] * (1 - 1e-9) <= t.c_a <= c_a[1] * (1 + 1e-9)
