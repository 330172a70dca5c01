"""Figures of the engines chapter: AUTO-07p's demo problems as our continuation computed them.

Plotting never computes: the curves come from :mod:`shimmylib.compendium.auto_demo_runs`.
"""

from __future__ import annotations

import pandas as pd

from . import figure, legend_below

#: Marker of each kind of special point (the kinds' names, as :class:`PointKind` gives them).
MARKERS = {"HOPF": ("o", "Hopf"), "LP": ("s", "fold"), "LPC": ("s", "fold of cycles"), "BP": ("D", "branch point"),
           "NS": ("^", "torus (NS)"), "PD": ("v", "period doubling"), "CUSP": ("*", "cusp"),
           "BT": ("P", "Bogdanov-Takens"), "USER": ("x", "user point")}
#: What each demo's diagram shows on its axes (parameter, measure).
AXES = {"ab": ("$p_1$", "$u_1$ / orbit size"), "pp2": ("$p_1$", "$u_1$"), "plp": (r"$\rho$", "$S$ / orbit size"),
        "fhn": ("$a$", "$x$ / orbit size"), "tor": ("$r_n$", "$x$ / orbit size"), "lor": (r"$\rho$", "orbit size")}


def demo_diagrams(runs: list) -> tuple:
    """One panel per demo run: each branch's parameter against its measure (an equilibrium's first
    state, a periodic orbit's RMS size), special points marked by kind; a legend of the branches in
    each panel and one of the kinds below."""
    fig, axes = figure(len(runs), squeeze=False)
    seen = {}
    for ax, run in zip(axes.flat, runs):
        for curve in run.curves:
            ax.plot(curve.parameter, curve.measure, lw=1.2, label=curve.label)
            for kind, x, y in curve.special:
                marker, name = MARKERS.get(kind, ("o", kind))
                seen[kind] = ax.plot(x, y, marker, color="black", ms=5, ls="none", label=name)[0]
        ax.set(xlabel=AXES[run.name][0], ylabel=AXES[run.name][1], title=run.name)
        ax.legend(handles=[line for line in ax.get_lines() if line.get_linestyle() != "None"],
                  loc="best")
    legend_below(fig, handles=list(seen.values()), ncols=3)
    return fig, axes


def comparison_table(rows: list) -> pd.DataFrame:
    """Our values beside the references: one row per value, significant digits that show the
    difference, the reference with its source (exact, scipy or auto), the relative difference with
    its tolerance, and whether the two agree within it."""
    def text(v) -> str:
        return f"{v.real:.9g}{v.imag:+.9g}i" if isinstance(v, complex) else f"{float(v):.10g}"

    return pd.DataFrame({
        "quantity": [f"{r.demo}: {r.quantity}" for r in rows], "ours": [text(r.ours) for r in rows],
        "reference": [f"{text(r.reference.value)} ({r.reference.kind})" for r in rows],
        "rel. diff. (tol.)": [f"{r.relative_difference:.0e} ({r.rtol:.0e})" for r in rows],
        "agree": ["yes" if r.agrees else "no" for r in rows]})
