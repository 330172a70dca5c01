"""Benchmark: shimmylib against AUTO-07p on the matched k_nl = 0 cycle branch and its fold curve.

AUTO-07p is not run here: this script compares against the figures recorded in issue 24 (December
2026), measured side by side on the 2-core development machine kind (AUTO-07p built from source,
serial, ``-O``; five interleaved runs; the same model, tolerances and mesh: the k_nl = 0 cycle branch
from the Hopf point at V = 5.4833 with NTST 100, NCOL 4, ds_max 0.05, and the fold-of-cycles curve
through the cusp). Running AUTO-07p itself (an ``AUTO_DIR`` build) is left out: it cannot be built
on this machine, so that path could not be tested.

Our side is :func:`bench_continuation.worker` (case ``matched``) in fresh subprocesses with
single-threaded BLAS, ``--repeat`` times; the minimum CPU time is compared (CPU time is the steadier
measure on a shared machine). Printed: each task's AUTO-07p figure, ours, and the ratio ours / AUTO
(below 1: faster than AUTO-07p). Usage::

    python benchmarks/bench_auto.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: AUTO-07p's recorded figures (issue 24, 2026-12, the 2-core development machine kind): CPU per
#: branch point of the matched branch (536 points), a range over five runs, and the fold curve's CPU
#: time (214 points).
AUTO_RECORDED = {"date": "2026-12 (issue 24)", "machine": "2-core development machine, AUTO-07p serial -O",
                 "ms_per_point": (1.44, 1.53), "branch_points": 536, "fold_s": 1.65, "fold_points": 214}


def run_ours(repeat: int) -> dict:
    """The minimum over ``repeat`` fresh processes of the matched case's CPU times (this checkout)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1", OMP_NUM_THREADS="1")
    script = str(ROOT / "benchmarks" / "bench_continuation.py")
    runs = []
    for _ in range(repeat):
        out = subprocess.run([sys.executable, "-P", script, "--worker", "case", "matched"], env=env, cwd=ROOT,
                             capture_output=True, text=True, check=True).stdout
        runs.append(json.loads(out.strip().splitlines()[-1]))
    return {"branch_cpu": min(r["branch_cpu"] for r in runs), "points": runs[0]["points"],
            "fold_cpu": min(r["fold_cpu"] for r in runs), "fold_points": runs[0]["fold_points"],
            "folds": runs[0]["folds"], "turns": runs[0]["turns"]}


def table(ours: dict, auto: dict = AUTO_RECORDED) -> list[str]:
    """The comparison as Markdown table rows: task, AUTO-07p recorded, ours, ratio ours / AUTO."""
    ms = 1e3 * ours["branch_cpu"] / ours["points"]
    lo, hi = auto["ms_per_point"]
    return ["| task | AUTO-07p (recorded) | shimmylib | ratio |", "|---|---|---|---|",
            f"| cycle branch, CPU per point | {lo:.2f}-{hi:.2f} ms ({auto['branch_points']} points) | "
            f"{ms:.2f} ms ({ours['points']} points) | {ms / hi:.1f}-{ms / lo:.1f} |",
            f"| fold curve, CPU | {auto['fold_s']:.2f} s ({auto['fold_points']} points) | "
            f"{ours['fold_cpu']:.2f} s ({ours['fold_points']} points) | {ours['fold_cpu'] / auto['fold_s']:.1f} |"]


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    if args.repeat < 1:
        raise ValueError(f"repeat must be at least 1, got {args.repeat}")
    ours = run_ours(args.repeat)
    print(f"AUTO-07p figures recorded {AUTO_RECORDED['date']} on the {AUTO_RECORDED['machine']} "
          f"(AUTO-07p not run here); ours: minimum CPU time of {args.repeat} fresh processes")
    print("\n".join(table(ours)))
    print(f"folds V = {[round(v, 9) for v in ours['folds']]}, cusp (V, k_nl) = "
          f"{[[round(x, 9) for x in t] for t in ours['turns']]}")


if __name__ == "__main__":
    main()
