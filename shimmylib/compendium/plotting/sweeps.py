"""Figures of the design-sweep chapter: absorber optima over inertia ratio and trail, critical softening.

Nothing here computes: every function draws arrays or xarray objects that the notebook obtained
from :mod:`shimmylib.analyses.tuning`, :mod:`shimmylib.analyses.hopf` and
:func:`shimmylib.compendium.sweep.map_grid`.

Conventions: log axes are labelled by :func:`shimmylib.compendium.plotting.log_ticks` (inertia
ratios as percentages); every map of ``v_max`` uses one colour scale (:data:`VMAX_CMAP` on a
logarithmic norm: dark is a small, good ``v_max``, yellow a large one), the scale of the tuning
chapter's maps; light blue always means "stable at every towing speed".
"""

from __future__ import annotations

from typing import Mapping, Sequence

import matplotlib as mpl
import matplotlib.colors as mcolors
import numpy as np
import xarray as xr
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from . import COLORS, REFERENCE_LINE, figure, legend_below, log_ticks, mark_level

__all__ = ["VMAX_CMAP", "optimal_values_figure", "optimal_tuning_figure", "trail_ratio_map_figure",
           "retuning_figure", "critical_softening_figure"]

#: The colour map of every v_max map (the book's default, as in the tuning chapter).
VMAX_CMAP = "viridis"

_OBJECTIVE_STYLE = {"v_max": dict(color="#1f4e79", marker="o", label=r"min $v_{\max}$"),
                    "v_min": dict(color="#b35806", marker="s", label=r"max $v_{\min}$"),
                    "width": dict(color="#00897b", marker="^", label=r"min $\Delta v$")}

_STABLE_LABEL = "stable at every $V$ possible"


def _percent_axis(ax) -> None:
    ax.set_xscale("log")
    log_ticks(ax, "x", percent=True)
    ax.set_xlabel(r"inertia ratio $I_a / I_z$")


def _log_y(ax) -> None:
    ax.set_yscale("log")
    log_ticks(ax, "y")


def _shade_stable_everywhere(ax, ratio: np.ndarray, everywhere: np.ndarray) -> bool:
    """Shade the ratios (log axis) from midway (geometrically) before the first one at which no V
    is unstable; True if anything was shaded."""
    if not everywhere.any():
        return False
    first = int(np.argmax(everywhere))
    start = ratio[first] if first == 0 else np.sqrt(ratio[first - 1] * ratio[first])
    ax.axvspan(start, ratio.max() * 1.05, color=COLORS["stable"], zorder=0)
    return True


def _stable_everywhere(optima: xr.Dataset) -> np.ndarray:
    """Ratios at which every objective's optimum leaves no V unstable; shape (ratio,)."""
    return (optima["kind"] == "stable_everywhere").all("objective").values


def _solid(kind: np.ndarray) -> np.ndarray:
    """Optima that are one definite tuning (not 'stable_everywhere', not on the box edge)."""
    return ~np.isin(kind, ["stable_everywhere", "edge"])


def _objective_handles(optima: xr.Dataset, shaded: bool, hollow: bool) -> list:
    handles = [Line2D([], [], ls="-", ms=5, **_OBJECTIVE_STYLE[str(name)])
               for name in optima["objective"].values]
    if hollow:
        handles.append(Line2D([], [], ls="", marker="o", mfc="none", mec="0.3", ms=5,
                              label="hollow: one of many stable tunings, or box edge"))
    if shaded:
        handles.append(Patch(color=COLORS["stable"], label=_STABLE_LABEL))
    return handles


def optimal_values_figure(optima: xr.Dataset, wheel_only: Mapping[str, float]):
    """The best achievable v_max, v_min and Delta v against the inertia ratio, one line per objective.

    Parameters
    ----------
    optima : xarray.Dataset
        Dims ``(objective, ratio)``; variables ``value`` and ``kind`` as gathered from
        :class:`shimmylib.analyses.tuning.TuningOptimum` by :func:`shimmylib.compendium.sweep.map_grid`.
    wheel_only : mapping
        ``objective -> value`` of the wheel without absorber, drawn as dashed lines of the objective's
        colour.

    Returns
    -------
    (Figure, Axes)
        Values on a log scale; ratios at which some tuning leaves no V unstable are shaded and have
        no value.
    """
    fig, ax = figure(width=7.0, height=4.6)
    ratio = optima["ratio"].values
    _percent_axis(ax)
    shaded = _shade_stable_everywhere(ax, ratio, _stable_everywhere(optima))
    for name in optima["objective"].values:
        sel = optima.sel(objective=name)
        style = dict(_OBJECTIVE_STYLE[str(name)])
        style.pop("label")
        ax.plot(ratio, np.where(_solid(sel["kind"].values), sel["value"].values, np.nan), ms=5, **style)
        ax.axhline(wheel_only[str(name)], color=style["color"], ls="--", lw=1.2)
    _log_y(ax)
    ax.set_ylabel("optimal speed $V$ (objective's value)")
    handles = _objective_handles(optima, shaded, hollow=False)
    handles.insert(len(optima["objective"]), Line2D([], [], color="0.3", ls="--", lw=1.2,
                                                    label="wheel alone (objective's colour)"))
    legend_below(fig, handles, ncols=2)
    return fig, ax


def optimal_tuning_figure(optima: xr.Dataset):
    """The optimal frequency ratio gamma and damping ratio zeta_a against the inertia ratio.

    Takes ``optima`` as :func:`optimal_values_figure` (variables ``gamma``, ``zeta_a``, ``kind``).
    Tunings that are only one of many (stable at every V) or that lie on the edge of the search box
    are drawn hollow; the ratios where some tuning leaves no V unstable are shaded.

    Returns
    -------
    (Figure, array of 2 Axes)
    """
    fig, axes = figure(ncols=2, width=7.0, height=3.6)
    ratio = optima["ratio"].values
    shaded = False
    for ax in axes:
        _percent_axis(ax)
        shaded = _shade_stable_everywhere(ax, ratio, _stable_everywhere(optima))
    hollow = False
    for name in optima["objective"].values:
        sel = optima.sel(objective=name)
        style = dict(_OBJECTIVE_STYLE[str(name)])
        style.pop("label")
        solid = _solid(sel["kind"].values)
        hollow |= bool((~solid).any())
        for ax, var in ((axes[0], "gamma"), (axes[1], "zeta_a")):
            ax.plot(ratio[solid], sel[var].values[solid], ms=5, **style)
            ax.plot(ratio[~solid], sel[var].values[~solid], ls="", mfc="none", ms=5, color=style["color"],
                    marker=style["marker"])
    axes[0].set_ylabel(r"optimal $\gamma = \omega_a / \omega_1$")
    axes[1].set_ylabel(r"optimal $\zeta_a$")
    _log_y(axes[1])
    legend_below(fig, _objective_handles(optima, shaded, hollow), ncols=2)
    return fig, axes


def _vmax_norm(values: np.ndarray) -> mcolors.LogNorm:
    finite = values[np.isfinite(values) & (values > 0)]
    return mcolors.LogNorm(*((finite.min(), finite.max()) if finite.size else (1.0, 10.0)))


def trail_ratio_map_figure(optima: xr.Dataset, wheel_stable_trail: float):
    """Optimal v_max over (inertia ratio, trail e), the absorber retuned at every cell.

    Parameters
    ----------
    optima : xarray.Dataset
        Dims ``(e, ratio)``; variables ``value`` (optimal v_max) and ``kind``. Cells stable at every
        V are light blue and labelled "stable"; optima on the search-box edge are left white ("edge").
    wheel_stable_trail : float
        Trail above which the wheel alone is stable at every V (noted in the title).

    The cells are drawn on index axes labelled with the grid values, one cell per optimisation,
    coloured by :data:`VMAX_CMAP` on a log scale and labelled with their value.

    Returns
    -------
    (Figure, Axes)
    """
    fig, ax = figure(width=7.0, height=4.8)
    ratio, e = optima["ratio"].values, optima["e"].values
    value = optima["value"].values
    kind = optima["kind"].values
    everywhere = (kind == "stable_everywhere") | (value <= 0)
    edge = kind == "edge"
    shown = np.where(everywhere | edge, np.nan, value)
    norm = _vmax_norm(shown)
    cmap = mpl.colormaps[VMAX_CMAP]
    x, y = np.arange(ratio.size), np.arange(e.size)
    mesh = ax.pcolormesh(x, y, shown, shading="nearest", cmap=cmap, norm=norm)
    ax.pcolormesh(x, y, np.where(everywhere, 1.0, np.nan), shading="nearest",
                  cmap=mcolors.ListedColormap([COLORS["stable"]]), vmin=0, vmax=1)
    for (i, j), v in np.ndenumerate(value):
        if everywhere[i, j] or edge[i, j]:
            text, color = ("stable" if everywhere[i, j] else "edge"), "0.2"
        else:
            r, g, b, _ = cmap(norm(v))
            text, color = f"{v:.3g}", "white" if 0.299 * r + 0.587 * g + 0.114 * b < 0.5 else "black"
        ax.annotate(text, (j, i), ha="center", va="center", color=color)
    bar = fig.colorbar(mesh, ax=ax, label=r"optimal $v_{\max}$ (log scale)")
    log_ticks(bar.ax, "y")
    ax.set_xticks(x, [f"{100 * r:.3g}%" for r in ratio], rotation=45)
    ax.set_yticks(y, [f"{v:g}" for v in e])
    ax.set_xlabel(r"inertia ratio $I_a / I_z$")
    ax.set_ylabel("mechanical trail $e$")
    ax.set_title(f"wheel alone stable at every $V$ for $e > {wheel_stable_trail:.3f}$")
    ax.grid(False)
    handles = [Patch(color=COLORS["stable"], label=_STABLE_LABEL)]
    if edge.any():
        handles.append(Patch(facecolor="white", edgecolor="0.5", label="optimum on the search-box edge"))
    legend_below(fig, handles, ncols=2)
    return fig, ax


def retuning_figure(e: np.ndarray, fixed: np.ndarray, wheel_only: np.ndarray, retuned: xr.DataArray,
                    design_e: float, ratio: float):
    """v_max against the trail for a fixed tuning, a tuning redone at every trail, and no absorber.

    Parameters
    ----------
    e, fixed, wheel_only : ndarray, shape (N,)
        Trail values and v_max of the absorber tuned at ``design_e`` (kept fixed) and of the wheel alone.
    retuned : xarray.DataArray
        Optimal v_max over the dim ``e`` (retuned at each trail); zero where stable at every V,
        drawn as triangles on the lower edge.
    design_e, ratio : float
        The trail the fixed absorber was tuned at (grey vertical) and the inertia ratio I_a / I_z.

    Returns
    -------
    (Figure, Axes)
    """
    fig, ax = figure(width=7.0, height=4.4)
    ax.plot(e, wheel_only, color=COLORS["wheel_only"], ls="--", label="wheel alone")
    ax.plot(e, fixed, color=COLORS["numeric"], label=f"absorber tuned at $e = {design_e:g}$, kept")
    positive = retuned.values > 0
    ax.plot(retuned["e"].values[positive], retuned.values[positive], "o", color=COLORS["optimum"], ms=6,
            label="absorber retuned at each $e$")
    _log_y(ax)
    floor = 0.5 * min(np.nanmin(fixed[fixed > 0]), np.nanmin(retuned.values[positive], initial=np.inf))
    ax.set_ylim(bottom=floor)
    if (~positive).any():
        ax.plot(retuned["e"].values[~positive], np.full((~positive).sum(), floor), "v",
                color=COLORS["optimum"], ms=8, clip_on=False, label="retuned: stable at every $V$")
    ax.axvline(design_e, label="design trail", **REFERENCE_LINE)
    ax.set_xlabel("mechanical trail $e$")
    ax.set_ylabel(r"$v_{\max}$")
    ax.set_title(f"$I_a / I_z = {100 * ratio:g}\\%$")
    fig.legend(loc="outside lower center", ncols=2)
    return fig, ax


def critical_softening_figure(ratio: np.ndarray, k_nl: Mapping[str, np.ndarray],
                              reference: Mapping[str, tuple[Sequence[float], Sequence[float]]] | None = None,
                              relative: Mapping[str, np.ndarray] | None = None):
    """Critical cubic stiffness k_nl against the inertia ratio, one curve per criterion.

    Parameters
    ----------
    ratio : ndarray, shape (N,)
        Inertia ratios I_a / I_z.
    k_nl : mapping
        ``label -> k_nl`` of shape (N,), NaN where the criterion does not apply (no Hopf point).
    reference : mapping, optional
        ``label -> (ratios, k_nl values)`` points to mark with crosses (e.g. the paper's values at 5 %).
    relative : mapping, optional
        ``label -> k_nl / k_a`` of shape (N,), drawn in a second panel.

    Returns
    -------
    (Figure, array of 1 or 2 Axes)
        The legend, below the panels, names every curve and the crosses.
    """
    fig, axes = figure(ncols=2 if relative else 1, width=7.0, height=4.0, squeeze=False)
    axes = axes[0]
    styles: Sequence[dict] = (dict(color=COLORS["analytic"], marker="o"),
                              dict(color="#1565c0", marker="s"),
                              dict(color=COLORS["fold"], marker="^"),
                              dict(color=COLORS["numeric"], marker="D"))
    if len(k_nl) > len(styles):
        raise ValueError(f"k_nl: at most {len(styles)} criteria, got {len(k_nl)}")
    handles = []
    for (label, values), style in zip(k_nl.items(), styles):
        axes[0].plot(ratio, values, ms=5, **style)
        handles.append(Line2D([], [], ms=5, label=label, **style))
        if reference and label in reference:
            axes[0].plot(*reference[label], ls="", marker="x", ms=9, mew=1.6, color=style["color"])
        if relative and label in relative:
            axes[1].plot(ratio, relative[label], ms=5, **style)
    if reference:
        handles.append(Line2D([], [], ls="", marker="x", ms=9, mew=1.6, color="0.3",
                              label="the paper's values (curve's colour)"))
    for ax in axes:
        _percent_axis(ax)
        mark_level(ax, 0.0)
    axes[0].set_ylabel(r"critical $k_\mathrm{nl}$")
    if relative:
        axes[1].set_ylabel(r"critical $k_\mathrm{nl} / k_a$")
    legend_below(fig, handles, ncols=2)
    return fig, axes
