"""The compiled DOP853 steps (:mod:`shimmylib.engines.dynamics.kernels`): time per step against a named
baseline in the same process, and bitwise identity of the trajectories.

Problems: the towed wheel with the NLTVA (5 states, :func:`shimmylib.models.towed_wheel.system`) on its
shimmy cycle and near its torus (``k_nl = -0.04421``, ``V = 1.378`` and ``3.111``), and the wheel on the
semi-discretised string tyre (:func:`shimmylib.models.brush_tyre.system`, ``--cells`` cells), each from
the small perturbation of chapter 5. Each is integrated by
:func:`shimmylib.engines.dynamics.flows.integrate` (every step kept) and by the solver alone
(:class:`~shimmylib.engines.dynamics.kernels.KernelDOP853` stepped to the end: the code this module
holds, without integrate's per-step checks).

Baseline: ``kernels.py`` of another checkout (``--baseline DIR``, e.g. ``git worktree add /tmp/h1-base
HEAD`` before a change), loaded next to ours in the same process (the rest of shimmylib is this
checkout's); ``integrate`` is pointed at one or the other solver. The two alternate ``--repeats`` times
and the fastest time of each is compared, so that both see the same load on a shared machine (the load
average is printed). The times and states of every step must agree bit for bit; the script says
whether they do.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import time
from pathlib import Path

import numpy as np

from shimmylib.engines.dynamics import flows
from shimmylib.engines.dynamics.kernels import KernelDOP853
from shimmylib.models import brush_tyre, towed_wheel
from shimmylib.models.paper import paper_params


#: the tolerances of both ways of running (integrate's defaults)
TOL = dict(rtol=1e-8, atol=1e-10)


def _baseline_solver(checkout: Path) -> type:
    """KernelDOP853 of the baseline's ``kernels.py`` (as a module of this shimmylib's package)."""
    path = checkout / "shimmylib" / "engines" / "dynamics" / "kernels.py"
    spec = importlib.util.spec_from_file_location("shimmylib.engines.dynamics._baseline_kernels", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.KernelDOP853


def _problems(t_final: float, cells: int) -> dict[str, tuple]:
    """``name: (flow, x0, t_end)``."""
    p = paper_params(k_nl=-0.04421)
    wheel = towed_wheel.system(p.n_states)
    tyre_system = brush_tyre.system(cells)
    x_tyre = np.zeros(tyre_system.n)
    x_tyre[0] = 0.05
    par = towed_wheel.parameter_values(p).values()
    tyre_par = brush_tyre.parameters(p, brush_tyre.BrushTyre.from_magic_formula(p), 1.378)
    return {"wheel, cycle": (flows.Flow.from_system(wheel, [1.378, *par]), [0.05, 0, 0, 0, 0], t_final),
            "wheel, torus": (flows.Flow.from_system(wheel, [3.111, *par]), [0.05, 0, 0, 0, 0], t_final),
            f"tyre, {tyre_system.n} states": (flows.Flow.from_system(tyre_system, tyre_par), x_tyre, t_final / 4)}


def _measure(solver: type, flow, x0, t_end: float) -> dict[str, tuple[float, int, np.ndarray, np.ndarray]]:
    """``{"integrate" | "solver alone": (seconds, steps, times, states)}`` with ``solver``."""
    flows.KernelDOP853 = solver  # integrate builds this class for a flow with a kernel
    try:
        t0 = time.perf_counter()
        traj = flows.integrate(flow, x0, (0.0, t_end), **TOL)
        out = {"integrate": (time.perf_counter() - t0, int(traj.n_steps), traj.t, traj.x)}
    finally:
        flows.KernelDOP853 = KernelDOP853
    run = solver(flow.fun, 0.0, np.asarray(x0, float), t_end, kernel=flow.kernel, on_not_finite=RuntimeError, **TOL)
    t0, ts, ys = time.perf_counter(), [], []
    while run.status == "running":
        run.step()
        ts.append(run.t)
        ys.append(run.y)
    out["solver alone"] = (time.perf_counter() - t0, len(ts), np.array(ts), np.array(ys))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="checkout of the baseline code (omit: no baseline)")
    parser.add_argument("--t-final", type=float, default=200.0, help="seconds of the wheel's runs (tyre: a quarter)")
    parser.add_argument("--cells", type=int, default=20, help="cells of the tyre's contact patch")
    parser.add_argument("--repeats", type=int, default=7, help="alternating rounds (the fastest counts)")
    args = parser.parse_args()
    solvers = {"ours": KernelDOP853}
    if args.baseline:
        solvers["baseline"] = _baseline_solver(args.baseline.resolve())
    same = True
    load = [os.getloadavg()[0]]
    for name, (flow, x0, t_end) in _problems(args.t_final, args.cells).items():
        for solver in solvers.values():
            _measure(solver, flow, x0, 1.0)  # compile and warm up
        best: dict[tuple[str, str], float] = {}
        runs: dict[str, dict] = {}
        for r in range(args.repeats):
            for label in (list(solvers) if r % 2 == 0 else list(solvers)[::-1]):
                runs[label] = _measure(solvers[label], flow, x0, t_end)
                for how, (s, *_) in runs[label].items():
                    best[label, how] = min(best.get((label, how), np.inf), s)
        load.append(os.getloadavg()[0])
        for how, (_, steps, ts, xs) in runs["ours"].items():
            line = f"{name}, {how}: {steps} steps; ours {1e6 * best['ours', how] / steps:.2f} us/step"
            if "baseline" in runs:
                _, base_steps, base_ts, base_xs = runs["baseline"][how]
                identical = base_steps == steps and np.array_equal(ts, base_ts) and np.array_equal(xs, base_xs)
                same &= identical
                line += (f", baseline {1e6 * best['baseline', how] / steps:.2f} us/step, ours / baseline "
                         f"{best['ours', how] / best['baseline', how]:.3f}; bitwise identical: {identical}")
            print(line)
    print(f"fastest of {args.repeats} alternating rounds; load average {' -> '.join(f'{x:.1f}' for x in load)} "
          f"on {os.cpu_count()} CPUs")
    if args.baseline:
        print(f"every trajectory bitwise identical to the baseline's: {same}")


if __name__ == "__main__":
    main()
