"""Command line of shimmylib.

Design an absorber for an uncertain wheel from a TOML file (format: :mod:`shimmylib.analyses.robust_file`;
its own exit status: :mod:`shimmylib.compendium.design_report`)::

    python -m shimmylib design examples/paper_wheel.toml

Sweep a notebook over a grid of parameter values (see :mod:`shimmylib.compendium.sweep`)::

    python -m shimmylib sweep notebooks/02_hopf_analysis.ipynb -p quality test \\
        -p k_nl_chart -0.03 -0.04421 --out _build/sweeps/hopf_k_nl --jobs 2
    python -m shimmylib sweep NOTEBOOK -p NAME VALUE ... --scheduler tcp://host:8786
    python -m shimmylib collect _build/sweeps/hopf_k_nl

Values are Python literals (``0.8``, ``'test'``, ``True``, ``"(0.0, 1.0)"``, ``"[1, 2]"``); anything
else is taken as a string. Run the same command again to resume an interrupted sweep or to rerun the
points that failed.

Exit status (see :data:`EXIT_CODES`): 0 every point done, 1 some points failed (each named on
stderr with its folder), 2 usage error or bad input (nothing ran), 3 the output folder could not be
written, 130 interrupted.
"""

from __future__ import annotations

import argparse
import signal
import sys

from .compendium import design_report
from .compendium.nbrun import _parse_value
from .compendium.sweep import collect, run_sweep

#: Exit status of ``python -m shimmylib`` -> meaning (the README lists them too).
EXIT_CODES = {
    0: "every point done (sweep) or the table written (collect)",
    1: "some points failed; each is named on stderr with the folder holding its error and notebook",
    2: "usage error or bad input (unknown option, missing or malformed notebook, undeclared parameter, "
       "--out a file, not a sweep folder); nothing ran",
    3: "the output folder could not be written (read-only, disk full); what was computed is kept",
    130: "interrupted (Ctrl-C or SIGTERM); run the same command again to resume",
}


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def _error(message: str, code: int) -> int:
    print(f"error: {message}", file=sys.stderr)
    return code


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m shimmylib", description=__doc__.split("\n")[0],
                                 epilog="exit status: " + "; ".join(f"{k} {v}" for k, v in EXIT_CODES.items()))
    sub = ap.add_subparsers(dest="command", required=True)
    sw = sub.add_parser("sweep", help="run a notebook at every point of a parameter grid")
    sw.add_argument("notebook")
    sw.add_argument("-p", "--parameter", nargs="+", action="append", required=True,
                    metavar=("NAME", "VALUES"), help="a parameter name followed by its values (Python literals)")
    sw.add_argument("--out", help="output folder (default _build/sweeps/<notebook stem>)")
    sw.add_argument("--jobs", type=int, default=None, help="local parallel points (default: CPU count)")
    sw.add_argument("--scheduler", help="dask.distributed scheduler address (default $SHIMMYLIB_SCHEDULER)")
    sw.add_argument("--timeout", type=float, default=None, help="seconds allowed per point")
    sw.add_argument("--force", action="store_true", help="rerun points already done")
    co = sub.add_parser("collect", help="collect a sweep folder into results.csv")
    co.add_argument("out")
    design_report.add_subcommand(sub)
    args = ap.parse_args(argv)  # exits with status 2 on a usage error

    if args.command == "design":
        return design_report.command(args)

    if args.command == "collect":
        try:
            table, _ = collect(args.out)
        except (FileNotFoundError, ValueError) as exc:
            return _error(str(exc), 2)
        except OSError as exc:
            return _error(f"cannot write the results of {args.out}: {exc}", 3)
        print(f"{len(table)} rows -> {args.out}/results.csv and results.nc")
        return 0
    axes = {}
    for name, *values in args.parameter:
        if not values:
            ap.error(f"-p {name} needs at least one value")
        if name in axes:
            ap.error(f"-p {name} given twice")
        axes[name] = [_parse_value(v) for v in values]
    signal.signal(signal.SIGTERM, _raise_interrupt)  # a killed job stops its points cleanly
    try:
        report = run_sweep(args.notebook, axes, args.out, jobs=args.jobs, scheduler=args.scheduler,
                           timeout=args.timeout, force=args.force)
    except KeyboardInterrupt:
        print("sweep interrupted; run the same command again to resume", file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError) as exc:
        return _error(str(exc), 2)
    except OSError as exc:
        return _error(f"cannot write the output folder: {exc}", 3)
    print(report.summary())
    if report.collect_error:
        return 3
    return 1 if report.failed else 0


if __name__ == "__main__":
    sys.exit(main())
