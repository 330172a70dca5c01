"""Chapter 8's figures: the string tyre's convergence, the models' unstable ranges, their cycle branches
and the marks on their LIM maps (the maps themselves: :func:`shimmylib.compendium.plotting.integrity.lim_maps`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np

from . import figure

if TYPE_CHECKING:
    from ...analyses.tyre_study import ConvergenceStudy, CycleStudy, TuningStudy

__all__ = ["convergence_figure", "ranges_figure", "branches_figure", "mark_lim_map"]


def convergence_figure(conv: Mapping[str, ConvergenceStudy], N: int):
    """Relative error of each exact Hopf speed against the cells ``N`` of the patch, per scheme
    (``upwind1`` dashed, ``upwind2`` solid), with the study's ``N`` marked."""
    fig, ax = figure(height=3.6)
    N_conv = conv["upwind2"].N
    for j, V in enumerate(conv["upwind2"].exact):
        for s, style in (("upwind1", "--"), ("upwind2", "-")):
            ax.loglog(N_conv, conv[s].error[:, j] / conv[s].exact[j], style, marker="o", ms=4,
                      color=f"C{j}", label=f"$V_H$ = {V:.3f}, {s}")
    ax.axvline(N, color="0.5", lw=0.8)
    ax.set_xlabel("cells $N$ along the patch")
    ax.set_ylabel("relative error of the Hopf speed")
    ax.legend(ncol=2, fontsize="small")
    return fig


def ranges_figure(own: Mapping[str, Sequence[tuple[float, float]]], tunes: Mapping[str, TuningStudy],
                  criteria: Mapping[str, str], V_range: tuple[float, float]):
    """Per model, three bars of unstable speeds (log axis over ``V_range``): without the absorber,
    with the paper's tuning and with the model's best tuning for its criterion."""
    fig, ax = figure(height=3.4)
    labels = []
    for row, (m, t) in enumerate(tunes.items()):
        sets = [("no absorber", own[m]), ("paper's tuning", t.ranges[0]), ("best " + criteria[m], t.ranges[1])]
        for k, (what, ranges) in enumerate(sets):
            y = len(sets) * row + k
            for lo, hi in ranges:
                if np.isfinite(lo):
                    ax.plot([lo, min(hi, V_range[1])], [y, y], lw=5, color=f"C{k}", solid_capstyle="butt")
            labels.append((y, f"{m}: {what}"))
    ax.set_xscale("log")
    ax.set_xlim(*V_range)
    ax.set_yticks([y for y, _ in labels], [s for _, s in labels])
    ax.invert_yaxis()
    ax.set_xlabel("towing speed $V$")
    return fig


def branches_figure(cycles: Mapping[str, CycleStudy], k_nl: Sequence[float],
                    titles: Mapping[str, str]):
    """Per model a panel of its cycle branches (max ``|psi|`` against ``V``), one colour per ``k_nl``:
    stable solid, unstable dotted, beyond the model's validity limit faint; the legend in the last slot."""
    fig, axes = figure(ncols=2, nrows=2, height=3.0)
    axes = axes.ravel()
    for ax, (m, c) in zip(axes, cycles.items()):
        for i, k in enumerate(k_nl):
            for h in np.unique(c.hopf_V[c.k_nl == k]):
                sel = (c.k_nl == k) & (c.hopf_V == h)
                V, A, s, ok = c.V[sel], c.amplitude[sel], c.stable[sel], c.valid[sel]
                for mask, ls, alpha in ((s & ok, "-", 1.0), (~s & ok, ":", 1.0), (~ok, "-", 0.3)):
                    ax.plot(V, np.where(mask, A, np.nan), ls, color=f"C{i}", lw=1.4, alpha=alpha)
        ax.set_title(titles[m], fontsize="medium")
        ax.set_xlabel("$V$")
        ax.set_ylabel(r"max $|\psi|$ (rad)")
    legend = axes[-1]
    for i, k in enumerate(k_nl):
        legend.plot([], [], color=f"C{i}", label=f"$k_\\mathrm{{nl}}$ = {k:g}")
    legend.plot([], [], "k-", label="stable cycle")
    legend.plot([], [], "k:", label="unstable cycle")
    legend.plot([], [], "k-", alpha=0.3, label="beyond friction limit")
    legend.legend(loc="center")
    legend.axis("off")
    return fig


def mark_lim_map(ax: plt.Axes, hopf: Sequence[float], k_box: float) -> None:
    """On a LIM map's axes: the Hopf speeds within its speed range (dashed) and, if finite, the
    softening ``k_box`` below which the static equilibria lie inside the box (dotted)."""
    lo, hi = ax.get_xlim()
    for v in hopf:
        if lo <= v <= hi:
            ax.axvline(v, color="0.6", ls="--", lw=1.2)
    if np.isfinite(k_box):
        ax.axhline(k_box, color="0.3", ls=":", lw=1.6)
