"""Benchmark: shimmylib against AUTO-07p on the matched tasks of issue 24, side by side, with ratios.

The tasks: the k_nl = 0 cycle branch of the paper wheel from its lowest Hopf point (V = 0.7467;
the branch arrives at the Hopf point at V = 5.4833) with NTST 100, NCOL 4, ds 0.02, ds_max 0.05,
Newton tolerance 1e-7 and the mesh adapted every 5 steps, and the fold-of-cycles curve in
(V, k_nl) from its fold at V = 13.29 through the cusp towards softer absorbers. Printed per task:
AUTO-07p's figure, ours and the ratio ours / AUTO-07p (below 1: faster than AUTO-07p):

* cycle branch, CPU per point (ours: :func:`bench_continuation.worker`'s ``matched`` case, after a
  warm-up; AUTO-07p: the CPU time of its periodic run, from the operating system's accounting);
* cycle branch, whole process: ours a fresh Python process that imports, finds the Hopf point and
  computes the branch, wall time from outside; AUTO-07p the wall time of its periodic run;
* fold curve, CPU (and per point: the two may take other numbers of points);
* one-off before the first point: ours a fresh process to the branch's first point beyond one that
  imports NumPy and SciPy's linear algebra only; AUTO-07p compiling and linking the equations with
  its library (and the trivial equilibrium run that finds the Hopf point).

With ``AUTO_DIR`` naming a built AUTO-07p (``./configure --without-openmp; make``: serial, ``-O``),
the script writes the wheel as an AUTO-07p problem (its Fortran ``FUNC`` with ``F``, ``DFDU`` and
``DFDP`` printed from shimmylib's SymPy model, ``JAC = 1``; the same parameter values, mesh,
tolerances and step bounds; AUTO-07p's own step control, ``EPSS = 1e-5``), runs both ``--repeat``
times, interleaved, and prints the minimum of each and the median of the pairwise ratios. Without
it, ours are compared with the figures recorded in issue 24 (:data:`AUTO_RECORDED`, 2026-12, the
2-core development machine, AUTO-07p serial ``-O``). Both sides run with single-threaded BLAS and
OpenMP. Usage::

    python benchmarks/bench_auto.py [--repeat 3]
    AUTO_DIR=$HOME/auto/07p python benchmarks/bench_auto.py --repeat 5
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "benchmarks"))

#: AUTO-07p's figures recorded in issue 24 (measured 2026-12 on the 2-core development machine,
#: AUTO-07p built from source, serial, -O, five interleaved runs): CPU per point of the cycle branch
#: (536 points), that run's whole-process wall time, the fold curve's CPU time (214 points) and the
#: compile-and-link time before the first point.
AUTO_RECORDED = {"source": "recorded in issue 24 (2026-12, 2-core development machine, AUTO-07p serial -O)",
                 "ms_per_point": (1.44, 1.53), "points": 536, "branch_s": 0.83, "fold_cpu": 1.65,
                 "fold_points": 214, "one_off_s": (0.14, 0.20)}
#: The matched settings (bench_continuation's ``matched`` case; the fold curve takes half the step).
NTST, NCOL, DS, DS_MAX, ADAPT_EVERY = 100, 4, 0.02, 0.05, 5
V_RANGE, K_NL_RANGE = (0.05, 40.0), (-0.1, 0.03)
ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def fresh(mode: str) -> None:
    """What a fresh process does for the one-off (``first``: to the branch's first point), the whole
    process (``whole``: the branch) and the floor (``floor``: NumPy and SciPy's linear algebra)."""
    import numpy  # noqa: F401
    import scipy.linalg  # noqa: F401
    import scipy.sparse.linalg  # noqa: F401

    if mode == "floor":
        return
    from shimmylib.analyses import hopf
    from shimmylib.analyses import limit_cycles as lc
    from shimmylib.models.paper import paper_params

    p = paper_params(k_nl=0.0)
    steps = {"max_steps": 1} if mode == "first" else {}
    lc.cycles_from_hopf(p, hopf.hopf_points(p)[0], V_RANGE, "book", ntst=NTST, ncol=NCOL, ds_max=DS_MAX, **steps)


def _timed(*args: str) -> tuple[float, float, str]:
    """Wall and CPU time of a subprocess (this checkout first on its path), and its output."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), **ENV)
    c0, t0 = _children_cpu(), time.perf_counter()
    out = subprocess.run([sys.executable, "-P", *args], env=env, cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout
    return time.perf_counter() - t0, _children_cpu() - c0, out


def run_ours() -> dict:
    """One round of our side: the matched case in a warm process, a fresh whole-branch process, a
    fresh process to the first point and the NumPy/SciPy floor."""
    out = _timed(__file__, "--ours")[2]
    r = json.loads(out.strip().splitlines()[-1])
    walls = {mode: _timed(__file__, "--fresh", mode)[0] for mode in ("floor", "first", "whole")}
    return r | {"whole_s": walls["whole"], "one_off_s": walls["first"] - walls["floor"]}


# --------------------------------------------------------------------------- AUTO-07p
def _fortran(assignments: list[tuple[str, object]], prefix: str) -> tuple[list[str], list[str]]:
    """Fortran statements for ``(target, expression)`` pairs, common subexpressions shared:
    ``(temporary names, lines)``."""
    import sympy as sp

    temps, reduced = sp.cse([e for _, e in assignments], symbols=sp.numbered_symbols(prefix))
    lines = [sp.fcode(e, assign_to=t.name, source_format="free", standard=95) for t, e in temps]
    lines += [sp.fcode(e, assign_to=name, source_format="free", standard=95)
              for (name, _), e in zip(assignments, reduced)]
    return [t.name for t, _ in temps], ["  " + line.replace("\n", "\n  ") for line in lines]


def auto_problem(V_start: float) -> tuple[str, dict[str, int], int]:
    """The wheel (with the paper's absorber, k_nl = 0) as an AUTO-07p equations file from its SymPy
    model: ``(source, {parameter name: PAR index}, NPAR)``. ``V`` is ``PAR(1)``; the other parameters
    take 2-10 and 21 on (11-20 are AUTO-07p's own: the period is ``PAR(11)``). The start is the
    straight run at ``V_start``."""
    import sympy as sp

    from shimmylib.analyses import limit_cycles as lc
    from shimmylib.models import towed_wheel
    from shimmylib.models.paper import paper_params

    system = towed_wheel.system(5)
    x, theta = system.symbols
    _, par = lc.engine_parameters(paper_params(k_nl=0.0), V_start)
    index, k = {}, 1
    for name in system.params:
        index[name] = k
        k = 21 if k == 10 else k + 1
    # Fortran names are case-blind (the model has both e and E): X1.. for the states, P1.. for the parameters
    xs, ps = sp.symbols(f"X1:{system.n + 1}"), sp.symbols(f"P1:{len(theta) + 1}")
    f = sp.Matrix(system.exprs).xreplace(dict(zip(x, xs)) | dict(zip(theta, ps)))
    J, Jp = f.jacobian(sp.Matrix(xs)), f.jacobian(sp.Matrix(ps))
    n = system.n
    tf, lf = _fortran([(f"F({i + 1})", f[i]) for i in range(n)], "TF")
    tj, lj = _fortran([(f"DFDU({i + 1},{j + 1})", J[i, j]) for i in range(n) for j in range(n) if J[i, j] != 0], "TJ")
    tp, lp = _fortran([(f"DFDP({i + 1},{index[theta[j].name]})", Jp[i, j]) for i in range(n) for j in range(len(ps))
                       if Jp[i, j] != 0], "TP")
    names = [str(v) for v in (*xs, *ps)] + tf + tj + tp
    lines = ["! the towed wheel with its absorber, printed from shimmylib's SymPy model",
             "SUBROUTINE FUNC(NDIM, U, ICP, PAR, IJAC, F, DFDU, DFDP)", "  IMPLICIT NONE",
             "  INTEGER NDIM, IJAC, ICP(*)",
             "  DOUBLE PRECISION U(NDIM), PAR(*), F(NDIM), DFDU(NDIM, NDIM), DFDP(NDIM, *)"]
    lines += [f"  DOUBLE PRECISION {', '.join(names[i:i + 8])}" for i in range(0, len(names), 8)]
    lines += [f"  X{i + 1} = U({i + 1})" for i in range(n)]
    lines += [f"  P{j + 1} = PAR({index[t.name]})" for j, t in enumerate(theta)]
    lines += lf + ["  IF (IJAC == 0) RETURN", "  DFDU = 0d0"] + lj + ["  IF (IJAC == 1) RETURN"]
    lines += [f"  DFDP(:, {index[t.name]}) = 0d0" for t in theta] + lp + ["END SUBROUTINE FUNC", ""]
    lines += ["SUBROUTINE STPNT(NDIM, U, PAR, T)", "  IMPLICIT NONE", "  INTEGER NDIM",
              "  DOUBLE PRECISION U(NDIM), PAR(*), T", "  U = 0d0"]
    lines += [f"  PAR({index[name]}) = {float(v)!r}d0" for name, v in zip(system.params, par)]
    lines += ["END SUBROUTINE STPNT", ""]
    lines += [f"SUBROUTINE {s}\nEND SUBROUTINE {s}\n" for s in ("BCND", "ICND", "FOPT", "PVLS")]
    return "\n".join(lines) + "\n", index, max(index.values())


def auto_files(work: Path, hopf_V: float, points: int, fold_points: int) -> None:
    """The equations file, the constants of the three runs (the trivial equilibria past the Hopf
    point, the cycles from it, the fold curve) and the script that times them, in ``work``.
    ``points`` and ``fold_points`` bound AUTO-07p's runs to our numbers of points."""
    source, index, npar = auto_problem(hopf_V - 0.2)
    (work / "wheel.f90").write_text(source)
    common = (f"NDIM= 5, NBC= 0, NINT= 0, JAC= 1, NPAR= {npar}, EPSL= 1e-07, EPSU= 1e-07, EPSS= 1e-05, "
              f"ITMX= 8, ITNW= 8, NWTN= 3, IID= 0, IPLT= 0, MXBF= 0, NPR= 0, IADS= 1\n")
    mesh = f"NTST= {NTST}, NCOL= {NCOL}, IAD= {ADAPT_EVERY}"
    k_nl = index["k_nl"]
    (work / "c.wheel.eq").write_text(common + f"IPS= 1, IRS= 0, ILP= 0, ISP= 1, ISW= 1, ICP= [1], {mesh}\n"
                                     f"NMX= 200, DS= 0.01, DSMIN= 1e-05, DSMAX= {DS_MAX}\n"
                                     f"UZSTOP= {{1: {hopf_V + 0.2}}}\n")
    (work / "c.wheel.po").write_text(common + f"IPS= 2, ILP= 1, ISP= 2, ISW= 1, ICP= [1, 11], {mesh}\n"
                                     f"NMX= {points}, DS= {DS}, DSMIN= 1e-07, DSMAX= {DS_MAX}\n"
                                     f"UZSTOP= {{1: {list(V_RANGE)}}}\n")
    (work / "c.wheel.lpc").write_text(common + f"IPS= 2, ILP= 0, ISP= 0, ISW= 2, ICP= [{k_nl}, 1, 11], {mesh}\n"
                                      f"NMX= {fold_points}, DS= {-DS / 4}, DSMIN= 1e-07, DSMAX= {DS_MAX / 2}\n"
                                      f"UZSTOP= {{{k_nl}: {list(K_NL_RANGE)}}}\n")
    (work / "bench.auto").write_text(textwrap.dedent(f"""\
        import json, resource, time
        def cpu():
            r = resource.getrusage(resource.RUSAGE_CHILDREN)
            return r.ru_utime + r.ru_stime
        t0 = time.perf_counter()
        eq = run(e='wheel', c='wheel.eq')
        t1, c1 = time.perf_counter(), cpu()
        hb = min(eq('HB'), key=lambda s: abs(s['PAR(1)'] - {hopf_V!r}))
        po = run(hb, c='wheel.po')
        t2, c2 = time.perf_counter(), cpu()
        folds = sorted(s['PAR(1)'] for s in po('LP'))
        start = run(max(po('LP'), key=lambda s: s['PAR(1)']), c='wheel.lpc')
        lpc = run(start)
        c3 = cpu()
        print('RESULT', json.dumps({{'one_off_s': t1 - t0, 'hopf_V': hb['PAR(1)'], 'branch_cpu': c2 - c1,
                                    'branch_s': t2 - t1, 'points': len(po[0]), 'folds': folds,
                                    'fold_cpu': c3 - c2, 'fold_points': len(lpc[0]),
                                    'k_nl_min': min(row['PAR({k_nl})'] for row in lpc[0])}}))
        """))


def run_auto(auto_dir: Path, hopf_V: float, points: int, fold_points: int) -> dict:
    """One round of AUTO-07p's side in a fresh folder (its equations compiled and linked anew)."""
    with tempfile.TemporaryDirectory(prefix="bench_auto_") as tmp:
        work = Path(tmp)
        auto_files(work, hopf_V, points, fold_points)
        env = dict(os.environ, AUTO_DIR=str(auto_dir), **ENV)
        out = subprocess.run([sys.executable, str(auto_dir / "python" / "auto" / "interactiveBindings.py"),
                              "bench.auto"], env=env, cwd=work, capture_output=True, text=True, check=True).stdout
    line = next(ln for ln in out.splitlines() if ln.startswith("RESULT "))
    return json.loads(line[len("RESULT "):])


# --------------------------------------------------------------------------- the table
def _ratios(ours: list[dict], auto: list[dict], key, per: str | None = None) -> float:
    """The median over the rounds of ours / AUTO-07p's ``key`` (per point of ``per`` if given)."""
    value = (lambda r: r[key] / r[per]) if per else (lambda r: r[key])
    return statistics.median(value(o) / value(a) for o, a in zip(ours, auto))


def table(ours: list[dict], auto: list[dict] | None) -> list[str]:
    """Markdown rows: task, AUTO-07p, shimmylib, ratio (the minimum of each side's rounds; measured:
    the median of the pairwise ratios)."""
    best = {k: min(r[k] for r in ours) for k in ("branch_cpu", "fold_cpu", "whole_s", "one_off_s")}
    o_ms, o_fold_ms = 1e3 * best["branch_cpu"] / ours[0]["points"], 1e3 * best["fold_cpu"] / ours[0]["fold_points"]
    rows = ["| task | AUTO-07p | shimmylib | ratio |", "|---|---|---|---|"]
    if auto is None:
        rec = AUTO_RECORDED
        lo, hi = rec["ms_per_point"]
        a_fold_ms = 1e3 * rec["fold_cpu"] / rec["fold_points"]
        rows += [f"| cycle branch, CPU per point | {lo:.2f}-{hi:.2f} ms ({rec['points']} points) | {o_ms:.2f} ms "
                 f"({ours[0]['points']} points) | {o_ms / hi:.2f}-{o_ms / lo:.2f} |",
                 f"| cycle branch, whole process | {rec['branch_s']:.2f} s | {best['whole_s']:.2f} s | "
                 f"{best['whole_s'] / rec['branch_s']:.2f} |",
                 f"| fold curve, CPU | {rec['fold_cpu']:.2f} s ({rec['fold_points']} points, "
                 f"{a_fold_ms:.1f} ms each) | "
                 f"{best['fold_cpu']:.2f} s ({ours[0]['fold_points']} points, {o_fold_ms:.1f} ms each) | "
                 f"{best['fold_cpu'] / rec['fold_cpu']:.2f} ({o_fold_ms / a_fold_ms:.2f} per point) |",
                 f"| one-off before the first point | {rec['one_off_s'][0]:.2f}-{rec['one_off_s'][1]:.2f} s "
                 f"(compile, link) | "
                 f"{best['one_off_s']:.2f} s (beyond NumPy and SciPy) | |"]
        return rows
    a = {k: min(r[k] for r in auto) for k in ("branch_cpu", "fold_cpu", "branch_s", "one_off_s")}
    a_ms, a_fold_ms = 1e3 * a["branch_cpu"] / auto[0]["points"], 1e3 * a["fold_cpu"] / auto[0]["fold_points"]
    rows += [f"| cycle branch, CPU per point | {a_ms:.2f} ms ({auto[0]['points']} points) | {o_ms:.2f} ms "
             f"({ours[0]['points']} points) | {_ratios(ours, auto, 'branch_cpu', 'points'):.2f} |",
             f"| cycle branch, whole process | {a['branch_s']:.2f} s | {best['whole_s']:.2f} s | "
             f"{statistics.median(o['whole_s'] / x['branch_s'] for o, x in zip(ours, auto)):.2f} |",
             f"| fold curve, CPU | {a['fold_cpu']:.2f} s ({auto[0]['fold_points']} points, {a_fold_ms:.1f} ms each) | "
             f"{best['fold_cpu']:.2f} s ({ours[0]['fold_points']} points, {o_fold_ms:.1f} ms each) | "
             f"{_ratios(ours, auto, 'fold_cpu'):.2f} "
             f"({_ratios(ours, auto, 'fold_cpu', 'fold_points'):.2f} per point) |",
             f"| one-off before the first point | {a['one_off_s']:.2f} s (compile, link, equilibria) | "
             f"{best['one_off_s']:.2f} s (beyond NumPy and SciPy) | {_ratios(ours, auto, 'one_off_s'):.2f} |"]
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--ours", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--fresh", choices=("floor", "first", "whole"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.ours:
        from bench_continuation import worker

        print(json.dumps(worker("matched")))
        return
    if args.fresh:
        fresh(args.fresh)
        return
    if args.repeat < 1:
        ap.error(f"--repeat must be at least 1, got {args.repeat}")
    auto_dir = Path(os.environ["AUTO_DIR"]) if os.environ.get("AUTO_DIR") else None
    if auto_dir is not None and not (auto_dir / "lib" / "main.o").is_file():
        ap.error(f"AUTO_DIR={auto_dir} has no built AUTO-07p (lib/main.o): run ./configure and make there")
    from shimmylib.analyses import hopf
    from shimmylib.models.paper import paper_params

    hopf_V = hopf.hopf_points(paper_params(k_nl=0.0))[0].V
    ours, auto = [], [] if auto_dir else None
    for _ in range(args.repeat):  # interleaved
        ours.append(run_ours())
        if auto_dir:
            auto.append(run_auto(auto_dir, hopf_V, ours[0]["points"], ours[0]["fold_points"]))
    source = (f"AUTO-07p at {auto_dir}, run now (minimum of {args.repeat}; ratios: median of the pairwise ratios)"
              if auto_dir else f"AUTO-07p's figures {AUTO_RECORDED['source']}")
    print(f"{source}; shimmylib: minimum of {args.repeat} runs, CPU time unless said")
    print("\n".join(table(ours, auto)))
    print(f"shimmylib: folds V = {[round(v, 9) for v in ours[0]['folds']]}, cusp (V, k_nl) = "
          f"{[[round(x, 9) for x in t] for t in ours[0]['turns']]}")
    if auto:
        print(f"AUTO-07p: Hopf point V = {auto[0]['hopf_V']:.9g}, folds V = {[round(v, 9) for v in auto[0]['folds']]} "
              f"(detected to EPSS = 1e-5), smallest k_nl of the fold curve {auto[0]['k_nl_min']:.9g}")


if __name__ == "__main__":
    main()
