"""The continuation kernels as a native module built ahead of time, so that a fresh process loads them
without Numba.

:mod:`~shimmylib.engines.continuation.kernels` holds the kernels as Numba functions. Run just in
time, they cost a fresh process about 0.5 s before its first factorisation even with Numba's disk
cache warm (Numba's import and its target initialisation), more than all the rest of the way to a
branch's first point. Built ahead of time with ``numba.pycc`` (the same LLVM code for this machine's
processor, so the same results, bit for bit), they are an extension module that imports in a
millisecond and needs neither Numba nor its initialisation.

:func:`kernels` returns the module that :class:`.condensation.CondensedLU` calls, with the
functions of :data:`SIGNATURES`:

* the ahead-of-time module, if it was built for this source, Numba version, Python and processor
  (``__pycache__/kernels_aot_<digest>.*`` beside :mod:`~shimmylib.engines.continuation.kernels`,
  where Numba keeps its own cache);
* otherwise, where Numba's cache holds no compiled kernels either (a fresh clone: the first process
  would compile them, about 25 s), the ahead-of-time module is built now instead, in about the same
  time;
* otherwise, or where the build fails (no C compiler, no ``numba.pycc``), the Numba functions of
  :mod:`~shimmylib.engines.continuation.kernels` themselves.

``python -m shimmylib.engines.continuation.compiled`` builds the module where Numba's cache is warm.
``SHIMMYLIB_KERNELS=jit`` always takes the Numba functions (``aot``: always the built module, built
if missing).
"""

from __future__ import annotations

import functools
import hashlib
import importlib.machinery
import importlib.metadata
import importlib.util
import os
import platform
import sys
import sysconfig
import tempfile
import warnings
from pathlib import Path
from types import ModuleType

__all__ = ["KERNELS_ENV", "SIGNATURES", "build", "kernels", "module_path"]

#: Environment variable choosing the kernels: ``jit`` (Numba's) or ``aot`` (the built module).
KERNELS_ENV = "SHIMMYLIB_KERNELS"

_F1, _F2, _F3, _F4 = "float64[::1]", "float64[:, ::1]", "float64[:, :, ::1]", "float64[:, :, :, ::1]"
_I1, _I2, _STATUS = "int64[::1]", "int64[:, ::1]", "Tuple((int64, float64))"
_SOLVE = f"{_F1}({_F3}, {_I2}, {_F3}, {_F3}, {_I2}, {_F3}, {_F2}, {_I1}, {_F1})"
#: Numba signatures of the exported kernels (C-contiguous arrays, as :mod:`.condensation` passes them).
SIGNATURES = {
    "collocation_blocks": f"{_F3}({_F4}, float64, {_F3}, {_F2})",
    "condense": f"{_STATUS}({_F3}, {_F3}, {_F3}, {_I2})",
    "condense_jacobian": f"{_STATUS}({_F4}, float64, {_F3}, {_F2}, {_F3}, {_F3}, {_I2})",
    "rebordered": f"{_F3}({_F3}, {_I2}, {_F3})",
    "eliminate": f"{_STATUS}({_F3}, {_F3}, {_F3}, {_F2}, {_F3}, {_I2}, {_F3}, {_F2}, {_I1})",
    "solve": _SOLVE,
    "solve_transposed": _SOLVE,
    "transfer_product": f"{_F2}({_F3}, int64)",
    "interval_maps": f"{_F4}({_F3}, int64)",
}


def _source() -> Path:
    return Path(__file__).with_name("kernels.py")


def _processor() -> str:
    """This machine's processor, for the key (the module is built for it): its model and flags."""
    try:
        info = Path("/proc/cpuinfo").read_text()
    except OSError:
        return platform.machine() + platform.processor()
    lines = [ln for ln in info.splitlines() if ln.startswith(("model name", "flags"))]
    return "\n".join(sorted(set(lines)))


def module_path() -> Path:
    """Where the ahead-of-time module of this source, Numba, Python and processor lives."""
    key = "\n".join([_source().read_text(), repr(sorted(SIGNATURES.items())), importlib.metadata.version("numba"),
                     sys.version, _processor()])
    name = f"kernels_aot_{hashlib.sha256(key.encode()).hexdigest()[:16]}"
    return _source().parent / "__pycache__" / (name + sysconfig.get_config_var("EXT_SUFFIX"))


def _load(path: Path) -> ModuleType:
    name = path.name.split(".")[0]
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    module = importlib.util.module_from_spec(importlib.util.spec_from_file_location(name, path, loader=loader))
    loader.exec_module(module)
    return module


def build(path: Path | None = None) -> Path:
    """Build the ahead-of-time module at ``path`` (default :func:`module_path`): compiled in a
    temporary folder beside it and renamed into place, so that a process never loads a half-written
    one (processes building at once each rename a whole module); the modules of other digests in
    that folder (an edited source, another Numba) are removed. Returns the path."""
    path = module_path() if path is None else Path(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # numba.pycc's pending deprecation
        from numba.pycc import CC

    from . import kernels as jit

    path.parent.mkdir(parents=True, exist_ok=True)
    name = path.name.split(".")[0]
    with tempfile.TemporaryDirectory(dir=path.parent, prefix=f".{name}.") as tmp:
        cc = CC(name)
        cc.output_dir, cc.target_cpu, cc.verbose = tmp, "host", False
        for kernel, signature in SIGNATURES.items():
            cc.export(kernel, signature)(getattr(jit, kernel).py_func)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            cc.compile()
        os.replace(Path(tmp) / path.name, path)
    for stale in path.parent.glob("kernels_aot_*"):
        if stale.is_file() and stale.name.split(".")[0] != name:
            stale.unlink(missing_ok=True)
    return path


def _jit_cache_warm() -> bool:
    """Whether Numba's cache holds compiled kernels of the current
    :mod:`~shimmylib.engines.continuation.kernels` (an index file written after the source was last
    changed)."""
    pattern = "kernels.condense_jacobian-*.nbi"
    folder = os.environ.get("NUMBA_CACHE_DIR")
    found = Path(folder).rglob(pattern) if folder else (_source().parent / "__pycache__").glob(pattern)
    edited = _source().stat().st_mtime
    return any(index.stat().st_mtime >= edited for index in found)


@functools.cache
def kernels() -> ModuleType:
    """The kernels :mod:`.condensation` calls (see the module docstring for which), chosen once per
    process."""
    choice = os.environ.get(KERNELS_ENV, "")
    if choice not in ("", "jit", "aot"):
        raise ValueError(f"{KERNELS_ENV} must be 'jit' or 'aot' (or unset), got {choice!r}")
    if choice != "jit":
        path = module_path()
        if path.is_file():
            return _load(path)
        if choice == "aot" or not _jit_cache_warm():
            try:
                return _load(build(path))
            except Exception as err:  # no compiler, no numba.pycc, a read-only folder: Numba's JIT
                if choice == "aot":
                    raise RuntimeError(f"{KERNELS_ENV}=aot: the kernels could not be built ({err})") from err
    from . import kernels as jit

    return jit


if __name__ == "__main__":
    print(build())
