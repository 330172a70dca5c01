"""Figures of Section 4.3 (and Fig. 3c): limit-cycle branches, their special points and loci.

Plotting never computes: every function takes :class:`shimmylib.analyses.limit_cycles.CycleBranch` and
:class:`~shimmylib.analyses.limit_cycles.LocusCurve` objects (or plain arrays) that the analysis
produced.

Conventions, stated once and drawn into every legend: solid stable, dashed unstable; a thick line is
a continued branch, a thin line of the same colour the normal-form prediction; each cubic stiffness
``k_nl`` has its own colour (:func:`k_nl_colors`), the same in every figure of the chapter; green
marks folds of cycles (dots and loci), red Neimark-Sacker points, white diamonds Hopf points.
Special points the engine only detected (not located) are drawn open.
"""

from __future__ import annotations

from typing import Iterable, Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from ...engines.continuation import PointKind
from . import COLORS, figure, legend_below, stable_unstable_parts, styled

__all__ = ["k_nl_colors", "k_nl_label", "draw_branch", "draw_normal_form", "wheel_alone_figure",
           "hopf_neighbourhood_figure", "branches_3d", "branches_3d_interactive", "offline_html",
           "loci_plane", "unsafe_ranges_figure"]

#: ``kind -> (marker, face colour, legend label)`` of the special points on a branch.
_SPECIAL = {"LPC": ("o", COLORS["fold"], "fold of cycles (LPC)"),
            "NS": ("o", COLORS["ns"], "Neimark-Sacker (NS)"),
            "PD": ("s", "tab:orange", "period doubling (PD)"),
            "BP": ("X", "tab:purple", "branch point (BP)"),
            "Hopf": ("D", "white", "Hopf point")}

#: Branch colours in order of increasing k_nl; no green, red or magenta (those mean folds,
#: Neimark-Sacker points and normal forms); the linear absorber's place is black when it falls there.
_PALETTE = ("#5e3c99", "#1f78b4", "#17becf", "#8c8c8c", "#ff7f00", "black", "#8c510a", "#e6ab02")

#: The special points the three-dimensional views (Fig. 8a) draw.
_3D_KINDS = ("LPC", "NS")

_AMPLITUDE = r"max $|\psi|$ (rad)"
_LOCUS_LABEL = {"LPC": "fold-of-cycles locus", "NS": "Neimark-Sacker locus"}


def _locus_color(kind: PointKind) -> str:
    return COLORS["fold" if kind is PointKind.LPC else "ns"]


def k_nl_colors(k_nl: Iterable[float]) -> dict[float, str]:
    """One colour per cubic stiffness, by rank: pass every k_nl of the chapter once, use it everywhere.

    Raises
    ------
    ValueError
        If ``k_nl`` holds more distinct values than the palette has colours (8).
    """
    values = sorted(set(float(k) for k in k_nl))
    if len(values) > len(_PALETTE):
        raise ValueError(f"k_nl: at most {len(_PALETTE)} distinct values get their own colour, "
                         f"got {len(values)}")
    return dict(zip(values, _PALETTE))


def k_nl_label(k_nl: float) -> str:
    """Legend text of one cubic stiffness, e.g. ``$k_\\mathrm{nl} = -0.05926$``."""
    return rf"$k_\mathrm{{nl}} = {k_nl:g}$"


def _special_points(branches: Iterable, kinds: Sequence[str] | None = None):
    """``kind -> (V, k_nl, amplitude, located)`` arrays over all branches (kinds that occur only)."""
    found: dict[str, list] = {}
    for b in branches:
        for s in b.special_points:
            if kinds is None or s.kind in kinds:
                found.setdefault(str(s.kind), []).append((s.V, b.k_nl, s.amplitude, s.located))
    return {k: tuple(np.array(c) for c in zip(*rows)) for k, rows in found.items()}


def _inside(V, V_max: float | None) -> np.ndarray:
    """Mask of the velocities ``V`` up to ``V_max`` (all of them when None)."""
    return np.ones(np.shape(V), bool) if V_max is None else np.asarray(V) <= V_max


def draw_branch(ax, branch, color: str = COLORS["numeric"], lw: float = 2.2, special: bool = True,
                xlim: tuple[float, float] | None = None) -> None:
    """Amplitude against V of one branch (solid stable, dashed unstable) with its special points.

    ``xlim`` keeps only the special points inside it (markers are not clipped by the axes).
    """
    solid, dashed = stable_unstable_parts(branch.amplitude, branch.stable)
    ax.plot(branch.V, solid, color=color, lw=lw)
    ax.plot(branch.V, dashed, color=color, lw=lw, ls="--")
    if not special:
        return
    for s in branch.special_points:
        if xlim is not None and not xlim[0] <= s.V <= xlim[1]:
            continue
        marker, face, _ = _SPECIAL.get(str(s.kind), ("o", "0.5", str(s.kind)))
        ax.plot(s.V, s.amplitude, marker=marker, mfc=face if s.located else "white", mec="black", mew=0.8,
                ms=6 if s.kind != "Hopf" else 5, zorder=4, ls="")


def draw_normal_form(ax, V: np.ndarray, amplitude: np.ndarray, stable: bool,
                     color: str = COLORS["analytic"], lw: float = 1.0) -> None:
    """A normal-form amplitude curve: thin, solid if the predicted cycles are stable, else dashed."""
    ax.plot(V, amplitude, color=color, ls="-" if stable else "--", lw=lw)


def _style_handles(branches: Iterable, normal_form: bool, kinds: Sequence[str] | None = None,
                   windows: Sequence[tuple[float, float]] | None = None) -> list:
    """Legend proxies for what the branches show: line styles and the special points drawn.

    Only special points of ``kinds`` (every kind when None) with V inside one of the ``windows``
    (anywhere when None) get an entry: pass what the figure draws.
    """
    branches = list(branches)
    handles = [Line2D([], [], color="0.3", lw=2.2, label="stable cycles")]
    if any((~b.stable).any() for b in branches):
        handles.append(Line2D([], [], color="0.3", lw=2.2, ls="--", label="unstable cycles"))
    if normal_form:
        handles.append(Line2D([], [], color="0.3", lw=1.0, label="normal form (thin)"))
    located = []
    for kind, (V, _, _, loc) in _special_points(branches, kinds).items():
        inside = (np.ones(V.shape, bool) if windows is None
                  else np.any([(V >= lo) & (V <= hi) for lo, hi in windows], axis=0))
        if inside.any():
            marker, face, label = _SPECIAL.get(kind, ("o", "0.5", kind))
            handles.append(Line2D([], [], ls="", marker=marker, mfc=face, mec="black", ms=6, label=label))
            if kind != "Hopf":  # Hopf points are drawn open anyway
                located.append(bool(loc[inside].all()))
    if not all(located):
        handles.append(Line2D([], [], ls="", marker="o", mfc="white", mec="black", ms=6,
                              label="detected, not located"))
    return handles


def _set_amplitude_axes(ax, xlim=None, ylim=None, title: str | None = None) -> None:
    ax.set(xlabel="towing velocity $V$", ylabel=_AMPLITUDE, xlim=xlim, ylim=ylim)
    if title:
        ax.set_title(title)


def wheel_alone_figure(branch, normal_forms: Sequence[tuple[np.ndarray, np.ndarray, bool]],
                       zoom: tuple[tuple[float, float], tuple[float, float]], ylim: tuple[float, float]):
    """Fig. 3c: the wheel's one branch of cycles (black) and the normal forms (magenta).

    Parameters
    ----------
    branch : CycleBranch
        The branch joining the two Hopf points.
    normal_forms : sequence of (V, amplitude, stable)
        Normal-form curves, arrays of shape (N,), one per Hopf point; the first is also drawn in
        the zoom.
    zoom : ((V_lo, V_hi), (amp_lo, amp_hi))
        The window of panel (b), near the lower Hopf point.
    ylim : (float, float)
        Amplitude range of panel (a).

    Returns
    -------
    (Figure, array of 2 Axes)
    """
    fig, axes = figure(ncols=2, width=7.0, height=3.4)
    for ax, curves, xlim in ((axes[0], normal_forms, None), (axes[1], normal_forms[:1], zoom[0])):
        draw_branch(ax, branch, xlim=xlim)
        for V, amp, stable in curves:
            draw_normal_form(ax, V, amp, stable, lw=1.6)
    _set_amplitude_axes(axes[0], ylim=ylim, title="(a) whole branch")
    _set_amplitude_axes(axes[1], *zoom, title="(b) near the lower Hopf point")
    handles = [Line2D([], [], color=COLORS["numeric"], lw=2.2, label="continuation, stable cycles"),
               Line2D([], [], color=COLORS["analytic"], lw=1.6, label="normal form"),
               Line2D([], [], ls="", marker="D", mfc="white", mec="black", ms=5, label="Hopf point")]
    legend_below(fig, handles, ncols=3)
    return fig, axes


def hopf_neighbourhood_figure(branches: Mapping[float, object],
                              normal_forms: Sequence[Mapping[float, tuple[np.ndarray, np.ndarray, bool]]],
                              windows: Sequence[tuple[tuple[float, float], str]],
                              ylim: tuple[float, float], colors: Mapping[float, str]):
    """Fig. 7: the branches of several k_nl near the Hopf points, with their normal forms.

    Parameters
    ----------
    branches : mapping
        ``k_nl -> CycleBranch``, one colour each from ``colors``.
    normal_forms : sequence of mappings
        For each panel, ``k_nl -> (V, amplitude, stable)`` of the normal form at that panel's Hopf point.
    windows : sequence of ((V_lo, V_hi), title)
        One velocity window and title per panel (at most two panels).
    ylim : (float, float)
        The amplitude range of every panel.
    colors : mapping
        ``k_nl -> colour`` (:func:`k_nl_colors`).

    Returns
    -------
    (Figure, array of Axes)
    """
    if not 1 <= len(windows) <= 2 or len(normal_forms) != len(windows):
        raise ValueError(f"windows: one or two panels, each with its normal forms; got {len(windows)} "
                         f"windows and {len(normal_forms)} sets of normal forms")
    fig, axes = figure(ncols=len(windows), width=7.0, height=3.5, squeeze=False)
    axes = axes[0]
    for ax, (xlim, title), curves in zip(axes, windows, normal_forms):
        for k, b in branches.items():
            draw_branch(ax, b, color=colors[k], xlim=xlim)
            if k in curves:
                draw_normal_form(ax, *curves[k], color=colors[k])
        _set_amplitude_axes(ax, xlim, ylim, title)
    for ax in axes[1:]:
        ax.set_ylabel(None)
    handles = [Line2D([], [], color=colors[k], lw=2.2, label=k_nl_label(k)) for k in sorted(branches)]
    handles += _style_handles(branches.values(), normal_form=True, windows=[xlim for xlim, _ in windows])
    legend_below(fig, handles, ncols=3)
    return fig, axes


def branches_3d(branches: Sequence, loci: Sequence = (), colors: Mapping[float, str] | None = None,
                V_max: float | None = None, elev: float = 25, azim: float = -60):
    """Fig. 8a: branches in (V, k_nl, max ``|psi|``), with their folds and NS points and the loci.

    Parameters
    ----------
    branches : sequence of CycleBranch
        Drawn in ``colors[branch.k_nl]`` (black if ``colors`` is None).
    loci : sequence of LocusCurve
        Fold-of-cycles (green) and Neimark-Sacker (red) loci.
    V_max : float, optional
        Upper end of the velocity axis; parts of branches and loci beyond it are not drawn.

    Returns
    -------
    (Figure, Axes3D)
    """
    with styled():
        fig = plt.figure(figsize=(7.0, 5.6), constrained_layout=True)
        ax = fig.add_subplot(projection="3d")

    for b in branches:
        color = COLORS["numeric"] if colors is None else colors[b.k_nl]
        solid, dashed = stable_unstable_parts(np.where(_inside(b.V, V_max), b.amplitude, np.nan), b.stable)
        k = np.full(b.V.shape, b.k_nl)
        ax.plot(b.V, k, solid, color=color, lw=1.4)
        ax.plot(b.V, k, dashed, color=color, lw=1.4, ls="--")
    for kind, (V, k, amp, located) in _special_points(branches, _3D_KINDS).items():
        keep = _inside(V, V_max)
        faces = np.where(located, _SPECIAL[kind][1], "white")  # open where only detected
        ax.scatter(V[keep], k[keep], amp[keep], color=list(faces[keep]), edgecolors="black", linewidths=0.5,
                   s=22, depthshade=False)
    for c in loci:
        keep = _inside(c.V, V_max)
        ax.plot(c.V[keep], c.k_nl[keep], c.amplitude[keep], color=_locus_color(c.kind), lw=2.0)
    ax.set_xlabel("$V$", labelpad=6)
    ax.set_ylabel("$k_\\mathrm{nl}$", labelpad=10)
    ax.set_zlabel(_AMPLITUDE, labelpad=6)
    if V_max is not None:
        ax.set_xlim(0, V_max)
    ax.view_init(elev=elev, azim=azim)
    handles = []
    if colors is not None:
        handles += [Line2D([], [], color=colors[k], lw=2.0, label=k_nl_label(k))
                    for k in sorted({b.k_nl for b in branches})]
    handles += _style_handles(branches, normal_form=False, kinds=_3D_KINDS,
                              windows=None if V_max is None else [(-np.inf, V_max)])
    handles += [Line2D([], [], color=_locus_color(kind), lw=2.0, label=_LOCUS_LABEL[kind])
                for kind in sorted({c.kind for c in loci})]
    legend_below(fig, handles, ncols=3)
    return fig, ax


def branches_3d_interactive(branches: Sequence, loci: Sequence = (),
                            colors: Mapping[float, str] | None = None, V_max: float | None = None,
                            height: int = 620):
    """Fig. 8a as a plotly figure: rotate, zoom, hover for values, click a legend entry to hide it.

    Takes what :func:`branches_3d` takes and draws the same, with one legend entry per k_nl.
    Needs ``plotly``; turn it into self-contained HTML with :func:`offline_html`.

    Returns
    -------
    plotly.graph_objects.Figure
    """
    import plotly.graph_objects as go

    def nan_to_none(a):  # plotly breaks a line at None
        return [None if not np.isfinite(v) else float(v) for v in a]

    fig = go.Figure()
    hover = "V = %{x:.4f}<br>k<sub>nl</sub> = %{y:g}<br>max |ψ| = %{z:.4f} rad"
    shown: set[float] = set()
    for b in branches:
        color = COLORS["numeric"] if colors is None else colors[b.k_nl]
        name = f"k<sub>nl</sub> = {b.k_nl:g}"
        keep = _inside(b.V, V_max)
        for z, dash, state in zip(stable_unstable_parts(np.where(keep, b.amplitude, np.nan), b.stable), ("solid", "dash"),
                                  ("stable", "unstable")):
            if not np.isfinite(z).any():
                continue
            fig.add_trace(go.Scatter3d(
                x=b.V[keep], y=np.full(keep.sum(), b.k_nl), z=nan_to_none(z[keep]), mode="lines",
                line=dict(color=color, width=5, dash=dash), name=name, legendgroup=name,
                showlegend=b.k_nl not in shown, hovertemplate=hover + f"<extra>{state}</extra>"))
            shown.add(b.k_nl)
    for kind, (V, k, amp, located) in _special_points(branches, _3D_KINDS).items():
        keep = _inside(V, V_max)
        faces = np.where(located, _SPECIAL[kind][1], "white")  # open where only detected
        fig.add_trace(go.Scatter3d(
            x=V[keep], y=k[keep], z=amp[keep], mode="markers", name=_SPECIAL[kind][2],
            marker=dict(size=5, color=list(faces[keep]), line=dict(color="black", width=1)),
            hovertemplate=hover + f"<extra>{kind}</extra>"))
    for kind in sorted({c.kind for c in loci}):
        for i, c in enumerate(c for c in loci if c.kind == kind):
            keep = _inside(c.V, V_max)
            fig.add_trace(go.Scatter3d(
                x=c.V[keep], y=c.k_nl[keep], z=c.amplitude[keep], mode="lines", name=_LOCUS_LABEL[kind],
                legendgroup=kind, showlegend=i == 0, line=dict(color=_locus_color(kind), width=7),
                hovertemplate=hover + f"<extra>{kind} locus</extra>"))
    fig.update_layout(
        # no title (the caption says what is drawn): a title sat under the toolbar, above an empty band
        template="plotly_white", height=height, margin=dict(l=0, r=0, t=0, b=10),
        font=dict(size=14), legend=dict(itemsizing="constant", orientation="h", y=-0.02, yanchor="top"),
        scene=dict(xaxis_title="V", yaxis_title="k<sub>nl</sub>", zaxis_title="max |ψ| (rad)",
                   xaxis_range=None if V_max is None else [0, V_max],
                   camera=dict(eye=dict(x=1.3, y=-2.1, z=0.9))))
    return fig


def offline_html(fig) -> str:
    """Self-contained HTML of a plotly figure: plotly.js inline (about 5 MB), no network needed."""
    return fig.to_html(include_plotlyjs=True, full_html=False, default_width="100%",
                       config={"responsive": True, "displaylogo": False})


def loci_plane(loci: Sequence, hopf_V: Sequence[float] = (), branch_k_nl: Sequence[float] = (),
               colors: Mapping[float, str] | None = None, xlim: tuple[float, float] | None = None):
    """Fig. 8b: fold-of-cycles (green) and Neimark-Sacker (red) loci in the (V, k_nl) plane.

    ``hopf_V`` draws the (k_nl-independent) Hopf velocities as dotted verticals; ``branch_k_nl`` the
    k_nl of the one-parameter branches as thin horizontals in their ``colors``; the turning points of
    each locus in k_nl (``LocusCurve.turns``) are marked with black-edged dots.

    Returns
    -------
    (Figure, Axes)
    """
    fig, ax = figure(width=7.0, height=4.4)
    for V in hopf_V:
        ax.axvline(V, color="0.4", ls=":", lw=1.2)
    for k in branch_k_nl:
        ax.axhline(k, color="0.75" if colors is None else colors[k], lw=1.0, alpha=0.8)
    for c in loci:
        ax.plot(c.V, c.k_nl, color=_locus_color(c.kind), lw=2.0)
        for V, k in c.turns:
            ax.plot(V, k, "o", mfc=_locus_color(c.kind), mec="black", ms=6, zorder=4)
    ax.set(xlabel="towing velocity $V$", ylabel="$k_\\mathrm{nl}$", xlim=xlim)
    handles = [Line2D([], [], color=_locus_color(kind), lw=2.0, label=_LOCUS_LABEL[kind])
               for kind in sorted({c.kind for c in loci})]
    if any(c.turns for c in loci):
        handles.append(Line2D([], [], ls="", marker="o", mfc="0.6", mec="black", ms=6,
                              label="turning point in $k_\\mathrm{nl}$"))
    if len(hopf_V):
        handles.append(Line2D([], [], color="0.4", ls=":", lw=1.2, label="Hopf velocities"))
    if len(branch_k_nl):
        handles.append(Line2D([], [], color="0.6", lw=1.0, label="$k_\\mathrm{nl}$ of a branch (its colour)"))
    legend_below(fig, handles, ncols=3)
    return fig, ax


def unsafe_ranges_figure(k_nl: Sequence[float], ranges: Sequence[Sequence[tuple[float, float]]],
                         unstable: Sequence[tuple[float, float]], loci: Sequence = (),
                         xlim: tuple[float, float] | None = None):
    """Unsafe V ranges (stable equilibrium and stable cycle together) as horizontal bars per k_nl.

    ``ranges[i]`` are the unsafe intervals at ``k_nl[i]``; ``unstable`` the (k_nl-independent)
    unstable intervals of the equilibrium, shaded grey; ``loci`` (fold curves) are overlaid in green.

    Returns
    -------
    (Figure, Axes)
    """
    if len(k_nl) != len(ranges):
        raise ValueError(f"ranges: one list of intervals per k_nl ({len(k_nl)}), got {len(ranges)}")
    fig, ax = figure(width=7.0, height=4.4)
    for lo, hi in unstable:
        ax.axvspan(lo, hi, color="0.85", lw=0)
    dk = 0.35 * np.min(np.diff(np.sort(k_nl))) if len(k_nl) > 1 else 0.002
    for k, iv in zip(k_nl, ranges):
        for lo, hi in iv:
            ax.fill_between([lo, hi], k - dk, k + dk, color=COLORS["optimum"], alpha=0.85, lw=0)
    for c in loci:
        ax.plot(c.V, c.k_nl, color=COLORS["fold"], lw=1.4)
    ax.set(xlabel="towing velocity $V$", ylabel="$k_\\mathrm{nl}$", xlim=xlim)
    none = [k for k, iv in zip(k_nl, ranges) if not iv]
    left = ax.get_xlim()[0] + 0.015 * np.ptp(ax.get_xlim())
    ax.plot(np.full(len(none), left), none, ls="", marker="x", color="0.3", ms=6)
    handles = [Patch(color=COLORS["optimum"], alpha=0.85,
                     label="unsafe: stable cycle beside stable equilibrium"),
               Patch(color="0.85", label="equilibrium unstable")]
    if none:
        handles.append(Line2D([], [], ls="", marker="x", color="0.3", ms=6,
                              label="no unsafe range at this $k_\\mathrm{nl}$"))
    if len(loci):
        handles.append(Line2D([], [], color=COLORS["fold"], lw=1.4, label=_LOCUS_LABEL["LPC"]))
    legend_below(fig, handles, ncols=2)
    return fig, ax
