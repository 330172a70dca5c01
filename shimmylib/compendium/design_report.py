"""``python -m shimmylib design FILE``: solve a design file and write its report and figure.

:func:`run` parses the file (:func:`shimmylib.analyses.robust_file.load`), solves the problem
(:func:`shimmylib.analyses.robust.solve`, resumable through the cache: a rerun after an interruption
reuses every finished part), and writes the report (JSON or TOML, by the suffix of
``output.report``) and the figure (the worst-case objective map over ``(k_a, c_a)`` with both
tunings, and the inertia front where one is asked for). :func:`report` is the report's content.
"""

from __future__ import annotations

import json
from pathlib import Path

import matplotlib

from ..analyses import robust
from ..analyses.robust_file import DesignFile, load, to_toml
from ..analyses.robust_store import encode
from ..engines.storage import atomic_write_text

__all__ = ["report", "run", "add_subcommand", "command"]


def _design(d: robust.Design, names: tuple[str, ...]) -> dict:
    out = {"k_a": d.k_a, "c_a": d.c_a, "worst_case": d.worst.value, "worst_at": dict(zip(names, d.worst.theta)),
           "worst_case_search": encode(d.worst.status), "worst_at_vertex": d.worst.at_vertex,
           "nominal_value": d.nominal_value, "certificate": encode(d.certificate)}
    out["certificate"]["theta"] = dict(zip(names, d.certificate.theta))
    out["certificate"]["fine_theta"] = dict(zip(names, d.certificate.fine_theta))
    out["certificate"]["monotone"] = dict(zip(names, d.certificate.monotone))
    if d.nonlinear is not None:
        out["nonlinear"] = encode(d.nonlinear)
    if d.lim is not None:
        out["lim"] = encode(d.lim)
    return out


def report(file: DesignFile, result: robust.RobustDesign, grid: bool = True) -> dict:
    """The report of a solved design file as JSON data (``grid``: include the outer search's grid)."""
    p = file.problem
    out = {"status": result.status.name, "status_text": result.status.value, "model": p.model.name,
           "objective": p.objective.value, "V_max": p.V_max, "I_a": p.I_a, "quality": file.quality,
           "uncertainty": {k: list(v) for k, v in p.box.items()}, "price_at_nominal": result.price,
           "margin": result.margin, "robust": _design(result.robust, p.names) | {"gamma": result.gamma,
                                                                               "zeta_a": result.zeta_a},
           "reference": _design(result.reference, p.names)}
    if result.front:
        out["front"] = {k: [encode(getattr(f, k)) for f in result.front]
                        for k in ("I_a", "k_a", "c_a", "worst", "fine_worst", "violation", "status")}
    if grid:
        out["grid"] = encode(result.grid)
    return encode(out)


def run(path: str | Path, quality: str | None = None, progress: bool = True) -> tuple[DesignFile, robust.RobustDesign]:
    """Solve the design file ``path`` (``quality`` overrides its ``design.quality``) and write its outputs.

    Raises
    ------
    ValueError, TypeError
        A bad design file (the message names the key).
    OSError
        An output that cannot be written.
    """
    file = load(path)
    if quality is not None:
        file = DesignFile(file.problem, quality, file.report, file.figure)
    result = robust.solve(file.problem, file.quality, progress=progress)
    toml = file.report.suffix == ".toml"
    data = report(file, result, grid=not toml)
    file.report.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(file.report, to_toml(data) + "\n" if toml else json.dumps(data, indent=1))
    matplotlib.use("Agg")
    from .plotting import robust as plot  # after the backend is chosen
    ab = file.problem.nominal.absorber
    front = ([f.I_a for f in result.front], [f.fine_worst for f in result.front]) if result.front else None
    fig, _ = plot.design_figure(result.grid, {"robust:robust tuning": (result.robust.k_a, result.robust.c_a),
                                              "reference:reference tuning": (ab.k_a, ab.c_a)},
                                file.problem.objective.value, front,
                                (file.problem.I_a, result.reference.certificate.fine_worst))
    fig.savefig(file.figure)
    return file, result


def add_subcommand(sub) -> None:
    """Add the ``design`` subcommand to the ``python -m shimmylib`` subparsers ``sub``."""
    de = sub.add_parser("design", help="robust absorber design from a TOML design file (writes a report and a figure)",
                        description="Exit status: 0 the design is certified and meets its constraints, 1 solved "
                                    "but its status is not OK (the report says why), 2 a bad design file (the "
                                    "message names the key), 3 an output could not be written, 130 interrupted "
                                    "(run it again to resume from the cache).")
    de.add_argument("file", help="the design file (format: shimmylib.analyses.robust_file)")
    de.add_argument("--quality", choices=sorted(robust.PRESETS), help="override design.quality")
    de.add_argument("--no-progress", action="store_true", help="no progress bars")


def command(args) -> int:
    """Run the ``design`` subcommand for the parsed ``args``; the exit status (see :func:`add_subcommand`)."""
    import sys

    try:
        file, result = run(args.file, args.quality, progress=not args.no_progress)
    except KeyboardInterrupt:
        print("design interrupted; run the same command again to resume from the cache", file=sys.stderr)
        return 130
    except (ValueError, TypeError, FileNotFoundError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: cannot write the report: {exc}", file=sys.stderr)
        return 3
    print(f"{result.status.name}: robust k_a = {result.robust.k_a:.5g}, c_a = {result.robust.c_a:.5g}, worst case "
          f"{result.robust.certificate.fine_worst:.5g} (reference {result.reference.certificate.fine_worst:.5g}) "
          f"-> {file.report}, {file.figure}")
    return 0 if result.status is robust.DesignStatus.OK else 1
