"""Figures of the Hopf chapter: Lyapunov coefficient along the boundary, criticality charts, rho(k_nl)."""

from __future__ import annotations

import math

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from . import COLORS, legend_below, log_ticks

__all__ = ["rho_along_boundary", "criticality_chart", "rho_versus_k_nl", "zoom_on_zeros"]

_SYMBOLS = {"e": r"mechanical trail $e$", "V": r"towing velocity $V$"}


def rho_along_boundary(ax, boundary, labels: tuple[str, ...] = (), colors: tuple[str, ...] = (),
                       ls: str = "-") -> None:
    """Plot ``rho`` of each column of a :class:`~shimmylib.analyses.hopf.HopfBoundary` against its parameter.

    The vertical axis is symmetric-logarithmic, linear below a power of ten just under the smallest
    ``|rho|`` (so the labels ``0`` and ``-10^k`` are a decade apart and small values near a sign
    change stay visible); the line ``rho = 0`` separates supercritical (below) from subcritical
    (above). Call it again with another boundary and ``ls`` to overlay a variant; the caller draws
    the legend (e.g. :func:`~shimmylib.compendium.plotting.legend_below`).
    """
    for k in range(boundary.rho.shape[1]):
        kw = {"label": labels[k] if k < len(labels) else None, "ls": ls}
        if k < len(colors):
            kw["color"] = colors[k]
        ax.plot(boundary.values, boundary.rho[:, k], **kw)
    finite = np.abs(boundary.rho[np.isfinite(boundary.rho)])
    smallest = max(float(np.min(finite[finite > 0])), 1e-12) if np.any(finite > 0) else 1e-6
    ax.set_yscale("symlog", linthresh=10.0 ** math.floor(math.log10(smallest)), linscale=0.6)
    ax.axhline(0.0, color=COLORS["boundary"], lw=0.8)
    ax.set_xlabel(_SYMBOLS.get(boundary.name, boundary.name))
    ax.set_ylabel(r"$\rho$")


def criticality_chart(ax, boundary, bautin=(), color: str | None = None, legend: bool = True) -> list:
    """The Hopf boundary in the (V, parameter) plane: solid where supercritical, dashed where subcritical.

    Draws each curve of :meth:`~shimmylib.analyses.hopf.HopfBoundary.curves`, split where the sign of l1
    changes; Bautin points (``l1 = 0``) are marked with diamonds. V is on a logarithmic axis. The
    legend (line styles, Bautin points) goes under the axes unless ``legend`` is false; its handles
    are returned, for a legend shared by several panels.
    """
    color = color or COLORS["boundary"]
    for path in boundary.curves():
        V = boundary.V[path[:, 0], path[:, 1]]
        y = boundary.values[path[:, 0]]
        sub = boundary.l1[path[:, 0], path[:, 1]] > 0
        for flag, style in ((False, "-"), (True, "--")):
            keep = (sub == flag) | np.r_[False, sub[:-1] == flag]  # extend runs by one point to join them
            ax.plot(np.where(keep, V, np.nan), y, ls=style, color=color)
    if len(bautin):
        ax.plot([b.V for b in bautin], [b.value for b in bautin], "D", color=COLORS["analytic"], ms=6, zorder=3)
    ax.set_xscale("log")
    log_ticks(ax, "x")
    ax.set_xlabel(_SYMBOLS["V"])
    ax.set_ylabel(_SYMBOLS.get(boundary.name, boundary.name))
    handles = [Line2D([], [], color=color, ls="-", label="supercritical Hopf"),
               Line2D([], [], color=color, ls="--", label="subcritical Hopf")]
    if len(bautin):
        handles.append(Line2D([], [], color=COLORS["analytic"], marker="D", ls="", label="Bautin point"))
    if legend:
        legend_below(ax, handles)
    return handles


def rho_versus_k_nl(ax, k_nl_range, critical, labels, paper=None, legend: bool = True) -> list:
    """``rho = rho_0 + k_nl slope`` for each Hopf point (ours solid), the paper's lines dashed.

    ``k_nl_range`` is the ``(lowest, highest)`` k_nl drawn; ``critical`` holds one
    :class:`~shimmylib.analyses.hopf.CriticalStiffness` per line, ``labels`` their names, and ``paper``
    an optional pair ``(rho_0, slope)`` of sequences in the same order (the paper's Eqs. 13-14).
    The zero of each line (the criticality change) is marked: a filled dot for ours, an open one for
    the paper's. The legend goes under the axes unless ``legend`` is false; its handles are returned.
    """
    k_nl = np.asarray(k_nl_range, dtype=float)  # the lines are straight: their two ends draw them
    handles = []
    for i, (c, lab) in enumerate(zip(critical, labels)):
        (line,) = ax.plot(k_nl, c.rho_0 + k_nl * c.slope)
        ax.plot(c.k_nl, 0.0, "o", color=line.get_color(), ms=6, zorder=4)
        if paper is not None:
            rho_0, slope = paper[0][i], paper[1][i]
            ax.plot(k_nl, rho_0 + k_nl * slope, ls="--", color=line.get_color(), lw=1.0)
            ax.plot(-rho_0 / slope, 0.0, "o", color=line.get_color(), mfc="white", ms=8, zorder=3)
        handles.append(Line2D([], [], color=line.get_color(), label=lab))
    ax.axhline(0.0, color=COLORS["boundary"], lw=0.8)
    ax.set_xlabel(r"cubic absorber stiffness $k_\mathrm{nl}$")
    ax.set_ylabel(r"$\rho$")
    ax.xaxis.set_major_locator(MaxNLocator(nbins=4))
    handles.append(Line2D([], [], color="0.3", marker="o", ms=6, label=r"ours; $\bullet$ where $\rho = 0$"))
    if paper is not None:
        handles.append(Line2D([], [], color="0.3", ls="--", lw=1.0, marker="o", mfc="white", ms=8,
                              label=r"paper, Eqs. (13)-(14); $\circ$ where $\rho = 0$"))
    if legend:
        legend_below(ax, handles, ncols=2)
    return handles


def zoom_on_zeros(ax, zeros, half_height: float = 4e-4, pad: float = 0.15) -> None:
    """Limit ``ax`` to the k_nl around ``zeros`` (where lines of rho cross zero), ``pad`` of their spread
    on each side, and rho to ``+-half_height``, labelled in units of 1e4 rho."""
    zeros = np.asarray(zeros, dtype=float)
    lo, hi = float(zeros.min()), float(zeros.max())
    margin = pad * (hi - lo)
    exponent = -math.floor(math.log10(half_height))
    ax.set(xlim=(lo - margin, hi + margin), ylim=(-half_height, half_height),
           ylabel=rf"$10^{{{exponent}}}\,\rho$")
    ax.yaxis.set_major_formatter(lambda value, _: f"{value * 10.0 ** exponent:g}")
