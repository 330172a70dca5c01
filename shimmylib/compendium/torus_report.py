"""Chapter 5's tables, printed lines, claims and glued text, from :mod:`shimmylib.analyses.torus_study`.

Printed lines are folded to the book's column (:func:`wrapped`); the claims record the statements of
Sect. 4.3 on the reproduction page; :func:`summary_glue` gives every number the chapter's prose quotes.
"""

from __future__ import annotations

import textwrap
from typing import Mapping, Sequence

import numpy as np
from IPython.display import Markdown

from ..analyses import simulate as sim
from ..analyses.torus_study import CRITERIA, AmplitudeRatios, Criteria, NSBoundary, NSComparison, TorusProbe
from .results import Recorder

__all__ = ["COLUMN", "wrapped", "unstable_text", "ns_table", "record_ns_claim", "ns_comparison_text",
           "torus_ranges_text", "boundary_text", "probe_text", "record_coexistence_claim", "ratio_text",
           "record_amplitude_claim", "threshold_text", "record_threshold_claim", "summary_glue",
           "resolution_md", "criteria_glue"]

#: Width of a printed line in the book (characters).
COLUMN = 79
#: The library's k_nl in Markdown.
K_NL = r"$k_\mathrm{nl}$"


def wrapped(line: str) -> str:
    """``line`` folded to :data:`COLUMN` characters, continuation lines indented by four spaces."""
    return textwrap.fill(line, COLUMN, subsequent_indent="    ")


def unstable_text(unstable: Sequence[tuple[float, float]]) -> str:
    """The unstable velocity intervals (m/s), to 4 decimals, as a printed line."""
    return f"x = 0 is linearly unstable for V in {[tuple(round(v, 4) for v in seg) for seg in unstable]}"


def _listed(values: Sequence[float], digits: int) -> str:
    """``values`` to ``digits`` decimals, comma-separated ("none" if empty)."""
    return ", ".join(f"{v:.{digits}f}" for v in values) or "none"


def ns_table(k_nl: Sequence[float], ns_points: Mapping[float, Sequence],
             shooting: Mapping[float, sim.ShootingBranch], dV: float) -> Markdown:
    """A Markdown table of the NS velocities of each k_nl by continuation and by shooting (step ``dV``)."""
    ns_shooting = {k: sim.neimark_sacker_velocities(b) for k, b in shooting.items()}
    rows = [f"| {k:g} | {_listed([s.V for s in ns_points[k]], 4)} | "
            + (_listed(ns_shooting[k], 3) if k in ns_shooting else "no stable cycle to start from") + " |"
            for k in k_nl]
    header = f"| $k_\\mathrm{{nl}}$ | NS points $V$, continuation | NS points $V$, shooting (step {dV}) |"
    return Markdown("\n".join([header, "|---|---|---|", *rows]))


def record_ns_claim(rec: Recorder, comparison: NSComparison, dV: float):
    """Record the method check of the NS points (shooting against collocation)."""
    c = comparison
    return rec.claim(
        "4.3", "Neimark-Sacker points: shooting (simulation engine) and collocation (continuation engine) agree",
        paper="(method check)",
        ours=(f"largest difference {c.worst:.3f} in V over {len(c.pairs)} points" if c.pairs
              else "no NS point from shooting to compare (no stable cycle in the upward sweeps to start from)"),
        agrees=c.agrees, check=True,
        note=(f"agreement means the same number of NS points on the V span both methods cover and a "
              f"difference at most a quarter of the shooting step {dV}; pairs (k_nl, shooting, collocation): "
              + "; ".join(f"{k:g}: {v:.3f} / {w:.4f}" for k, v, w in c.pairs)))


def ns_comparison_text(comparison: NSComparison) -> str:
    """The largest difference of the two methods' NS velocities, as a printed line."""
    return (f"largest difference between the methods: {comparison.worst:.3f} in V "
            f"over {len(comparison.pairs)} points")


def torus_ranges_text(torus_V: Mapping[float, np.ndarray], n_V: int) -> str:
    """For each k_nl the number of speeds with a torus (of ``n_V``) and their span, as printed lines."""
    lines = []
    for k, Vs in torus_V.items():
        span = f"{Vs.min():.2f} .. {Vs.max():.2f}" if Vs.size else "none"
        lines.append(f"k_nl = {k:+.5f}: torus at {Vs.size:2d} of {n_V} speeds, V in {span}")
    return "\n".join(lines)


def _span(span: tuple[float | None, float | None]) -> str:
    """A k_nl span as text, an open end as "end of locus"."""
    return "(" + ", ".join("end of locus" if k is None else f"{k:.5f}" for k in span) + ")"


def boundary_text(b: NSBoundary) -> str:
    """Where the NS locus crosses V_H, its spans beyond, and each k_nl's NS points where rest is
    stable, as printed lines."""
    lines = [f"NS locus crosses V = {b.V_H:.4f} at k_nl = {[round(k, 6) for k in b.ends]}",
             "above it (rest stable at the NS point) for k_nl in " + (", ".join(map(_span, b.spans)) or "none")]
    lines += [f"k_nl = {k:+.5f}: engine NS points where rest is stable: {[round(s.V, 4) for s in pts]}"
              for k, pts in b.in_stable.items()]
    return "\n".join(lines)


def probe_text(k_nl: float, probe: TorusProbe) -> str:
    """The torus probe's windows and verdict, as a printed line (folded)."""
    w = probe.windows
    return wrapped(
        f"k_nl = {k_nl}: NS at V = {probe.V_ns:.4f}; at V = {probe.V_probe:.4f} (rest stable: "
        f"{probe.rest_stable}) psi_dot spread {np.round(w.spread, 4).tolist()} rad/s in windows of "
        f"{probe.t_window:g} s (limit {probe.limit:.4f}), mean {np.round(w.mean, 3).tolist()}"
        f"{'' if w.completed else ', an integration stopped early'}"
        f": {'torus' if probe.torus else 'no persisting torus'}")


def record_coexistence_claim(rec: Recorder, k_nl: float, probe: TorusProbe | None, boundary: NSBoundary,
                             inside: Sequence[bool], directions: Sequence[str], dV_sweep: float):
    """Record "quasiperiodic motion only where x = 0 is linearly unstable": every sweep torus at a
    linearly unstable V (``inside``) and no torus found by the ``probe`` at ``k_nl``."""
    coexists = probe is not None and probe.torus
    b = boundary
    range_text = ", ".join(map(_span, b.spans)) or "none"
    ours = (("no: " if coexists else "yes: ")
            + f"NS points above V = {b.V_H:.4f} (rest stable) for k_nl in {range_text}; "
            + (f"at k_nl = {k_nl}, V = {probe.V_probe:.4f} a torus coexists with the stable straight run"
               if coexists else "no torus found next to the stable straight run"))
    note = (f"{sum(inside)} of {len(inside)} sweep tori at linearly unstable V (continuation by simulation, "
            f"{' and '.join(directions)}, V step {dV_sweep:.2f}); engine NS points where rest is stable: "
            + "; ".join(f"{k:g}: {[round(s.V, 4) for s in pts]}" for k, pts in b.in_stable.items())
            + f"; NS locus crossing V = {b.V_H:.4f} at k_nl = {[round(k, 6) for k in b.ends]} (located on the locus)")
    if probe is not None:
        note += (f"; probe at k_nl = {k_nl}, V = {probe.V_probe:.4f}: psi_dot spread at the section "
                 f"{', '.join(f'{v:.4f}' for v in probe.windows.spread)} rad/s in consecutive windows of "
                 f"{probe.t_window:g} s (extrapolated {probe.limit:.4f}), started from a torus reached at "
                 f"V = {probe.V_in:.4f}")
    return rec.claim("4.3", "quasiperiodic motion only where x = 0 is linearly unstable", paper="yes", ours=ours,
                     agrees=bool(inside) and all(inside) and not coexists, note=note, cause="torus-where-stable")


def ratio_text(r: AmplitudeRatios) -> str:
    """The largest torus / cycle amplitude ratios, as two printed lines (folded)."""
    return "\n".join([
        wrapped(f"largest torus / unstable-cycle amplitude ratio: {r.worst:.3f} (k_nl = {r.k_worst}, "
                f"V = {r.V_worst:.2f}); {r.n_compared} of {r.n_tori} tori compared"),
        wrapped(f"largest torus / nearest stable cycle amplitude ratio: {r.nearest:.3f} (k_nl = {r.k_nearest}, "
                f"torus at V = {r.V_torus:.2f}, cycle at V = {r.V_cycle:.2f})")])


def record_amplitude_claim(rec: Recorder, r: AmplitudeRatios, limit: float):
    """Record "quasiperiodic amplitude not much larger than the unstable periodic one" (ratio <= ``limit``)."""
    return rec.claim(
        "4.3", "quasiperiodic amplitude not much larger than the unstable periodic one",
        paper="not significantly larger", ours=round(float(r.worst), 3),
        # False when no torus could be compared
        agrees=bool(r.worst <= limit), cause="torus-amplitude",
        note=(f"largest ratio of max|psi| on a torus to max|psi| on the unstable cycle at the same V "
              f"(continuation engine; k_nl = {r.k_worst}, V = {r.V_worst:.2f}); agreement means ratio <= "
              f"{limit}; against the stable cycle at the neighbouring periodic grid V of the same sweep the "
              f"largest ratio is {r.nearest:.3f} (k_nl = {r.k_nearest}, V = {r.V_torus:.2f} against "
              f"{r.V_cycle:.2f})"))


def threshold_text(found: Mapping[float, bool], expected: Mapping[float, bool]) -> str:
    """Torus found and expected from the paper's threshold, per k_nl, as printed lines."""
    return "\n".join(f"k_nl = {k:+.5f}: torus found {found[k]}, expected from the paper's threshold {expected[k]}"
                     for k in found)


def record_threshold_claim(rec: Recorder, k_threshold: float, found: Mapping[float, bool],
                           expected: Mapping[float, bool], ns_points: Mapping[float, Sequence], dV_sweep: float):
    """Record "Neimark-Sacker (torus) motions exist only for k_nl <= ``k_threshold``"."""
    return rec.claim(
        "4.3", f"Neimark-Sacker (torus) motions exist only for k_nl <= {k_threshold:g}", paper=k_threshold,
        ours=", ".join(f"{k:g}: {'torus' if found[k] else 'none'}" for k in found),
        agrees=found == expected,
        note=(f"torus found by the V sweeps (step {dV_sweep:.2f}) at each listed k_nl; Neimark-Sacker points of "
              f"the continuation engine: "
              + "; ".join(f"{k:g}: {[round(s.V, 3) for s in v]}" for k, v in ns_points.items())))


def _interval(lo: str, hi: str, op: str = "<") -> str:
    """A velocity interval as Markdown, e.g. '$0.75 < V < 5.48$'."""
    return f"${lo} {op} V {op} {hi}$"


def _torus_md(k: float, Vs: np.ndarray) -> str:
    """Where the sweeps at ``k`` found tori, as Markdown."""
    where = ("none" if not Vs.size else f"only at $V = {Vs[0]:.2f}$" if Vs.size == 1
             else "for " + _interval(f"{Vs.min():.2f}", f"{Vs.max():.2f}", r"\le"))
    return f"at {K_NL} = {k:g}: {where}"


def summary_glue(tuning: tuple[float, float], unstable: Sequence[tuple[float, float]],
                 torus_V: Mapping[float, np.ndarray], threshold_holds: bool, k_portrait: float,
                 ns_portrait: Sequence, comparison: NSComparison, dV_cycle: float, V_fig9: float,
                 frequencies: tuple[float, float], amplitude: float, boundary: NSBoundary,
                 probe: TorusProbe | None, ratios: AmplitudeRatios, ratio_limit: float
                 ) -> dict[str, str | Markdown]:
    """Every number and generated phrase of the chapter's summary, by glue name (Markdown for
    ``{glue:md}``, text for ``{glue:text}``)."""
    coexists = probe is not None and probe.torus
    f_return, f_mod = frequencies
    return {
        "k_a": f"{tuning[0]:.4f}", "c_a": f"{tuning[1]:.4g}",
        "unstable_ranges": Markdown(" and ".join(_interval(f"{a:.4f}", f"{b:.4f}") for a, b in unstable)),
        "torus_ranges": Markdown("; ".join(_torus_md(k, Vs) for k, Vs in torus_V.items())),
        "threshold_verdict": Markdown("That matches" if threshold_holds else "That does not match"),
        "ns_portrait": " and ".join(f"{s.V:.4f}" for s in ns_portrait),
        "worst_ns": f"{comparison.worst:.3f}", "dV_cycle": f"{dV_cycle:g}",
        "V_fig9": f"{V_fig9:g}", "f_return": f"{f_return:.3f}", "f_mod": f"{f_mod:.4f}",
        "amp_fig9": f"{amplitude:.3f}", "V_H": f"{boundary.V_H:.4f}",
        "ns_crossings": " and ".join(f"{k:.5f}" for k in sorted(boundary.ends)),
        "ns_beyond": Markdown(" and ".join(f" < {K_NL} < ".join("?" if k is None else f"{k:.5f}" for k in span)
                                           for span in boundary.spans) or f"no {K_NL}"),
        "coexistence": Markdown(
            f"at {K_NL} = {k_portrait}, $V = {probe.V_probe:.4f}$ an attracting torus coexists with the stable "
            f"straight run (its section spread settles to about {probe.limit:.3f} rad/s instead of decaying)"
            if coexists else "no torus was found persisting next to the stable straight run"),
        "ratio_worst": f"{ratios.worst:.2f}", "ratio_where": f"{ratios.k_worst:g}",
        "ratio_V": f"{ratios.V_worst:.2f}", "ratio_limit": f"{ratio_limit:g}",
    }


def criteria_glue(k_portrait: float, k_threshold: float, criteria: Criteria = CRITERIA) -> dict[str, str]:
    """The chapter's fixed settings its prose quotes, as text by glue name."""
    return {"k_portrait": f"{k_portrait:g}", "k_ns_paper": f"{k_threshold:g}",
            "fig9_rounding": f"{10.0 ** -criteria.fig9_digits:g}",
            "probe_inside": f"{criteria.probe_inside:g}", "probe_beyond": f"{criteria.probe_beyond:g}",
            "probe_enlarge": f"{(criteria.probe_enlarge - 1) * 100:.3g} %",
            "ns_tolerance": f"{criteria.ns_tolerance:g}"}


def resolution_md(presets: Mapping[str, sim.SweepSettings], V_range: tuple[float, float]) -> Markdown:
    """The resolution note's description of the book and paper presets, as Markdown."""
    def sweep(s: sim.SweepSettings) -> str:
        return f"{s.n_V} velocities (step ${(V_range[1] - V_range[0]) / (s.n_V - 1):.2g}$)"
    b, p = presets["book"], presets["paper"]
    c = b.classify
    return Markdown(
        f"At book quality the velocity sweeps have {sweep(b)} from $V = {V_range[0]:g}$ to ${V_range[1]:g}$, "
        f"a transient of {c.t_transient:g} s for the first run of a sweep and {c.t_transient / 3:g} s "
        f"for the following ones, records of {c.t_record:g} s "
        f"(extended up to {c.max_extensions} times while the motion still contracts) and Lyapunov runs of "
        f"{c.t_lyap:g} s; the motion of paper Fig. 9 is classified after a transient of {c.t_transient:g} s "
        f"over a record of {c.t_record:g} s. Paper quality: {sweep(p)}, transients of "
        f"{p.classify.t_transient:g} s, records of {p.classify.t_record:g} s, Lyapunov runs of "
        f"{p.classify.t_lyap:g} s.")
