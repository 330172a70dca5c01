"""One interface for a dynamical system, built once from a SymPy model, taken by every engine.

:func:`from_sympy` turns states, parameters and right-hand-side expressions into a :class:`System`:

.. math::

    \\dot x = f(x, \\mathrm{par}), \\qquad x \\in \\mathbb R^n, \\quad \\mathrm{par} \\in \\mathbb R^k .

A :class:`System` evaluates, exactly (SymPy differentiates, then code is generated), the field ``f``,
its Jacobian ``df_i/dx_j``, the derivatives with respect to each parameter ``df_i/dpar_k`` and
``d2 f_i/dx_j dpar_k``, and the second and third state-derivative tensors that normal forms need;
:meth:`System.numba_rhs` gives the same field as a compiled ``rhs(x, q, out)`` for the batched
integrator of :mod:`shimmylib.engines.basins.batched`.

Conventions (all evaluators)
----------------------------
``x`` has shape ``(n, ...)``; ``par`` is a sequence of ``k`` values, each a scalar or an array that
broadcasts against ``x[0]`` (so a parameter grid is evaluated in one call). Outputs carry the
broadcast shape as trailing axes: ``f -> (n, ...)``, ``jac -> (n, n, ...)``, ``hess -> (n, n, n, ...)``,
``d3 -> (n, n, n, n, ...)``.

Generated code
--------------
Every tensor is printed by the one code generator, :mod:`shimmylib.engines.codegen`, as a plain
NumPy module (common subexpressions shared) and written once to
``<cache>/systems/gen_<key>_<tensor>.py``, where the key (:attr:`System.key`) hashes the expressions,
the symbol names and this generator's version; a fresh process that asks for the same model imports
the module instead of differentiating and printing again. Tensors are generated on first use only
(the third-derivative tensor of a large model is never built unless a normal form asks for it). A
module that cannot be imported, or does not end with its own key (truncated), is generated again.

Models known by their source
----------------------------
Building a model's expressions needs SymPy, whose import alone costs most of a fresh process's
start-up. :func:`from_source` takes, instead of expressions, the state and parameter names, a
function that builds the expressions, the source files that function reads, and a label for the
model's structural arguments (number of states, cells, scheme...). Such a system builds nothing and
imports no SymPy until an expression is needed: its key is read from
``<cache>/systems/model_<source key>.json``, the *source key* hashing the contents of those files,
of this module and of the code generator, the label and the names. On a miss, or an unreadable entry,
the expressions are built and hashed, and the entry is written. An entry only names an expression
key, so generated code stays keyed by expressions. It can point to old code only if the
expressions change while none of the hashed files does (a builder that reads something outside its
files; the installed SymPy version is hashed too, since a release may build the same model
differently); two checks catch that. With
``SHIMMYLIB_VERIFY=1`` in the environment, every such system builds its expressions and compares
the keys before any code is loaded; and whenever a process builds the expressions anyway (a tensor
not generated yet, a symbolic analysis of the model), it compares too; a missing tensor is named by
the key checked so. A mismatch rewrites the entry, drops the code loaded under the old key and warns
with :class:`StaleModelWarning`, or raises :class:`StaleModelError` if such code was already handed
out (to a flow, which would keep evaluating the old model).

Example
-------
>>> import sympy as sp
>>> x, y, mu = sp.symbols("x y mu")
>>> hopf = from_sympy([x, y], [mu], [mu * x - y - x * (x**2 + y**2), x + mu * y - y * (x**2 + y**2)])
>>> hopf.f([1.0, 0.0], [0.5]).tolist()
[-0.5, 1.0]
>>> hopf.jac([0.0, 0.0], [0.5]).tolist()
[[0.5, -1.0], [1.0, 0.5]]
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import importlib.metadata
import json
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from . import checks
from .codegen import GENERATOR_VERSION, array_module_source, cached_field, flat_entries, generated, load_generated
from .storage import atomic_write_text, cache_dir

if TYPE_CHECKING:  # SymPy is imported where expressions are built, not by importing this module
    import sympy as sp

__all__ = ["StaleModelError", "StaleModelWarning", "System", "from_source", "from_sympy"]

#: Environment variable that makes every source-keyed system check its entry against its expressions.
VERIFY_ENV = "SHIMMYLIB_VERIFY"

#: What a model builder returns: state symbols, parameter symbols and one expression per state.
Model = tuple["tuple[sp.Symbol, ...]", "tuple[sp.Symbol, ...]", "tuple[sp.Expr, ...]"]


class StaleModelWarning(RuntimeWarning):
    """A source-keyed entry named other expressions than the model's builder gives now (it is rewritten)."""


class StaleModelError(RuntimeError):
    """A source-keyed system found its entry stale after it had handed out compiled code of the old
    expressions (a :meth:`System.numba_rhs` or a :meth:`System.compiled` function that a flow holds)."""


def _derive_by_states(array: sp.NDimArray, x: Sequence[sp.Symbol]) -> sp.NDimArray:
    """``d array[...] / d x_k`` with the new index last (shape ``array.shape + (len(x),)``).

    Only the non-zero entries are differentiated, each only by the states it contains (the others
    give zero): the same expressions as ``permutedims(derive_by_array(array, x), ...)``, without
    differentiating every entry by every state (which dominates the generation of a large, sparse
    model's Hessian).
    """
    import sympy as sp

    n = len(x)
    flat = flat_entries(array)
    out = [sp.S.Zero] * (len(flat) * n)
    for a, e in enumerate(flat):
        if e != 0:
            free = e.free_symbols
            for k, xk in enumerate(x):
                if xk in free:
                    out[a * n + k] = e.diff(xk)
    return sp.Array(out, array.shape + (n,))


def _checked(states: Sequence[sp.Symbol], params: Sequence[sp.Symbol], exprs: Sequence[sp.Expr]) -> Model:
    """``(states, params, exprs)`` as tuples, or :class:`ValueError` saying what is inconsistent."""
    import sympy as sp

    states, params = tuple(states), tuple(params)
    exprs = tuple(sp.sympify(e) for e in exprs)
    if not states:
        raise ValueError("states must hold at least one symbol")
    if len(exprs) != len(states):
        raise ValueError(f"exprs has {len(exprs)} expressions for {len(states)} states")
    if not all(isinstance(s, sp.Symbol) for s in states + params):
        raise ValueError("states and params must be sympy Symbols")
    _distinct([s.name for s in states + params])
    free = set().union(*(e.free_symbols for e in exprs)) - set(states) - set(params)
    if free:
        raise ValueError(f"exprs use symbols that are neither states nor params: {sorted(map(str, free))}")
    _smooth(exprs)
    return states, params, exprs


def _smooth(exprs: Sequence[sp.Expr]) -> None:
    """:class:`ValueError` naming the first term of ``exprs`` that is not smooth (``Abs``, ``sign``,
    ``Heaviside``, ``Min``, ``floor``, ``Piecewise``, ...): the exact derivatives the engines need do
    not exist there (SymPy would differentiate them into ``sign``, ``DiracDelta`` or nothing at all)."""
    import sympy as sp

    kinds = (sp.Abs, sp.sign, sp.Heaviside, sp.DiracDelta, sp.Min, sp.Max, sp.floor, sp.ceiling, sp.frac,
             sp.Mod, sp.Piecewise, sp.re, sp.im, sp.arg, sp.conjugate)
    for i, e in enumerate(exprs):
        rough = sorted(e.atoms(*kinds), key=sp.default_sort_key)
        if rough:
            raise ValueError(f"exprs[{i}] has the non-smooth term {rough[0]} ({type(rough[0]).__name__}); write the "
                             f"field without it (e.g. sqrt(x**2 + eps**2) for Abs(x))")


def _distinct(names: Sequence[str]) -> None:
    """:class:`ValueError` unless the state and parameter ``names`` are all different."""
    if len(set(names)) != len(names):
        raise ValueError(f"states and params must have distinct names, got {list(names)}")


def _verify() -> bool:
    """Whether ``SHIMMYLIB_VERIFY`` asks source-keyed systems to check their entries."""
    return os.environ.get(VERIFY_ENV, "") not in ("", "0")


def _source_key(sources: Sequence[Path | str], label: str, states: tuple[str, ...], params: tuple[str, ...]) -> str:
    """Hash of the contents of ``sources``, of this module and of :mod:`.codegen`, the installed SymPy
    version (read from its metadata, without importing it: a release may build the same model
    differently), ``label`` and the names (no paths: two checkouts of the same code share entries)."""
    own = (Path(__file__), Path(__file__).with_name("codegen.py"))  # the system contract, the code generator
    files = {Path(p).resolve() for p in (*sources, *own)}
    digests = sorted((f.name, hashlib.sha256(f.read_bytes()).hexdigest()) for f in files)
    text = repr((GENERATOR_VERSION, digests, _sympy_version(), label, states, params))
    return hashlib.sha256(text.encode()).hexdigest()[:24]


@functools.lru_cache(maxsize=1)
def _sympy_version() -> str:
    """The installed SymPy's version ("" if its metadata is missing)."""
    try:
        return importlib.metadata.version("sympy")
    except importlib.metadata.PackageNotFoundError:
        return ""


@dataclass(frozen=True, eq=False)
class System:
    """An autonomous ODE ``dx/dt = f(x, par)`` with exact derivatives; build it with :func:`from_sympy`
    (from expressions) or :func:`from_source` (from a model builder, expressions built when needed).

    Attributes
    ----------
    states : tuple of str
        State names, in the order of ``x`` (length ``n``).
    params : tuple of str
        Parameter names, in the order of ``par`` (length ``k``).
    name : str
        A label for messages and file names.
    exprs : tuple of sympy.Expr
        The right-hand side, one expression per state (built on first access).
    """

    states: tuple[str, ...]
    params: tuple[str, ...]
    name: str = "system"
    _build: Callable[[], Model] | None = field(default=None, repr=False)
    #: ``(source key, label)`` of a system made by :func:`from_source`; None for :func:`from_sympy`.
    _source: tuple[str, str] | None = field(default=None, repr=False)

    def __getstate__(self) -> dict:
        """Only the definition is pickled (for a worker process); what was built or loaded is not."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    # ------------------------------------------------------------------ shape and naming
    @property
    def n(self) -> int:
        """Number of states."""
        return len(self.states)

    @property
    def k(self) -> int:
        """Number of parameters."""
        return len(self.params)

    def param_index(self, name: str) -> int:
        """Position in ``par`` of the parameter called ``name`` (one of :attr:`params`).

        Raises
        ------
        TypeError
            If ``name`` is not a string (a position is not accepted), naming the argument.
        ValueError
            If the system has no parameter of that name, listing its parameters.
        """
        return checks.named("name", name, self.params, "parameter")

    def par(self, values: Mapping[str, ArrayLike]) -> list:
        """The parameter sequence from a mapping by name; every parameter must be given."""
        missing = [p for p in self.params if p not in values]
        if missing:
            raise ValueError(f"missing parameter values for {missing} of {self.name}")
        return [values[p] for p in self.params]

    # ------------------------------------------------------------------ the model and its key
    @functools.cached_property
    def _model(self) -> Model:
        """States, parameters and expressions, built once (a source-keyed system checks its entry)."""
        if self._build is None:
            raise TypeError(f"{self.name} has no model builder: make a System with from_sympy or from_source")
        states, params, exprs = _checked(*self._build())
        names = (tuple(s.name for s in states), tuple(s.name for s in params))
        if names != (self.states, self.params):
            raise ValueError(f"the builder of {self.name} gives states {names[0]} and parameters {names[1]}, "
                             f"not the declared {self.states} and {self.params}")
        object.__setattr__(self, "_model", (states, params, exprs))  # seen by the check below
        if self._source is not None and "key" in self.__dict__:
            self._check_entry(self.__dict__["key"])
        return states, params, exprs

    @property
    def exprs(self) -> tuple[sp.Expr, ...]:
        """The right-hand side, one expression per state."""
        return self._model[2]

    @property
    def symbols(self) -> tuple[tuple[sp.Symbol, ...], tuple[sp.Symbol, ...]]:
        """``(state symbols, parameter symbols)`` of the expressions, in the order of ``x`` and ``par``
        (lengths ``n`` and ``k``; the model is built on first access)."""
        return self._model[:2]

    def _expression_key(self) -> str:
        import sympy as sp

        text = repr((GENERATOR_VERSION, self.states, self.params, [sp.srepr(e) for e in self.exprs]))
        return hashlib.sha256(text.encode()).hexdigest()[:20]

    @functools.cached_property
    def key(self) -> str:
        """Hash of the model (expressions and symbol names) and of the code generator.

        A :func:`from_source` system reads it from its source-keyed entry without building the
        expressions (see the module docstring); with ``SHIMMYLIB_VERIFY`` set it builds and checks.
        """
        if self._source is None or _verify() or "_model" in self.__dict__:
            return self._check_entry(None)
        return self._read_entry() or self._check_entry(None)

    @property
    def _entry_path(self) -> Path:
        return cache_dir() / "systems" / f"model_{self._source[0]}.json"

    def _read_entry(self) -> str | None:
        """The expression key the source-keyed entry names; None if it is missing or garbled."""
        try:
            entry = json.loads(self._entry_path.read_text())
            if entry["states"] == list(self.states) and entry["params"] == list(self.params) \
                    and isinstance(entry["key"], str):
                return entry["key"]
        except (OSError, ValueError, KeyError, TypeError):
            pass
        return None

    def _check_entry(self, used: str | None) -> str:
        """The expression key; a source-keyed system (re)writes its entry when it names another key,
        and if code was loaded under another key ``used``, drops that code and warns, or raises
        :class:`StaleModelError` if some of it was handed out (held by a flow, say)."""
        key = self._expression_key()
        if self._source is None:
            return key
        path, written = self._entry_path, self._read_entry()
        if written != key:
            if written is not None:
                warnings.warn(f"{self.name}: the cached entry {path} named expressions {written}, its builder "
                              f"gives {key}; the entry is rewritten", StaleModelWarning, stacklevel=3)
            entry = {"key": key, "label": self._source[1], "states": list(self.states), "params": list(self.params)}
            try:
                atomic_write_text(path, json.dumps(entry, indent=1))
            except OSError:  # a read-only cache: the next process builds the expressions again
                pass
        if used is not None and used != key:
            self.__dict__["key"] = key
            self._code.clear()
            handed = sorted(self._handed | ({"numba_rhs"} & self.__dict__.keys()))
            self.__dict__.pop("numba_rhs", None)
            self._handed.clear()
            if handed:
                raise StaleModelError(f"{self.name}: compiled code of the stale expressions {used} "
                                      f"({', '.join(handed)}) was already handed out; rebuild what holds it "
                                      f"(the entry {path} is rewritten)")
        return key

    # ------------------------------------------------------------------ symbolic tensors
    @functools.cached_property
    def _jacobian_matrix(self) -> sp.Matrix:
        import sympy as sp

        x, _ = self.symbols
        return sp.Matrix(self.exprs).jacobian(x)

    def _symbolic(self, what: str) -> sp.Array:
        import sympy as sp

        x, q = self.symbols
        if what == "f":
            return sp.Array(list(self.exprs))
        if what == "jac":
            return sp.Array(self._jacobian_matrix)
        if what == "fjac":  # both, their common subexpressions shared
            return sp.Array(list(self.exprs) + list(self._jacobian_matrix))
        if what == "hess":
            return self._hess_array
        if what == "d3":
            return _derive_by_states(self._hess_array, x)
        kind, _, j = what.partition("_")
        if kind == "dpar":
            return sp.Array([e.diff(q[int(j)]) for e in self.exprs])
        if kind == "jacdpar":
            return sp.Array(self._jacobian_matrix.diff(q[int(j)]))
        raise KeyError(what)

    @functools.cached_property
    def _hess_array(self) -> sp.Array:
        import sympy as sp

        x, _ = self.symbols
        return _derive_by_states(sp.Array(self._jacobian_matrix), x)

    @functools.cached_property
    def _code(self) -> dict[str, Callable]:
        """Generated functions loaded in this process, by tensor name."""
        return {}

    @functools.cached_property
    def _handed(self) -> set[str]:
        """Tensors whose function :meth:`compiled` returned to a caller outside this class."""
        return set()

    def compiled(self, what: str) -> Callable:
        """The generated NumPy function of one tensor, for a caller that keeps it (a flow); a stale
        entry found later raises :class:`StaleModelError` instead of silently dropping it.

        ``what`` names the tensor: ``"f"``, ``"jac"``, ``"hess"``, ``"d3"``, ``"dpar_<name>"`` or
        ``"jacdpar_<name>"`` (``name`` one of :attr:`params`, as :meth:`dpar` takes it). The function
        takes the ``n`` states and the ``k`` parameters as separate arguments, ``g(*x, *par)``, and
        returns the tensor with the broadcast shape as trailing axes (as :meth:`f`, :meth:`jac`, ...
        do). :class:`ValueError` naming ``what`` for another tensor or an unknown parameter.
        """
        kind, _, name = what.partition("_")
        if kind in ("dpar", "jacdpar"):
            what = f"{kind}_{checks.named('what', name, self.params, 'parameter')}"
        elif what not in ("f", "jac", "hess", "d3"):
            raise ValueError(f"what must be 'f', 'jac', 'hess', 'd3', 'dpar_<name>' or 'jacdpar_<name>', "
                             f"got {what!r}")
        code = self._function(what)
        self._handed.add(what)
        return code

    def _function(self, what: str) -> Callable:
        """The generated NumPy function of one tensor (built symbolically only if not on disk)."""
        if what not in self._code:
            code = load_generated(f"{self.key}_{what}")
            if code is None:  # a miss: build the model first (a source-keyed key is then checked)
                x, q = self.symbols
                code = generated(f"{self.key}_{what}", lambda k: array_module_source(self._symbolic(what), (*x, *q), k))
            self._code[what] = code
        return self._code[what]

    def _eval(self, what: str, x: ArrayLike, par: Sequence[ArrayLike]) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        if x.ndim == 0 or x.shape[0] != self.n:
            raise ValueError(f"x must have shape ({self.n}, ...) for {self.name}, got {x.shape}")
        if len(par) != self.k:
            raise ValueError(f"par must hold {self.k} values {list(self.params)} for {self.name}, got {len(par)}")
        return self._function(what)(*x, *map(_argument, par))

    # ------------------------------------------------------------------ numeric evaluators
    def f(self, x: ArrayLike, par: Sequence[ArrayLike]) -> np.ndarray:
        """The field ``f(x, par)``; shape ``(n, ...)``."""
        return self._eval("f", x, par)

    def jac(self, x: ArrayLike, par: Sequence[ArrayLike]) -> np.ndarray:
        """The Jacobian ``df_i/dx_j``; shape ``(n, n, ...)``."""
        return self._eval("jac", x, par)

    def f_jac(self, x: ArrayLike, par: Sequence[ArrayLike]) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`f` and :meth:`jac` in one generated function, their common subexpressions evaluated
        once (a Newton step of collocation needs both at the same points): shapes ``(n, ...)`` and
        ``(n, n, ...)``."""
        both = self._eval("fjac", x, par)
        return both[: self.n], both[self.n:].reshape((self.n, self.n) + both.shape[1:])

    def dpar(self, x: ArrayLike, par: Sequence[ArrayLike], name: str) -> np.ndarray:
        """``df_i/dpar_k`` for the parameter ``par_k`` called ``name``; shape ``(n, ...)``.

        A position is refused (:class:`TypeError`), an unknown name too (:class:`ValueError`), each
        naming the argument ``name``.
        """
        return self._eval(f"dpar_{self.param_index(name)}", x, par)

    def jac_dpar(self, x: ArrayLike, par: Sequence[ArrayLike], name: str) -> np.ndarray:
        """``d2 f_i / dx_j dpar_k`` for the parameter ``par_k`` called ``name``; shape ``(n, n, ...)``;
        errors as :meth:`dpar`."""
        return self._eval(f"jacdpar_{self.param_index(name)}", x, par)

    def hess(self, x: ArrayLike, par: Sequence[ArrayLike]) -> np.ndarray:
        """Second derivatives ``d2 f_i / dx_j dx_k``; shape ``(n, n, n, ...)``."""
        return self._eval("hess", x, par)

    def d3(self, x: ArrayLike, par: Sequence[ArrayLike]) -> np.ndarray:
        """Third derivatives ``d3 f_i / dx_j dx_k dx_l``; shape ``(n, n, n, n, ...)``."""
        return self._eval("d3", x, par)

    @functools.cached_property
    def numba_rhs(self) -> Callable:
        """The field as a Numba function ``rhs(x, q, out)`` (float64 ``x`` (n,), ``q`` (k,), ``out`` (n,))."""
        def build() -> tuple:
            import sympy as sp

            x, q = self.symbols
            # plain positional names, so that a state called ``x`` or ``out`` cannot shadow an argument
            xs, qs = sp.symbols(f"_x0:{self.n}"), sp.symbols(f"_q0:{self.k}") if self.k else ()
            rename = dict(zip((*x, *q), (*xs, *qs)))
            return [e.xreplace(rename) for e in self.exprs], xs, qs

        return cached_field(lambda: self.key, build)


def _argument(value: ArrayLike) -> np.ndarray | np.float64:
    """A parameter value for generated code: a NumPy scalar (arithmetic on 0-d arrays is several times
    slower, and an ODE solver evaluates one state at a time) or a float array."""
    if isinstance(value, np.float64):
        return value
    value = np.asarray(value, dtype=float)
    return value[()] if value.ndim == 0 else value


def from_sympy(states: Sequence[sp.Symbol], params: Sequence[sp.Symbol], exprs: Sequence[sp.Expr], *,
               name: str = "system") -> System:
    """Build a :class:`System` from SymPy states, parameters and right-hand-side expressions.

    Parameters
    ----------
    states : sequence of sympy.Symbol, length n
        State symbols, in the order of ``x``.
    params : sequence of sympy.Symbol, length k
        Parameter symbols, in the order of ``par`` (a continuation parameter is one of them).
    exprs : sequence of sympy.Expr, length n
        ``dx_i/dt``, one expression per state, in the states and parameters only.
    name : str
        A label used in error messages.

    Raises
    ------
    ValueError
        If the lengths differ, a name repeats, an expression uses a symbol that is neither a state
        nor a parameter, or it has a non-smooth term (``Abs``, ``sign``, ``Heaviside``, ``Min``, ...)
        whose exact derivatives do not exist.
    """
    model = _checked(states, params, exprs)
    return System(states=tuple(s.name for s in model[0]), params=tuple(s.name for s in model[1]), name=name,
                  _build=functools.partial(_given, model))


def _given(model: Model) -> Model:
    """The builder of a :func:`from_sympy` system (a partial of this pickles, a lambda would not)."""
    return model


def from_source(states: Sequence[str], params: Sequence[str], build: Callable[[], Model], *,
                sources: Sequence[Path | str], label: str, name: str = "system") -> System:
    """A :class:`System` whose expressions ``build()`` makes only when they are needed.

    Its generated code is found through an entry keyed by the contents of ``sources`` and of the code
    generator, ``label`` and the names (see "Models known by their source" in the module docstring),
    so that a process that finds every tensor it needs on disk imports no SymPy.

    Parameters
    ----------
    states, params : sequence of str
        The names of the states and parameters ``build`` gives, in order (checked when it runs).
    build : callable
        Returns ``(state symbols, parameter symbols, expressions)`` as :func:`from_sympy` takes them;
        a module-level function or a :func:`functools.partial` of one, so that the system pickles.
    sources : sequence of path
        Every source file whose content determines what ``build`` returns (the code generator is
        always included). Editing any of them gives a new entry.
    label : str
        Identifies this model among those ``sources`` define: the builder and its structural
        arguments, e.g. ``"towed_wheel.system(5)"``.
    name : str
        A label used in error messages.

    Raises
    ------
    ValueError
        If the names are empty or repeat, ``sources`` is empty or names a file that does not exist, or
        ``label`` is empty (at once); or if the builder's output is inconsistent or does not match the
        names (when it runs).
    TypeError
        If ``build`` is not callable.
    """
    states, params = tuple(states), tuple(params)
    if not states:
        raise ValueError("states must hold at least one name")
    if not all(isinstance(s, str) for s in states + params):
        raise ValueError("states and params of from_source must be names (str)")
    _distinct(states + params)
    if not callable(build):
        raise TypeError(f"build must be callable, got {build!r}")
    if isinstance(sources, (str, Path)) or not (sources := tuple(sources)):
        raise ValueError(f"sources must be a non-empty sequence of file paths, got {sources!r}")
    missing = [str(p) for p in sources if not Path(p).is_file()]
    if missing:
        raise ValueError(f"sources must be existing files; not found: {missing}")
    if not isinstance(label, str) or not label:
        raise ValueError(f"label must be a non-empty str, got {label!r}")
    return System(states=states, params=params, name=name, _build=build,
                  _source=(_source_key(sources, label, states, params), label))
