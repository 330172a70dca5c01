"""Benchmark: the k_nl = 0 limit-cycle branch (lower Hopf point, both folds, upper Hopf point, with
Floquet multipliers) and the fold curve through the cusp, against a baseline checkout.

Every measurement runs in a fresh subprocess, alternating between this checkout and the baseline
(another checkout of the library, e.g. ``git worktree add /tmp/A-base <commit>``, put first on
``PYTHONPATH``), repeated; the minimum over the repeats is reported. Both run with single-threaded
BLAS (``OPENBLAS_NUM_THREADS=1``: the blocks are small) and both the wall-clock and the process's
CPU time are reported: on a shared, oversubscribed machine the CPU time is the steadier measure and
the ratios are taken from it. Cases:

* ``matched``: NTST = 100, NCOL = 4, ds_max = 0.05 (the settings matched against AUTO-07p);
* ``book``: the "book" preset of :data:`shimmylib.analyses.limit_cycles.PRESETS`;
* ``string20``: a larger system, the string tyre at N = 20 cells (25 states,
  :func:`shimmylib.models.wheels.string_model`): 40 steps of the cycle branch from the Hopf
  point closing its first unstable range (NTST = 20, NCOL = 4, as ``benchmarks/bench_tyre_models.py``
  times it), against the same branch of the 5-state wheel, as cost per point and per state.

Printed per case and checkout: ms per branch point, points per second, branch total, fold-curve total,
and the folds and cusp found (the two checkouts must agree); then the one-off cost of a fresh process
(import of :mod:`shimmylib.analyses.limit_cycles` plus building the wheel's system, generated code
cached on disk). Usage::

    python benchmarks/bench_continuation.py [--baseline /tmp/A-base] [--new .] [--repeat 3]
                                            [--cases matched,book,string20]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CASES = {"matched": dict(quality="book", ntst=100, ncol=4, ds_max=0.05), "book": dict(quality="book"),
         "string20": dict(N=20, ntst=20, max_steps=40, ds_max=0.5)}


def worker(case: str) -> dict:
    """Time one branch and its fold curve in this process (after a warm-up run)."""
    from shimmylib.analyses import hopf
    from shimmylib.analyses import limit_cycles as lc
    from shimmylib.models.paper import paper_params

    cfg = dict(CASES[case])
    quality = cfg.pop("quality")
    p = paper_params(k_nl=0.0)
    hp = hopf.hopf_points(p)[0]
    lc.cycles_from_hopf(p, hp, (0.05, 40.0), "test", max_steps=3)  # warm-up: generated code loaded
    t0, c0 = time.perf_counter(), time.process_time()
    b = lc.cycles_from_hopf(p, hp, (0.05, 40.0), quality, **cfg)
    t1, c1 = time.perf_counter(), time.process_time()
    folds = [s.V for s in b.points("LPC")]
    curve = lc.fold_curve(p, b.points("LPC")[1], (-0.1, 0.03), direction=-1, quality=quality, **cfg)
    t2, c2 = time.perf_counter(), time.process_time()
    return {"branch_s": t1 - t0, "branch_cpu": c1 - c0, "points": int(b.V.size), "status": b.status.name,
            "folds": folds, "fold_s": t2 - t1, "fold_cpu": c2 - c1, "fold_points": int(curve.V.size),
            "fold_status": curve.status.name, "turns": [list(t) for t in curve.turns]}


def tyre_worker(case: str) -> dict:
    """Time the cycle branch of the 5-state wheel and of the string tyre (after a warm-up run each)."""
    from shimmylib.analyses import limit_cycles as lc
    from shimmylib.analyses import tyre_study as ts
    from shimmylib.analyses.abscissa import unstable_on_grid
    from shimmylib.models import wheels
    from shimmylib.models.paper import paper_params

    cfg = dict(CASES[case])
    p, out = paper_params(), {}
    for name, model in (("wheel", wheels.paper_model()), ("string", wheels.string_model(cfg.pop("N")))):
        lo, hi = unstable_on_grid(model, p, ts.speed_grid(300))[0]
        hopf_V = hi if hi < float("inf") else lo
        lc.cycles_from_hopf(p, hopf_V, (0.3, 40.0), "test", model=model, **(cfg | dict(max_steps=3)))  # warm-up
        c0 = time.process_time()
        b = lc.cycles_from_hopf(p, hopf_V, (0.3, 40.0), "test", model=model, **cfg)
        out |= {f"{name}_cpu": time.process_time() - c0, f"{name}_points": int(b.V.size),
                f"{name}_states": model.n, f"{name}_folds": [s.V for s in b.points("LPC")],
                f"{name}_status": b.status.name}
    return out


def one_off() -> dict:
    """Seconds from the start of the imports to a built system (code generation cached)."""
    t0, c0 = time.perf_counter(), time.process_time()
    from shimmylib.analyses import limit_cycles  # noqa: F401
    from shimmylib.models import towed_wheel
    t1, c1 = time.perf_counter(), time.process_time()
    towed_wheel.system(5)
    return {"import_s": t1 - t0, "build_s": time.perf_counter() - t1, "cpu_s": time.process_time() - c0,
            "import_cpu": c1 - c0}


def _run(path: Path, mode: str, case: str = "") -> dict:
    # -P: the script's folder is not put on sys.path, so PYTHONPATH alone picks the checkout
    env = dict(os.environ, PYTHONPATH=str(path), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-P", __file__, "--worker", mode, case], env=env, cwd=path,
                         capture_output=True, text=True, check=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def _difference(new: list[float], old: list[float]) -> float:
    """Largest absolute difference of two lists of numbers (infinite if their lengths differ)."""
    return max((abs(a - b) for a, b in zip(new, old)), default=0.0) if len(new) == len(old) else float("inf")


def _print_tyre(case: str, best: dict[str, dict], repeat: int) -> None:
    print(f"[{case}] {CASES[case]} (minimum of {repeat}; CPU time)")
    per_point = {}
    for name, r in best.items():
        ms = {m: 1e3 * r[f"{m}_cpu"] / r[f"{m}_points"] for m in ("wheel", "string")}
        per_state = {m: ms[m] / r[f"{m}_states"] for m in ms}
        per_point[name] = ms["string"]
        print(f"  {name:8s}: wheel ({r['wheel_states']} states) {ms['wheel']:6.2f} ms/point, {r['wheel_points']} points "
              f"({r['wheel_status']}); string ({r['string_states']} states) {ms['string']:6.2f} ms/point, "
              f"{r['string_points']} points ({r['string_status']}), folds V = {[round(v, 9) for v in r['string_folds']]}; "
              f"cost per state {per_state['string'] / per_state['wheel']:.1f}x the wheel's")
    if "baseline" in per_point:
        print(f"  speed-up vs baseline (CPU time per point of the string tyre): "
              f"{per_point['baseline'] / per_point['new']:.2f}x")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="/tmp/A-base", help="checkout of the code before the change")
    ap.add_argument("--new", default=str(ROOT), help="checkout of the code to measure (default: this one)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cases", default="matched,book,string20")
    ap.add_argument("--worker", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.worker:
        mode, case = args.worker
        print(json.dumps(one_off() if mode != "case" else tyre_worker(case) if case == "string20" else worker(case)))
        return
    base = Path(args.baseline)
    checkouts = {"new": Path(args.new)} | ({"baseline": base} if (base / "shimmylib").is_dir() else {})
    if "baseline" not in checkouts:
        print(f"no baseline checkout at {base}: timing this checkout only")
    for case in args.cases.split(","):
        runs: dict[str, list[dict]] = {}
        for _ in range(args.repeat):
            for name, path in checkouts.items():  # interleaved
                runs.setdefault(name, []).append(_run(path, "case", case))
        best = {name: {key: (min(r[key] for r in rs) if key.endswith(("_s", "_cpu")) else rs[0][key])
                       for key in rs[0]} for name, rs in runs.items()}
        if case == "string20":
            _print_tyre(case, best, args.repeat)
            continue
        print(f"[{case}] {CASES[case]} (minimum of {args.repeat}; CPU time, wall time in brackets)")
        for name, r in best.items():
            ms = 1e3 * r["branch_cpu"] / r["points"]
            print(f"  {name:8s}: branch {r['branch_cpu']:6.2f} s [{r['branch_s']:6.2f} s], {r['points']} points, "
                  f"{ms:5.1f} ms/point [{1e3 * r['branch_s'] / r['points']:5.1f}], {1e3 / ms:6.1f} points/s "
                  f"({r['status']}); folds V = {[round(v, 9) for v in r['folds']]}")
            print(f"  {'':8s}  fold curve {r['fold_cpu']:6.2f} s [{r['fold_s']:6.2f} s], {r['fold_points']} points "
                  f"({r['fold_status']}), turns {[[round(x, 9) for x in t] for t in r['turns']]}")
        if "baseline" in best:
            n, b = best["new"], best["baseline"]
            print(f"  speed-up vs baseline (CPU time): {b['branch_cpu'] / n['branch_cpu']:.2f}x branch "
                  f"({(b['branch_cpu'] / b['points']) / (n['branch_cpu'] / n['points']):.2f}x per point), "
                  f"{b['fold_cpu'] / n['fold_cpu']:.2f}x fold curve")
            print(f"  largest difference from the baseline: folds {_difference(n['folds'], b['folds']):.1e}, "
                  f"cusp (V, k_nl) {_difference(sum(n['turns'], []), sum(b['turns'], [])):.1e}")
    costs: dict[str, list[dict]] = {name: [] for name in checkouts}
    for _ in range(args.repeat):
        for name, path in checkouts.items():
            costs[name].append(_run(path, "one_off"))
    for name, rs in costs.items():
        r = min(rs, key=lambda c: c["cpu_s"])
        print(f"one-off cost of a fresh process ({name}): {r['cpu_s']:.2f} s CPU (import {r['import_cpu']:.2f} s); "
              f"wall: import {r['import_s']:.2f} s + system build {r['build_s']:.2f} s (generated code cached)")


if __name__ == "__main__":
    main()
