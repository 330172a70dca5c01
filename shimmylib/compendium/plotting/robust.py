"""Figures of the robust design chapter: worst-case stability charts, the design objective map, the inertia front.

Nothing here computes: the charts come from :func:`shimmylib.analyses.robust.worst_case_chart`, the
map and the front from :func:`shimmylib.analyses.robust.solve`.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from . import COLORS, figure, legend_below
from .stability import stable_patch

__all__ = ["LABELS", "worst_case_charts", "objective_map", "inertia_front", "design_figure"]

#: Axis labels of the uncertain parameters and objectives.
LABELS = {"e": r"mechanical trail $e$", "sigma0": r"relaxation length $\sigma_0$", "c_psi": r"yaw damping $c_\psi$",
          "k_psi": r"yaw stiffness $k_\psi$", "v_max": r"worst-case $v_{\max}$",
          "unstable_measure": r"worst-case unstable measure"}
_MARK = {"robust": dict(marker="o", color=COLORS["optimum"], mec="white", mew=0.8, ms=7, ls="", zorder=5),
         "reference": dict(marker="s", mfc="none", mec=COLORS["paper"], mew=1.6, ms=10, ls="", zorder=4)}


def worst_case_charts(charts: Sequence[Mapping[str, np.ndarray]], titles: Sequence[str], name: str,
                      worst: Sequence[tuple[float, float]] | None = None, nominal: float | None = None):
    """Stability charts over ``(V, name)``, one panel per chart (stable region shaded).

    ``charts`` are :func:`~shimmylib.analyses.robust.worst_case_chart` results; ``worst`` the
    ``(V, value)`` of each chart's reported worst case (marked); ``nominal`` the nominal value of the
    parameter (a dotted line).
    """
    fig, axes = figure(ncols=len(charts), sharey=True, squeeze=False)
    for ax, chart, title, k in zip(axes.flat, charts, titles, range(len(charts))):
        stable = (np.asarray(chart["growth"]) < 0).astype(float)
        ax.contourf(chart["V"], chart["values"], stable, levels=[0.5, 1.5], colors=[COLORS["stable"]])
        ax.contour(chart["V"], chart["values"], np.asarray(chart["growth"]), levels=[0.0],
                   colors=COLORS["boundary"], linewidths=1.2)
        if worst is not None:
            ax.plot(*worst[k], **_MARK["robust"], label="worst case")
        if nominal is not None:
            ax.axhline(nominal, color=COLORS["wheel_only"], ls=":", lw=1.0, label="nominal")
        ax.set_xscale("log")
        ax.set_xlabel("towing speed $V$")
        ax.set_title(title, fontsize="medium")
    axes.flat[0].set_ylabel(LABELS.get(name, name))
    handles, _ = axes.flat[0].get_legend_handles_labels()
    legend_below(fig, handles=[stable_patch("stable straight run")] + handles)
    return fig, axes.ravel()


def objective_map(grid: Mapping[str, np.ndarray], optima: Mapping[str, tuple[float, float]], objective: str = "v_max",
                  ax=None):
    """The worst-case objective over the outer search's ``(k_a, c_a)`` grid, with the tunings marked.

    ``optima`` maps ``"robust"`` and/or ``"reference"`` (and their labels) to ``(k_a, c_a)``: keys
    ``"robust"``/``"reference"`` choose the marker, the label is the key's text after a colon if any.
    """
    fig, ax = figure() if ax is None else (ax.figure, ax)
    score = np.asarray(grid["score"], dtype=float)
    # the grid is regular in (gamma, zeta_a), curvilinear in (k_a, c_a): filled contours
    levels = np.linspace(score.min(), score.max(), 21) if score.max() > score.min() else 2
    mesh = ax.contourf(grid["k_a"], grid["c_a"], score, levels=levels)
    fig.colorbar(mesh, ax=ax, label=LABELS.get(objective, objective), format="%.3g")
    for key, point in optima.items():
        kind, _, label = key.partition(":")
        ax.plot(*point, **_MARK[kind], label=label or kind)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("absorber stiffness $k_a$")
    ax.set_ylabel("absorber damping $c_a$")
    legend_below(ax)
    return fig, ax


def inertia_front(I_a: Sequence[float], worst: Sequence[float], objective: str = "v_max",
                  reference: tuple[float, float] | None = None, ax=None):
    """The best worst case against the absorber inertia ``I_a``; ``reference`` marks ``(I_a, worst)`` of
    the reference tuning."""
    fig, ax = figure() if ax is None else (ax.figure, ax)
    ax.plot(I_a, worst, "o-", color=COLORS["numeric"], label="robust optimum")
    if reference is not None:
        ax.plot(*reference, **_MARK["reference"], label="reference tuning")
    ax.set_xscale("log")
    ax.set_xlabel("absorber inertia $I_a$")
    ax.set_ylabel(LABELS.get(objective, objective))
    legend_below(ax)
    return fig, ax


def design_figure(grid: Mapping[str, np.ndarray], optima: Mapping[str, tuple[float, float]], objective: str,
                  front: tuple[Sequence[float], Sequence[float]] | None = None,
                  reference: tuple[float, float] | None = None):
    """The command's figure: the objective map and, where there is one, the inertia front beside it."""
    fig, axes = figure(ncols=2 if front else 1, squeeze=False)
    objective_map(grid, optima, objective, ax=axes.flat[0])
    if front:
        inertia_front(*front, objective=objective, reference=reference, ax=axes.flat[1])
    return fig, axes.ravel()
