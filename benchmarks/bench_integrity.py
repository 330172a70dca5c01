"""Fig. 10 at the paper's resolution: wall time of the LIM maps, against a named baseline in the same run.

The grid is the paper's: 21 k_nl values times 15 velocities on each side of the unstable range (the
axes of chapter 6), the DynIn-compatible estimator with 80 runs of at most t_final = 2000 per cell, on
``--workers`` local processes, one series (seed) per cell. Two maps are timed, as chapter 6 draws
them: DynIn's own rule (``dynin``), then the map that counts slow transients as returning
(``slow``), which reuses every series of the first map that had no slow transient (the two rules then
decide alike) where the code supports it.

Each measurement runs in a fresh Python process with an empty result cache (import, code generation and
loading the compiled integrator are part of the time, as for a notebook run); an untimed warm-up run of
each checkout compiles its integrator into Numba's cache first, so that neither pays that once-only cost.

Baseline: the same maps computed by the code of another checkout (``--baseline DIR``, for example
``git worktree add /tmp/B-base <commit>``), run the same way right before ours. Both use the seed rule
of :func:`shimmylib.analyses.integrity.grid_seed` with base seed 0, so the maps must agree; the largest
difference is printed. ``--every K`` keeps every K-th k_nl and V (K = 1: the full grid) and the full
grid's time is then extrapolated by the number of cells.

Timings on a shared machine are noisy: the load average before and after and the CPU time of each map
(the process and its pool workers) are printed; CPU time / 2 is what two idle cores would need.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
K_NL = np.linspace(-0.15, 0.05, 21)
V_AXIS = np.concatenate([np.linspace(0.40, 0.74, 15), np.linspace(5.6, 14.0, 15)])
MAPS = ("dynin", "slow")


def _cpu() -> float:
    """CPU seconds of this process and of its finished children (the pool workers of a finished map)."""
    return sum(u.ru_utime + u.ru_stime for u in (resource.getrusage(resource.RUSAGE_SELF),
                                                 resource.getrusage(resource.RUSAGE_CHILDREN)))


def _measure(every: int, workers: int, out: str) -> None:
    """Runs inside the child process: both maps with the checkout on PYTHONPATH."""
    t0 = time.perf_counter()
    import shimmylib
    from shimmylib.analyses import integrity
    from shimmylib.engines.basins.lim import DynIn
    from shimmylib.models.paper import paper_params

    k_nl, V = K_NL[::every], V_AXIS[::every]
    times = {"import_s": time.perf_counter() - t0, "code": str(Path(shimmylib.__file__).parents[1])}
    t1, c1 = time.perf_counter(), _cpu()
    grid = integrity.lim_grid(paper_params(), k_nl, V, DynIn(), seeds=(0,), workers=workers, progress=False)
    times["dynin_s"], times["dynin_cpu"] = time.perf_counter() - t1, _cpu() - c1
    t2, c2 = time.perf_counter(), _cpu()
    slow = integrity.lim_grid(paper_params(), k_nl, V, DynIn(slow_as_converging=True), seeds=(0,),
                              workers=workers, progress=False)
    times["slow_s"], times["slow_cpu"] = time.perf_counter() - t2, _cpu() - c2
    np.save(out, np.stack([grid.radius, slow.radius]))
    print(json.dumps(times | {"cells": int(np.sum(grid.stable)), "total": int(grid.stable.size)}))


def _run(checkout: Path, every: int, workers: int) -> tuple[dict, np.ndarray]:
    with tempfile.TemporaryDirectory(prefix="bench_lim_") as tmp:
        env = dict(os.environ, SHIMMYLIB_CACHE=tmp, PYTHONPATH=str(checkout))
        out = str(Path(tmp) / "radius.npy")
        load0 = os.getloadavg()[0]
        cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--measure", "--every", str(every),
                               "--workers", str(workers), "--out", out],
                              cwd=checkout, env=env, capture_output=True, text=True, check=True)
        wall = time.perf_counter() - t0
        cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (cpu1.ru_utime + cpu1.ru_stime) - (cpu0.ru_utime + cpu0.ru_stime)  # the process and its workers
        stats = json.loads(proc.stdout.strip().splitlines()[-1]) | {"wall_s": wall, "cpu_s": cpu,
                                                                     "load": (load0, os.getloadavg()[0])}
        return stats, np.load(out)


def _report(label: str, stats: dict, every: int) -> dict[str, float]:
    """Print one measurement; return the full grid's seconds (extrapolated if ``every > 1``) per map."""
    scale = V_AXIS.size * K_NL.size / stats["total"]
    full = ({m: stats[f"{m}_s"] * scale for m in MAPS} | {f"{m}_cpu": stats[f"{m}_cpu"] * scale for m in MAPS}
            | {"cpu": stats["cpu_s"] * scale})
    print(f"{label} [{stats['code']}]: {stats['cells']} stable cells of {stats['total']}; DynIn map "
          f"{stats['dynin_s']:.1f} s ({stats['dynin_cpu']:.1f} s CPU), slow-transient map {stats['slow_s']:.1f} s "
          f"({stats['slow_cpu']:.1f} s CPU); process "
          f"{stats['wall_s']:.1f} s wall, {stats['cpu_s']:.1f} s CPU (import {stats['import_s']:.1f} s); load "
          f"average {stats['load'][0]:.1f} -> {stats['load'][1]:.1f}")
    if every > 1:
        print(f"    full 21 x 30 grid extrapolated: DynIn map {full['dynin']:.0f} s ({full['dynin_cpu']:.0f} s CPU), "
              f"slow-transient map {full['slow']:.0f} s ({full['slow_cpu']:.0f} s CPU), process {full['cpu']:.0f} s CPU")
    return full


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="checkout of the baseline code (omit: no baseline)")
    parser.add_argument("--every", type=int, default=1, help="keep every K-th k_nl and V (1: full grid)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--measure", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--out", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        _measure(args.every, args.workers, args.out)
        return
    print(f"Fig. 10 grid: {K_NL[::args.every].size} k_nl x {V_AXIS[::args.every].size} V (every {args.every}), "
          f"DynIn 80 runs, t_final 2000, one seed, {args.workers} workers, {os.cpu_count()} CPUs")
    checkouts = ([("baseline", args.baseline.resolve())] if args.baseline else []) + [("ours", ROOT)]
    for _, checkout in checkouts:  # warm-up: compile each checkout's integrator into Numba's cache
        _run(checkout, 7, 1)
    results = {label: _run(checkout, args.every, args.workers) for label, checkout in checkouts}
    full = {label: _report(label, stats, args.every) for label, (stats, _) in results.items()}
    if args.baseline:
        diff = np.abs(results["ours"][1] - results["baseline"][1])
        ok = np.isfinite(diff)
        print(f"maps (DynIn, slow transients): largest difference {diff[ok].max():.2e}, cells differing by more "
              f"than 1e-12: {np.sum(diff[ok] > 1e-12)} of {ok.sum()}")
        pair = {label: {"pair": sum(full[label][m] for m in MAPS),
                        "pair_cpu": sum(full[label][f"{m}_cpu"] for m in MAPS)} for label in full}
        for m, name in (("dynin", "DynIn map"), ("slow", "slow-transient map"), ("pair", "pair, as chapter 6 draws it")):
            base, ours = full["baseline"] | pair["baseline"], full["ours"] | pair["ours"]
            print(f"speed-up of the {name} (baseline / ours): wall {base[m] / ours[m]:.2f}x, "
                  f"CPU {base[f'{m}_cpu'] / ours[f'{m}_cpu']:.2f}x")
    goal = 120.0
    print(f"goal: the DynIn map at paper resolution in under {goal:.0f} s on 2 cores; ours: "
          f"{full['ours']['dynin']:.0f} s (CPU of both maps {full['ours']['cpu']:.0f} s, "
          f">= {full['ours']['cpu'] / 2:.0f} s on 2 idle cores)")


if __name__ == "__main__":
    main()
