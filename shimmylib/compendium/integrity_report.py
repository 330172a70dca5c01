"""Chapter 6's tables, claims and glued text, from the results of :mod:`shimmylib.analyses.integrity_study`.

Each table function returns a :class:`~shimmylib.compendium.tables.BookTable` (or Markdown);
:func:`record_claims` records the statements of Sect. 4.3 on the reproduction page;
:func:`summary_texts` gives every number the chapter's prose quotes, as text to glue.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
from IPython.display import Markdown

from ..analyses.integrity_study import CRITERIA, Criteria, Fig10Findings, Fig10Maps, SustainedRun
from ..engines.basins.lim import DynIn, LIMResult, PhaseSpace
from .results import Recorder
from .tables import BookTable, book_table

__all__ = ["estimator_table", "final_time_table", "undecided_table", "spread_table", "median_table",
           "end_velocity_lines", "percent", "record_map_claims", "record_static_claims",
           "stability_text", "static_equilibria_text", "phase_space_md", "estimator_texts", "attractor_text",
           "summary_texts", "span_text"]


def estimator_table(results: Mapping[str, LIMResult]) -> BookTable:
    """One cell's estimates by estimator (name -> result): LIM, certified lower bound, runs and
    undecided runs."""
    runs = results.values()
    return book_table(pd.DataFrame({
        "estimator": list(results),
        "LIM": [round(r.radius, 4) for r in runs],
        "certified lower bound": [f"{r.lower_bound:.1e}" for r in runs],
        "runs": [r.n_runs for r in runs],
        "undecided at t_f": [r.n_undecided for r in runs],
    }).set_index("estimator"))


def final_time_table(by_time: Mapping[float, float]) -> Markdown:
    """A one-row Markdown table of the DynIn LIM (4 decimals) against the final time (s)."""
    header = " | ".join(f"{T:g}" for T in by_time)
    values = " | ".join(f"{R:.4f}" for R in by_time.values())
    return Markdown(f"| final time $t_f$ | {header} |\n"
                    f"|---|{'---|' * len(by_time)}\n"
                    f"| DynIn LIM | {values} |")


def undecided_table(maps: Fig10Maps) -> BookTable:
    """Per panel of the DynIn map: stable cells, cells with undecided runs, undecided runs, those
    still decaying, and the cells computed again with slow transients returning."""
    g = maps.grid
    ok = g.stable
    counts = {side: {
        "cells": int(ok[:, s].sum()),
        "cells with undecided runs": int(np.sum(g.n_undecided[:, s][ok[:, s]] > 0)),
        "undecided runs": int(np.nansum(g.n_undecided[:, s])),
        "of which still decaying": int(np.nansum(g.n_slow[:, s])),
        "cells computed again": int(np.sum(g.per_seed[4][:, s] > 0)),
    } for side, s in maps.sides.items()}
    return book_table(pd.DataFrame(counts).rename_axis("DynIn map"))


def spread_table(maps: Fig10Maps, n_seeds: int, quality: str, threshold: float = 0.1) -> Markdown:
    """The spread (largest over smallest estimate, minus 1) of the series of every cell, for both
    maps: median, 90 % quantile, largest, and the cells above ``threshold``; a sentence when
    ``n_seeds`` is 1 (no spread)."""
    if n_seeds <= 1:
        return Markdown(f"One series per cell at `quality=\"{quality}\"`: "
                        "no spread to report (the paper preset runs three).")
    rows = {}
    for name, g in (("DynIn", maps.grid), ("DynIn, slow transients returning", maps.grid_slow)):
        spread = g.spread[g.stable]
        rows[name] = {
            "median": f"{np.median(spread):.1%}",
            "90 % quantile": f"{np.quantile(spread, 0.9):.1%}",
            "largest": f"{spread.max():.1%}",
            f"cells above {percent(threshold)}": f"{np.sum(spread > threshold)} of {spread.size}",
        }
    return book_table(pd.DataFrame(rows).T.rename_axis(f"spread over {n_seeds} series"))


def median_table(maps: Fig10Maps) -> BookTable:
    """The median LIM (slow transients returning) over each panel's velocities, for every k_nl."""
    g = maps.grid_slow
    columns = {f"median LIM {side}": np.round(np.nanmedian(g.radius[:, s], axis=1), 3)
               for side, s in maps.sides.items()}
    return book_table(pd.DataFrame({"k_nl": np.round(maps.k_nl, 3)} | columns).set_index("k_nl"))


def end_velocity_lines(maps: Fig10Maps, findings: Fig10Findings) -> dict[str, np.ndarray]:
    """The LIM against k_nl at the end velocities of both panels (those stable at every k_nl), by label."""
    ends = [maps.V[s][i] for s in maps.sides.values() for i in (0, -1)]
    return {f"V = {V:.2f}": findings.lim[:, j] for j, V in enumerate(findings.V) if V in ends}


def percent(share: float) -> str:
    """A share as a percentage in the book's style: ``0.05`` -> ``"5 %"``."""
    return f"{share * 100:g} %"


def record_map_claims(rec: Recorder, maps: Fig10Maps, findings: Fig10Findings, box_radius: float,
                      criteria: Criteria = CRITERIA) -> None:
    """Record the four statements of Sect. 4.3 on the map itself (hardening, softening, the box radius,
    the fall at large softening) tested in ``findings`` on the reproduction page."""
    f, k_nl = findings, maps.k_nl
    rec.claim("4.3", "hardening (k_nl > 0) lowers the LIM", paper="lower",
              ours=f"max LIM(k_nl>0)/LIM(0) = {f.hard_ratio:.2f}", agrees=f.hardening_lowers,
              note=f"velocity by velocity over both panels, {percent(criteria.allowance)} sampling allowance")
    rec.claim("4.3", "softening (k_nl < 0) raises the LIM", paper="higher",
              ours=f"best LIM(k_nl<0) >= LIM(0) at {f.soft_share:.0%} of V", agrees=f.softening_raises)
    missed = ", ".join(f"{v:.2f} (best {b:.2f})" for v, b in zip(f.V[~f.reached], f.best_soft[~f.reached]))
    rec.claim("4.3", "a small softening makes the equilibrium practically globally stable (within the box)",
              paper="globally stable",
              ours=f"box radius reached by some k_nl < 0 at {f.reached.sum()} of {f.reached.size} V",
              agrees=f.box_reached, cause="global-stability",
              note=f"not reached at V = {missed}; box radius {box_radius:.3f}" if not f.box_reached else "")
    rec.claim("4.3", "for large softening the LIM falls again", paper="falls",
              ours=f"LIM(k_nl={k_nl[0]:g}) below the best softening value at {np.mean(f.fall):.0%} of V",
              agrees=f.falls_again)


def record_static_claims(rec: Recorder, maps: Fig10Maps, findings: Fig10Findings) -> None:
    """Record the two statements of Sect. 4.3 on the cause of the fall at large softening (the static
    equilibria cap the LIM; no other attractor) tested in ``findings`` on the reproduction page."""
    f, k_nl = findings, maps.k_nl
    ratio = f.static_ratio
    rec.claim("4.3", "the LIM at large softening stays below the distance of the static equilibria",
              paper="static loss of stability",
              ours=f"LIM / distance of the static equilibria in [{ratio.min():.2f}, {ratio.max():.2f}]",
              agrees=f.below_static,
              note="the unstable static equilibria are non-basin points, so LIM <= their distance up to "
                   "sampling error")
    rec.claim("4.3", "no other attractor behind the fall at large softening", paper="no other attractor",
              ours="runs on a sustained oscillation: "
                   + ", ".join(f"k_nl={k:g}: {o}" for k, o in zip(k_nl[f.inside], f.sustained)),
              agrees=f.no_other_attractor, cause="global-stability",
              note="sustained = undecided at t_final without decay of the Lyapunov function over the last "
                   "half; one is integrated again with another solver, shown in the chapter")


def attractor_text(run: SustainedRun) -> Markdown:
    """The paragraph on a re-integrated run: its late distance, steer angle and Poincaré section."""
    late = run.late
    span = run.section_span
    shape = ("coincide to within $10^{-3}$: the run has settled on a periodic orbit" if run.periodic else
             f"spread over {span[0]:.3f} rad in $\\varphi$ and {span[1]:.3f} rad/s in $\\dot\\varphi$")
    return Markdown(
        f"Over the last fifth of the run the weighted distance stays between "
        f"{run.distance[late].min():.3f} and {run.distance[late].max():.3f} (the LIM "
        f"estimate there is {run.probe.radius:.3f}); the steer angle swings up to "
        f"$|\\psi| = {np.abs(run.x[0][late]).max():.2f}$ rad, and its "
        f"{len(run.t_cross)} section points {shape}.")


def span_text(values: Sequence[float], digits: int) -> str:
    """The least and largest of ``values`` as text ("a to b"; "-" if none)."""
    values = np.asarray(values, dtype=float)
    return f"{values.min():.{digits}f} to {values.max():.{digits}f}" if values.size else "-"


def summary_texts(maps: Fig10Maps, findings: Fig10Findings, one: Mapping[str, LIMResult],
                  by_time: Mapping[float, float], box_radius: float, n_seeds: int,
                  paper_cells: tuple[int, int], n_runs: int, thin_interval: Sequence[float]) -> dict[str, str]:
    """Every number of the chapter's summary, as text by glue name."""
    f = findings
    k_sustained = maps.k_nl[f.inside][f.sustained > 0]
    return {
        "box_radius": f"{box_radius:.3f}",
        "lim_dynin": f"{one['dynin'].radius:.3f}",
        "lim_rays": f"{one['rays'].radius:.3f}",
        "tf_values": ", ".join(f"{T:g}" for T in by_time),
        "lim_by_tf": ", ".join(f"{R:.4f}" for R in by_time.values()),
        "grid_cells": f"{len(maps.k_nl)} × {maps.n_V}",
        "paper_cells": f"{paper_cells[0]} × {paper_cells[1]}",
        "n_runs": f"{n_runs}",
        "n_series": f"{n_seeds}",
        "unstable_cells": f"{int(np.sum(~maps.grid.stable))}",
        "thin_interval": " to ".join(f"{v:.2f}" for v in thin_interval),
        "hard_ratio": f"{f.hard_ratio:.2f}",
        "soft_share": f"{f.soft_share:.0%}",
        "fall_share": f"{np.mean(f.fall):.0%}",
        "k_most_soft": f"{maps.k_nl[0]:g}",
        "static_ratio": span_text(f.static_ratio, 2),
        "n_missed": f"{np.sum(~f.reached)} of {f.reached.size}",
        "missed_V": span_text(f.V[~f.reached], 1),
        "missed_best": span_text(f.best_soft[~f.reached], 2),
        "k_sustained": f"{k_sustained.max():g}" if k_sustained.size else "-",
        "n_sustained": f"{f.sustained.sum()}",
    }


def stability_text(intervals: Sequence[tuple[float, float]], box_radius: float) -> str:
    """The unstable speed intervals (m/s) and the box radius, rounded to 4 decimals, as printed lines."""
    rounded = [(round(a, 4), round(b, 4)) for a, b in intervals]
    return (f"unstable V intervals: {rounded}\n"
            f"largest measurable LIM (box radius): {round(box_radius, 4)}")


def static_equilibria_text(k_nl: float, x: np.ndarray, distance: np.ndarray) -> str:
    """The phi of the static equilibria ``x`` (shape ``(m, 5)``) at ``k_nl`` and their weighted
    ``distance`` (shape ``(m,)``), rounded to 4 decimals, as printed lines."""
    return (f"static equilibria at k_nl = {k_nl:g}:\n"
            f"  phi = {np.round(x[:, 3], 4)}\n"
            f"  weighted distance = {np.round(distance, 4)}")


def _multiple_of_pi(value: float) -> str:
    """``value`` as a multiple of pi in MathJax where it is one with a small denominator, else as a number."""
    ratio = Fraction(value / math.pi).limit_denominator(8)
    if not math.isclose(float(ratio) * math.pi, value, rel_tol=1e-12):
        return f"{value:g}"
    numerator = "" if ratio.numerator == 1 else f"{float(ratio.numerator):g}"
    if ratio.denominator == 1:
        return f"{numerator}\\pi"
    if ratio.numerator == 1:
        return f"\\pi/{ratio.denominator}"
    return f"{float(ratio):g}\\pi"


def phase_space_md(space: PhaseSpace, symbols: Sequence[str]) -> dict[str, Markdown]:
    """The weights and the box of ``space`` written in MathJax, for the states named by ``symbols``
    (MathJax): ``weights`` (``w=(1, 1/20, ...)``) and ``box`` (``|x|\\le a`` for each state,
    states with equal bounds grouped), as Markdown for ``{glue:md}``."""
    weights = ", ".join(f"{w:g}" if w >= 1 else f"1/{1 / w:g}" for w in space.weights)
    bounds: dict[str, list[str]] = {}
    for name, upper in zip(symbols, space.upper):
        bounds.setdefault(_multiple_of_pi(upper), []).append(name)
    box = ", ".join(f"$|{'|,|'.join(names)}|\\le {bound}$" for bound, names in bounds.items())
    return {"weights": Markdown(f"$w=({weights})$"), "box": Markdown(box)}


def _power_of_ten(value: float) -> str:
    """``value`` as ``$10^{k}$`` (MathJax) where it is a power of ten, else as a number."""
    k = round(math.log10(value)) if value > 0 else 0
    return f"$10^{{{k}}}$" if value > 0 and math.isclose(value, 10.0 ** k, rel_tol=1e-12) else f"{value:g}"


def estimator_texts(estimator: DynIn) -> dict[str, str | Markdown]:
    """The settings of a DynIn estimator the chapter quotes, by glue name (text; the tolerance as
    Markdown for ``{glue:md}``)."""
    return {"dynin_n_runs": f"{estimator.n_runs}", "dynin_t_final": f"{estimator.t_final:g}",
            "dynin_rtol": Markdown(_power_of_ten(estimator.rtol)), "dynin_cells_around": f"{estimator.cells_around}",
            "dynin_n_cells": f"{estimator.n_cells}", "dynin_restart": f"{estimator.restart_factor:g}"}
