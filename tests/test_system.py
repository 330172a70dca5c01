"""The one system interface: exact derivatives of known fields, input checks, the code cache."""

from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from shimmylib.engines import codegen
from shimmylib.engines import system as system_module
from shimmylib.engines.codegen import compile_array
from shimmylib.engines.system import from_sympy
from shimmylib.models import towed_wheel
from shimmylib.models.paper import paper_params

X, Y, MU, W = sp.symbols("x y mu omega")
#: Hopf normal form with frequency omega: f = (mu x - w y - x r^2, w x + mu y - y r^2)
HOPF = from_sympy([X, Y], [MU, W], [MU * X - W * Y - X * (X**2 + Y**2), W * X + MU * Y - Y * (X**2 + Y**2)],
                  name="Hopf normal form")


def test_field_and_derivatives_of_the_hopf_normal_form_are_exact():
    x, y, mu, w = 0.3, -0.7, 0.2, 1.5
    r2 = x * x + y * y
    assert np.allclose(HOPF.f([x, y], [mu, w]), [mu * x - w * y - x * r2, w * x + mu * y - y * r2], rtol=1e-15)
    jac = [[mu - r2 - 2 * x * x, -w - 2 * x * y], [w - 2 * x * y, mu - r2 - 2 * y * y]]
    assert np.allclose(HOPF.jac([x, y], [mu, w]), jac, rtol=1e-15)
    assert np.allclose(HOPF.dpar([x, y], [mu, w], "mu"), [x, y])
    assert np.allclose(HOPF.dpar([x, y], [mu, w], "omega"), [-y, x])
    assert np.allclose(HOPF.jac_dpar([x, y], [mu, w], "omega"), [[0, -1], [1, 0]])
    assert np.allclose(HOPF.compiled("dpar_omega")(x, y, mu, w), [-y, x])  # a tensor of a parameter by name
    # f_0 = -x^3 - x y^2 + ...: d2 f_0/dx2 = -6x, d2 f_0/dxdy = -2y, d2 f_0/dy2 = -2x; d3 f_0/dx3 = -6
    h = HOPF.hess([x, y], [mu, w])
    assert np.allclose(h[0], [[-6 * x, -2 * y], [-2 * y, -2 * x]])
    assert h[0, 0, 1] == h[0, 1, 0]
    d3 = HOPF.d3([x, y], [mu, w])
    assert d3[0, 0, 0, 0] == -6 and d3[0, 0, 1, 1] == -2 and d3[1, 1, 1, 1] == -6 and d3[0, 0, 0, 1] == 0


def test_evaluators_broadcast_over_states_and_parameter_grids():
    x = np.random.default_rng(0).normal(size=(2, 4, 3))
    mu = np.linspace(-1, 1, 3)
    out = HOPF.f(x, [mu, 1.0])
    assert out.shape == (2, 4, 3) and HOPF.jac(x, [mu, 1.0]).shape == (2, 2, 4, 3)
    for j in range(3):
        assert np.allclose(out[:, :, j], HOPF.f(x[:, :, j], [mu[j], 1.0]))


def test_the_wheel_system_matches_finite_differences_of_its_own_field():
    p = paper_params(k_nl=-0.05)
    s = towed_wheel.system(5)
    par = [2.0, *p.values().values()]
    x = np.array([0.1, -0.2, 0.05, 0.02, 0.3])
    h = 1e-6
    fd = np.column_stack([(s.f(x + h * e, par) - s.f(x - h * e, par)) / (2 * h) for e in np.eye(5)])
    assert np.allclose(s.jac(x, par), fd, atol=1e-7)
    i = s.param_index("k_nl")
    bumped = [v + (h if j == i else 0.0) for j, v in enumerate(par)]
    assert np.allclose(s.dpar(x, par, "k_nl"), (s.f(x, bumped) - s.f(x, par)) / h, atol=1e-6)


@pytest.mark.parametrize("call, message", [
    (lambda: from_sympy([X], [MU], [MU * X, X]), "2 expressions for 1 states"),
    (lambda: from_sympy([X], [MU], [MU * X * Y]), "neither states nor params"),
    (lambda: from_sympy([X, X], [MU], [X, X]), "distinct names"),
    (lambda: from_sympy([], [MU], []), "at least one"),
    (lambda: HOPF.f([1.0, 2.0, 3.0], [0.1, 1.0]), "x must have shape"),
    (lambda: HOPF.f([1.0, 2.0], [0.1]), "par must hold 2 values"),
    (lambda: HOPF.dpar([1.0, 2.0], [0.1, 1.0], "nu"), "name: 'nu' is not a parameter"),
    (lambda: HOPF.jac_dpar([1.0, 2.0], [0.1, 1.0], "nu"), "name: 'nu' is not a parameter"),
    (lambda: HOPF.compiled("dpar_nu"), "what: 'nu' is not a parameter"),
    (lambda: HOPF.compiled("dpar_0"), "what: '0' is not a parameter"),
    (lambda: HOPF.compiled("gradient"), "what must be"),
    (lambda: HOPF.par({"mu": 1.0}), "missing parameter values"),
])
def test_bad_input_is_refused_with_a_message_naming_it(call, message):
    with pytest.raises(ValueError, match=message):
        call()


def test_generated_code_is_reused_from_disk_and_a_corrupt_file_is_regenerated(tmp_path, monkeypatch):
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path))
    a, b = sp.symbols("a b")
    g = compile_array([a, b], [a * b, a + b, 0])
    assert np.allclose(g(np.arange(3.0), 2.0), [[0, 2, 4], [2, 3, 4], [0, 0, 0]])
    (path,) = (tmp_path / "systems").glob("gen_*.py")
    built = []
    reused = compile_array([a, b], None, key=path.stem[4:], build=lambda: built.append(1))
    assert not built and np.allclose(reused(1.0, 2.0), [2, 3, 0])
    path.write_text("def g(:\n")  # garbled
    again = compile_array([a, b], [a * b, a + b, 0])
    assert np.allclose(again(1.0, 2.0), [2, 3, 0])
    assert "def g(_a0, _a1)" in path.read_text()


def test_a_changed_model_gets_a_new_key():
    other = from_sympy([X, Y], [MU, W], [MU * X - W * Y, W * X + MU * Y])
    assert other.key != HOPF.key
    same = from_sympy([X, Y], [MU, W], list(HOPF.exprs))
    assert same.key == HOPF.key


def test_numba_rhs_is_the_same_field():
    out = np.empty(2)
    HOPF.numba_rhs(np.array([0.3, -0.7]), np.array([0.2, 1.5]), out)
    assert np.allclose(out, HOPF.f([0.3, -0.7], [0.2, 1.5]), rtol=1e-15)
    assert codegen.GENERATOR_VERSION >= 1


# --------------------------------------------------------------------------- systems known by their source
def _hopf_builder(calls: list, omega_sign: int = 1):
    """A builder of the Hopf normal form (``omega_sign=-1``: another model under the same names)."""
    def build():
        calls.append(1)
        w = omega_sign * W
        return (X, Y), (MU, W), [MU * X - w * Y - X * (X**2 + Y**2), w * X + MU * Y - Y * (X**2 + Y**2)]
    return build


def _lazy(calls: list, source, omega_sign: int = 1):
    return system_module.from_source(("x", "y"), ("mu", "omega"), _hopf_builder(calls, omega_sign),
                                     sources=[source], label="hopf", name="Hopf normal form")


@pytest.fixture
def model_file(tmp_path, monkeypatch):
    """A fresh cache and a file standing for the model's source."""
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path / "cache"))
    monkeypatch.delenv(system_module.VERIFY_ENV, raising=False)
    path = tmp_path / "model.py"
    path.write_text("# the model\n")
    return path


def test_a_source_keyed_system_builds_nothing_when_its_code_is_on_disk(model_file):
    calls: list = []
    first = _lazy(calls, model_file)
    assert first.key == HOPF.key and calls == [1]  # a miss: built, hashed, entry written
    assert np.allclose(first.f([0.3, -0.7], [0.2, 1.5]), HOPF.f([0.3, -0.7], [0.2, 1.5]), rtol=1e-15)
    assert np.allclose(first.jac([0.3, -0.7], [0.2, 1.5]), HOPF.jac([0.3, -0.7], [0.2, 1.5]), rtol=1e-15)
    again = _lazy(calls, model_file)  # as a fresh process would
    assert np.allclose(again.jac([0.3, -0.7], [0.2, 1.5]), HOPF.jac([0.3, -0.7], [0.2, 1.5]), rtol=1e-15)
    assert again.key == HOPF.key and calls == [1]
    assert again.exprs == HOPF.exprs and calls == [1, 1]  # built on demand, and it agrees with its entry


def test_editing_a_source_file_gives_a_new_entry(model_file):
    calls: list = []
    _lazy(calls, model_file).f([0.3, -0.7], [0.2, 1.5])
    model_file.write_text("# the model, edited\n")
    other = _lazy(calls, model_file, omega_sign=-1)
    assert np.allclose(other.f([1.0, 0.0], [0.0, 1.5]), [-1.0, -1.5]) and len(calls) == 2
    assert len(list((model_file.parent / "cache" / "systems").glob("model_*.json"))) == 2


def test_a_stale_entry_is_found_when_the_expressions_are_built(model_file, monkeypatch):
    """Same sources, other expressions (what a SymPy upgrade could do): the entry is caught and rewritten."""
    _lazy([], model_file).f([1.0, 0.0], [-1.0, 1.5])
    stale = _lazy([], model_file, omega_sign=-1)
    assert np.allclose(stale.f([1.0, 0.0], [0.0, 1.5]), [-1.0, 1.5])  # the entry's (old) code, unchecked
    with pytest.warns(system_module.StaleModelWarning, match="rewritten"):
        stale.exprs
    assert np.allclose(stale.f([1.0, 0.0], [0.0, 1.5]), [-1.0, -1.5]) and stale.key != HOPF.key
    assert _lazy([], model_file, omega_sign=-1).key == stale.key  # the rewritten entry
    monkeypatch.setenv(system_module.VERIFY_ENV, "1")
    checked = _lazy([], model_file)
    with pytest.warns(system_module.StaleModelWarning):
        assert np.allclose(checked.f([1.0, 0.0], [0.0, 1.5]), [-1.0, 1.5])  # checked before any code is loaded


def test_a_stale_entry_files_the_new_model_under_its_own_key(model_file):
    """Model A computes f; model B (same sources, other expressions) then generates its Jacobian: that
    code must be filed under B's key, so that A, built from expressions, still gets its own Jacobian."""
    x, par = [1.0, 0.0], [0.0, 1.5]
    jac_a, jac_b = [[-3.0, -1.5], [1.5, -1.0]], [[-3.0, 1.5], [-1.5, -1.0]]  # by hand, omega -> -omega
    _lazy([], model_file).f(x, par)
    stale = _lazy([], model_file, omega_sign=-1)
    with pytest.warns(system_module.StaleModelWarning, match="rewritten"):
        assert np.allclose(stale.jac(x, par), jac_b, rtol=1e-15)
    fresh_a = from_sympy([X, Y], [MU, W], [MU * X - W * Y - X * (X**2 + Y**2), W * X + MU * Y - Y * (X**2 + Y**2)])
    assert np.allclose(fresh_a.jac(x, par), jac_a, rtol=1e-15)
    assert np.allclose(_lazy([], model_file, omega_sign=-1).jac(x, par), jac_b, rtol=1e-15)


@pytest.mark.parametrize("handed", ["numba_rhs", "jac"])
def test_a_stale_entry_found_after_code_was_handed_out_raises(model_file, handed):
    """Code of the old expressions held by a caller (a flow) cannot be dropped: a named error, and the
    system itself then serves the new model."""
    x, par = [1.0, 0.0], [0.0, 1.5]
    first = _lazy([], model_file)
    first.numba_rhs if handed == "numba_rhs" else first.jac(x, par)
    stale = _lazy([], model_file, omega_sign=-1)
    stale.numba_rhs if handed == "numba_rhs" else stale.compiled("jac")  # the old model's code, unchecked
    with pytest.warns(system_module.StaleModelWarning), pytest.raises(system_module.StaleModelError, match=handed):
        stale.exprs
    assert np.allclose(stale.jac(x, par), [[-3.0, 1.5], [-1.5, -1.0]], rtol=1e-15)
    if handed == "numba_rhs":
        out = np.zeros(2)
        stale.numba_rhs(np.array(x), np.array(par), out)
        assert np.allclose(out, [-1.0, -1.5], rtol=1e-15)


@pytest.mark.parametrize("damage", ["{not json", '{"key": 3}', ""])
def test_a_corrupt_entry_is_rebuilt(model_file, damage):
    _lazy([], model_file).key
    (entry,) = (model_file.parent / "cache" / "systems").glob("model_*.json")
    entry.write_text(damage)
    calls: list = []
    s = _lazy(calls, model_file)
    assert s.key == HOPF.key and calls == [1] and f'"key": "{HOPF.key}"' in entry.read_text()


def test_a_truncated_generated_module_is_generated_again(model_file):
    s = _lazy([], model_file)
    s.f([0.3, -0.7], [0.2, 1.5])
    (path,) = (model_file.parent / "cache" / "systems").glob("gen_*_f.py")
    text = path.read_text()
    path.write_text(text[:text.index("KEY")])  # valid Python, but not the whole file
    assert np.allclose(_lazy([], model_file).f([0.3, -0.7], [0.2, 1.5]), HOPF.f([0.3, -0.7], [0.2, 1.5]))
    assert path.read_text() == text


def test_a_builder_that_does_not_match_its_names_is_refused(model_file):
    s = system_module.from_source(("x", "z"), ("mu", "omega"), _hopf_builder([]), sources=[model_file], label="hopf")
    with pytest.raises(ValueError, match="not the declared"):
        s.key
    with pytest.raises(ValueError, match="distinct names"):
        system_module.from_source(("x", "x"), (), _hopf_builder([]), sources=[model_file], label="hopf")
    with pytest.raises(ValueError, match="names"):
        system_module.from_source((X,), (), _hopf_builder([]), sources=[model_file], label="hopf")


@pytest.mark.parametrize("bad, match", [
    ({"sources": "model.py"}, "sources must be a non-empty sequence"),
    ({"sources": []}, "sources must be a non-empty sequence"),
    ({"sources": iter([])}, "sources must be a non-empty sequence"),
    ({"sources": ["no/such/model.py"]}, r"sources must be existing files; not found: \['no/such/model.py'\]"),
    ({"label": ""}, "label must be a non-empty str"),
    ({"build": "not a function"}, "build must be callable"),
])
def test_from_source_names_the_bad_argument(model_file, bad, match):
    kwargs = {"build": _hopf_builder([]), "sources": [model_file], "label": "hopf"} | bad
    error = TypeError if "build" in bad else ValueError
    with pytest.raises(error, match=match):
        system_module.from_source(("x", "y"), ("mu", "omega"), kwargs.pop("build"), **kwargs)


def test_the_wheel_names_a_bad_number_of_states():
    with pytest.raises(ValueError, match="n must be 3 or 5"):
        towed_wheel.system(4)


def test_a_system_without_a_builder_says_how_to_make_one():
    with pytest.raises(TypeError, match="from_sympy or from_source"):
        system_module.System(states=("x",), params=()).exprs


def test_the_wheel_in_a_fresh_process_with_its_code_on_disk_imports_no_sympy(tmp_path):
    """Nor Numba, SciPy's statistics or the LIM before a continuation needs its kernels: the imports
    of the cycle continuations and the Hopf points (the start of a branch of cycles) included."""
    import subprocess
    import sys

    code = ("import sys; from shimmylib.models import towed_wheel, brush_tyre, rigid_wheel; "
            "from shimmylib.models.paper import paper_params; s = towed_wheel.system(5); "
            "par = [2.0, *paper_params().values().values()]; x = [0.1, 0.2, 0.05, 0.0, 0.1]; "
            "s.f(x, par); s.jac(x, par); s.dpar(x, par, 'V'); brush_tyre.system(4).key; rigid_wheel.system().key; "
            "from shimmylib.analyses import stability, hopf, limit_cycles; "
            "stability.characteristic_polynomial(paper_params()); hopf.hopf_points(paper_params()); "
            "print(*(m in sys.modules for m in ('numba', 'scipy.stats', 'shimmylib.engines.basins.lim', 'sympy')))")
    env = {**__import__("os").environ, "SHIMMYLIB_CACHE": str(tmp_path)}
    env.pop(system_module.VERIFY_ENV, None)
    run = [subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
           for _ in range(2)]
    assert [r.stdout.split()[-4:] for r in run] == [["False"] * 3 + ["True"], ["False"] * 4]


def test_editing_a_model_module_changes_its_entry(tmp_path, monkeypatch):
    """The wheel's entry is keyed by the model package's source: an edited copy gives a new one."""
    monkeypatch.setenv("SHIMMYLIB_CACHE", str(tmp_path))
    copy = tmp_path / "towed_wheel.py"
    copy.write_text(Path(towed_wheel.__file__).read_text())
    monkeypatch.setattr(towed_wheel, "SOURCES", (copy,))
    assert towed_wheel.system.__wrapped__(5).key == towed_wheel.system(5).key
    entries = lambda: sorted((tmp_path / "systems").glob("model_*.json"))  # noqa: E731
    before = entries()
    copy.write_text(copy.read_text() + "\n# edited\n")
    assert towed_wheel.system.__wrapped__(5).key == towed_wheel.system(5).key  # same expressions, built again
    assert len(entries()) == len(before) + 1


@pytest.mark.parametrize("make", [lambda: HOPF, lambda: towed_wheel.system(5)], ids=["from_sympy", "from_source"])
def test_a_system_pickles_with_its_definition_only(make):
    """Systems travel to worker processes; generated code loaded here does not (it would not unpickle)."""
    import pickle

    s = make()
    x, par = [0.3, -0.7], [0.2, 1.5]
    if s.n == 5:
        x, par = [0.1, -0.2, 0.05, 0.02, 0.3], [2.0, *paper_params(k_nl=-0.05).values().values()]
    expected = s.jac(x, par)
    copy = pickle.loads(pickle.dumps(s))
    assert copy is not s and copy.states == s.states and "_code" not in copy.__dict__
    assert np.array_equal(copy.jac(x, par), expected)
