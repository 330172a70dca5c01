"""On-disk cache for long computations, keyed by their inputs and by the code that computes them.

A computation is identified by a name, a JSON-serialisable description of its inputs (parameters,
settings) and the *code fingerprint* of the function that computes it: a SHA-256 of the syntax
trees (docstrings and comments left out) of that function's module and of every first-party module
it imports, directly or indirectly. Editing the algorithm anywhere below the computing function
therefore gives new keys, with no version number to bump by hand; editing a docstring, a comment
or the layout of a file does not. Modules are found without being imported, and each parsed module
is remembered under ``<cache>/code_digests/`` by its bytes, so that a fresh process fingerprints the
library in milliseconds.

Results are stored as ``.npz`` files under ``$SHIMMYLIB_CACHE`` (default ``~/.cache/shimmylib``),
``<cache>/<name>/<key>.npz``, each with a manifest (array names and SHA-256 of their bytes) and the
computation's identity (name, description and code fingerprint: what the key is the hash of), so that
a valid entry of another computation found under a key is told apart. Files are written to a
temporary name and renamed, so an interrupted run never leaves a truncated entry; temporary files
that a killed writer left behind are removed by the next write into their folder once they are
:data:`STALE_TEMPORARY_S` old. An entry that cannot be read back (truncated, emptied, garbled, an
array missing or changed, another computation's, a folder) is reported by path in a
:class:`CacheWarning`, removed (where the cache is writable) and recomputed. An entry that cannot be
written (read-only folder, full disk) is reported the same way and the computed result returned.

Why not ``joblib.Memory``: it keys on the decorated function's own code only, not on the functions
it calls, and the computations cached here are closures over the library's algorithms (a change in
:mod:`shimmylib.engines.continuation` must invalidate a cached cycle branch); it also stores
pickles, which loading executes. This module keeps the library's dependency list unchanged.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import hashlib
import importlib.util
import io
import json
import sys
import time
import types
import warnings
from pathlib import Path
from typing import Any, Callable, Iterable

import numpy as np

from ..engines.storage import atomic_write_bytes, atomic_write_text, cache_dir
from . import records

__all__ = ["CacheWarning", "cache_dir", "cache_key", "cache_path", "code_fingerprint", "atomic_write_text",
           "atomic_write_bytes", "cached_arrays", "cached_result", "STALE_TEMPORARY_S"]

_MANIFEST = "__manifest__"
_IDENTITY = "__identity__"
_FORMAT = 2  # entries hold their identity since format 2; the format is part of the key

#: Age (s) after which a temporary file beside the entries (``.<key>.npz.*.tmp``, left by a writer
#: killed mid-write) is removed by the next write into that folder; a live write takes seconds.
STALE_TEMPORARY_S = 600.0


class CacheWarning(RuntimeWarning):
    """A cache entry could not be read (it is removed and recomputed) or written (the result is kept)."""


def _jsonable(obj: Any) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"__type__": type(obj).__name__, **{k: _jsonable(v) for k, v in dataclasses.asdict(obj).items()}}
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in sorted(obj.items())}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return {"__array__": obj.tolist(), "dtype": str(obj.dtype)}
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


# --------------------------------------------------------------------------- code fingerprints
def _strip_docstrings(tree: ast.AST) -> ast.AST:
    for node in ast.walk(tree):
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return tree


def _module_file(name: str) -> Path | None:
    """The source file of module ``name`` if it is importable and a ``.py`` file, else None.

    Found without importing anything: only the top-level package is located (``find_spec`` of a
    dotted name would import every parent package, and with them SymPy, Numba or SciPy), and a
    submodule is the ``.py`` file or package ``__init__.py`` at the matching path below it.
    """
    module = sys.modules.get(name)
    path = getattr(module, "__file__", None) if module is not None else None
    if path is None:
        top, _, rest = name.partition(".")
        try:
            spec = importlib.util.find_spec(top)
        except (ImportError, ValueError, AttributeError):
            return None
        if spec is None:
            return None
        if not rest:
            path = spec.origin
        elif spec.submodule_search_locations:
            below = Path(list(spec.submodule_search_locations)[0], *rest.split("."))
            # as Python's path finder: a package directory wins over a module of the same name beside it
            files = [f for f in (below / "__init__.py", below.parent / f"{below.name}.py") if f.is_file()]
            path = str(files[0]) if files else None
    return Path(path) if path and path.endswith(".py") else None


def _imports(tree: ast.AST, module: str, is_package: bool) -> set[str]:
    """Absolute names of the modules ``module``'s syntax tree imports (also inside functions)."""
    package = module if is_package else module.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            try:
                base = importlib.util.resolve_name("." * node.level + (node.module or ""), package) \
                    if node.level else node.module
            except (ImportError, ValueError):
                continue
            if base:
                out.add(base)
                out.update(f"{base}.{alias.name}" for alias in node.names)  # submodules, if they are
    return out


@functools.lru_cache(maxsize=1)
def _parser_digest() -> str:
    """SHA-256 of this module's source: a memo of :func:`_module_digest` is keyed by the code that parsed it."""
    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()


@functools.lru_cache(maxsize=None)
def _module_digest(name: str) -> tuple[str, tuple[str, ...]]:
    """``(SHA-256 of the module's docstring-free syntax tree, first-party modules it imports)``.

    Parsing is the slow part, so its result is kept on disk, in ``<cache>/code_digests/``, keyed by
    the module's name and bytes, the Python version (whose ``ast.dump`` it is) and this module's
    source (the parser's own code); an unreadable
    memo is parsed again.
    """
    path = _module_file(name)
    if path is None:
        return "", ()
    source, package = path.read_bytes(), path.name == "__init__.py"
    memo_key = hashlib.sha256(repr((name, package, sys.version_info[:2], _parser_digest())).encode() + source
                              ).hexdigest()[:32]
    memo = cache_dir() / "code_digests" / f"{memo_key}.json"
    try:
        digest, imported = json.loads(memo.read_text())
        if not (isinstance(digest, str) and all(isinstance(m, str) for m in imported)):
            raise TypeError("garbled memo")
    except (OSError, ValueError, TypeError):
        tree = _strip_docstrings(ast.parse(source.decode("utf-8")))
        first_party = {name.partition(".")[0], "shimmylib"}
        digest = hashlib.sha256(ast.dump(tree).encode()).hexdigest()
        imported = sorted(m for m in _imports(tree, name, package) if m.partition(".")[0] in first_party and m != name)
        try:
            atomic_write_text(memo, json.dumps([digest, imported]))
        except OSError:  # a read-only cache: parsed again next time
            pass
    return digest, tuple(m for m in imported if _module_file(m) is not None)


def _module_of(obj: Callable[..., Any] | types.ModuleType | str) -> str:
    if isinstance(obj, str):
        return obj
    if isinstance(obj, types.ModuleType):
        return obj.__name__
    target = getattr(obj, "func", obj)  # functools.partial
    name = getattr(target, "__module__", None) if callable(target) else None
    if not name:
        raise TypeError(f"cannot tell the module of {obj!r}: pass a function, module or module name")
    return name


def code_fingerprint(*code: Callable[..., Any] | types.ModuleType | str) -> str:
    """SHA-256 of the code behind ``code`` (functions, modules or module names).

    It covers each object's module and, transitively, every module of the same top-level package or
    of ``shimmylib`` that these import (anywhere in the file, also inside functions), as syntax
    trees without docstrings: a change of any statement changes it, a change of a docstring,
    comment or layout does not. Modules without Python source (built-ins, ``__main__`` of an
    interactive session) contribute nothing.

    >>> code_fingerprint(code_fingerprint) == code_fingerprint("shimmylib.runtime.cache")
    True
    """
    seen: dict[str, str] = {}
    todo = [_module_of(c) for c in code]
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen[name], deps = _module_digest(name)
        todo.extend(deps)
    return hashlib.sha256(json.dumps(sorted(seen.items())).encode()).hexdigest()


# --------------------------------------------------------------------------- entries
def _identity(name: str, description: Any, code: Iterable[Callable[..., Any] | types.ModuleType | str]) -> str:
    """The computation's identity as canonical JSON: name, inputs, code fingerprint and entry format."""
    code = list(code)
    inputs = {"name": name, "inputs": _jsonable(description), "format": _FORMAT}
    if code:
        inputs["code"] = code_fingerprint(*code)
    return json.dumps(inputs, sort_keys=True, default=repr)


def _key_of(identity: str) -> str:
    return hashlib.sha256(identity.encode()).hexdigest()[:24]


def cache_key(name: str, description: Any, code: Iterable[Callable[..., Any] | types.ModuleType | str] = ()) -> str:
    """Stable hexadecimal key of computation ``name`` with inputs ``description`` and code ``code``.

    ``code`` (functions or modules, see :func:`code_fingerprint`) is the code the result depends
    on; with none, the key depends on the inputs only.
    """
    return _key_of(_identity(name, description, code))


def cache_path(name: str, description: Any, code: Iterable[Callable[..., Any] | types.ModuleType | str] = (),
               directory: Path | str | None = None) -> Path:
    """The file of a :func:`cached_arrays` entry: ``<directory or cache_dir()>/<name>/<key>.npz``."""
    return _path(name, _identity(name, description, code), directory)


def _path(name: str, identity: str, directory: Path | str | None) -> Path:
    return Path(directory or cache_dir()) / name / f"{_key_of(identity)}.npz"


def _digest(array: np.ndarray) -> str:
    return hashlib.sha256(f"{array.dtype.str}{array.shape}".encode() + np.ascontiguousarray(array).tobytes()).hexdigest()


def _encode(arrays: dict[str, np.ndarray], identity: str) -> bytes:
    manifest = json.dumps({k: _digest(v) for k, v in arrays.items()}, sort_keys=True)
    buf = io.BytesIO()
    np.savez(buf, **arrays, **{_MANIFEST: np.array(manifest), _IDENTITY: np.array(identity)})
    return buf.getvalue()


def _load(path: Path, identity: str) -> dict[str, np.ndarray]:
    """The arrays of entry ``path``; ``ValueError`` unless it is exactly what :func:`_encode` wrote for
    the computation ``identity``."""
    if path.is_dir():
        raise IsADirectoryError(f"{path} is a folder, not an entry (it is left in place)")
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    stored = str(arrays.pop(_IDENTITY, ""))
    if stored != identity:
        raise ValueError(f"the entry belongs to another computation ({stored[:200] or 'no identity stored'})")
    manifest = json.loads(str(arrays.pop(_MANIFEST)))
    if sorted(manifest) != sorted(arrays):
        raise ValueError(f"arrays {sorted(arrays)} do not match the manifest {sorted(manifest)}")
    changed = [k for k, v in arrays.items() if _digest(v) != manifest[k]]
    if changed:
        raise ValueError(f"arrays {changed} differ from their checksums")
    return arrays


def cached_arrays(name: str, description: Any, compute: Callable[[], dict[str, np.ndarray]],
                  directory: Path | str | None = None, *,
                  code: Iterable[Callable[..., Any] | types.ModuleType | str] | None = None,
                  keep: Callable[[dict[str, np.ndarray]], bool] | None = None) -> dict[str, np.ndarray]:
    """Return ``compute()``'s dict of arrays, from the cache if this exact computation ran before.

    Parameters
    ----------
    name
        The computation's folder under the cache root.
    description
        Every input of ``compute`` (JSON-serialisable: numbers, strings, arrays, dataclasses, ...).
    compute
        Computes the result, a dict of array-likes, with no arguments.
    directory
        Cache root (default :func:`cache_dir`).
    code
        The functions or modules whose code the result depends on (default: ``compute`` itself, so
        its module and every first-party module that module imports; see :func:`code_fingerprint`).
    keep
        If given, a result for which ``keep(result)`` is False is returned but not stored (for
        example a grid with failed points, to be retried by the next call).

    Returns
    -------
    dict of ndarray
        The result. An unreadable entry (also another computation's entry, or a folder at the entry's
        path) gives a :class:`CacheWarning` naming its path, is removed where it can be (a file in a
        writable cache) and recomputed; an entry that cannot be written gives one too, and the result
        is returned uncached.
    """
    identity = _identity(name, description, [compute] if code is None else code)
    path = _path(name, identity, directory)
    if path.exists():
        try:
            return _load(path, identity)
        except Exception as exc:  # any unreadable entry, whatever numpy/zipfile/json raised
            warnings.warn(f"cache entry {path} is unreadable ({type(exc).__name__}: {exc}); "
                          f"{_remove(path)}, recomputing", CacheWarning, stacklevel=2)
    result = {k: np.asarray(v) for k, v in compute().items()}
    reserved = sorted({_MANIFEST, _IDENTITY} & set(result))
    if reserved:
        raise ValueError(f"compute() returned the reserved array name {reserved[0]!r}")
    if keep is None or keep(result):
        try:
            _remove_stale_temporaries(path.parent)
            atomic_write_bytes(path, _encode(result, identity))
        except OSError as exc:
            warnings.warn(f"cache entry {path} could not be written ({exc}); the result is not cached",
                          CacheWarning, stacklevel=2)
    return result


def cached_result(name: str, description: Any, compute: Callable[[], Any], directory: Path | str | None = None, *,
                  code: Iterable[Callable[..., Any] | types.ModuleType | str] | None = None,
                  keep: Callable[[Any], bool] | None = None) -> Any:
    """Return ``compute()``'s typed result (a frozen dataclass, say), from the cache if this exact
    computation ran before.

    As :func:`cached_arrays`, for any value that :func:`.records.encode` stores as arrays (no pickles):
    the result computed by this call is returned as it is; one read back from an entry is rebuilt by
    :func:`.records.decode`, through the dataclasses' constructors. An entry that cannot be rebuilt
    (for example a class whose fields changed without a change of the code fingerprint) is unreadable:
    a :class:`CacheWarning`, removed, recomputed (and returned uncached where it cannot be removed). ``keep`` is called with the typed result.
    """
    code = [compute] if code is None else list(code)
    made: list[Any] = []

    def arrays() -> dict[str, np.ndarray]:
        made.append(compute())
        return records.encode(made[0])

    kept = None if keep is None else (lambda _: keep(made[0]))
    stored = cached_arrays(name, description, arrays, directory, code=code, keep=kept)
    if made:
        return made[0]
    try:
        return records.decode(stored)
    except Exception as exc:  # an entry of an older shape of the result's classes
        path = cache_path(name, description, code, directory)
        warnings.warn(f"cache entry {path} cannot be rebuilt ({type(exc).__name__}: {exc}); "
                      f"{_remove(path)}, recomputing", CacheWarning, stacklevel=2)
        if path.exists():  # not removed (a read-only cache): the result is not cached
            return compute()
        return cached_result(name, description, compute, directory, code=code, keep=keep)


def _remove(path: Path) -> str:
    """Remove the unreadable entry ``path`` if it is a file; say what was done, for the warning."""
    if path.is_dir():
        return "a folder is left in place"
    try:
        path.unlink(missing_ok=True)
    except OSError as exc:  # a read-only cache
        return f"not removed ({type(exc).__name__}: {exc})"
    return "removed"


def _remove_stale_temporaries(folder: Path) -> None:
    """Delete the entries' temporary files in ``folder`` older than :data:`STALE_TEMPORARY_S`."""
    now = time.time()
    for tmp in folder.glob(".*.npz.*.tmp") if folder.is_dir() else ():
        try:
            if now - tmp.stat().st_mtime > STALE_TEMPORARY_S:
                tmp.unlink()
        except OSError:  # removed by a concurrent writer, or not ours to remove: the write goes on
            continue
