"""Issue 22, items 4-7: every finding of the campaign as a regression test.

Bad input raises :class:`TypeError` / :class:`ValueError` naming the argument; a valid input still gives
the right answer (checked against an independent computation where the finding was a wrong one).
"""

import importlib
import inspect
import math
import pkgutil

import numpy as np
import pytest
import sympy as sp

import shimmylib
from shimmylib import Absorber, Params
from shimmylib.analyses import delay_stability as ds
from shimmylib.analyses import abscissa, hopf, integrity, limit_cycles, robust_search, simulate, tuning, tyre_study as ts
from shimmylib.engines import checks
from shimmylib.engines.continuation import branches
from shimmylib.engines.continuation.events import PointKind
from shimmylib.engines.dynamics import Status
from shimmylib.engines.intervals import IntervalSet
from shimmylib.engines.normal_form import lyapunov_coefficient
from shimmylib.engines.system import from_sympy
from shimmylib.models import brush_tyre as bt
from shimmylib.models import rigid_wheel as rw
from shimmylib.models import towed_wheel as tw
from shimmylib.models import tyre
from shimmylib.models import wheels
from shimmylib.models.paper import paper_params
from shimmylib.models.parameters import check_params, check_speed_grid

P, P3 = paper_params(k_nl=-0.05), Params()
TY = bt.BrushTyre.from_magic_formula(P3)
STRUT = rw.RigidStrut.from_magic_formula(P3)
BAD_SPEEDS = [(0.0, ValueError), (math.nan, ValueError), (math.inf, ValueError), (-1.0, ValueError),
              ("1.0", TypeError), (None, TypeError), (True, TypeError)]


# --------------------------------------------------------------------------- the shared checks
def test_integer_refuses_bools_floats_strings_and_sizes_out_of_range():
    assert checks.integer("n", np.int64(7), 1) == 7 and type(checks.integer("n", np.int64(7), 1)) is int
    for value, error in ((True, TypeError), (2.5, TypeError), (4.0, TypeError), ("4", TypeError), (None, TypeError),
                         (0, ValueError), (10**12, ValueError)):
        with pytest.raises(error, match="^n "):
            checks.integer("n", value, 1)


def test_real_and_positive_refuse_what_is_not_a_finite_number():
    assert checks.positive("x", np.float32(0.5)) == 0.5 and checks.real("x", -3) == -3.0
    for value, error in (("1.0", TypeError), (True, TypeError), (1j, TypeError), (math.nan, ValueError),
                         (math.inf, ValueError), (0.0, ValueError), (-1e-300, ValueError), (2.0, ValueError)):
        with pytest.raises(error, match="^x "):
            checks.positive("x", value, maximum=1.0)


@pytest.mark.parametrize("bad", [{}, None, Absorber(0.4, 0.01), "Params()", P3.values()])
def test_check_params_names_the_argument(bad):
    with pytest.raises(TypeError, match="^q must be a Params"):
        check_params(bad, "q")
    with pytest.raises(ValueError, match="p must have an absorber"):
        check_params(P3, absorber=True)


@pytest.mark.parametrize("grid, error", [([1.0], ValueError), ([2.0, 1.0], ValueError), ([[1.0, 2.0]], ValueError),
                                         ([0.0, 1.0], ValueError), ([1.0, math.nan], ValueError),
                                         ("abc", TypeError), (None, TypeError), ([1, "2"], TypeError)])
def test_speed_grids_are_checked_naming_them(grid, error):
    with pytest.raises(error, match="V_grid"):
        check_speed_grid(grid)


# --------------------------------------------------------------------------- item 4: the tyre models' inputs
@pytest.mark.parametrize("V, error", BAD_SPEEDS)
def test_characteristic_roots_refuse_bad_speeds_naming_V(V, error):
    with pytest.raises(error, match="V"):
        ds.characteristic_roots(P3, TY, V)
    with pytest.raises(error, match="V"):
        bt.characteristic_function(1j, V, P3, TY)  # was NaN silently at V = 0
    with pytest.raises(error, match="V"):
        bt.semidiscrete_matrix(4, V, P3, TY)
    with pytest.raises(error, match="V"):
        rw.characteristic_coefficients(P3, STRUT, V)


@pytest.mark.parametrize("N, error", [(0, ValueError), (1, ValueError), (10**12, ValueError), (True, TypeError),
                                      (2.5, TypeError), (None, TypeError), ("4", TypeError)])
def test_cell_counts_are_checked_before_anything_is_allocated(N, error):
    for call in (lambda: bt.semidiscrete_matrix(N, 2.0, P3, TY), lambda: bt.transport_stencil(N),
                 lambda: bt.system(N), lambda: bt.state_names(N, True, True)):
        with pytest.raises(error, match="N"):
            call()


@pytest.mark.parametrize("kwargs, name", [(dict(hi=-1), "hi"), (dict(lo=True), "lo"), (dict(lo=0), "lo"),
                                          (dict(lo=40, hi=32), "hi"), (dict(omega=math.nan), "omega"),
                                          (dict(omega=-1.0), "omega"), (dict(hi=10**9), "hi")])
def test_chebyshev_size_refuses_bad_settings(kwargs, name):
    with pytest.raises((TypeError, ValueError), match=name):
        ds.chebyshev_size(2.0, TY, **kwargs)


def test_chebyshev_size_is_the_documented_degree():
    assert ds.chebyshev_size(2.0, TY) == 32 + math.ceil(2 * 8.0 * 0.8 / 2.0)
    assert ds.chebyshev_size(1e-3, TY) == 160


@pytest.mark.parametrize("kwargs, name", [(dict(count=True), "count"), (dict(count=0), "count"),
                                          (dict(count=None), "count"), (dict(count=2.0), "count"),
                                          (dict(m=3), "m"), (dict(m=2.5), "m"), (dict(m=10**6), "m")])
def test_characteristic_roots_refuse_bad_counts(kwargs, name):
    with pytest.raises((TypeError, ValueError), match=name):
        ds.characteristic_roots(P3, TY, 2.0, **kwargs)


def test_the_tyre_study_refuses_negative_and_string_speeds():
    RM = wheels.rigid_model()
    with pytest.raises(ValueError, match="V"):
        hopf.hopf_point(RM, P, -1.0)
    with pytest.raises(TypeError, match="hopf_point"):
        limit_cycles.cycles_from_hopf(P, "1.0", (0.5, 2.0), "test", model=RM, max_steps=2)
    with pytest.raises(ValueError, match="hopf_point"):
        limit_cycles.cycles_from_hopf(P, 3.0, (0.5, 5.0), "test", model=RM, max_steps=2)
    with pytest.raises(ValueError, match="V"):
        integrity.static_equilibria(P, math.nan, RM)
    with pytest.raises(TypeError, match="model"):
        abscissa.abscissa("rigid", P, 1.0)
    with pytest.raises(ValueError, match="p must have an absorber"):
        abscissa.abscissa(RM, P3, 1.0)


@pytest.mark.parametrize("call, name", [
    (lambda: ts.speed_grid(True), "n_V"), (lambda: ts.speed_grid(1), "n_V"), (lambda: ts.speed_grid(10, (1.0, 0.5)), "V_range"),
    (lambda: ts.speed_grid(10, (0.0, 2.0)), "V_range"), (lambda: wheels.model("string", 2.5), "N"),
    (lambda: wheels.model(["paper"]), "name"), (lambda: ts.tuning_study("paper", P, ["v_max"], "fast"), "quality"),
    (lambda: ts.criticality_study("paper", {}, "test"), "^p must be a Params"), (lambda: ts.lim_study("brush", P, "test"), "name"),
    (lambda: ts.cycle_study("paper", P, (1.0, math.nan), "test"), "bounds"),
    (lambda: ts.static_study("paper", P, [-0.1, "x"], 1.0, "test"), "k_nl"),
    (lambda: tuning.optimise_absorber(P, "v_max", model=wheels.paper_model(), V_grid=[2.0, 1.0]), "V_grid"),
    (lambda: tuning.optimise_absorber(P, "v_max", model=wheels.paper_model(), gamma=(2.0, 1.0)), "gamma"),
    (lambda: tuning.optimise_absorber(P, "v_max", model=wheels.string_model(4)), "V_grid"),
    (lambda: integrity.local_integrity_measure(P, 1.0, seed=-1, model=wheels.paper_model()), "seed"),
    (lambda: integrity.local_integrity_measure(P, 1.0, estimator="DynIn"), "estimator"),
    (lambda: integrity.static_equilibria(P, 1.0, model="rigid"), "model"),
    (lambda: abscissa.track_modes([1.0, 2.0], np.zeros((3, 2))), "lam"),
])
def test_the_tyre_study_entry_points_name_their_bad_argument(call, name):
    with pytest.raises((TypeError, ValueError), match=name):
        call()


def test_tuned_absorber_and_the_ratio_search_check_their_ratios():
    """They took a negative gamma (a valid-looking Params), a zero n_grid (argmin of nothing) and a gamma
    range backwards; the closed forms still hold and a start outside the box (an undamped absorber's
    zeta_a = 0) is scored inf and not used."""
    q = tuning.tuned_absorber(P, 1.1, 0.0)
    assert q.absorber.c_a == 0.0 and q.gamma == pytest.approx(1.1, rel=1e-14)
    for kwargs, name in ((dict(gamma=-1.0), "gamma"), (dict(zeta=-0.1), "zeta"), (dict(gamma=True), "gamma")):
        with pytest.raises((TypeError, ValueError), match=f"^{name} "):
            tuning.tuned_absorber(P, **(dict(gamma=1.0, zeta=0.1) | kwargs))
    with pytest.raises(ValueError, match="p must have an absorber"):
        tuning.tuned_absorber(P3, 1.0, 0.1)
    bowl = lambda g, z: (g - 1.2) ** 2 + (math.log(z) - math.log(0.05)) ** 2
    base = dict(score=bowl, gamma=(0.6, 2.0), zeta=(0.01, 0.5), n_grid=4, max_evaluations=80)
    for kwargs, name in ((dict(n_grid=0), "n_grid"), (dict(gamma=(2.0, 1.0)), "gamma"), (dict(zeta=(0.0, 0.5)), "zeta"),
                         (dict(score="bowl"), "score"), (dict(start=(1.0,)), "start"), (dict(max_evaluations=2.5), "max")):
        with pytest.raises((TypeError, ValueError), match=f"^{name}"):
            robust_search.minimise_over_ratios(**(base | kwargs))
    g, z, _ = robust_search.minimise_over_ratios(**base, start=(1.0, 0.0))
    assert g == pytest.approx(1.2, abs=1e-3) and z == pytest.approx(0.05, rel=1e-3)


@pytest.mark.parametrize("call, name", [
    (lambda: ds.semidiscrete_hopf(lambda V: np.eye(2), [(1.0, 1.0)], tol=-1.0), "tol"),
    (lambda: ds.semidiscrete_hopf(lambda V: np.eye(2), [(1.0, 1.0)], max_steps=0), "max_steps"),
    (lambda: ds.semidiscrete_hopf(lambda V: np.eye(2), [(-1.0, 1.0)]), "V"),
    (lambda: ds.semidiscrete_hopf(lambda V: np.eye(2), [1.0]), "guesses"),
    (lambda: ds.semidiscrete_hopf(np.eye(2), [(1.0, 1.0)]), "matrix"),
    (lambda: ds.convergence(P3, TY, [10, 2.5], [1.0, 2.0]), "N"),
    (lambda: ds.convergence(P3, TY, [10], [1.0, 2.0], scheme="upwind3"), "scheme"),
    (lambda: ds.stability_chart(P3, TY, [1.0, math.nan], [1.0, 2.0]), "e_values"),
    (lambda: ds.hopf_points(P3, TY, [2.0, 1.0]), "V_grid"),
    (lambda: ds.abscissa(P3, TY, [1.0, -2.0]), "V"),
])
def test_the_delay_analyses_name_their_bad_argument(call, name):
    with pytest.raises((TypeError, ValueError), match=name):
        call()


def test_the_rigid_wheel_checks_its_strut_state_and_parameters():
    with pytest.raises(TypeError, match="strut"):
        rw.parameters(P3, TY, 1.0)
    with pytest.raises(TypeError, match="absorber"):
        rw.system("yes")
    with pytest.raises(ValueError, match="par"):
        rw.contact_force(np.zeros(3), [1.0, 2.0])
    with pytest.raises(TypeError, match="x"):
        rw.contact_force("abc", rw.parameters(P3, STRUT, 1.0))
    assert rw.friction_load(np.zeros((3, 2)), rw.parameters(P3, STRUT, 1.0), STRUT) == 0.0


def test_towed_wheel_state_counts_are_integers():
    with pytest.raises(TypeError, match="n"):
        tw.system(5.0)
    with pytest.raises(ValueError, match="n"):
        tw.system(4)


# --------------------------------------------------------------------------- item 5: settings that change the answer
@pytest.mark.parametrize("tol, error", [(-1.0, ValueError), (0.0, ValueError), (math.nan, ValueError),
                                        (1.0, ValueError), ("1e-12", TypeError)])
def test_bautin_points_refuse_a_tolerance_that_cannot_work(tol, error):
    with pytest.raises(error, match="tol"):
        hopf.bautin_points(P, [0.8, 1.0, 1.2], "e", tol=tol)


@pytest.mark.parametrize("gap, error", [(math.nan, ValueError), (math.inf, ValueError), (-1.0, ValueError),
                                        ("0", TypeError), (None, TypeError)])
def test_bridging_refuses_a_gap_that_bridges_nothing(gap, error):
    with pytest.raises(error, match="gap"):
        IntervalSet([(0.0, 1.0), (1.5, 2.0)]).bridged(gap)
    assert IntervalSet([(0.0, 1.0), (1.5, 2.0)]).bridged(0.5) == IntervalSet([(0.0, 2.0)])


@pytest.mark.parametrize("I_a, error", [(math.nan, ValueError), (-1.0, ValueError), (0.0, ValueError),
                                        ("0.025", TypeError)])
def test_search_box_refuses_an_inertia_that_is_not_positive(I_a, error):
    with pytest.raises(error, match="I_a"):
        tuning.search_box(P, I_a)


@pytest.fixture(scope="module")
def hopf_point():
    return hopf.hopf_points(P)[0]


@pytest.mark.parametrize("override, error", [(dict(ncol=99), ValueError), (dict(ncol="4"), TypeError),
                                             (dict(ntst=2.5), TypeError), (dict(ntst=10**12), ValueError),
                                             (dict(amplitude0=10.0), ValueError), (dict(ncol=0), ValueError)])
def test_cycles_from_hopf_refuses_meshes_and_amplitudes_it_cannot_use(hopf_point, override, error):
    with pytest.raises(error, match=next(iter(override))):
        limit_cycles.cycles_from_hopf(P, hopf_point, (0.05, 10.0), "test", **override)


@pytest.fixture(scope="module")
def normal_form_hopf():
    """The Hopf normal form z' = (mu + i) z - z |z|^2 (l1 = -2) and its Hopf point at mu = 0."""
    u, v, mu = sp.symbols("u v mu")
    s = from_sympy([u, v], [mu], [mu * u - v - u * (u**2 + v**2), u + mu * v - v * (u**2 + v**2)])
    problem, br = branches.equilibrium_branch(s, [0.0, 0.0], [-0.5], "mu", (-0.5, 0.5))
    return s, problem, next(p for p in br.special if p.kind is PointKind.HOPF)


@pytest.mark.parametrize("override, error", [(dict(ncol=99), ValueError), (dict(ncol="4"), TypeError),
                                             (dict(ntst=2.5), TypeError), (dict(ntst=10**12), ValueError),
                                             (dict(amplitude=math.nan), ValueError), (dict(ds=1.0), ValueError),
                                             (dict(adapt_every=-1), ValueError), (dict(max_steps=None), TypeError)])
def test_the_engines_cycles_from_hopf_checks_its_settings(normal_form_hopf, override, error):
    s, problem, h = normal_form_hopf
    with pytest.raises(error, match=next(iter(override))):
        branches.cycles_from_hopf(s, problem, h, (-0.5, 0.5), **override)


def test_the_engines_cycles_from_hopf_still_continues_the_normal_form(normal_form_hopf):
    """The branch of the normal form: mu = |z|^2, so the cycle of radius r sits at mu = r^2 (period 2 pi)."""
    s, problem, h = normal_form_hopf
    orbits, br = branches.cycles_from_hopf(s, problem, h, (-0.5, 0.3), ntst=20, ncol=4, max_steps=15)
    mu = br["mu"]
    radius = np.array([np.max(np.hypot(*orbits.coll.split(u)[0].T)) for u in br.points])
    assert mu.size > 5 and np.allclose(mu, radius**2, rtol=1e-6, atol=1e-9)


SIM = dict(V=2.0, x0=[0.05, 0, 0, 0, 0], t_end=1.0)


@pytest.mark.parametrize("kwargs, error, name", [
    (dict(rtol=math.inf), ValueError, "rtol"), (dict(rtol=math.nan), ValueError, "rtol"),
    (dict(rtol=2.0), ValueError, "rtol"), (dict(atol=math.inf), ValueError, "atol"),
    (dict(atol="1e-10"), TypeError, "atol"), (dict(t_end="1.0"), TypeError, "t_end"),
    (dict(dt="0.1"), TypeError, "dt"), (dict(t_end=True), TypeError, "t_end"),
])
def test_simulate_refuses_bad_settings_instead_of_reporting_a_status(kwargs, error, name):
    """rtol = inf was reported as DIVERGED ('the field is not finite'): a bad setting blamed on the model."""
    with pytest.raises(error, match=name):
        simulate.simulate(P, **(SIM | kwargs))


@pytest.mark.parametrize("kwargs, error, name", [(dict(tol="abc"), TypeError, "tol"), (dict(tol=-1.0), ValueError, "tol"),
                                                 (dict(tol=math.nan), ValueError, "tol"),
                                                 (dict(t_min=2.0, t_max=1.0), ValueError, "t_min"),
                                                 (dict(t_max=math.inf), ValueError, "t_max")])
def test_periodic_orbit_checks_its_settings(kwargs, error, name):
    with pytest.raises(error, match=name):
        simulate.periodic_orbit(P, 2.0, [0.05, 0, 0, 0, 0], **kwargs)


# --------------------------------------------------------------------------- item 6: clear errors everywhere
NOT_PARAMS = [{}, Absorber(0.4, 0.01), None, "Params()"]
NOT_MAPPINGS = [Absorber(0.4, 0.01), None, 1.0]  # for an argument annotated ``Params | dict``
_UNTOUCHED = object()  # every other required argument: nothing may look at it before the Params is checked


def _is_params(annotation: object) -> bool:
    """Whether an annotation (a string under ``from __future__ import annotations``) admits a Params:
    ``Params`` itself or a union with it (``Callable[[Params, ...], ...]`` does not take one)."""
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", str(annotation))
    return any(part.strip().strip("'\"") == "Params" for part in text.split("|"))


def _public_callables():
    """Every public function, method, classmethod and constructor of shimmylib's modules, found by
    introspection (a module's ``__all__`` where it has one), as ``(id, call, signature)``; ``call``
    takes the keyword arguments (an instance method gets a placeholder ``self``)."""
    for info in pkgutil.walk_packages(shimmylib.__path__, "shimmylib."):
        if info.name.endswith("__main__"):
            continue
        module = importlib.import_module(info.name)
        public = getattr(module, "__all__", [n for n in vars(module) if not n.startswith("_")])
        for name in public:
            obj = getattr(module, name, None)
            if getattr(obj, "__module__", None) != module.__name__:
                continue
            if inspect.isfunction(obj):
                yield f"{info.name}.{name}", obj, inspect.signature(obj)
            elif inspect.isclass(obj):
                for attr, raw in vars(obj).items():
                    if attr.startswith("_") and attr != "__init__":
                        continue
                    if attr == "__init__" and inspect.isfunction(raw):
                        yield f"{info.name}.{name}", obj, inspect.signature(obj)
                    elif isinstance(raw, (classmethod, staticmethod)):
                        yield f"{info.name}.{name}.{attr}", getattr(obj, attr), inspect.signature(getattr(obj, attr))
                    elif inspect.isfunction(raw):
                        method = lambda *, _f=raw, **kw: _f(_UNTOUCHED, **kw)
                        yield f"{info.name}.{name}.{attr}", method, inspect.signature(obj.__dict__[attr].__get__(_UNTOUCHED))


def _params_entry_points() -> dict[str, tuple]:
    """``"module.function:argument" -> (call, argument, bad values)`` for every argument that takes a Params."""
    found = {}
    for ident, call, sig in _public_callables():
        for arg in sig.parameters.values():
            if _is_params(arg.annotation):
                bad = NOT_MAPPINGS if "dict" in str(arg.annotation) else NOT_PARAMS
                found[f"{ident}:{arg.name}"] = (call, sig, arg.name, bad)
    return found


PARAMS_ENTRY_POINTS = _params_entry_points()


def test_the_introspection_finds_the_entry_points_taking_a_params():
    """The enumeration below cannot pass by finding nothing: it holds known entry points of every layer."""
    for known in ("shimmylib.analyses.stability.unstable_intervals:p", "shimmylib.analyses.hopf.hopf_points:p",
                  "shimmylib.analyses.abscissa.abscissa:p", "shimmylib.analyses.tuning.TuningOptimum.params:p",
                  "shimmylib.analyses.stability.UnstableSet.of:p", "shimmylib.analyses.limit_cycles.LocusCurve:params",
                  "shimmylib.analyses.robust_problem.DesignProblem:nominal", "shimmylib.models.tyre.lateral_force:p",
                  "shimmylib.analyses.robust_search.eigen_objective:p", "shimmylib.models.towed_wheel.jacobian:p"):
        assert known in PARAMS_ENTRY_POINTS
    assert len(PARAMS_ENTRY_POINTS) >= 90
    assert not any("WheelModel:" in k for k in PARAMS_ENTRY_POINTS)  # its Callable[[Params, ...]] fields take none


@pytest.mark.parametrize("entry", sorted(PARAMS_ENTRY_POINTS))
def test_a_non_params_is_a_type_error_naming_the_argument(entry):
    """85 such calls raised AttributeError. Every public function, method and constructor taking a
    Params checks it first (:func:`check_params`), so the call fails on it with every other required
    argument a placeholder nothing may look at."""
    call, sig, name, bad_values = PARAMS_ENTRY_POINTS[entry]
    for bad in bad_values:
        kwargs = {a.name: _UNTOUCHED for a in sig.parameters.values()
                  if a.default is inspect.Parameter.empty and a.kind not in (a.VAR_POSITIONAL, a.VAR_KEYWORD)}
        with pytest.raises(TypeError, match=f"^{name} must be a Params"):
            call(**(kwargs | {name: bad}))


@pytest.mark.parametrize("bad", [1.0, None, Absorber(0.4, 0.01)])
def test_the_magic_formula_takes_a_params_or_a_mapping(bad):
    with pytest.raises(TypeError, match="^p must be a Params or a mapping"):
        tyre.lateral_force(0.1, bad)
    assert tyre.lateral_force(0.1, P3.values()) == tyre.lateral_force(0.1, P3)


@pytest.mark.parametrize("term", ["Abs", "sign", "Heaviside", "Max", "Min", "floor", "Piecewise"])
def test_from_sympy_refuses_non_smooth_terms_at_construction_naming_them(term):
    x, y, a = sp.symbols("x y a")
    rough = {"Abs": sp.Abs(x), "sign": sp.sign(x) * y, "Heaviside": sp.Heaviside(x - a), "Max": sp.Max(x, a),
             "Min": sp.Min(x, 0), "floor": sp.floor(x), "Piecewise": sp.Piecewise((x, x > 0), (0, True))}[term]
    with pytest.raises(ValueError, match=f"exprs\\[1\\].*{term}"):
        from_sympy([x, y], [a], [y, a * y + rough])


def test_from_sympy_keeps_smooth_fields_and_their_exact_derivatives():
    x, y, a = sp.symbols("x y a")
    s = from_sympy([x, y], [a], [y, -sp.sin(x) - a * sp.sqrt(x**2 + a**2) * y])
    J = s.jac(np.array([0.3, 0.2]), [0.5])
    assert J[1, 0] == pytest.approx(-math.cos(0.3) - 0.5 * 0.3 / math.hypot(0.3, 0.5) * 0.2, rel=1e-14)


def test_lyapunov_coefficient_refuses_a_point_that_is_not_an_equilibrium():
    """It returned a number with only an off-axis warning; the equilibrium itself still gives l1 = -2."""
    u, v, mu = sp.symbols("u v mu")
    s = from_sympy([u, v], [mu], [mu * u - v - u * (u**2 + v**2), u + mu * v - v * (u**2 + v**2)])
    assert float(lyapunov_coefficient(s, [0.0, 0.0], [0.0]).l1) == pytest.approx(-2.0, rel=1e-12)
    with pytest.raises(ValueError, match=r"x is not an equilibrium.*residual"):
        lyapunov_coefficient(s, [0.3, 0.0], [0.0])
    with pytest.raises(ValueError, match=r"batch index \(1,\)"):
        lyapunov_coefficient(s, np.array([[0.0, 0.3], [0.0, 0.0]]), [np.zeros(2)])


STIFF_START = dict(V=18.263835987826663, x0=[0.8217701239287258, -138.1279717416778, -2.7541588563828316,
                                            -2.9008341868288254, 187.9621435201635])


def test_a_stiff_start_with_rk45_is_not_diverged_at_t0():
    """|f(x0)| = 6e4 is finite, but RK45's first trial stages reached where the tyre's relaxation length
    underflows: that was reported as DIVERGED at t = 0. A non-finite trial stage is now a rejected
    step; the run follows the trajectory until the field itself stops being finite on it (sigma0
    exp(-alpha^2) underflows near alpha = -18.5), as the implicit BDF run from the start does."""
    assert np.all(np.isfinite(tw.vector_field(STIFF_START["x0"], STIFF_START["V"], P)))
    rk = simulate.simulate(P, **STIFF_START, t_end=5.0, method="RK45", bound=1e6)
    bdf = simulate.simulate(P, **STIFF_START, t_end=5.0, method="BDF", bound=1e6)
    assert bdf.status is Status.DIVERGED and bdf.t_last > 0.01
    assert rk.status is Status.DIVERGED and rk.t_last == pytest.approx(bdf.t_last, rel=0.01)
    assert np.allclose(rk.x_last[[0, 1, 4]], bdf.x_last[[0, 1, 4]], rtol=0.01)  # the fast alpha, phi aside
    assert np.max(np.abs(tw.vector_field(rk.x_last, STIFF_START["V"], P))) > 1e100  # where sigma has underflowed


# --------------------------------------------------------------------------- item 7: one convention for open ends
def test_an_interval_open_at_the_top_of_the_grid_ends_at_inf_in_both_analyses():
    """The string tyre (exact delay equation and N = 20 cells): unstable from 6.055 to 17.13; a grid up to
    12 sees the interval still open and both end it at inf; a grid up to 40 closes it in both."""
    P0 = paper_params()
    tyre_ = bt.BrushTyre.from_magic_formula(P0)
    short, long = np.geomspace(1.0, 12.0, 30), np.geomspace(1.0, 40.0, 60)
    for grid, top in ((short, math.inf), (long, pytest.approx(17.128, rel=1e-3))):
        exact = ds.unstable_ranges(P0, tyre_, grid)
        semi = abscissa.unstable_on_grid(wheels.string_model(20), P0, grid)
        assert len(exact) == len(semi) == 2
        assert exact[-1][1] == top and semi[-1][1] == pytest.approx(exact[-1][1], rel=1e-3)
        assert exact[0][0] == pytest.approx(2.8000, rel=1e-4) and exact[0][1] == pytest.approx(4.3191, rel=1e-4)
