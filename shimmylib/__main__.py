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
else is taken as a string, except a value that starts with ``(`` or ``[``, which must be a literal.
Run the same command again to resume an interrupted sweep or to rerun the points that failed. A
sweep into a folder that another sweep is writing waits for it (saying so), then skips what it did.

Exit status (see :data:`EXIT_CODES`): 0 every point done, 1 some points failed (each named on
stderr with its folder) or no point recorded anything, 2 usage error or bad input (nothing ran),
3 the output folder could not be written, 130 interrupted.
"""

from __future__ import annotations

import argparse
import ast
import signal
import sys
import warnings

from .compendium import design_report
from .compendium.nbrun import parse_value
from .compendium.sweep import collect, run_sweep

#: Exit status of ``python -m shimmylib`` -> meaning (the README lists them too).
EXIT_CODES = {
    0: "every point done (sweep) or the table written (collect)",
    1: "some points failed; each is named on stderr with the folder holding its error and notebook; or no "
       "point recorded anything (the notebook records no claim or value at these parameters)",
    2: "usage error or bad input (unknown option, missing or malformed notebook, undeclared parameter, "
       "a value starting with '(' or '[' that is not a Python literal, --out a file, not a sweep folder); "
       "nothing ran",
    3: "the output folder could not be written (read-only, disk full); what was computed is kept",
    130: "interrupted (Ctrl-C or SIGTERM); run the same command again to resume",
}


def _raise_interrupt(signum, frame):
    raise KeyboardInterrupt(f"signal {signum}")


def _error(message: str, code: int) -> int:
    print(f"error: {message}", file=sys.stderr)
    return code


def _value(name: str, text: str) -> object:
    """The value of ``-p name text``: a Python literal, or the text itself (see the module docstring).

    Raises
    ------
    ValueError
        If ``text`` starts with ``(`` or ``[`` but is not a literal (a tuple or list mistyped, which
        would otherwise reach the notebook as a string).
    """
    if text.lstrip().startswith(("(", "[")):
        try:
            return ast.literal_eval(text)
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError) as exc:
            raise ValueError(f"-p {name}: {text!r} starts with '(' or '[' but is not a Python literal "
                             f"({type(exc).__name__}: {exc})") from None
    return parse_value(text)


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
            points, table, _ = collect(args.out)
        except (FileNotFoundError, ValueError) as exc:
            return _error(str(exc), 2)
        except OSError as exc:
            return _error(f"cannot write the results of {args.out}: {exc}", 3)
        print(f"{len(points)} points, {len(table)} records -> {args.out}/results.csv, records.csv and results.nc")
        return 0
    axes = {}
    for name, *values in args.parameter:
        if not values:
            ap.error(f"-p {name} needs at least one value")
        if name in axes:
            ap.error(f"-p {name} given twice")
        try:
            axes[name] = [_value(name, v) for v in values]
        except ValueError as exc:
            ap.error(str(exc))
    signal.signal(signal.SIGTERM, _raise_interrupt)  # a killed job stops its points cleanly
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="no point of the sweep", category=RuntimeWarning)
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
    if report.failed:
        return 1
    if report.silent:
        return _error(f"no point recorded anything: the notebook records no claim or value at these "
                      f"parameters (see the notebooks in {report.out / 'points'})", 1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
