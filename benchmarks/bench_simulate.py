"""Chapter 5's simulations: time per run and of the velocity sweeps, against a named baseline in the same run.

Per run: one book-quality classification (:func:`shimmylib.analyses.simulate.classify`) of a torus
(``k_nl = -0.04421``, ``V = 3.111``, with its Lyapunov exponent) and of a shimmy cycle (``V = 1.378``),
from the chapter's small perturbation, and one Newton shooting of that cycle with its monodromy matrix
(:func:`~shimmylib.analyses.simulate.periodic_orbit`). Sweeps: the chapter's velocity sweeps (``--n-V``
velocities from 0.8 to 6, 10 in the book, up and down, at book quality) for each ``--k-nl``, uncached; ours through
:func:`~shimmylib.runtime.fanout.fan_out` on ``--jobs`` processes, the baseline one after the other
as chapter 5 ran them before.

Baseline: the same measurements with the code of another checkout (``--baseline DIR``, for example
``git worktree add /tmp/C-base HEAD`` before a change), each in a fresh Python process with an empty
result cache, run right before ours. The attractor kinds of both must agree; the number that differ and
the largest amplitude difference are printed. Timings on a shared machine are noisy: the load average
is printed with each measurement.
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

ROOT = Path(__file__).resolve().parents[1]
X0 = [0.05, 0.0, 0.0, 0.0, 0.0]
K_NL = [-0.1, -0.05926, -0.04421, -0.031, -0.025]


def _measure(code: str, k_nl: list[float], n_V: int, jobs: int) -> None:
    """Runs inside the child process with the API of ``code`` ("new" or "old"); prints one JSON line."""
    import numpy as np

    from shimmylib.analyses import simulate as sim
    from shimmylib.models.paper import TUNING_V_MAX, paper_params

    base = paper_params(tuning=TUNING_V_MAX)
    s = sim.PRESETS["book"].classify
    p = base.replace(k_nl=-0.04421)
    t0 = time.perf_counter()
    # load or compile the code of the field, the Lyapunov run and shooting once, outside the timed runs
    short = sim.classify(p, 1.378, X0, s.replace(t_transient=20.0, t_record=20.0))
    sim.periodic_orbit(p, 1.378, short.x_end, tol=1e-3)
    sim.classify(p, 3.0, X0, s.replace(t_transient=5.0, t_record=5.0, t_lyap=5.0))
    warm_up = time.perf_counter() - t0
    runs = {}
    for label, V in (("torus", 3.111), ("cycle", 1.378)):
        t0, c0 = time.perf_counter(), time.process_time()
        att = sim.classify(p, V, X0, s)
        runs[label] = {"s": time.perf_counter() - t0, "cpu": time.process_time() - c0, "kind": str(att.kind)}
    _, on_cycle = sim.poincare_section(p, 1.378, att.x_end, 20.0)
    t0, c0 = time.perf_counter(), time.process_time()
    orbit = sim.periodic_orbit(p, 1.378, on_cycle[:, 0])
    runs["shooting"] = {"s": time.perf_counter() - t0, "cpu": time.process_time() - c0, "kind": orbit.status.value}
    V = np.linspace(0.8, 6.0, n_V)
    calls = [dict(p=base.replace(k_nl=k), V=grid, x0=X0, settings=s, use_cache=False, progress=False)
             for k in k_nl for grid in (V, V[::-1])]
    if code == "new":
        from shimmylib.runtime.fanout import fan_out  # not in a baseline checkout before it
    t0 = time.perf_counter()
    if code == "new":
        sweeps = fan_out(sim.velocity_sweep, calls, jobs=jobs)
    else:
        sweeps = [sim.velocity_sweep(**call) for call in calls]
    sweep_s = time.perf_counter() - t0
    print(json.dumps({"runs": runs, "sweep_s": sweep_s, "warm_up_s": warm_up,
                      "kinds": [[str(k) for k in _field(run, "kind")] for run in sweeps],
                      "amplitudes": [np.nan_to_num(_field(run, "amplitude"), nan=-1.0).tolist() for run in sweeps]}))


def _field(run, name: str):
    """A field of a sweep: a SweepRun's attribute, or a key of the dict a baseline checkout returns."""
    return run[name] if isinstance(run, dict) else getattr(run, name)


def _run(code: str, checkout: Path, args: argparse.Namespace) -> dict:
    with tempfile.TemporaryDirectory(prefix="bench_sim_") as tmp:
        env = dict(os.environ, SHIMMYLIB_CACHE=tmp, PYTHONPATH=str(checkout))
        load0 = os.getloadavg()[0]
        cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--measure", code, "--jobs",
                               str(args.jobs), "--n-V", str(args.n_V), "--k-nl", *map(str, args.k_nl)],
                              cwd=checkout, env=env, capture_output=True, text=True, check=True)
        stats = json.loads(proc.stdout.strip().splitlines()[-1])
        cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (cpu1.ru_utime + cpu1.ru_stime) - (cpu0.ru_utime + cpu0.ru_stime)  # the process and its workers
        return stats | {"wall_s": time.perf_counter() - t0, "cpu_s": cpu, "load": (load0, os.getloadavg()[0])}


def _report(label: str, stats: dict) -> None:
    runs = ", ".join(f"{name} {r['s']:.2f} s wall / {r['cpu']:.2f} s CPU ({r['kind']})"
                     for name, r in stats["runs"].items())
    print(f"{label}: compiled-code loading {stats['warm_up_s']:.1f} s; per run {runs}; sweeps "
          f"{stats['sweep_s']:.1f} s wall; whole process {stats['wall_s']:.1f} s wall, {stats['cpu_s']:.1f} s CPU "
          f"with its workers; load average {stats['load'][0]:.1f} -> {stats['load'][1]:.1f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="checkout of the baseline code (omit: no baseline)")
    parser.add_argument("--k-nl", type=float, nargs="+", default=K_NL, help="k_nl of the sweeps (default: chapter 5's)")
    parser.add_argument("--n-V", type=int, default=10, help="velocities per sweep (default: the book's 10)")
    parser.add_argument("--jobs", type=int, default=2, help="processes for our sweeps")
    parser.add_argument("--measure", choices=("new", "old"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.measure:
        _measure(args.measure, args.k_nl, args.n_V, args.jobs)
        return
    print(f"chapter 5 at book quality: sweeps for k_nl = {args.k_nl} (up and down, {args.n_V} V each); "
          f"ours on {args.jobs} processes; {os.cpu_count()} CPUs")
    base = _run("old", args.baseline.resolve(), args) if args.baseline else None
    if base:
        _report(f"baseline ({args.baseline})", base)
    ours = _run("new", ROOT, args)
    _report("ours", ours)
    if base:
        ratios = ", ".join(f"{name} {base['runs'][name]['s'] / r['s']:.2f}x wall, "
                           f"{base['runs'][name]['cpu'] / r['cpu']:.2f}x CPU" for name, r in ours["runs"].items())
        kinds = sum(a != b for x, y in zip(base["kinds"], ours["kinds"]) for a, b in zip(x, y))
        amp = max(abs(a - b) for x, y in zip(base["amplitudes"], ours["amplitudes"]) for a, b in zip(x, y))
        print(f"speed-up (baseline / ours): per run {ratios}; sweeps {base['sweep_s'] / ours['sweep_s']:.2f}x "
              f"wall; whole process {base['cpu_s'] / ours['cpu_s']:.2f}x CPU; "
              f"attractor kinds differing: {kinds} of {sum(map(len, ours['kinds']))}; largest amplitude "
              f"difference {amp:.2e} rad")


if __name__ == "__main__":
    main()
