"""Figures of the dynamical-integrity chapter (Fig. 10): LIM maps, estimator diagnostics and the other
attractor found at large softening.

Plotting only: every function takes results (LIM grids, arrays) produced by
:mod:`shimmylib.analyses.integrity` and :mod:`shimmylib.analyses.simulate`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping, Sequence

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch, Rectangle
from matplotlib.ticker import MaxNLocator

from . import COLORS, figure, legend_below

if TYPE_CHECKING:
    from ...analyses.integrity import LIMGrid

__all__ = ["lim_maps", "estimate_history", "lim_against_static_equilibria", "attractor_time_series",
           "attractor_portrait"]

#: Grey hatching of the cells where the straight run is linearly unstable (no LIM).
_UNSTABLE = dict(facecolor="0.85", edgecolor="0.45", hatch="///", lw=0.0)


def _edges(centres: np.ndarray) -> np.ndarray:
    """Cell edges of a uniform grid of ``centres`` (one more entry)."""
    step = np.ptp(centres) / max(len(centres) - 1, 1) if len(centres) > 1 else 1.0
    return np.concatenate([centres - step / 2, [centres[-1] + step / 2]])


def lim_maps(panels: Sequence[LIMGrid], hopf: Sequence[float] = (),
             folds: Sequence[tuple[np.ndarray, np.ndarray]] = (), titles: Sequence[str] = (),
             vmax: float | None = None):
    """Fig. 10: one LIM map over (V, k_nl) per panel (at most two), with the Hopf velocities and folds.

    Parameters
    ----------
    panels : sequence of LIMGrid
        Outputs of :func:`shimmylib.analyses.integrity.lim_grid`, each restricted to one velocity range
        (:meth:`~shimmylib.analyses.integrity.LIMGrid.columns`). Cells where ``stable`` is False are
        hatched grey.
    hopf : sequence of float
        Velocities of the Hopf points (ends of the unstable intervals); drawn where in range.
    folds : sequence of (V, k_nl) arrays
        Fold-of-cycles curves to overlay, if available.
    titles : sequence of str
        Panel titles.
    vmax : float, optional
        Top of the colour scale (same unit as ``radius``), so that several figures share one scale;
        None: the largest LIM of the panels.
    """
    if vmax is not None and not vmax > 0:
        raise ValueError(f"vmax must be positive (the colour scale starts at 0), got {vmax!r}")
    fig, axes = figure(len(panels), 1, height=3.6)
    axes = np.atleast_1d(axes)
    if vmax is None:
        vmax = max(float(np.nanmax(g.radius)) for g in panels)
    any_unstable = False
    for k, (ax, g) in enumerate(zip(axes, panels)):
        V_edges, k_edges = _edges(np.asarray(g.V)), _edges(np.asarray(g.k_nl))
        mesh = ax.pcolormesh(V_edges, k_edges, g.radius, vmin=0, vmax=vmax, cmap="magma")
        for i, j in zip(*np.nonzero(~np.asarray(g.stable, bool))):
            ax.add_patch(Rectangle((V_edges[j], k_edges[i]), V_edges[j + 1] - V_edges[j],
                                   k_edges[i + 1] - k_edges[i], **_UNSTABLE))
            any_unstable = True
        for V in hopf:
            if V_edges[0] <= V <= V_edges[-1]:
                ax.axvline(V, color="0.6", ls="--", lw=1.2)  # visible on dark and light cells
        for V_f, k_f in folds:
            ax.plot(V_f, k_f, color=COLORS["fold"], lw=1.6)
        ax.set_xlim(V_edges[0], V_edges[-1])
        ax.set_ylim(k_edges[0], k_edges[-1])
        ax.xaxis.set_major_locator(MaxNLocator(4))
        ax.set_xlabel("towing velocity $V$")
        ax.set_ylabel("cubic stiffness $k_\\mathrm{nl}$" if k == 0 else "")
        ax.grid(False)
        if k < len(titles):
            ax.set_title(titles[k])
    handles = [Line2D([], [], color="0.6", ls="--", lw=1.2, label="Hopf velocity")]
    if folds:
        handles.append(Line2D([], [], color=COLORS["fold"], lw=1.6, label="fold of cycles"))
    if any_unstable:
        handles.append(Patch(label="linearly unstable", **_UNSTABLE))
    fig.colorbar(mesh, ax=axes, label="LIM (weighted norm)")
    legend_below(fig, handles=handles)
    return fig


def estimate_history(runs: Mapping[str, np.ndarray], xlabel: str = "runs"):
    """Estimate against the number of runs (DynIn) or directions (RayBisection), one line per label."""
    fig, ax = figure(1, 1)
    for label, history in runs.items():
        ax.plot(np.arange(1, len(history) + 1), history, label=label)
    ax.set_xscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("LIM estimate")
    ax.legend()
    return fig


def lim_against_static_equilibria(k_nl: np.ndarray, lim: Mapping[str, np.ndarray],
                                  d_static: np.ndarray):
    """LIM against k_nl (one line per velocity) with the distance of the non-trivial equilibria."""
    fig, ax = figure(1, 1)
    for label, values in lim.items():
        ax.plot(k_nl, values, marker="o", ms=3, label=label)
    ax.plot(k_nl, d_static, color=COLORS["analytic"], ls="--", label="static equilibria $d = \\pm\\sqrt{-k_a/k_\\mathrm{nl}}$")
    ax.xaxis.set_major_locator(MaxNLocator(5))
    ax.set_xlabel("cubic stiffness $k_\\mathrm{nl}$")
    ax.set_ylabel("weighted distance")
    legend_below(ax, ncols=2)
    return fig


def attractor_time_series(t: np.ndarray, distance: np.ndarray, psi: np.ndarray, lim: float,
                          t_zoom: float = 20.0):
    """A run that stays away from the equilibrium: its weighted distance, and the steer angle at the end.

    Parameters
    ----------
    t : array (m,)
        Sample times (s), equally spaced.
    distance : array (m,)
        Weighted distance from the straight run at ``t``.
    psi : array (m,)
        Steer angle (rad) at ``t``.
    lim : float
        The LIM estimate at these parameters (drawn as a horizontal line).
    t_zoom : float
        Length (s) of the last stretch of the run shown in the lower panel.
    """
    fig, (top, bottom) = figure(1, 2, width=7.0, height=5.4)
    blocks = max(len(t) // 400, 1)  # the oscillation is far too fast to draw: its envelope over blocks
    m = (len(t) // blocks) * blocks
    t_b, d_b = t[:m].reshape(-1, blocks), distance[:m].reshape(-1, blocks)
    top.fill_between(t_b.mean(axis=1), d_b.min(axis=1), d_b.max(axis=1), color="0.6", lw=0,
                     label="range of $d$ over each stretch")
    top.axhline(lim, color=COLORS["optimum"], ls="--", label="LIM estimate")
    top.set_xlabel("time $t$ (s)")
    top.set_ylabel("weighted distance $d$")
    top.set_ylim(0, None)
    top.legend(loc="center right")
    late = t >= t[-1] - t_zoom
    bottom.plot(t[late], psi[late], color=COLORS["quasiperiodic"])
    bottom.set_xlabel("time $t$ (s)")
    bottom.set_ylabel("steer angle $\\psi$ (rad)")
    return fig


def attractor_portrait(x: np.ndarray, section: np.ndarray):
    """Phase portrait ``(psi, psi_dot)`` of a stretch of an orbit and its Poincare section.

    Parameters
    ----------
    x : array (5, m)
        States along the stretch (rows ``psi, psi_dot, alpha', phi, phi_dot``).
    section : array (5, k)
        States at the crossings of ``psi = 0`` with ``psi_dot > 0``; drawn in the ``(phi, phi_dot)``
        plane of the absorber.
    """
    fig, (left, right) = figure(2, 1)
    left.plot(x[0], x[1], color=COLORS["quasiperiodic"], lw=0.6)
    left.set_xlabel("$\\psi$ (rad)")
    left.set_ylabel("$\\dot\\psi$ (rad/s)")
    left.set_title("phase portrait")
    right.plot(section[3], section[4], "o", ms=3, color=COLORS["numeric"])
    for set_limits, values in ((right.set_xlim, section[3]), (right.set_ylim, section[4])):
        # a periodic orbit leaves one point: show a window around it instead of zooming into solver noise
        centre, half = 0.5 * (values.max() + values.min()), max(0.6 * np.ptp(values), 0.05)
        set_limits(centre - half, centre + half)
    right.ticklabel_format(useOffset=False)
    right.set_xlabel("$\\varphi$ (rad)")
    right.set_ylabel("$\\dot\\varphi$ (rad/s)")
    right.set_title("section $\\psi = 0$, $\\dot\\psi > 0$")
    for ax in (left, right):
        ax.xaxis.set_major_locator(MaxNLocator(4))
    return fig
