"""Figures of the simulation chapter: a quasiperiodic motion (Fig. 9) and attractor amplitudes over V.

Every figure is at most 7 in wide with at most two panels side by side (the book's style).

Plotting only: every function takes results (sweeps, arrays) produced by :mod:`shimmylib.analyses.simulate`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

from . import COLORS, figure, legend_below, mark_stable_unstable

if TYPE_CHECKING:
    from ...analyses.simulate import SweepRun

__all__ = ["KIND_STYLE", "beating_series", "section_portrait", "amplitude_sweeps"]

#: Marker and colour of each attractor kind in the sweep figure.
KIND_STYLE: dict[str, dict] = {
    "quasiperiodic": {"marker": "o", "color": COLORS["quasiperiodic"], "label": "quasiperiodic"},
    "periodic": {"marker": "s", "color": COLORS["numeric"], "label": "periodic"},
    "equilibrium": {"marker": "_", "color": "0.5", "label": "rest"},
    "chaotic": {"marker": "*", "color": COLORS["optimum"], "label": "chaotic"},
    "undecided": {"marker": "x", "color": "0.6", "label": "undecided"},
    "divergent": {"marker": "^", "color": "0.3", "label": "divergent"},
}


def beating_series(t: np.ndarray, psi: np.ndarray, envelope: tuple[np.ndarray, ...], zoom: tuple[float, float]):
    """Fig. 9a, legible: the yaw angle over several beats with its envelope, and a zoomed window.

    Parameters
    ----------
    t, psi : ndarray (m,)
        Times (s) and yaw angle (rad) of the plotted stretch.
    envelope : (t_max, psi_max, t_min, psi_min)
        The local maxima and minima of ``psi`` (as :func:`shimmylib.analyses.simulate.envelope` gives).
    zoom : (float, float)
        Time window (s) of the lower panel, marked in the upper one.

    Returns
    -------
    (fig, axes)
        (a) ``psi(t)`` in grey with the envelope (maxima and minima joined) in the quasiperiodic
        colour; (b) ``psi(t)`` over ``zoom``, where single shimmy oscillations are visible.
    """
    fig, axes = figure(1, 2, height=5.6)
    blue = COLORS["quasiperiodic"]
    t_max, y_max, t_min, y_min = envelope
    top, bottom = axes
    top.plot(t, psi, lw=0.4, color="0.7", label=r"$\psi(t)$")
    top.plot(t_max, y_max, color=blue, label="envelope (maxima, minima)")
    top.plot(t_min, y_min, color=blue)
    top.axvspan(*zoom, color=COLORS["paper"], alpha=0.25, lw=0, label="window of (b)")
    top.set(xlabel="t (s)", ylabel=r"$\psi$ (rad)", title="(a) several beats of the amplitude")
    legend_below(top, ncols=3)
    inside = (t >= zoom[0]) & (t <= zoom[1])
    bottom.plot(t[inside], psi[inside], color=COLORS["numeric"], lw=1.0)
    bottom.set(xlabel="t (s)", ylabel=r"$\psi$ (rad)", xlim=zoom, title="(b) zoom: single shimmy oscillations")
    return fig, axes


def section_portrait(x: np.ndarray, section: np.ndarray):
    """Fig. 9b-c: the trajectory in phase space and its Poincaré section psi = 0.

    Parameters
    ----------
    x : ndarray (5, m)
        States ``(psi, psi_dot, alpha, phi, phi_dot)`` of the plotted stretch.
    section : ndarray (5, k)
        Section points (psi = 0, psi increasing) over the same stretch or longer.

    Returns
    -------
    (fig, axes)
        (a) the trajectory in ``(psi, psi_dot, phi_dot)`` with the section points in red; (b) the
        section points in the ``(psi_dot, phi_dot)`` plane.
    """
    # the 3-D panel takes the wider slot: its box shrinks inside the axes to make room for its labels
    fig, axes = figure(2, 1, height=3.8, gridspec_kw={"width_ratios": (1.35, 1.0)})
    ax3 = fig.add_subplot(axes[0].get_subplotspec(), projection="3d")
    axes[0].remove()
    red = COLORS["ns"]
    ax3.plot(x[0], x[1], x[4], lw=0.3, color=COLORS["numeric"], alpha=0.4)
    ax3.scatter(section[0], section[1], section[4], s=4, color=red, depthshade=False)
    # labels clear of the tick labels (a negative pad puts them on the ticks)
    ax3.set_xlabel(r"$\psi$", labelpad=4)
    ax3.set_ylabel(r"$\dot\psi$", labelpad=4)
    ax3.set_zlabel(r"$\dot\varphi$", labelpad=2)
    ax3.set_box_aspect(None, zoom=0.9)  # room for the z label beside panel (b)
    ax3.tick_params(pad=0)
    ax3.locator_params(nbins=4)
    ax3.set_title("(a) phase space")
    axes[1].plot(section[1], section[4], ".", ms=3, color=red)
    axes[1].set(xlabel=r"$\dot\psi$ (rad/s)", ylabel=r"$\dot\varphi$ (rad/s)",
                title=r"(b) section $\psi = 0$, $\dot\psi > 0$")
    return fig, [ax3, axes[1]]


def amplitude_sweeps(sweeps: Mapping[float, Sequence[SweepRun]],
                     unstable: Sequence[tuple[float, float]],
                     cycles: Mapping[float, Any] | None = None, V_max: float | None = None,
                     cycle_label: str = "cycle branch"):
    """Largest ``|psi|`` on the attractors found by continuation by simulation, one panel per k_nl.

    Panels go two to a row (:func:`~shimmylib.compendium.plotting.figure`), sharing the amplitude axis;
    the legend sits below them, or in the free slot of the last row when the number of panels is odd.

    Parameters
    ----------
    sweeps : mapping k_nl -> sequence of SweepRun
        Results of :func:`shimmylib.analyses.simulate.velocity_sweep`, e.g. the upward and the
        downward sweep.
    unstable : sequence of (V_low, V_high)
        Linearly unstable intervals of the trivial equilibrium, shaded grey. Filled markers: the
        first sweep of each panel (upward), open markers: the second (downward).
    cycles : mapping k_nl -> cycle branch, optional
        Branches with arrays ``V``, ``amplitude`` and ``stable`` (a continuation branch of
        :mod:`shimmylib.analyses.limit_cycles`), drawn solid where the cycle is stable and dashed
        where it is not.
    V_max : float, optional
        Right end of the V axis.
    cycle_label : str
        Legend label of the cycle branches.

    Returns
    -------
    (fig, axes)
    """
    n = len(sweeps)
    slots = n + n % 2 if n > 1 else n  # an odd count leaves a slot: the legend takes it
    fig, axes = figure(slots, 1, height=3.0, sharey=True, squeeze=False)
    axes, spare = axes[0][:n], axes[0][n:]
    for ax, (k_nl, runs) in zip(axes, sweeps.items()):
        for j, (lo, hi) in enumerate(unstable):
            ax.axvspan(lo, hi, color="0.92", lw=0, label="$x = 0$ unstable" if j == 0 else None)
        for run, fill in zip(runs, ("full", "none")):
            for kind, style in KIND_STYLE.items():
                mask = run.of_kind(kind)
                if np.any(mask):
                    ax.plot(run.V[mask], run.amplitude[mask], ls="none", marker=style["marker"],
                            color=style["color"], mfc=style["color"] if fill == "full" else "none", ms=6,
                            label=style["label"])
            qp = np.where(run.of_kind("quasiperiodic"), run.amplitude, np.nan)
            ax.plot(run.V, qp, color=COLORS["quasiperiodic"], lw=1.0)
        branch = (cycles or {}).get(k_nl)
        if branch is not None and np.size(branch.V):
            mark_stable_unstable(ax, branch.V, branch.amplitude, branch.stable,
                                 color=COLORS["numeric"], lw=1.0, label=cycle_label)
        ax.set(title=f"$k_\\mathrm{{nl}} = {k_nl:g}$", xlabel="$V$")
        if V_max is not None:
            ax.set_xlim(0, V_max)
        ax.yaxis.set_tick_params(labelleft=True)
    for ax in axes[::2]:
        ax.set_ylabel(r"$\max|\psi|$ (rad)")
    entries = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    if len(spare):
        spare[0].set_axis_off()
        spare[0].legend(handles=list(entries.values()), loc="center", ncols=1)
    else:
        legend_below(fig, list(entries.values()), ncols=3)
    return fig, axes
