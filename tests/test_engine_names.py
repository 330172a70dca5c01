"""No public engine call takes a parameter or a state by position (issue 23): names only.

Three checks: a scan of the signatures of every public function, method and dataclass field of
``shimmylib.engines`` (no argument annotated to take a position and a name, ``int | str``, and no
argument that chooses a parameter or a state annotated with ``int``; the scan is shown to see planted
offenders); direct calls of :class:`~shimmylib.engines.system.System` with a position, refused
naming the argument; and the continuation problems asking a hand-written
:class:`~shimmylib.engines.continuation.field.Field` for derivatives by name only.
"""

from __future__ import annotations

import dataclasses
import enum
import importlib
import inspect
import pkgutil
import re

import numpy as np
import pytest
import sympy as sp

import shimmylib.engines as engines
from shimmylib.engines.continuation import Collocation, EquilibriumProblem, FoldCurve, HopfCurve, VectorField
from shimmylib.engines.continuation.codim2 import pairing_gradient
from shimmylib.engines.system import from_sympy

#: Arguments that choose a parameter or a state: they must take its name (``k`` is a count where used).
CHOOSERS = {"free", "name", "names", "component", "coordinate", "coordinates", "state", "states", "observable",
            "nu", "parameter", "param", "params", "mu_index", "index_of"}

x, y, eps, a, b = sp.symbols("x y eps a b")
#: Cusp normal form with an unused first parameter: the free ones are not first in ``par``.
CUSP = from_sympy([x], [eps, a, b], [a + b * x - x**3], name="cusp_third")
#: Hopf normal form in (x, y) with the bifurcation parameter ``b`` second and a frequency-like ``a``.
HOPF = from_sympy([x, y], [eps, b, a], [b * x - a * y - x * (x**2 + y**2), a * x + b * y - y * (x**2 + y**2)],
                  name="hopf_named")


def _public_callables():
    """``(qualified name, callable)`` of every public function, class (its constructor) and method
    of the modules of ``shimmylib.engines``, each once."""
    modules = [engines] + [importlib.import_module(m.name)
                           for m in pkgutil.walk_packages(engines.__path__, "shimmylib.engines.")]
    seen = set()
    for module in modules:
        for name, obj in vars(module).items():
            if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__ or id(obj) in seen:
                continue
            seen.add(id(obj))
            if inspect.isfunction(obj):
                yield f"{module.__name__}.{name}", obj
            elif inspect.isclass(obj):
                if not issubclass(obj, enum.Enum):  # an enum is called with a value, not by these names
                    yield f"{module.__name__}.{name}", obj
                for method_name, member in vars(obj).items():
                    function = member.__func__ if isinstance(member, (classmethod, staticmethod)) else member
                    if not method_name.startswith("_") and inspect.isfunction(function):
                        yield f"{module.__name__}.{name}.{method_name}", function


def _members(annotation: str) -> set[str]:
    """The members of a union annotation at its top level (``"int | str"`` -> ``{"int", "str"}``;
    ``"dict[str, int]"`` -> ``{"dict[str, int]"}``), ``Optional``/``Union`` spelled out included."""
    text = re.sub(r"\s+", "", annotation).strip("'\"")
    match = re.fullmatch(r"(?:typing\.)?(Union|Optional)\[(.*)\]", text)
    if match:
        text = match.group(2).replace(",", "|")
    members, depth, start = set(), 0, 0
    for i, char in enumerate(text + "|"):
        if char in "[(":
            depth += 1
        elif char in "])":
            depth -= 1
        elif char == "|" and depth == 0:
            members.add(text[start:i].strip("'\""))
            start = i + 1
    return members


def _integer(member: str) -> bool:
    return member in ("int", "np.integer", "numpy.integer", "Integral", "numbers.Integral")


def positional_arguments(qualname: str, function) -> list[str]:
    """The arguments of ``function`` that take, or may take, a position where a name would do: a
    union of an integer and a string, or a chooser of :data:`CHOOSERS` annotated with an integer or
    not annotated at all."""
    try:
        signature = inspect.signature(function)
    except (TypeError, ValueError):  # a builtin or a Protocol's constructor: nothing to read
        return []
    found = []
    for p in signature.parameters.values():
        if p.name in ("self", "cls") or p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
            continue
        annotation = p.annotation if isinstance(p.annotation, str) else inspect.formatannotation(p.annotation)
        members = _members(annotation)
        if any(map(_integer, members)) and "str" in members:
            found.append(f"{qualname}({p.name}: {annotation}): a position or a name")
        elif p.name in CHOOSERS and (p.annotation is p.empty or any(map(_integer, members))):
            found.append(f"{qualname}({p.name}: {annotation}): chooses a parameter or state by position")
    return found


def test_no_public_engine_call_takes_a_parameter_or_state_position():
    found = [line for qualname, function in _public_callables() for line in positional_arguments(qualname, function)]
    assert not found, "\n".join(found)


def test_the_scan_sees_a_planted_position():
    def by_either(x, par, k: int | str): ...
    def by_union(free: "Union[int, str]"): ...
    def by_position(component: int = 0): ...
    def unannotated(state): ...
    def by_name(component: str | None, coordinates: dict[str, int], n: int, index: int): ...

    @dataclasses.dataclass(frozen=True)
    class Chooser:
        observable: int | None = None

    for planted in (by_either, by_union, by_position, unannotated, Chooser):
        assert positional_arguments("planted", planted), planted
    assert positional_arguments("planted", by_name) == []
    assert len(list(_public_callables())) > 100  # the scan reads the engines, not an empty list


@pytest.mark.parametrize("position", [0, 1, np.int64(1), True, 1.0, None])
def test_a_system_refuses_a_parameter_position_naming_the_argument(position):
    x0, par = [0.3, -0.2], [0.0, 0.1, 1.0]
    for call in (lambda: HOPF.param_index(position), lambda: HOPF.dpar(x0, par, position),
                 lambda: HOPF.jac_dpar(x0, par, position)):
        with pytest.raises(TypeError, match="name must be a parameter name"):
            call()
    assert HOPF.param_index("a") == 2 and np.allclose(HOPF.dpar(x0, par, "a"), [0.2, 0.3])


def recording(system) -> tuple[VectorField, list]:
    """A :class:`VectorField` of ``system`` that records what its derivatives are asked for by."""
    asked = []

    def dpar(x, par, name):
        asked.append(name)
        return system.dpar(x, par, name)

    def jac_dpar(x, par, name):
        asked.append(name)
        return system.jac_dpar(x, par, name)

    return VectorField(system.n, system.f, system.jac, dpar, system.hess, jac_dpar, params=system.params,
                       states=system.states), asked


def test_the_continuation_problems_ask_a_field_for_derivatives_by_name():
    """Equilibria, fold and Hopf curves and collocation (with the codim-2 gradient) on fields whose
    free parameters are not first in ``par``: every derivative is asked for by a free parameter's
    name, and the answer is that of the system itself."""
    cusp, asked = recording(CUSP)
    par = [7.0, 0.0, 0.0]
    problem = EquilibriumProblem(cusp, par, "b")
    assert np.array_equal(problem.jacobian(problem.point([0.5])),
                          EquilibriumProblem(CUSP, par, "b").jacobian(problem.point([0.5])))
    fold = FoldCurve(cusp, [7.0, -2.0 / np.sqrt(27.0), 1.0], ("b", "a"))
    z0, _ = fold.start([1.0 / np.sqrt(3.0)])
    fold.jacobian(z0)
    assert asked and set(asked) == {"a", "b"} and all(type(k) is str for k in asked)

    hopf, asked = recording(HOPF)
    curve = HopfCurve(hopf, [7.0, 0.0, 1.0], ("a", "b"))
    curve.jacobian(curve.start([0.0, 0.0])[0])
    coll = Collocation(hopf, [7.0, 0.25, 1.0], ["b", "a"], ntst=4)
    tau = np.linspace(0.0, 1.0, coll.n_nodes)
    u = coll.join(0.5 * np.column_stack([np.cos(2 * np.pi * tau), np.sin(2 * np.pi * tau)]), 2 * np.pi,
                  coll.par)
    coll.linearisation(u, 2)
    vc = wc = np.ones((2, coll.ntst * coll.ncol))
    pairing_gradient(coll, hopf.hess, hopf.jac_dpar, u, vc, wc, 0.0)
    assert asked and set(asked) == {"a", "b"} and all(type(k) is str for k in asked)
