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
from shimmylib.engines.dynamics import Budget, Status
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
    U = stability.unstable_intervals(p)
    note(f"{p!r} -> {list(U)} {U.status!r}")
    assert all(0.0 <= lo < hi for lo, hi in U) and all(a[1] <= b[0] for a, b in zip(U, U[1:]))
    assert all(math.isfinite(lo) for lo, _ in U)
    if U.status == stability.Certificate.FAILED:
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
    U = stability.unstable_intervals(p)
    assume(U.status != stability.Certificate.FAILED)
    try:
        points = hopf.hopf_points(p)
    except ValueError as exc:  # warranted only where double precision cannot resolve the spectrum (below)
        assert _singular_at_a_root(p), f"hopf_points refused a valid parameter set {p!r} ({U.status!r}): {exc}"
        return
    ends = np.array([x for iv in U for x in iv if 0 < x < np.inf])
    a0_roots = stability.real_roots(stability.boundary_polynomials(p)[0])
    for x in ends if U.status == stability.Certificate.CERTIFIED else ():  # each certified crossing of a pair
        note(f"{p!r}: interval end {x!r}; Hopf V {[h.V for h in points]}")
        assert np.any(np.isclose(x, a0_roots, rtol=1e-9)) or any(abs(h.V - x) <= 1e-9 * x for h in points)
    for h in points:
        note(f"{p!r}: Hopf V={h.V!r} omega={h.omega!r}; interval ends {ends}")
        assert math.isfinite(h.V) and h.V > 0 and math.isfinite(h.omega) and h.omega > 0
        assert math.isfinite(h.l1) and h.criticality in ("supercritical", "subcritical", "degenerate")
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
    if t_end == 1e300:
        assert run.status is not Status.COMPLETED  # never a silent endless run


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
    again = tuning.UnstableSet.of(best.params(p)).objective(objective)
    assert again == pytest.approx(best.value, rel=1e-6, abs=max(best.tolerance, 1e-9)) or best.kind == "jump"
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
