"""Chapter 8's tables and the numbers of its prose, from the results of :mod:`shimmylib.analyses.tyre_study`.

Each ``*_table`` function takes the drivers' results (dicts by model name, as the chapter holds them)
and returns a :class:`pandas.DataFrame` for :func:`shimmylib.compendium.tables.book_table`; nothing
here computes a result. :func:`numbers` writes every number the chapter's prose quotes, for
``myst_nb.glue``.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np
import pandas as pd

from ..analyses import integrity
from ..analyses import limit_cycles as lc
from ..analyses import tyre_study as ts
from ..models import brush_tyre as bt
from ..analyses.quasi import QUASI_THRESHOLD, QuasiStudy
from ..analyses.verdict import Verdict
from ..engines.continuation import StopReason
from ..models.paper import FIG10_K_NL, TUNING_V_MAX

__all__ = ["names", "ranges_text", "convergence_table", "own_table", "tuning_table", "loss_table",
           "criticality_table", "bistable_table", "rigid_ends_table", "quasi_table", "lim_table", "cost_table",
           "cost_ratio_text", "resolution_text", "claim_rows", "stop_words", "conclusions_frame", "answer_markdown", "hopf_speeds", "numbers", "TUNING_COLUMNS",
           "LIM_COLUMNS"]

#: The columns of the tuning table: absorber, ratios and the three objectives.
TUNING_COLUMNS = ("k_a", "c_a", "gamma", "zeta_a", "v_min", "v_max", "width")
#: Headers of :func:`lim_table`, from the keys of :func:`shimmylib.analyses.tyre_study.lim_rows`.
LIM_COLUMNS = {"distance": "static eq. distance", "inside_box": "inside box", "median": "median LIM",
               "largest": "largest LIM", "largest_ratio": "largest LIM / distance", "undecided": "undecided runs"}


def names(N: int) -> dict[str, str]:
    """The chapter's names of its three models (``N`` cells of the string tyre)."""
    return {"paper": "paper (MF, straight tangent)", "string": f"string tyre, N = {N}", "rigid": "rigid wheel"}


def ranges_text(ranges: Sequence[tuple[float, float]]) -> str:
    """Speed intervals in words: ``"0.6271 < V < 89.71, ..."`` (4 significant digits)."""
    return ", ".join(f"{lo:.4g} < V < {hi:.4g}" for lo, hi in ranges)


def convergence_table(conv: Mapping[str, ts.ConvergenceStudy], N: int) -> pd.DataFrame:
    """Per exact Hopf speed: the observed order of each scheme and its relative error at ``N`` cells."""
    rel = {s: c.relative_error(N) for s, c in conv.items()}
    return pd.DataFrame({"exact Hopf speed": conv["upwind2"].exact}
                        | {f"order, {s}": c.order for s, c in conv.items()}
                        | {f"rel. error N={N}, {s}": rel[s] for s in conv})


def own_table(own: Mapping[str, Sequence[tuple[float, float]]], model_names: Mapping[str, str]) -> pd.DataFrame:
    """Each model's unstable speeds without the absorber."""
    return pd.DataFrame({"unstable without absorber": [ranges_text(iv) for iv in own.values()]},
                        index=pd.Index([model_names[m] for m in own], name="model"))


def tuning_table(tunes: Mapping[str, ts.TuningStudy]) -> pd.DataFrame:
    """Per model: the paper's tuning and each re-optimised one, with ratios and objectives."""
    rows = [{"model": m, "tuning": "paper's" if o == "given" else f"best {o}"}
            | {c: getattr(t, c)[i] for c in TUNING_COLUMNS}
            for m, t in tunes.items() for i, o in enumerate(t.objective)]
    return pd.DataFrame(rows).set_index(["model", "tuning"])


def loss_table(tunes: Mapping[str, ts.TuningStudy]) -> pd.DataFrame:
    """Per model: its design criterion with the paper's tuning and at its optimum, and the tuning distance."""
    crit = {m: ts.SETUPS[m].criterion for m in tunes}
    return pd.DataFrame({"criterion": list(crit.values()),
                         "paper's tuning": [getattr(tunes[m], c)[0] for m, c in crit.items()],
                         "model's optimum": [getattr(tunes[m], c)[1] for m, c in crit.items()],
                         "tuning distance": [tunes[m].tuning_distance for m in crit]},
                        index=pd.Index(list(crit), name="model"))


def criticality_table(crit: Mapping[str, ts.CriticalityStudy]) -> pd.DataFrame:
    """Per Hopf point: speed, frequency, ``l1`` at ``k_nl = 0``, the critical softening and its side."""
    rows = [{"model": m, "V_H": c.V[j], "omega": c.omega[j], "l1 (k_nl = 0)": c.l1[j],
             "k_nl*": c.k_nl_critical[j],
             "supercritical where": f"k_nl {'<' if c.dl1_dk_nl[j] > 0 else '>'} {c.k_nl_critical[j]:.4g}"}
            for m, c in crit.items() for j in range(c.V.size)]
    return pd.DataFrame(rows).set_index(["model", "V_H"])


def bistable_table(cycles: Mapping[str, ts.CycleStudy], k_nl: Sequence[float]) -> pd.DataFrame:
    """Per model and softening: bistable ranges, their length, the largest stable amplitude within the
    model's validity, where the friction limit is first exceeded, and the complete branches."""
    rows = []
    for m, c in cycles.items():
        for k in k_nl:
            b, st = c.bistable[c.bistable[:, 0] == k], c.stops[c.stops[:, 0] == k]
            cut = c.limit[c.limit[:, 0] == k]
            rows.append({"model": m, "k_nl": k,
                         "bistable ranges": ", ".join(f"{lo:.3g}-{hi:.3g}" for _, lo, hi in b) or "none",
                         "length": ts.bistable_length(c.bistable, k),
                         "largest stable amplitude": c.largest_stable_amplitude(k),
                         "friction limit": ", ".join(f"{v:.3g}" for v in cut[:, 2]) or "-",
                         "branches complete": f"{int(st[:, 2].sum())}/{len(st)}"})
    return pd.DataFrame(rows).set_index(["model", "k_nl"])


def stop_words(reason: StopReason) -> str:
    """A :class:`~shimmylib.engines.continuation.StopReason` in words (``MAX_STEPS`` -> ``"max steps"``)."""
    return StopReason(reason).value.replace("_", " ")


def rigid_ends_table(c: ts.CycleStudy) -> pd.DataFrame:
    """Per branch of the rigid wheel: where its contact force first exceeds the friction limit and
    where the branch ends, with the amplitudes there (rad), the force over the limit at the end and
    why the continuation stopped there."""
    rows = []
    for (k, h, v, a, load), reason in zip(c.ends, c.stop_reasons):
        cut = c.limit[(c.limit[:, 0] == k) & (c.limit[:, 1] == h)]
        rows.append({"k_nl": k, "friction limit at V": cut[0, 2] if len(cut) else np.nan,
                     "max |psi| there": cut[0, 3] if len(cut) else np.nan,
                     "branch ends at V": v, "max |psi| at end": a, "force / limit at end": load,
                     "stopped by": stop_words(reason)})
    return pd.DataFrame(rows).set_index("k_nl")


def quasi_table(runs: Mapping[str, QuasiStudy]) -> pd.DataFrame:
    """Per model and softening: torus width and its part beside the stable run, with their sampling
    resolution (fractions of the unstable width), runs added and retried, and an open edge."""
    rows = [{"model": m, "k_nl": k, "torus width / unstable": w / r.unstable_width,
             "beside stable run / unstable": s / r.unstable_width,
             "resolution / unstable": e / r.unstable_width, "runs added": int(n), "runs retried": int(t),
             "open at the sweep's edge": bool(o)}
            for m, r in runs.items()
            for k, w, s, e, n, t, o in zip(r.softenings, r.torus_width, r.stable_width, r.resolution,
                                           r.refined, r.retried, r.is_open)]
    columns = ["model", "k_nl", "torus width / unstable", "beside stable run / unstable", "resolution / unstable",
               "runs added", "runs retried", "open at the sweep's edge"]
    return pd.DataFrame(rows, columns=columns).set_index(["model", "k_nl"])


def lim_table(lims: Mapping[str, ts.LIMStudy], statics: Mapping[str, ts.StaticStudy]) -> pd.DataFrame:
    """:func:`~shimmylib.analyses.tyre_study.lim_rows` of every model's map against its static equilibria."""
    frame = pd.concat([pd.DataFrame(ts.lim_rows(L, statics[m])).assign(model=m) for m, L in lims.items()])
    return frame.rename(columns=LIM_COLUMNS).replace(np.inf, np.nan).set_index(["model", "k_nl"])


def cost_table(parts: Mapping[str, Mapping], lims: Mapping[str, ts.LIMStudy], N: int) -> pd.DataFrame:
    """Wall time (s) of each part per model when it was computed (``seconds`` of each result), and
    the string tyre's cost per state relative to a 5-state model: the paper's wheel, and for the LIM
    map, per computed cell, the rigid wheel (the paper's map is chapter 6's)."""
    n_string = 5 + N
    cells = {m: int(L.stable.sum()) for m, L in lims.items()}
    rows = []
    for part, results in parts.items():
        five = "rigid" if part == "lim" else "paper"
        sec = {m: r.seconds for m, r in results.items()}
        per = {m: s / (cells[m] if part == "lim" else 1) for m, s in sec.items()}
        rows.append({"part": part} | {f"{m} (s)": s for m, s in sec.items()}
                    | {"string / 5-state per state": per["string"] / per[five] * 5 / n_string})
    return pd.DataFrame(rows).set_index("part")


def conclusions_frame(verdicts: list[dict], model_names: Mapping[str, str]) -> pd.DataFrame:
    """:func:`~shimmylib.analyses.tyre_study.conclusions_table` as rows of conclusions, columns of models."""
    t = pd.DataFrame(ts.conclusions_table(verdicts)).T[list(model_names)]
    return t.rename(columns=dict(model_names)).rename_axis("conclusion")


def answer_markdown(verdicts: list[dict], model_names: Mapping[str, str]) -> str:
    """The chapter's answer, one bullet per model (:func:`~shimmylib.analyses.tyre_study.answer_lines`)."""
    return "\n".join(f"- {line}" for line in ts.answer_lines(verdicts, dict(model_names)))


def hopf_speeds(tunes: Mapping[str, ts.TuningStudy]) -> dict[str, list[float]]:
    """The finite ends of each model's unstable ranges at its LIM map's tuning (the paper's for the
    paper model, row 0; the design tuning otherwise, row 1)."""
    return {m: [v for lo, hi in t.ranges[0 if m == "paper" else 1] for v in (lo, hi) if np.isfinite(v)]
            for m, t in tunes.items()}


def numbers(p, conv, own, tunes, crit, cycles, statics, verdicts, N: int, box: float) -> dict[str, str]:
    """Every number of chapter 8's prose, by glue name, as text."""
    o1, o2 = conv["upwind1"].order, conv["upwind2"].order
    N_conv = list(conv["upwind2"].N)
    worst = ts.study_error(conv, N)
    first = float((conv["upwind1"].error[-1] / conv["upwind1"].exact).max())
    rigid_cut, rigid_end = cycles["rigid"].limit, cycles["rigid"].ends
    t_paper, t_string, t_rigid = tunes["paper"], tunes["string"], tunes["rigid"]
    thin = [iv for iv in t_paper.ranges[0] if np.isfinite(iv[0]) and iv[0] > t_paper.v_max[1]]
    text = {(c["model"], c["conclusion"]): f"{c['verdict'].value}: {c['numbers']}" for c in verdicts}
    out = {
        "order2": f"{o2.min():.1f}-{o2.max():.1f}", "order1": f"{o1.min():.1f}-{o1.max():.1f}",
        "err_study": f"{100 * worst:.1g} %", "n_study_states": f"N = {N} ({5 + N} states)",
        # cells the first-order scheme needs for the second-order error at N, extrapolated from its
        # finest N at its observed order
        "n_needed_upwind1": f"{N_conv[-1] * (first / worst) ** (1 / o1.min()):.0f}",
        "n_presets": ", ".join(f"{ts.PRESETS[q]['N']} at quality {q}" for q in ts.PRESETS),
        "rigid_limit_yaw": f"{rigid_cut[:, 3].min():.3f}-{rigid_cut[:, 3].max():.3f} rad "
                           f"({np.degrees(rigid_cut[:, 3].max()):.1f} degrees)",
        "rigid_limit_dV": f"{np.max(np.abs(rigid_cut[:, 2] - rigid_cut[:, 1])):.2g}",
        "rigid_hopf": ", ".join(f"V = {v:.4g}" for v in np.unique(rigid_cut[:, 1])),
        "rigid_end_load": "-".join(f"{x:,.0f}" for x in sorted({rigid_end[:, 4].min(), rigid_end[:, 4].max()})),
        "rigid_end_stop": ", ".join(sorted({stop_words(r) for r in cycles["rigid"].stop_reasons})),
        "thin_paper": "the paper's tuning" + "".join(f", less its thin unstable interval {lo:.4g} < V < {hi:.4g}"
                                                    for lo, hi in thin),
        "vmax_paper": f"{t_paper.v_max[1]:.4f}", "vmax_string": f"{t_string.v_max[1]:.4f}",
        "vmax_string_paper_tuning": f"{t_string.v_max[0]:.4g}",
        "gamma_string": f"{t_string.gamma[1]:.3f}", "zeta_string": f"{t_string.zeta_a[1]:.3f}",
        "gamma_paper": f"{t_paper.gamma[0]:.3f}", "zeta_paper": f"{t_paper.zeta_a[0]:.3f}",
        "onset_rigid": f"{t_rigid.v_min[1]:.4g}",
        "k_a_rigid_ratio": f"{t_rigid.k_a[1] / p.absorber.k_a:.2f}",
        "k_box_paper": f"{statics['paper'].k_box:.4f}",
        "k_box_string": f"{statics['string'].k_box:.4f}",
        "d_rigid": f"{statics['rigid'].distance.min():.3f}", "box_radius": f"{box:.3f}",
        "k_a_paper": f"{TUNING_V_MAX[0]:.4f}", "c_a_paper": f"{TUNING_V_MAX[1]:.5f}",
        "k_a_gap": f"{100 * abs(t_paper.k_a[1] / p.absorber.k_a - 1):.2g} %",
        "c_a_gap": f"{100 * abs(t_paper.c_a[1] / p.absorber.c_a - 1):.2g} %",
        "gamma_box": f"[{ts.SETUPS['paper'].gamma[0]:g}, {ts.SETUPS['paper'].gamma[1]:g}]",
        "gamma_box_rigid": f"[{ts.SETUPS['rigid'].gamma[0]:g}, {ts.SETUPS['rigid'].gamma[1]:g}]",
        "exact_rel": f"{100 * ts.EXACT_REL:g} %",
        "undecided_max": f"{100 * ts.UNDECIDED_MAX:g} %", "lim_margin": f"{100 * ts.LIM_MARGIN:g} %",
        "lim_capped": f"{ts.LIM_CAPPED:g}", "zeta_box": f"[{ts.ZETA_BOX[0]:g}, {ts.ZETA_BOX[1]:g}]",
        "quasi_threshold": f"{100 * QUASI_THRESHOLD:g} %", "k_nl_range": f"[{FIG10_K_NL[0]:g}, {FIG10_K_NL[1]:g}]",
        "trail_string": f"{bt.BrushTyre.from_magic_formula(p).pneumatic_trail:.3f}", "D_t": f"{p.t_p0:g}",
    }
    out |= {f"own_{m}": ranges_text(iv) if m != "rigid" else f"{iv[0][0]:.3f}" for m, iv in own.items()}
    out |= {f"kstar_{m}": ", ".join(f"{k:.4f}" for k in c.k_nl_critical) for m, c in crit.items()}
    for m in ("paper", "string"):
        b = cycles[m].bistable
        out[f"bistable_{m}"] = ", ".join(f"{lo:.3g}-{hi:.3g}" for _, lo, hi in b[b[:, 0] == 0.0])
    for m in tunes:
        out[f"lim_{m}"] = text[(m, ts.CONCLUSIONS[4])]
        out[f"removes_{m}"] = text[(m, ts.CONCLUSIONS[2])]
        out[f"quasi_{m}"] = text[(m, ts.CONCLUSIONS[3])]
    return out


def cost_ratio_text(costs: pd.DataFrame) -> str:
    """The cost table's last column in words (``"tuning 1.5, criticality 0.68, ..."``)."""
    return ", ".join(f"{part} {v:.2g}" for part, v in costs["string / 5-state per state"].items())



def resolution_text(quality: str = "book") -> str:
    """The chapter's resolution at ``quality`` in words (its linear scans, cycle meshes and LIM maps), as
    plain text (it is glued as text, where TeX would stay unrendered)."""
    res, Q, P = ts.PRESETS[quality], integrity.QUALITY[quality], integrity.QUALITY["paper"]
    cyc = lc.preset(quality)
    return (f"linear scans on {res['n_V']} speeds (ends solved by Brent's method); cycle branches by collocation on "
            f"{cyc.ntst} mesh intervals of {cyc.ncol} points (chapter 4's); LIM maps with the DynIn-compatible estimator, {Q.n_runs} runs "
            f"per cell, final time {Q.t_final:g}, slow transients returning, the string tyre's and the "
            f"rigid wheel's on {res['lim_V']} × {res['lim_k_nl']} cells (the paper's wheel on chapter 6's "
            f"{Q.n_V} × {Q.n_k_nl} per panel; {P.n_V} × {P.n_k_nl} at paper quality)")


def claim_rows(verdicts: list[dict]) -> list[dict]:
    """The chapter's claims, one per verdict of :func:`~shimmylib.analyses.tyre_study.conclusions`, as
    keyword arguments of :meth:`shimmylib.compendium.results.Recorder.claim` (after the section): the
    LIM conclusion as its two halves (:data:`~shimmylib.analyses.tyre_study.LIM_HALVES`), as the
    chapter's table shows it; a paper-wheel LIM half that does not hold has the cause
    ``global-stability``."""
    note = "the paper's conclusion tested on another wheel model (tyre_study.conclusions)"
    rows = []
    for c in verdicts:
        parts = [(c["conclusion"], c["verdict"], c["numbers"])] if "halves" not in c else \
            [(half, verdict, f"{cell}; {c['numbers']}") for half, (verdict, cell) in c["halves"].items()]
        for conclusion, verdict, ours in parts:
            agrees = verdict.holds
            rows.append({"quantity": f"{c['model']}: {conclusion}", "paper": None, "ours": ours, "agrees": agrees,
                         "note": note + ("; not applicable" if verdict is Verdict.NOT_APPLICABLE else ""),
                         "beyond_paper": True,
                         "cause": "global-stability" if "halves" in c and c["model"] == "paper" and agrees is False
                         else ""})
    return rows
