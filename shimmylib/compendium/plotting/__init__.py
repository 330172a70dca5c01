"""One figure style for every chapter, and small drawing helpers.

Plotting never computes: every function here takes arrays that the analysis modules produced.
Chapter-specific figures live in submodules of this package (``plotting.stability``, ...), all built
on :func:`figure` and the palette below.

Sizes, for the book's layout and for the browser check of the built pages:

* :data:`CONTENT_WIDTH_IN` (7 in) is the widest figure :func:`figure` draws: the book's content width.
  At most :data:`MAX_PANELS_PER_ROW` (2) panels sit side by side; more panels wrap onto more rows.
* :data:`SMALLEST_FONT_PT` (10 pt) is the smallest text the style draws (tick labels, legends,
  colour-bar labels); titles, axis labels and annotations are 11 pt. Never pass a smaller
  ``fontsize``. The displayed size of that text, in CSS pixels, is
  ``SMALLEST_FONT_PT / 72 * DPI * displayed_width_px / image_width_px``.
* :data:`DPI` (200) is both ``figure.dpi`` and ``savefig.dpi``: Jupyter's inline backend saves at
  ``figure.dpi`` (with ``bbox_inches="tight"``), so a 7 in figure is about 1400 px wide.
"""

from __future__ import annotations

import math
from contextlib import contextmanager
from typing import Iterator, Sequence

import matplotlib as mpl
import matplotlib.pyplot as plt
import matplotlib.ticker as mticker
import matplotlib.transforms as mtransforms
import numpy as np
from numpy.typing import ArrayLike

__all__ = ["STYLE", "COLORS", "CONTENT_WIDTH_IN", "MAX_PANELS_PER_ROW", "SMALLEST_FONT_PT", "DPI",
           "REFERENCE_LINE",
           "use_style", "styled", "figure", "mark_level", "mark_stable_unstable", "stable_unstable_parts", "log_ticks", "legend_below"]

#: Widest figure (inches): the book's content width. :func:`figure` never exceeds it.
CONTENT_WIDTH_IN = 7.0
#: Most panels side by side at :data:`CONTENT_WIDTH_IN`; more panels go onto more rows.
MAX_PANELS_PER_ROW = 2
#: Smallest font size (points) of any text the style draws: ticks, legends, colour bars.
SMALLEST_FONT_PT = 10.0
#: Resolution (dots per inch) of figures on screen and saved: figure.dpi = savefig.dpi.
DPI = 200
_BODY_FONT_PT = 11.0
_PANEL_HEIGHT_IN = 3.2  # height of one row of panels
_SINGLE_WIDTH_IN = 5.6  # a lone panel: narrower than the column, so it is not stretched flat
_BELOW_AXES_IN = 0.5  # room under an axes for its tick labels and axis label (inches)

#: The rcParams every chapter figure uses.
STYLE: dict = {
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
    "savefig.bbox": "tight",
    "figure.figsize": (_SINGLE_WIDTH_IN, _PANEL_HEIGHT_IN),
    "font.size": _BODY_FONT_PT,
    "axes.titlesize": _BODY_FONT_PT,
    "axes.labelsize": _BODY_FONT_PT,
    "figure.titlesize": _BODY_FONT_PT,
    "figure.labelsize": _BODY_FONT_PT,
    "xtick.labelsize": SMALLEST_FONT_PT,
    "ytick.labelsize": SMALLEST_FONT_PT,
    "legend.fontsize": SMALLEST_FONT_PT,
    "legend.title_fontsize": SMALLEST_FONT_PT,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "image.cmap": "viridis",
    "lines.linewidth": 1.6,
}

#: Semantic colours, shared by every chapter: one meaning per colour across the book.
COLORS = {
    "stable": "#d9e6f2",      # shaded stable region of stability charts (light blue)
    "unstable": "white",
    "boundary": "black",      # exact stability boundaries
    "analytic": "#c2185b",    # magenta: normal-form / closed-form results
    "numeric": "black",       # continuation / numerical results
    "wheel_only": "0.35",     # dashed reference: the wheel without absorber
    "fold": "#2e7d32",        # green: fold of cycles
    "ns": "#c62828",          # red: Neimark-Sacker
    "quasiperiodic": "#1565c0",
    "optimum": "#d32f2f",     # red: our optimum or tuning
    "paper": "#ff8f00",       # amber: values printed in the paper
}

#: A thin grey line marking a reference value (a level of the axis, not a result).
REFERENCE_LINE = {"color": "0.6", "lw": 0.8}


def use_style() -> None:
    """Apply :data:`STYLE` globally (notebooks call this once)."""
    mpl.rcParams.update(STYLE)


@contextmanager
def styled() -> Iterator[None]:
    """A context in which Matplotlib uses the book's :data:`STYLE` (restored on exit); interactive
    mode, which a backend resolved inside may turn on, is kept."""
    with mpl.rc_context(STYLE):
        yield
        interactive = mpl.is_interactive()  # a backend resolved inside (Jupyter's inline) turns it on
    mpl.interactive(interactive)  # rc_context would undo that: later figures would not be shown


def figure(ncols: int = 1, nrows: int = 1, width: float | None = None, height: float | None = None,
           **kwargs):
    """A styled ``(fig, axes)`` pair at most :data:`CONTENT_WIDTH_IN` wide.

    ``axes`` has the shape :func:`matplotlib.pyplot.subplots` gives for ``(nrows, ncols)`` (squeezed
    unless ``squeeze=False``), but a row of more than :data:`MAX_PANELS_PER_ROW` panels is wrapped
    onto several rows, in reading order, so that no panel is shrunk below legibility. ``width``
    (inches) is capped at the content width; ``height`` (inches) is that of one requested row and
    grows with the wrapping. Other keywords go to ``subplots``.
    """
    if int(ncols) != ncols or int(nrows) != nrows or ncols < 1 or nrows < 1:
        raise ValueError(f"ncols and nrows must be positive integers, got ncols={ncols!r}, nrows={nrows!r}")
    per_row = min(int(ncols), MAX_PANELS_PER_ROW)
    wraps = math.ceil(ncols / per_row)
    rows = int(nrows) * wraps
    w = min(width or (_SINGLE_WIDTH_IN if per_row == 1 else CONTENT_WIDTH_IN), CONTENT_WIDTH_IN)
    h = (height / nrows if height else _PANEL_HEIGHT_IN) * rows
    squeeze = kwargs.pop("squeeze", True)
    kwargs.setdefault("layout", "constrained")
    kwargs.pop("constrained_layout", None)
    with styled():
        fig, grid = plt.subplots(rows, per_row, figsize=(w, h), squeeze=False, **kwargs)
    axes = np.empty((int(nrows), int(ncols)), dtype=object)
    for r in range(int(nrows)):
        for c in range(int(ncols)):
            axes[r, c] = grid[r * wraps + c // per_row, c % per_row]
    used = {id(ax) for ax in axes.flat}
    for ax in grid.flat:
        if id(ax) not in used:
            ax.remove()
    if not squeeze:
        return fig, axes
    if axes.size == 1:
        return fig, axes[0, 0]
    return fig, (axes.ravel() if 1 in axes.shape else axes)


def mark_level(ax, y: float) -> None:
    """A :data:`REFERENCE_LINE` across ``ax`` at the height ``y`` (e.g. the wheel's trail on a chart over e)."""
    ax.axhline(y, **REFERENCE_LINE)


def stable_unstable_parts(y: ArrayLike, stable: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """``(stable part, unstable part)`` of ``y`` (shape (n,)), NaN elsewhere; each unstable run takes
    the stable points next to it, so the solid and dashed pieces of a branch join."""
    y, stable = np.asarray(y, dtype=float), np.asarray(stable, dtype=bool)
    solid, dashed = np.where(stable, y, np.nan), np.where(stable, np.nan, y)
    edge = np.flatnonzero(stable[1:] != stable[:-1])
    ends = np.where(stable[edge], edge, edge + 1)  # the stable point at each change
    dashed[ends] = y[ends]
    return solid, dashed


def mark_stable_unstable(ax, x, y, stable, **kwargs) -> None:
    """Draw a branch ``y(x)`` solid where ``stable`` and dashed where not (paper convention)."""
    solid, dashed = stable_unstable_parts(y, stable)
    ax.plot(x, solid, ls="-", **kwargs)
    ax.plot(x, dashed, ls="--", **{k: v for k, v in kwargs.items() if k != "label"})


def _subs_for(decades: float) -> Sequence[float]:
    """Mantissas of the labelled log ticks for an axis spanning ``decades``: 3 to about 10 labels."""
    if decades <= 0.6:
        return (1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0)
    if decades <= 1.5:
        return (1.0, 2.0, 3.0, 5.0)
    if decades <= 2.5:
        return (1.0, 2.0, 5.0)
    if decades <= 4.5:
        return (1.0, 3.0)
    return (1.0,)


class _LogTicks(mticker.LogLocator):
    """Major log ticks whose mantissas follow the visible span, so an axis always has several labels."""

    def tick_values(self, vmin, vmax):
        if vmin > 0 and vmax > 0 and np.isfinite(vmin) and np.isfinite(vmax):
            self.set_params(subs=_subs_for(abs(math.log10(vmax / vmin))))
        return super().tick_values(vmin, vmax)


def _plain(value: float, _pos=None) -> str:
    """A log tick as a plain number (0.05, 20) between 1e-3 and 1e5, else as a power of ten."""
    if value <= 0:
        return ""
    if 1e-3 <= value < 1e5:
        return f"{value:g}"
    exponent = math.floor(math.log10(value) + 1e-9)
    mantissa = value / 10.0 ** exponent
    head = "" if abs(mantissa - 1.0) < 1e-6 else rf"{mantissa:g}\times"
    return rf"${head}10^{{{exponent}}}$"


def _percent(value: float, _pos=None) -> str:
    """A log tick of a ratio as a percentage (0.05 -> 5%)."""
    return f"{100 * value:g}%" if value > 0 else ""


def log_ticks(ax, which: str = "both", percent: bool = False) -> None:
    """Label a logarithmic axis of ``ax`` with several plain-number ticks (``which``: "x", "y", "both").

    The labelled mantissas adapt to the visible span (1, 1.5, 2, ... within half a decade; 1, 2, 3, 5
    within 1.5; 1, 2, 5 within 2.5; 1, 3 within 4.5; powers of ten beyond), so a short log axis never
    carries a single label. ``percent`` labels a ratio as a percentage (0.05 as 5%). Unlabelled minor
    ticks mark the other mantissas. Call it after setting the axis to log scale; ``ax`` may also be
    the axes of a colour bar.
    """
    if which not in ("x", "y", "both"):
        raise ValueError(f"which must be 'x', 'y' or 'both', got {which!r}")
    axes = {"x": [ax.xaxis], "y": [ax.yaxis], "both": [ax.xaxis, ax.yaxis]}[which]
    for axis in axes:
        if axis.get_scale() != "log":
            continue
        axis.set_major_locator(_LogTicks(subs=(1.0,), numticks=12))
        axis.set_major_formatter(mticker.FuncFormatter(_percent if percent else _plain))
        axis.set_minor_locator(mticker.LogLocator(subs="auto", numticks=12))
        axis.set_minor_formatter(mticker.NullFormatter())


def legend_below(target, handles=None, ncols: int | None = None, **kwargs):
    """A legend under the axes (or under the whole figure), where it cannot cover a curve.

    ``target`` is an Axes or a Figure (a figure legend collects the first axes' entries unless
    ``handles`` are given). ``ncols`` defaults to as many columns as fit about three entries per
    row. Returns the legend.
    """
    if handles is None:
        source = target.axes[0] if isinstance(target, mpl.figure.Figure) else target
        handles, _ = source.get_legend_handles_labels()
    ncols = ncols or min(len(handles), 3) or 1
    if isinstance(target, mpl.figure.Figure):
        return target.legend(handles=handles, loc="outside lower center", ncols=ncols, **kwargs)
    # anchored a fixed distance below the axes, clear of the tick labels and the axis label
    below = target.transAxes + mtransforms.ScaledTranslation(0.0, -_BELOW_AXES_IN, target.figure.dpi_scale_trans)
    return target.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, 0.0), bbox_transform=below,
                         ncols=ncols, **kwargs)
