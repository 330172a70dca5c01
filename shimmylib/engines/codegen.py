"""The one code generator: SymPy expressions printed once as Python modules, cached on disk by a key.

Two targets, one place:

* NumPy modules (:func:`compile_array`, and :func:`generated` / :func:`load_generated` with
  :func:`array_module_source` for the tensors of a :class:`~shimmylib.engines.system.System`): a
  function ``g(*args)`` evaluating a symbolic array, common subexpressions shared, broadcasting over
  its arguments, written to ``<cache>/systems/gen_<key>.py``. The key hashes the arguments' names, the
  array and :data:`GENERATOR_VERSION`; the file ends with ``KEY = <key>``, so a truncated one is
  generated again.
* Numba fields (:func:`compile_field`, :func:`cached_field`): ``rhs(x, q, out)`` writing ``dx/dt``,
  compiled with :func:`field_signature` for the batched integrator of
  :mod:`shimmylib.engines.basins.batched` and the DOP853 kernels of flows, written to
  ``<cache>/numba_fields/field_<hash>.py`` (the hash covers this module's source) and compiled with
  Numba's disk cache.

SymPy and Numba are imported only when code is generated or compiled, never by importing this module.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import math
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Sequence

from .storage import atomic_write_text, cache_dir

if TYPE_CHECKING:  # SymPy is imported where code is generated, not by importing this module
    import sympy as sp

__all__ = ["GENERATOR_VERSION", "array_module_source", "cached_field", "compile_array", "compile_field",
           "field_signature", "flat_entries", "generated", "load_generated"]

#: Bump when the printed code changes shape, so that old generated modules are not reused.
GENERATOR_VERSION = 2


# --------------------------------------------------------------------------- NumPy modules
def _tensor_source(name: str, entries: Sequence[tuple[int, sp.Expr]], shape: tuple[int, ...],
                   args: Sequence[sp.Symbol]) -> str:
    """Module source defining ``name(*args)``, which fills the nonzero ``entries`` (flat index,
    expression) of ``shape``."""
    import sympy as sp
    from sympy.printing.numpy import NumPyPrinter

    printer = NumPyPrinter({"fully_qualified_modules": False, "allow_unknown_functions": False})
    temps, reduced = sp.cse([e for _, e in entries], symbols=sp.numbered_symbols("_t"))
    arg_names = [f"_a{i}" for i in range(len(args))]
    rename = {s: sp.Symbol(a) for s, a in zip(args, arg_names)}
    lines = [f"def {name}({', '.join(arg_names)}):"]
    # Python and NumPy float scalars are skipped: numpy.shape of a scalar costs microseconds, and an
    # ODE solver calls these functions with scalar arguments at every stage
    lines.append(f"    _shape = numpy.broadcast_shapes(*{{numpy.shape(_v) for _v in ({', '.join(arg_names)},)"
                 f" if not isinstance(_v, float)}})")
    lines.append(f"    _out = numpy.zeros(({math.prod(shape)},) + _shape)")
    for t, e in temps:
        lines.append(f"    {t} = {printer.doprint(e.xreplace(rename))}")
    for (i, _), e in zip(entries, reduced):
        lines.append(f"    _out[{i}] = {printer.doprint(e.xreplace(rename))}")
    lines.append(f"    return _out.reshape({shape!r} + _shape)")
    # only the functions used: ``from numpy import *`` would import numpy.testing and numpy.f2py
    imports = [f"from {module} import {', '.join(sorted(names))}"
               for module, names in sorted(printer.module_imports.items())]
    return "\n".join(["import numpy", *imports, "", ""] + lines) + "\n"


def flat_entries(array: sp.NDimArray) -> list[sp.Expr]:
    """The entries of ``array`` in C order (a rank-1 array as it is)."""
    return list(array.reshape(math.prod(array.shape))) if array.rank() > 1 else list(array)


def array_module_source(array: sp.NDimArray, args: Sequence[sp.Symbol], key: str) -> str:
    """The generated module of ``g(*args)`` evaluating ``array``; its last line records ``key``."""
    entries = [(i, e) for i, e in enumerate(flat_entries(array)) if e != 0]
    return _tensor_source("g", entries, array.shape, args) + f"\n\nKEY = {key!r}\n"


def _import(path: Path, key: str):
    """``g`` of the generated module at ``path``; :class:`ValueError` unless the file ends with ``key``."""
    stem = path.stem
    spec = importlib.util.spec_from_file_location(stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[stem] = module
    spec.loader.exec_module(module)
    if getattr(module, "KEY", None) != key:
        raise ValueError(f"{path} is incomplete")
    return module.g


def _generated_path(key: str) -> Path:
    """Where the generated module of ``key`` lives: ``<cache>/systems/gen_<key>.py``."""
    return cache_dir() / "systems" / f"gen_{key}.py"


def load_generated(key: str) -> Callable | None:
    """The function ``g`` of the cached module ``gen_<key>.py``; None if it is missing or unreadable
    (a corrupt or truncated file is deleted, to be generated again)."""
    path = _generated_path(key)
    if path.exists():
        try:
            return _import(path, key)
        except Exception:
            path.unlink(missing_ok=True)
    return None


def generated(key: str, source: Callable[[str], str]) -> Callable:
    """The function ``g`` of the cached module ``gen_<key>.py``, written from ``source(key)`` if it is
    missing or unreadable (a corrupt or truncated file is generated again)."""
    found = load_generated(key)
    if found is not None:
        return found
    path = _generated_path(key)
    atomic_write_text(path, source(key))
    return _import(path, key)


def _array_key(args: Sequence[sp.Symbol], array: sp.NDimArray) -> str:
    import sympy as sp

    text = repr((GENERATOR_VERSION, [a.name for a in args], array.shape, sp.srepr(array)))
    return hashlib.sha256(text.encode()).hexdigest()[:24]


def compile_array(args: Sequence[sp.Symbol] | Callable[[], Sequence[sp.Symbol]],
                  array: sp.NDimArray | sp.Matrix | Sequence[sp.Expr] | None, *,
                  key: str | None = None, build: Callable[[], sp.NDimArray] | None = None) -> Callable:
    """Generate (once, cached on disk) a NumPy function ``g(*values)`` of a symbolic array.

    This is the project's one code generator: :class:`System` uses it for every tensor, and analyses
    use it for other expressions (coefficients of a characteristic polynomial, say).

    Parameters
    ----------
    args : sequence of sympy.Symbol, or a function returning one
        The function's arguments, in order; each may be given a scalar or an array, and the outputs
        carry the broadcast shape as trailing axes. A function is called only when code is generated
        (with ``key`` and ``build``, a cached module is loaded without building any symbol).
    array : sympy array, matrix, sequence of expressions, or None
        What to evaluate; ``g`` returns an array of shape ``array.shape + broadcast shape``.
    key, build : str and callable, optional
        For arrays that are expensive to build symbolically: a caller-chosen key (it must identify
        the array, e.g. a hash of the model and the tensor's name) and a function that builds the
        array only when no generated module with that key is on disk. Give either ``array`` or both.
    """
    if array is None and (key is None or build is None):
        raise ValueError("give array, or both key and build")
    symbols = args if callable(args) else lambda: args
    if key is None:
        import sympy as sp

        array = sp.Array(array)
        key = _array_key(symbols(), array)

    def source(k: str) -> str:
        import sympy as sp

        return array_module_source(sp.Array(array if array is not None else build()), symbols(), k)

    return generated(key, source)


# --------------------------------------------------------------------------- Numba fields
@functools.lru_cache(maxsize=1)
def field_signature():
    """The Numba signature of every compiled field ``rhs(x, q, out)``: ``void(float64[::1] x3)``."""
    from numba import types

    return types.void(types.float64[::1], types.float64[::1], types.float64[::1])


def _field_source(exprs: Sequence[sp.Expr], states: Sequence[sp.Symbol], params: Sequence[sp.Symbol]) -> str:
    """Python source of ``rhs(x, q, out)`` for the expressions, with common subexpressions shared."""
    import sympy as sp
    from sympy.printing.pycode import PythonCodePrinter

    printer = PythonCodePrinter({"standard": "python3"})
    temps, reduced = sp.cse(list(exprs), symbols=sp.numbered_symbols("_t"))
    lines = ["import math", "", "", "def rhs(x, q, out):"]
    lines += [f"    {s.name} = x[{i}]" for i, s in enumerate(states)]
    lines += [f"    {s.name} = q[{i}]" for i, s in enumerate(params)]
    lines += [f"    {t} = {printer.doprint(e)}" for t, e in temps]
    lines += [f"    out[{i}] = {printer.doprint(e)}" for i, e in enumerate(reduced)]
    return "\n".join(lines) + "\n"


def compile_field(exprs: Sequence[sp.Expr], states: Sequence[sp.Symbol],
                  params: Sequence[sp.Symbol] = ()) -> Callable:
    """Compile SymPy expressions ``dx_i/dt = exprs[i]`` into a Numba field ``rhs(x, q, out)``.

    Parameters
    ----------
    exprs : sequence of sympy.Expr, length n
        Right-hand side, one expression per state.
    states : sequence of sympy.Symbol, length n
        State symbols, in the order of ``x``.
    params : sequence of sympy.Symbol, length k
        Parameter symbols, in the order of ``q``.

    Returns
    -------
    numba dispatcher
        ``rhs(x, q, out)`` with C-contiguous float64 arrays ``x`` (n,), ``q`` (k,), ``out`` (n,)
        (signature :func:`field_signature`).

    Notes
    -----
    The generated module is written once (as by :func:`cached_field`, keyed by the printed source,
    and written again if damaged) to ``<cache>/numba_fields/field_<hash>.py`` and compiled with
    ``cache=True``, so later processes (pool workers, notebook reruns) load the machine code from
    disk instead of compiling again.
    """
    source = _checked_source(exprs, states, params)
    digest = hashlib.sha256(source.encode()).hexdigest()
    return _field(lambda: digest, lambda: source)


def cached_field(key: Callable[[], str],
                 build: Callable[[], tuple[Sequence[sp.Expr], Sequence[sp.Symbol], Sequence[sp.Symbol]]]) -> Callable:
    """:func:`compile_field` of ``build()`` (expressions, states, parameters), found on disk by ``key()``.

    ``key()`` must identify the expressions (e.g. :attr:`shimmylib.engines.system.System.key`); the
    file ``<cache>/numba_fields/field_<hash>.py`` hashes it with this module's source, so that a change
    of the printed code is a new file. ``build`` is called only when that file is missing or damaged
    (it does not end with its own ``KEY`` line): a fresh process with the field on disk builds no
    expression and imports no SymPy. On a miss the file is named by ``key()`` asked again after
    ``build()``, which may have found the first answer stale.
    """
    return _field(key, lambda: _checked_source(*build()))


def _field(key: Callable[[], str], source: Callable[[], str]) -> Callable:
    """The field of the module named by ``key()``, written from ``source()`` if missing or damaged
    (named by ``key()`` asked again after ``source()``)."""
    path = _field_path(key())
    if _whole(path):
        return _jit(path)
    text = source()
    path = _field_path(key())
    atomic_write_text(path, text + f"\n\nKEY = {path.stem!r}\n")
    return _jit(path)


def _field_path(key: str) -> Path:
    return cache_dir() / "numba_fields" / f"field_{hashlib.sha256((key + _own_digest()).encode()).hexdigest()[:20]}.py"


@functools.lru_cache(maxsize=1)
def _own_digest() -> str:
    """SHA-256 of this module's source (read once per process)."""
    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()


def _whole(path: Path) -> bool:
    """Whether the field module at ``path`` ends with its own ``KEY`` line (written whole); a damaged
    one is deleted, to be generated again."""
    try:
        whole = path.read_text().rstrip().endswith(f"KEY = {path.stem!r}")
    except (OSError, UnicodeDecodeError):
        return False
    if not whole:
        path.unlink(missing_ok=True)
    return whole


def _checked_source(exprs: Sequence[sp.Expr], states: Sequence[sp.Symbol], params: Sequence[sp.Symbol]) -> str:
    """:func:`_source`, after checking the lengths and the free symbols (:class:`ValueError`)."""
    import sympy as sp

    if len(exprs) != len(states):
        raise ValueError(f"{len(exprs)} expressions for {len(states)} states")
    free = set().union(*(sp.sympify(e).free_symbols for e in exprs)) - set(states) - set(params)
    if free:
        raise ValueError(f"expressions use symbols that are neither states nor parameters: {sorted(map(str, free))}")
    return _field_source(exprs, states, params)


def _jit(path: Path) -> Callable:
    """The Numba field ``rhs`` of the generated module at ``path`` (machine code from Numba's disk cache)."""
    import numba

    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module  # Numba's disk cache re-imports the module by name
    spec.loader.exec_module(module)
    return numba.njit(field_signature(), cache=True, fastmath=False)(module.rhs)
