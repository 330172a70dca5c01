"""Benchmark: cost of the study's computations on each tyre model, per state, against the 5-state wheel.

For the paper's wheel (5 states), the rigid wheel (5 states) and the semi-discretised string tyre at
N cells (5 + N states), one run times, in the same process:

* a linear scan: the unstable speed ranges on 300 speeds (:func:`tyre_study.unstable_ranges`), and
  the part of it spent tracking the modes across the grid and locating their peaks (what finds thin
  intervals on a flank of the abscissa: :func:`tyre_study.track_modes`), with, as the baseline of
  the same run, the plain batched eigenvalue scan it starts from;
* a cycle branch: 40 continuation steps from the Hopf point that closes the first unstable range
  (its onset for the rigid wheel; collocation, 20 x 4);
* a LIM batch: DynIn with 8 runs, ``t_final = 200``, at a stable speed just beyond that Hopf point.

Each is reported in seconds and as the cost per state relative to the paper's wheel,
``(t_model / n_model) / (t_paper / 5)``; the issue asks for "a few times" at N = 20-40. Generated code
and Numba compilation are warmed first (their one-off cost is printed separately).

Run: ``python benchmarks/bench_tyre_models.py [N ...]`` (default N = 10 20). Timings depend on the
machine's load; compare the ratios of one run only.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from shimmylib.analyses import tyre_study as ts
from shimmylib.engines.basins.lim import DynIn
from shimmylib.models.paper import paper_params

P = paper_params()
V_GRID = ts.speed_grid(300)


def timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def costs(m: ts.WheelModel) -> dict[str, float]:
    """Seconds of each computation for model ``m`` at the paper's tuning (the first call warms)."""
    lo, hi = ts.unstable_ranges(m, P, V_GRID)[0]
    hopf_V, V_lim = (hi, 1.05 * hi) if hi < float("inf") else (lo, 0.9 * lo)
    est = DynIn(n_runs=8, t_final=200.0)
    warm = timed(lambda: ts.lim(m, P, V_lim, DynIn(n_runs=1, t_final=1.0)))
    J = ts._jacobian_map(m, P)
    eig = lambda: np.linalg.eigvals(J(V_GRID))
    lam = eig()
    return {"warm-up (s)": warm,
            "linear scan": timed(lambda: ts.unstable_ranges(m, P, V_GRID)),
            "eigenvalue scan": timed(eig),
            "mode tracking": timed(lambda: ts._mode_peaks(J, V_GRID, ts.track_modes(V_GRID, lam))),
            "cycle branch": timed(lambda: ts.cycle_branch(m, P, hopf_V, (0.3, 40.0), ntst=20, max_steps=40,
                                                          ds_max=0.5)),
            "LIM batch": timed(lambda: ts.lim(m, P, V_lim, est))}


def main(Ns: list[int]) -> None:
    models = [ts.paper_model(), ts.rigid_model()] + [ts.string_model(N) for N in Ns]
    results = {m.name: (m.n, costs(m)) for m in models}
    n0, base = results["paper"]
    print(f"{'model':>14} {'states':>6} " + " ".join(f"{k:>22}" for k in base))
    for name, (n, c) in results.items():
        cells = [f"{c[k]:8.3f} s" + ("" if k.startswith("warm") else f" ({c[k] / n / (base[k] / n0):5.2f} x/state)")
                 for k in c]
        print(f"{name:>14} {n:>6} " + " ".join(f"{s:>22}" for s in cells))
    print("mode tracking / eigenvalue scan, same run: "
          + ", ".join(f"{name} {c['mode tracking'] / c['eigenvalue scan']:.2f}" for name, (_, c) in results.items()))


if __name__ == "__main__":
    main([int(a) for a in sys.argv[1:]] or [10, 20])
