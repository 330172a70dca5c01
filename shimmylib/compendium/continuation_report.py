"""Chapter 4's tables, printed lines, claims and glued text, from :mod:`shimmylib.analyses.continuation_study`."""

from __future__ import annotations

import dataclasses
import textwrap
from typing import Mapping, Sequence

import numpy as np
import pandas as pd
from IPython.display import Markdown

from ..analyses import limit_cycles as lc
from ..analyses.continuation_study import CRITERIA, Criteria, PaperNumbers, WheelAlone
from ..models import paper
from .results import Claim, Recorder
from .tables import BookTable, book_table

__all__ = ["presets_table", "wheel_text", "record_wheel_claim", "hopf_text", "arrival_text", "branch_table",
           "loci_table", "record_paper_claims", "claims_table", "numbers_text", "unsafe_table", "power",
           "summary_glue", "resolution_md"]

#: Width of the wheel-alone branch's printed reason (characters).
REASON_COLUMN = 72


def presets_table(quality: str) -> BookTable:
    """The continuation presets (:data:`shimmylib.analyses.limit_cycles.PRESETS`), this run's marked."""
    frame = pd.DataFrame.from_dict({q: dataclasses.asdict(lc.preset(q)) for q in lc.PRESETS}, orient="index")
    frame.index = pd.Index([f"{q} (this run)" if q == quality else q for q in frame.index], name="quality")
    return book_table(frame)


def wheel_text(wheel: WheelAlone) -> str:
    """Why the wheel-alone branch stopped, where its last step reaches the equilibrium and the exact
    upper Hopf point, as printed lines."""
    lo, hi = sorted(wheel.arrival.V_bracket)
    return "\n".join([textwrap.fill(wheel.branch.reason, REASON_COLUMN),
                      f"the last step reaches the equilibrium for V in [{lo:.3f}, {hi:.3f}];",
                      f"the exact upper Hopf point is V = {wheel.hopf[-1].V:.3f}"])


def record_wheel_claim(rec: Recorder, wheel: WheelAlone, criteria: Criteria = CRITERIA) -> Claim:
    """Record Fig. 3c's statement: cycles much larger at low V than at high V."""
    return rec.claim(
        "3.2", (f"paper Fig. 3c: cycles much larger at low V than at high V "
                f"(max psi, V < {criteria.low_V:g} vs V > {criteria.high_V:g})"),
        paper="larger at low V", ours=f"{wheel.low:.3f} vs {wheel.high:.3f} rad", agrees=wheel.larger_at_low,
        note=f"one stable branch joins the Hopf points V = {wheel.hopf[0].V:.4f} and {wheel.hopf[1].V:.2f}")


def hopf_text(hopf_points: Sequence, intervals: Sequence[tuple[float, float]]) -> str:
    """The Hopf velocities and the unstable intervals, to 4 decimals, as printed lines."""
    return "\n".join(["Hopf points: V = " + ", ".join(f"{h.V:.4f}" for h in hopf_points),
                      "unstable intervals: " + ", ".join(f"[{a:.4f}, {b:.4f}]" for a, b in intervals)])


def arrival_text(worst: float) -> Markdown:
    """The largest distance of a branch's end from the Hopf point, as a Markdown sentence."""
    return Markdown(f"Largest $|V_{{end}} - V_{{Hopf}}|$ over these branches: {worst:.1e}.")


def branch_table(branches: Mapping[float, object]) -> BookTable:
    """Per k_nl: the branch's cycles, its special points between the two Hopf ends, its last V and
    amplitude, and how it ended."""
    arrival = {k: b.arrival() for k, b in branches.items()}
    return book_table(pd.DataFrame(
        {"cycles": [b.V.size for b in branches.values()],
         "special points (V)": [", ".join(f"{s.kind} {s.V:.4f}" for s in b.special_points[1:-1])
                                for b in branches.values()],
         "last V": [f"{e.V:.5f}" if e else "-" for e in arrival.values()],
         "its max |psi|": [f"{e.amplitude:.1e}" if e else "-" for e in arrival.values()],
         "end": [b.status for b in branches.values()]},
        index=pd.Index(list(branches), name="k_nl")))


def _span(x: np.ndarray, digits: int) -> str:
    return f"[{x.min():.{digits}f}, {x.max():.{digits}f}]"


def loci_table(loci: Sequence) -> BookTable:
    """Per locus: its kind, points, V and k_nl ranges, turning points and how it ended."""
    return book_table(pd.DataFrame({
        "locus": [c.kind.value for c in loci], "points": [c.V.size for c in loci],
        "V range": [_span(c.V, 3) for c in loci], "k_nl range": [_span(c.k_nl, 5) for c in loci],
        "turning points (V, k_nl)": [", ".join(f"({V:.4f}, {k:.5f})" for V, k in c.turns) for c in loci],
        "end": [c.status for c in loci]}), index=False)


def record_paper_claims(rec: Recorder, n: PaperNumbers, V_low: float, V_up: float, worst_arrival: float,
                        merged: bool) -> None:
    """Record the numbers of Sect. 4.3, each within one unit of the paper's last printed digit."""
    rec.claim("4.3", "k_nl = 0: the branches of both Hopf points merge into one", paper="one branch",
              ours="one branch" if merged else "separate", agrees=merged,
              note=(f"for every k_nl computed, the branch from V = {V_low:.4f} returns to the equilibrium within "
                    f"{worst_arrival:.1e} of the exact Hopf point V = {V_up:.4f} (the engine's last cycle, below "
                    f"the amplitude threshold, against the Hurwitz root)"))
    (left, right), k_b = paper.FOLDS_V_LINEAR, paper.BAUTIN_K_NL
    unit = paper.printed_unit
    rec.claim("4.3", "k_nl = 0: left fold of cycles V", paper=left, ours=n.f_left, abs_tol=unit(left))
    rec.claim("4.3", "k_nl = 0: right fold of cycles V", paper=right, ours=n.f_right, abs_tol=unit(right))
    rec.claim("4.3", f"k_nl = {k_b:g}: right fold of cycles V", paper=paper.FOLD_V_BAUTIN, ours=n.f_bautin,
              abs_tol=unit(paper.FOLD_V_BAUTIN))
    rec.claim("4.3", f"k_nl where the right unsafe region disappears (fold at V = {V_up:.4f})",
              paper=paper.K_NL_UNSAFE_CLOSES, ours=n.k_close, abs_tol=unit(paper.K_NL_UNSAFE_CLOSES),
              note=(f"located on the fold locus by Newton's method with V = {V_up:.6f} (AUTO-07p user zero, "
                    f"NTST 200: -0.0574405); linear interpolation between the curve points would give "
                    f"{n.k_interpolated:.7f}"))
    rec.claim("4.3", "k_nl below which the right fold disappears (cusp of the fold locus)", paper=paper.K_NL_CUSP,
              ours=n.k_cusp, abs_tol=unit(paper.K_NL_CUSP))
    rec.claim("4.3", "NS bifurcations exist for k_nl <= (top of the NS locus)", paper=paper.NS_K_NL_THRESHOLD,
              ours=n.k_ns, abs_tol=unit(paper.NS_K_NL_THRESHOLD))


def claims_table(claims: Sequence[Claim]) -> BookTable:
    """The chapter's claims: quantity, the paper's value, ours (5 significant digits) and the verdict."""
    return book_table(pd.DataFrame({
        "quantity": [c.quantity for c in claims], "paper": [c.paper for c in claims],
        "ours": [c.ours if isinstance(c.ours, str) else f"{c.ours:.5g}" for c in claims],
        "agrees": [c.verdict() for c in claims]}), index=False)


def numbers_text(n: PaperNumbers, k_bautin: float) -> str:
    """The folds, the closing k_nl, the cusp and the top of the NS locus, rounded, as printed lines."""
    return "\n".join([f"folds at k_nl = 0: V = {n.f_left:.3f}, {n.f_right:.2f}; "
                      f"at k_nl = {k_bautin:g}: V = {n.f_bautin:.2f}",
                      f"right unsafe region closes at k_nl = {n.k_close:.3f};",
                      f"cusp at k_nl = {n.k_cusp:.4f}; NS for k_nl <= {n.k_ns:.4f}"])


def unsafe_table(unsafe: Mapping[float, Sequence[tuple[float, float]]]) -> BookTable:
    """The unsafe V ranges of each k_nl (3 decimals; "none" if empty)."""
    shown = [", ".join(f"[{a:.3f}, {b:.3f}]" for a, b in r) or "none" for r in unsafe.values()]
    return book_table(pd.DataFrame({"unsafe V ranges": shown}, index=pd.Index(list(unsafe), name="k_nl")))


def power(x: float, digits: int = 0) -> Markdown:
    """``x`` in MathJax as a power of ten, e.g. ``$3 \\times 10^{-5}$`` (pasted as MyST)."""
    mantissa, exponent = f"{x:.{digits}e}".split("e")
    return Markdown(f"${mantissa} \\times 10^{{{int(exponent)}}}$")


def summary_glue(wheel: WheelAlone, tuning: tuple[float, float], hopf_points: Sequence,
                 intervals: Sequence[tuple[float, float]], worst_arrival: float, thin_amplitude: float,
                 n: PaperNumbers, claims: Sequence[Claim], criteria: Criteria = CRITERIA
                 ) -> dict[str, str | Markdown]:
    """Every number of the chapter's prose, by glue name (Markdown for the powers of ten)."""
    differing = [c.quantity for c in claims if not c.verdict()]
    (left, right) = paper.FOLDS_V_LINEAR
    return {
        "wheel_hopf_lo": f"{wheel.hopf[0].V:.4f}", "wheel_hopf_hi": f"{wheel.hopf[-1].V:.2f}",
        "amp_low": f"{wheel.low:.2f}", "amp_high": f"{wheel.high:.2f}",
        "low_V": f"{criteria.low_V:g}", "high_V": f"{criteria.high_V:g}",
        "k_a": f"{tuning[0]:.4f}", "c_a": f"{tuning[1]:.5f}",
        "V_hopf_low": f"{hopf_points[0].V:.4f}", "V_hopf_up": f"{hopf_points[1].V:.4f}",
        "worst_arrival": power(worst_arrival), "thin_amplitude": power(thin_amplitude, 1),
        "thin_lo": f"{intervals[1][0]:.4f}", "thin_hi": f"{intervals[1][1]:.4f}",
        "fold_left": f"{n.f_left:.3f}", "fold_right": f"{n.f_right:.2f}", "fold_4421": f"{n.f_bautin:.2f}",
        "k_close": f"{n.k_close:.5f}", "k_close_short": f"{n.k_close:.3f}", "k_cusp": f"{n.k_cusp:.5f}",
        "k_ns": f"{n.k_ns:.5f}",
        "n_agree": f"{len(claims) - len(differing)} of {len(claims)}", "differing": "; ".join(differing) or "none",
        "paper_fold_left": f"{left:g}", "paper_fold_right": f"{right:g}",
        "paper_fold_bautin": f"{paper.FOLD_V_BAUTIN:g}", "paper_k_close": f"{paper.K_NL_UNSAFE_CLOSES:g}",
        "paper_k_cusp": f"{paper.K_NL_CUSP:g}", "paper_k_ns": f"{paper.NS_K_NL_THRESHOLD:g}",
        "k_bautin": f"{paper.BAUTIN_K_NL:g}",
    }


def resolution_md(book: lc.CyclePreset, paper_preset: lc.CyclePreset, n_book_k: int,
                  paper_k: Sequence[float]) -> Markdown:
    """The resolution note's description of the book and paper presets (``lc.preset``) and the
    unsafe-range sweeps (``n_book_k`` values at book quality, ``paper_k`` at paper quality)."""
    return Markdown(
        f"At book quality the orbits are computed by collocation on {book.ntst} mesh intervals with "
        f"{book.ncol} points each, with arclength steps up to {book.ds_max:g} (paper quality: "
        f"{paper_preset.ntst} intervals of {paper_preset.ncol} points, steps up to "
        f"{paper_preset.ds_max:g}); the unsafe ranges are drawn from branches for {n_book_k} values of "
        f"$k_\\mathrm{{nl}}$ (paper quality: {len(paper_k)} values from ${min(paper_k):g}$ to "
        f"${max(paper_k):g}$, finer branches).")
