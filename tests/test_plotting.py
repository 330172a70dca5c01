"""The shared figure style: sizes for the book's column, panel wrapping, log ticks, exact boundary curves."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from made_results import cycle_rows, one_series, sweep_run  # noqa: E402

from shimmylib.compendium import plotting  # noqa: E402
from shimmylib.compendium.plotting.stability import boundary_segments  # noqa: E402


@pytest.fixture(autouse=True)
def _close():
    yield
    plt.close("all")


def test_smallest_font_is_what_the_style_draws():
    sizes = [plotting.STYLE[k] for k in ("font.size", "xtick.labelsize", "ytick.labelsize", "legend.fontsize",
                                         "legend.title_fontsize", "axes.labelsize", "axes.titlesize")]
    assert min(sizes) == plotting.SMALLEST_FONT_PT >= 10
    assert plotting.STYLE["figure.dpi"] == plotting.STYLE["savefig.dpi"] == plotting.DPI >= 150


@pytest.mark.parametrize("ncols, nrows, rows", [(1, 1, 1), (2, 1, 1), (3, 1, 2), (5, 1, 3), (3, 2, 4)])
def test_figure_never_exceeds_the_column_and_wraps_panels(ncols, nrows, rows):
    fig, axes = plotting.figure(ncols, nrows, width=13.0, squeeze=False)
    assert fig.get_size_inches()[0] <= plotting.CONTENT_WIDTH_IN
    assert axes.shape == (nrows, ncols)  # the shape callers index, whatever the layout
    assert len(fig.axes) == nrows * ncols  # spare slots of the wrapped grid are removed
    tops = {round(ax.get_position().y1, 6) for ax in fig.axes}
    lefts = {round(ax.get_position().x0, 6) for ax in fig.axes}
    assert len(tops) == rows and len(lefts) <= plotting.MAX_PANELS_PER_ROW


def test_figure_squeezes_like_subplots():
    assert isinstance(plotting.figure()[1], matplotlib.axes.Axes)
    assert plotting.figure(2)[1].shape == (2,)
    assert plotting.figure(3)[1].shape == (3,)
    assert plotting.figure(2, 2)[1].shape == (2, 2)
    with pytest.raises(ValueError, match="ncols"):
        plotting.figure(0)


@pytest.mark.parametrize("lo, hi", [(0.3, 0.7), (0.05, 200.0), (0.01, 1000.0), (2e-3, 5e-2)])
def test_log_ticks_label_several_ticks(lo, hi):
    fig, ax = plotting.figure()
    ax.plot([lo, hi], [lo, hi])
    ax.set(xscale="log", xlim=(lo, hi))
    plotting.log_ticks(ax, "x")
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.get_xticklabels() if t.get_text() and lo <= t.get_position()[0] <= hi]
    assert 3 <= len(labels) <= 10, labels


def test_legend_below_sits_under_the_axes():
    fig, ax = plotting.figure()
    ax.plot([0, 1], [0, 1], label="a")
    legend = plotting.legend_below(ax)
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    assert legend.get_window_extent(renderer).y1 < ax.get_window_extent(renderer).y0


def test_boundary_segments_close_an_ellipse_through_its_exact_roots():
    # an ellipse (log V - 1)^2 / 0.25 + y^2 = 1: two roots per row for |y| < 1, none outside
    y = np.linspace(-1.2, 1.2, 241)
    half = 0.5 * np.sqrt(np.clip(1 - y**2, 0, None))
    roots = np.where(np.abs(y)[:, None] < 1, np.exp(1 + np.array([-1, 1]) * half[:, None]), np.nan)
    segs = boundary_segments(y, roots)
    ends = segs.reshape(-1, 2)
    on = (np.log(ends[:, 0]) - 1) ** 2 / 0.25 + ends[:, 1] ** 2
    assert np.allclose(on, 1, atol=1e-12)  # every vertex is an exact root
    caps = segs[segs[:, 0, 1] == segs[:, 1, 1]]  # horizontal segments: the two fold caps
    assert len(caps) == 2 and np.all(np.abs(caps[:, 0, 1]) > 1 - 0.0101)  # within a row of the tip
    # closed: every vertex is shared by exactly two segments
    _, counts = np.unique(np.round(ends, 12), axis=0, return_counts=True)
    assert np.all(counts == 2)


def test_boundary_segments_reject_mismatched_rows():
    with pytest.raises(ValueError, match="one row per value"):
        boundary_segments(np.arange(3.0), np.ones((2, 2)))


def test_stable_and_unstable_pieces_share_their_junction_points():
    fig, ax = plt.subplots()
    x = np.arange(6.0)
    plotting.mark_stable_unstable(ax, x, x**2, [True, True, False, False, True, True])
    solid, dashed = ax.lines
    solid_pts = set(np.flatnonzero(np.isfinite(solid.get_ydata())))
    dashed_pts = set(np.flatnonzero(np.isfinite(dashed.get_ydata())))
    assert solid.get_linestyle() == "-" and dashed.get_linestyle() == "--"
    assert solid_pts & dashed_pts == {1, 4}  # the dashed run takes the stable point on each side
    assert solid_pts | dashed_pts == set(range(6))


def _branch(points):
    """A synthetic cycle branch over 1 <= V <= 10 with special points ``(kind, V, located)``."""
    from shimmylib.analyses.limit_cycles import CycleBranch, CyclePoint
    from shimmylib.engines.continuation import CycleRecord, PointKind, StopReason

    V = np.linspace(1.0, 10.0, 10)
    cycle = CycleRecord(np.ones(3), 0.1, 1.0, 0.1, False, 0.1)
    special = [CyclePoint(PointKind(kind), v, cycle, int(v) - 1, located) for kind, v, located in points]
    return CycleBranch(V=V, period=np.ones(10), amplitude=0.1 * np.ones(10), stable=V < 5,
                       multipliers=np.ones((10, 3)), special_points=special, status=StopReason.REACHED_EQUILIBRIUM,
                       reason="", k_nl=0.0, states=np.zeros((10, 1)), meshes=np.zeros((10, 2)))


def _labels(fig):
    return [t.get_text() for legend in fig.legends for t in legend.get_texts()]


def test_branch_legends_name_only_the_special_points_drawn():
    from shimmylib.compendium.plotting import continuation as plot

    b = _branch([("Hopf", 1.0, True), ("LPC", 2.0, True), ("NS", 8.0, False), ("Hopf", 10.0, True)])
    names = {kind: label for kind, (_, _, label) in plot._SPECIAL.items()}
    # Fig. 7: a window holding the Hopf point and the fold only
    fig, _ = plot.hopf_neighbourhood_figure({0.0: b}, [{}], [((0.5, 3.0), "(a)")], (0.0, 0.2), {0.0: "black"})
    labels = _labels(fig)
    assert names["Hopf"] in labels and names["LPC"] in labels
    assert names["NS"] not in labels and "detected, not located" not in labels
    # Fig. 8a draws folds and NS points, never Hopf points; the NS point, only detected, is open
    fig, ax = plot.branches_3d([b], colors={0.0: "black"})
    labels = _labels(fig)
    assert names["LPC"] in labels and names["NS"] in labels and "detected, not located" in labels
    assert names["Hopf"] not in labels
    faces = [tuple(c.get_facecolor()[0]) for c in ax.collections]
    assert matplotlib.colors.to_rgba("white") in faces
    # cut off before the NS point: neither it nor the open marker is named
    fig, _ = plot.branches_3d([b], colors={0.0: "black"}, V_max=5.0)
    labels = _labels(fig)
    assert names["NS"] not in labels and "detected, not located" not in labels


def test_log_ticks_label_ratios_as_percentages():
    fig, ax = plotting.figure()
    ax.plot([0.01, 0.2], [1, 2])
    ax.set(xscale="log", xlim=(0.01, 0.2))
    plotting.log_ticks(ax, "x", percent=True)
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.get_xticklabels() if t.get_text()]
    assert "1%" in labels and "10%" in labels and all(text.endswith("%") for text in labels)


def test_lim_maps_share_a_given_colour_scale_and_refuse_a_bad_one():
    from shimmylib.compendium.plotting import integrity as plot

    panel = one_series(np.linspace(-0.1, 0.0, 2), [[0.1, 0.2, 0.3], [0.2, 0.4, 0.5]], V=np.linspace(1.0, 2.0, 3))
    fig = plot.lim_maps([panel], vmax=2.0)
    assert fig.axes[0].collections[0].get_clim() == (0.0, 2.0)
    assert plot.lim_maps([panel]).axes[0].collections[0].get_clim() == (0.0, 0.5)  # the largest LIM
    plt.close("all")
    with pytest.raises(ValueError, match="vmax must be positive"):
        plot.lim_maps([panel], vmax=0.0)


def _sweep(V):
    V = np.asarray(V, dtype=float)
    return sweep_run(V, ["quasiperiodic"] * V.size, 0.1 + 0.01 * V)


@pytest.mark.parametrize("n, legend_in_slot", [(5, True), (4, False), (1, False)])
def test_amplitude_sweeps_put_the_legend_in_the_free_slot(n, legend_in_slot):
    from shimmylib.compendium.plotting.simulation import amplitude_sweeps
    sweeps = {-0.01 * (i + 1): [_sweep([1.0, 2.0, 3.0])] for i in range(n)}
    fig, axes = amplitude_sweeps(sweeps, unstable=[(0.7, 5.5)])
    assert len(axes) == n
    spare = [ax for ax in fig.axes if ax not in list(axes)]
    assert len(spare) == (1 if legend_in_slot else 0)
    if legend_in_slot:
        assert not spare[0].axison and spare[0].get_legend() is not None and not fig.legends
    else:
        assert len(fig.legends) == 1
    plt.close(fig)


def test_the_section_portraits_3d_panel_is_the_wider_one():
    from shimmylib.compendium.plotting.simulation import section_portrait
    t = np.linspace(0, 20, 400)
    x = np.vstack([np.sin(t), np.cos(t), 0 * t, 0 * t, np.sin(2 * t)])
    fig, (ax3, ax2) = section_portrait(x, x[:, ::40])
    fig.canvas.draw()
    w3, w2 = ax3.get_position().width, ax2.get_position().width
    assert w3 > w2 and ax3.xaxis.labelpad > 0 and ax3.yaxis.labelpad > 0
    plt.close(fig)


def test_rho_lines_cross_zero_at_the_critical_k_nl_and_the_zoom_holds_every_zero():
    from shimmylib.analyses.hopf import CriticalStiffness
    from shimmylib.compendium.plotting import hopf as hopf_plots

    lines = [CriticalStiffness(V=1.0, omega=1.0, rho_0=0.001, slope=0.04, k_nl=-0.025),
             CriticalStiffness(V=5.0, omega=1.0, rho_0=0.01, slope=0.25, k_nl=-0.04)]
    fig, ax = plt.subplots()
    hopf_plots.rho_versus_k_nl(ax, (-0.1, 0.03), lines, ("lower", "upper"), paper=((0.002, 0.01), (0.05, 0.2)),
                               legend=False)
    ours = [ln for ln in ax.lines if ln.get_marker() == "o" and ln.get_markerfacecolor() != "white"]
    assert sorted(float(ln.get_xdata()[0]) for ln in ours) == [-0.04, -0.025]
    hopf_plots.zoom_on_zeros(ax, [-0.04, -0.025, -0.05], half_height=4e-4)
    lo, hi = ax.get_xlim()
    assert lo < -0.05 and hi > -0.025 and ax.get_ylim() == (-4e-4, 4e-4)
    assert ax.get_ylabel() == r"$10^{4}\,\rho$"


def test_parameter_chart_draws_one_labelled_boundary_per_value_and_marks_table_1():
    from shimmylib import Params
    from shimmylib.analyses import stability
    from shimmylib.compendium.plotting.stability import parameter_chart

    wheel = Params()
    e = np.linspace(0.0, 2.0, 21)
    chart = stability.eigenvalue_chart(wheel, np.geomspace(0.01, 1000.0, 30), "e", e)
    boundaries = {c: stability.unstable_range(wheel.replace(c_psi=c), grid={"e": e}) for c in (0.04, wheel.c_psi)}
    fig, ax = plt.subplots()
    parameter_chart(ax, chart, boundaries, "c_psi", wheel.c_psi, e, (0.01, 1000.0), (0.0, 2.0), "title")
    labels = [ln.get_label() for ln in ax.lines]
    assert labels == [r"$c_\psi = 0.04$", rf"$c_\psi = {wheel.c_psi:g}$ (Table 1)"]
    assert ax.get_xscale() == "log" and ax.get_title() == "title"


def test_wheel_alone_lines_repeat_the_ends_of_the_unstable_set():
    from shimmylib.analyses.stability import UnstableSet
    from shimmylib.compendium.plotting.tuning import wheel_alone_lines
    from shimmylib.engines.intervals import IntervalSet

    values, low, high = wheel_alone_lines([1.0, 2.0, 3.0], UnstableSet(IntervalSet([(0.2, 90.0)])))
    assert list(values) == [1.0, 2.0, 3.0] and list(low) == [0.2] * 3 and list(high) == [90.0] * 3


def test_lim_map_marks_draw_only_the_hopf_speeds_in_range_and_a_finite_k_box():
    import matplotlib.pyplot as plt
    from shimmylib.compendium.plotting.tyre import mark_lim_map
    fig, ax = plt.subplots()
    ax.set_xlim(5.0, 14.0)
    mark_lim_map(ax, [0.6, 5.5, 20.0], -0.08)
    assert [line.get_xdata()[0] for line in ax.lines[:-1]] == [5.5]
    assert ax.lines[-1].get_ydata()[0] == -0.08
    fig2, ax2 = plt.subplots()
    mark_lim_map(ax2, [], float("nan"))
    assert not ax2.lines
    plt.close("all")


def test_tyre_branches_figure_puts_the_legend_in_the_free_slot():
    import numpy as np
    from shimmylib.compendium.plotting.tyre import branches_figure
    c = cycle_rows(k_nl=np.zeros(3), hopf_V=np.ones(3), V=[1.0, 2.0, 3.0], amplitude=[0.0, 0.1, 0.2],
                   stable=[True, True, False])
    fig = branches_figure({"a": c, "b": c, "c": c}, [0.0], {"a": "A", "b": "B", "c": "C"})
    legend_ax = fig.axes[3]
    assert not legend_ax.axison and legend_ax.get_legend() is not None
    assert [ax.get_title() for ax in fig.axes[:3]] == ["A", "B", "C"]
