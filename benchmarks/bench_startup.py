"""Start-up cost of a fresh process: imports plus a model's first evaluations, generated code on disk.

Each scenario runs in a fresh ``python -P`` subprocess per checkout (this one and a baseline, e.g.
``git worktree add /tmp/B-base HEAD``), interleaved, each checkout with its own cache folder that a
first untimed run fills; the minimum over ``--repeat`` runs is printed with the ratio baseline / new.

Scenarios:

* ``model``: ``towed_wheel.system(5)`` and its first ``f`` and ``jac`` (what any computation on the
  wheel pays first);
* ``cycles``: the same after importing :mod:`shimmylib.analyses.limit_cycles` (the one-off cost of
  ``benchmarks/bench_continuation.py``, plus the first evaluations);
* ``cached``: ``cycles`` plus the key of a cached cycle branch (the code fingerprint of
  :mod:`~shimmylib.analyses.limit_cycles` and all it imports: the first ``cached_arrays`` call of a notebook);
* ``field``: the wheel's compiled Numba field and one call (what a LIM worker process pays first);
* ``import``: ``import shimmylib`` alone;
* ``floor``: NumPy, ``scipy.linalg``, ``scipy.sparse.linalg`` and ``tqdm`` alone, what continuation
  needs whatever the library does (the same for both checkouts).

Times: ``wall`` from the first import to the end, ``cpu`` the whole process's CPU time (interpreter
start included); "sympy" says whether SymPy was imported.

    python benchmarks/bench_startup.py --baseline /tmp/B-base --repeat 7
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ("model", "cycles", "cached", "field", "import", "floor")


def worker(scenario: str) -> dict:
    """Time one scenario in this (fresh) process."""
    t0 = time.perf_counter()
    if scenario == "import":
        import shimmylib  # noqa: F401
    elif scenario == "floor":
        import numpy  # noqa: F401
        import scipy.linalg  # noqa: F401
        import scipy.sparse.linalg  # noqa: F401
        import tqdm  # noqa: F401
    else:
        if scenario in ("cycles", "cached"):
            from shimmylib.analyses import limit_cycles
            from shimmylib.runtime import cache

            if scenario == "cached":
                cache.cache_key("limit_cycle_branch", {}, [limit_cycles.cached_branch])
        from shimmylib.models import towed_wheel
        from shimmylib.models.paper import paper_params

        s = towed_wheel.system(5)
        par = [2.0, *paper_params(k_nl=-0.05).values().values()]
        x = [0.1, -0.2, 0.05, 0.02, 0.3]
        if scenario == "field":
            import numpy as np

            s.numba_rhs(np.array(x), np.array(par), np.empty(5))
        else:
            s.f(x, par)
            s.jac(x, par)
    return {"wall": time.perf_counter() - t0, "cpu": time.process_time(), "sympy": "sympy" in sys.modules}


def _run(checkout: Path, cache: Path, scenario: str) -> dict:
    # -P: the script's folder is not put on sys.path, so PYTHONPATH alone picks the checkout
    env = dict(os.environ, PYTHONPATH=str(checkout), SHIMMYLIB_CACHE=str(cache), OPENBLAS_NUM_THREADS="1",
               OMP_NUM_THREADS="1")
    env.pop("SHIMMYLIB_VERIFY", None)
    out = subprocess.run([sys.executable, "-P", __file__, "--worker", scenario], env=env, cwd=checkout,
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="/tmp/B-base", help="checkout of the code before the change")
    ap.add_argument("--new", default=str(ROOT), help="checkout of the code to measure (default: this one)")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--worker", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        print(json.dumps(worker(args.worker)))
        return
    scenarios = args.scenarios.split(",")
    unknown = [s for s in scenarios if s not in SCENARIOS]
    if unknown:
        ap.error(f"--scenarios: unknown {unknown}; choose from {SCENARIOS}")
    if args.repeat < 1:
        ap.error(f"--repeat must be at least 1, got {args.repeat}")
    base = Path(args.baseline)
    checkouts = {"new": Path(args.new)} | ({"baseline": base} if (base / "shimmylib").is_dir() else {})
    if "baseline" not in checkouts:
        print(f"no baseline checkout at {base}: timing this checkout only")
    with tempfile.TemporaryDirectory(prefix="bench_startup_") as tmp:
        caches = {name: Path(tmp) / name for name in checkouts}
        for scenario in scenarios:
            runs: dict[str, list[dict]] = {name: [] for name in checkouts}
            for name, path in checkouts.items():
                _run(path, caches[name], scenario)  # fills the cache: the timed runs find everything on disk
            for _ in range(args.repeat):
                for name, path in checkouts.items():  # interleaved
                    runs[name].append(_run(path, caches[name], scenario))
            print(f"[{scenario}] minimum of {args.repeat} fresh processes, generated code on disk")
            best = {name: {k: min(r[k] for r in rs) for k in ("wall", "cpu")} | {"sympy": rs[0]["sympy"]}
                    for name, rs in runs.items()}
            for name, b in best.items():
                print(f"  {name:8s}: wall {b['wall']:.3f} s, process CPU {b['cpu']:.3f} s, "
                      f"sympy imported: {b['sympy']}")
            if "baseline" in best:
                n, b = best["new"], best["baseline"]
                print(f"  baseline / new: {b['wall'] / n['wall']:.2f}x wall, {b['cpu'] / n['cpu']:.2f}x CPU")


if __name__ == "__main__":
    main()
