"""The reproduction page: every recorded claim once, tallied, and the differences grouped by cause.

:class:`ReproductionPage` reads the claims the chapters recorded (:func:`results.load_claims`) and
sorts each into one of four kinds:

- *agree* and *differ*: a statement of the paper, with our verdict;
- *check*: a diagnostic of ours (``Claim.check``), such as a model variant that explains a
  difference or two methods compared; shown apart, never counted as an agreement;
- *beyond*: a result the paper does not state (``Claim.beyond_paper``).

A statement of the paper checked in two chapters (the same paper number and the same computed value,
see :func:`merge_repeated`) is one claim: it is counted once and shown once, with a link to each
chapter. The recording call is the one place that says what a claim is: ``rec.claim(..., check=True)``
for a check, ``rec.claim(..., cause="<key>")`` for the :class:`Cause` in :data:`CAUSES` that a
difference is filed under; a check names the cause it explains, a result beyond the paper one it bears
on (its row links to that cause). A difference with no cause is shown under "cause not filed"; a key
that :data:`CAUSES` lacks is an error (:func:`claims_frame`).

The page's HTML (:meth:`ReproductionPage.tally_html` and the other ``*_html`` methods) links each row
to the cell that recorded it, through the anchor :func:`results.claim_anchor` gives and
:data:`CHAPTER_PAGE`, the one place that says where chapter pages live. Numeric claims get a relative
difference; notes become numbered footnotes, each distinct note once. The tables are readable at a
1000 px window and, through a stacked layout, at phone width.
"""

from __future__ import annotations

import html
import math
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import pandas as pd

from .results import load_claims, results_dir, tolerance_text

__all__ = ["CHAPTER_PAGE", "Cause", "CAUSES", "SECTION_TITLES", "chapter_box", "chapter_link", "claims_frame",
           "merge_repeated", "relative_difference", "ReproductionPage"]

#: Where a chapter page lives, relative to the reproduction page (the book serves the notebooks from
#: ``book/notebooks -> ../notebooks``); ``{notebook}`` is the notebook's name without ``.ipynb``.
CHAPTER_PAGE = "../notebooks/{notebook}.html"

#: Short topic of each section of the paper, for the tally.
SECTION_TITLES = {
    "3.1": "stability of the wheel",
    "3.2": "bifurcations of the wheel",
    "4.1": "tuning the absorber",
    "4.2": "Hopf criticality with the absorber",
    "4.3": "global behaviour with the absorber",
}


@dataclass(frozen=True)
class Cause:
    """A reason shared by one or more differences with the paper.

    ``key`` is what a recording call names (``rec.claim(..., cause=key)``); ``chapter`` is the
    notebook (name without ``.ipynb``) where the cause is explained, "" for none. ``explanation`` is
    our reading of the evidence, in words: the numbers are the claims' own.
    """

    key: str
    title: str
    explanation: str
    chapter: str


#: The causes of the differences, in the order the page shows them (by section of the paper).
CAUSES = (
    Cause("fig3a-sign", "No subcritical stretch on the wheel's boundary (paper Fig. 3a)",
          "Our rho is negative along the whole stability boundary of the wheel alone, so there is no "
          "Bautin point. The least negative point is confirmed supercritical by shooting for the stable "
          "cycle, and the variant with the relaxation length frozen (next cause) gives no positive "
          "stretch either. What produced the paper's subcritical region is not known.",
          "02_hopf_analysis"),
    Cause("rounded-optimum", "The printed optimum is rounded across a jump",
          "The v_max optimum lies on the edge where a thin unstable interval near V = 9 vanishes. The "
          "tuning the paper prints, rounded to four digits, lies just on the unstable side of that edge "
          "in our model, so sup U there is the end of the thin interval. On the good side of the edge "
          "we find the paper's v_max and its tuning (agreements of 4.1).",
          "03_nltva_tuning"),
    Cause("flat-c_a", "v_min is flat in c_a at its optimum",
          "Along the jump boundary where v_min is largest the objective hardly changes with c_a, so the "
          "optimal c_a, and zeta_a with it, is poorly determined. The optimal v_min, k_a and gamma agree.",
          "03_nltva_tuning"),
    Cause("relaxation-length", "Relaxation length in the normal form",
          "The slopes of rho in k_nl, which come from the absorber's cubic spring, match the paper's. "
          "The constant parts, which come from the tyre, are a few per cent lower, and the thresholds "
          "move with them. Holding the relaxation length at sigma0 in the cubic terms, instead of "
          "letting it shrink with slip as Eq. (1) states, reproduces the paper's numbers (the checks "
          "below); our results keep Eq. (1) as written.",
          "02_hopf_analysis"),
    Cause("torus-where-stable", "A torus where the straight run is stable",
          "The Neimark-Sacker locus crosses the upper stability boundary, so for a small range of "
          "softening a torus is born at speeds where the straight run is still linearly stable, and "
          "simulation finds it persisting there next to the stable equilibrium. The paper places every "
          "quasiperiodic motion inside the unstable range.",
          "05_quasiperiodicity"),
    Cause("torus-amplitude", "Amplitude of the quasiperiodic motion",
          "For some softening the largest |psi| on a torus exceeds that of the unstable cycle at the same "
          "speed by more than the bound fixed before the run (the note says where). Against the stable "
          "cycle next to the torus range the ratio is larger still.",
          "05_quasiperiodicity"),
    Cause("global-stability", "Global stability at large softening (paper Fig. 10)",
          "The paper finds the straight run practically globally stable for a small softening, and a LIM "
          "that falls at large softening only because of static equilibria. In our maps the LIM does not "
          "reach the edge of the phase-space box at every speed for any softening computed, and at the "
          "strongest softenings some runs stay on a sustained oscillation: another attractor.",
          "06_integrity"),
)

#: How a row that is not a difference refers to the cause its recording call names, when the page
#: shows that cause: a check explains it, a result beyond the paper bears on it.
_CAUSE_WORD = {"check": "explains", "beyond": "see"}

_UNFILED = Cause("", "Cause not filed", "No cause is filed for these differences yet; each note says "
                 "what the chapter found.", "")


def chapter_link(notebook: str, anchor: str = "") -> str:
    """URL of a chapter page (and a claim's anchor in it), relative to the reproduction page."""
    return CHAPTER_PAGE.format(notebook=notebook) + (f"#{anchor}" if anchor else "")


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


def relative_difference(paper, ours) -> float:
    """``(ours - paper) / |paper|`` for two numbers; NaN if either is not a number or paper is 0."""
    if not (_is_number(paper) and _is_number(ours)) or paper == 0:
        return math.nan
    return (ours - paper) / abs(paper)


def _kind(row: dict) -> str:
    if row["beyond_paper"]:
        return "beyond"
    if row["check"]:
        return "check"
    return "agree" if row["verdict"] else "differ"


def _check_causes(rows: list[dict]) -> None:
    """Raise ValueError naming every claim whose ``cause`` is not a key of :data:`CAUSES`."""
    known = {c.key for c in CAUSES}
    bad = [f"{r['notebook']}: {r['quantity']!r} names cause {r['cause']!r}" for r in rows
           if r["cause"] and r["cause"] not in known]
    if bad:
        raise ValueError("claims name causes that CAUSES lacks (known: " + ", ".join(sorted(known)) + "):\n  "
                         + "\n  ".join(bad))


def merge_repeated(frame: pd.DataFrame, rtol: float = 1e-9) -> pd.DataFrame:
    """One row per distinct statement of the paper.

    Two rows of kind agree/differ are the same statement when both are numeric, the paper's numbers
    are equal and ours agree to ``rtol`` (the same quantity computed in two chapters, such as the
    wheel-alone range in sections 3.1 and 4.1). The first by section and chapter is kept; ``also``
    lists the ``(notebook, anchor)`` of the others, and the kept row differs if any of them does.
    """
    frame = frame.copy()
    frame["also"] = [[] for _ in range(len(frame))]
    keep = []
    for i, row in frame.iterrows():
        twin = next((j for j in keep if _same_statement(frame.loc[j], row, rtol)), None)
        if twin is None:
            keep.append(i)
            continue
        frame.at[twin, "also"] = frame.at[twin, "also"] + [(row["notebook"], row["anchor"])]
        if row["kind"] == "differ":
            frame.at[twin, "kind"] = "differ"
            frame.at[twin, "cause"] = frame.at[twin, "cause"] or row["cause"]
    return frame.loc[keep].reset_index(drop=True)


def _same_statement(a: pd.Series, b: pd.Series, rtol: float) -> bool:
    paper_kinds = {"agree", "differ"}
    return (a["kind"] in paper_kinds and b["kind"] in paper_kinds and a["notebook"] != b["notebook"]
            and a["numeric"] and b["numeric"] and a["paper"] == b["paper"]
            and math.isclose(a["ours"], b["ours"], rel_tol=rtol, abs_tol=0.0))


def claims_frame(directory: Path | str | None = None) -> pd.DataFrame:
    """Every recorded claim once, as a DataFrame ordered by section and chapter.

    Columns: the :class:`~shimmylib.compendium.results.Claim` fields, ``notebook``, ``verdict``,
    ``anchor``, ``kind`` ("agree", "differ", "check", "beyond"), ``cause`` (the :class:`Cause` key the
    recording call named; "" when none), ``numeric`` (both values numbers), ``rel_diff``
    (:func:`relative_difference`), ``tolerance`` (text) and ``also`` (see :func:`merge_repeated`).
    Raises FileNotFoundError without claims, ValueError for a cause key that :data:`CAUSES` lacks.
    """
    rows = load_claims(directory)
    if not rows:
        raise FileNotFoundError(f"no recorded claims in {directory or results_dir()}: run the notebooks first")
    _check_causes(rows)
    for row in rows:
        row["kind"] = _kind(row)
        row["numeric"] = _is_number(row["paper"]) and _is_number(row["ours"])
        row["rel_diff"] = relative_difference(row["paper"], row["ours"])
        row["tolerance"] = tolerance_text(row)
    frame = pd.DataFrame(rows).sort_values(["section", "notebook"], kind="stable").reset_index(drop=True)
    return merge_repeated(frame)


# ----------------------------------------------------------------------------------- formatting
_GREEK = {"alpha": "α", "gamma": "γ", "zeta": "ζ", "rho": "ρ", "sigma": "σ", "psi": "ψ", "phi": "φ",
          "omega": "ω", "lambda": "λ", "Delta": "Δ"}
_GREEK_WORD = re.compile(r"\b(" + "|".join(_GREEK) + r")(0|_[A-Za-z0-9]+)?\b")
_SUBSCRIPT = re.compile(r"\b([A-Za-z])_(nl|max|min|a|z|cr|V|[0-9])\b")


def _greek(m: re.Match) -> str:
    """A Greek name with its suffix as HTML: psi -> ψ, sigma0 -> σ<sub>0</sub>, psi_dot -> ψ̇."""
    letter, suffix = _GREEK[m[1]], m[2] or ""
    if suffix == "_dot":
        return f"<i>{letter}\u0307</i>"
    return f"<i>{letter}</i>" + (f"<sub>{suffix.lstrip('_')}</sub>" if suffix else "")


def _symbols(text: str) -> str:
    """Escape ``text`` for HTML and write the paper's symbols in it as symbols (k_nl -> k<sub>nl</sub>)."""
    out = html.escape(str(text), quote=False)
    out = _GREEK_WORD.sub(_greek, out)
    return _SUBSCRIPT.sub(lambda m: f"<i>{m[1]}</i><sub>{m[2]}</sub>", out)


def _number(x) -> str:
    if not _is_number(x):
        return _symbols(x)
    return f"{x:.6g}".replace("-", "−")


def _percent(d: float) -> str:
    """A relative difference as a signed percentage with two significant digits ("+0.12 %")."""
    if math.isnan(d):
        return ""
    if abs(d) < 5e-6:
        return "0 %"
    p = 100 * d
    text = f"{p:+.0f}" if abs(p) >= 99.5 else f"{float(f'{p:.2g}'):+g}"
    return f"{text} %".replace("-", "−")


def _tolerance(row: pd.Series) -> str:
    """The tolerance, short: "0.5 %" (relative), "±0.05" (absolute), or the words of :func:`tolerance_text`."""
    if row["rel_tol"] and not row["abs_tol"]:
        return f"{row['rel_tol'] * 100:g} %"
    if row["abs_tol"] and not row["rel_tol"]:
        return f"±{row['abs_tol']:g}"
    return row["tolerance"]


_CSS = """<style>
.repro table { width: 100%; border-collapse: collapse; font-size: 0.9em; margin: 0.3em 0 1.2em; }
.repro th, .repro td { text-align: left; vertical-align: top; padding: 0.3em 0.45em;
  border-bottom: 1px solid var(--pst-color-border, #ccc); overflow-wrap: break-word; }
.repro table.tally td:first-child { white-space: nowrap; }
.repro th { font-weight: 600; }
.repro td.num, .repro th.num { text-align: right; white-space: nowrap; }
.repro .muted, .repro .tol { color: var(--pst-color-text-muted, #666); font-size: 0.85em; }
.repro .tol { display: block; }
.repro .differ { color: var(--pst-color-danger, #b71c1c); font-weight: 600; }
.repro .cause { margin: 1em 0 0.2em; }
.repro ol.notes { font-size: 0.85em; padding-left: 2em; }
.repro ol.notes li { margin-bottom: 0.35em; }
@media (max-width: 640px) {
  .repro table.claims, .repro table.claims tbody { display: block; width: 100%; }
  .repro table.claims thead, .repro table.claims colgroup { display: none; }
  .repro table.claims tr { display: block; padding: 0.35em 0;
    border-bottom: 1px solid var(--pst-color-border, #ccc); }
  .repro table.claims td { display: inline-block; border: none; padding: 0.1em 0.6em 0.1em 0; }
  .repro table.claims td.claim { display: block; }
  .repro table.claims td.text { display: block; }
  .repro table.claims td[data-label]::before { content: attr(data-label) " "; font-weight: 600;
    color: var(--pst-color-text-muted, #666); font-size: 0.85em; }
  .repro .tol { display: inline; }
  .repro table.tally { font-size: 0.8em; }
  .repro table.tally th, .repro table.tally td { padding: 0.25em 0.25em; }
}
</style>"""


class ReproductionPage:
    """The reproduction page over a folder of recorded claims (default :func:`results.results_dir`).

    ``frame`` is :func:`claims_frame`. The ``*_html`` methods return HTML strings for
    :class:`IPython.display.HTML`; footnotes are numbered in the order the page shows its parts
    (differences by cause, agreements by section, checks, beyond the paper).
    """

    def __init__(self, directory: Path | str | None = None):
        self.frame = claims_frame(directory)
        self.causes = self._causes()
        self.notes = self._number_notes()

    # ------------------------------------------------------------------------- data
    def _causes(self) -> list[tuple[str, Cause, pd.DataFrame]]:
        """(letter, cause, differing rows) for every cause with a difference, in page order."""
        differ = self.frame[self.frame.kind == "differ"]
        groups = []
        for cause in (*CAUSES, _UNFILED):  # claims_frame has refused keys CAUSES lacks
            rows = differ[differ.cause == cause.key]
            if len(rows):
                groups.append((chr(ord("A") + len(groups)), cause, rows))
        return groups

    def _parts(self) -> list[pd.DataFrame]:
        """The page's tables in display order (footnote numbering follows it)."""
        return ([rows for _, _, rows in self.causes]
                + [self.frame[(self.frame.kind == "agree") & (self.frame.section == s)] for s in self.sections()]
                + [self.frame[self.frame.kind == "check"], self.frame[self.frame.kind == "beyond"]])

    def _number_notes(self) -> dict[str, int]:
        notes: dict[str, int] = {}
        for part in self._parts():
            for note in part.note:
                if note and note not in notes:
                    notes[note] = len(notes) + 1
        return notes

    def sections(self) -> list[str]:
        """The sections with claims, in order."""
        return list(dict.fromkeys(self.frame.section))

    def tally(self) -> pd.DataFrame:
        """Per section: its topic and the number of distinct claims that agree, differ, are checks of
        ours, or go beyond the paper; a last row "all" sums them."""
        counts = pd.crosstab(self.frame.section, self.frame.kind).reindex(
            index=self.sections(), columns=["agree", "differ", "check", "beyond"], fill_value=0)
        counts.insert(0, "topic", [self._topic(s) for s in counts.index])
        counts.loc["all"] = ["", *counts[["agree", "differ", "check", "beyond"]].sum()]
        return counts.rename(columns={"check": "checks"}).rename_axis("section")

    def _topic(self, section: str) -> str:
        if section in SECTION_TITLES:
            return SECTION_TITLES[section]
        notebooks = self.frame.notebook[self.frame.section == section].unique()
        return ", ".join(re.sub(r"^\d+_", "", nb).replace("_", " ") for nb in notebooks)

    def cause_of(self, key: str) -> tuple[str, Cause] | None:
        """(letter, cause) of a cause key shown on the page, or None (also for "", no cause)."""
        return next(((letter, c) for letter, c, _ in self.causes if key and c.key == key), None)

    # ------------------------------------------------------------------------- HTML
    def tally_html(self) -> str:
        """The tally as a table (with the page's style sheet, so call it first)."""
        t = self.tally()
        head = "".join(f'<th class="num">{c}</th>' for c in ("agree", "differ", "checks", "beyond"))
        body = []
        for section, r in t.iterrows():
            cells = "".join(f'<td class="num{" differ" if c == "differ" and r[c] else ""}">{r[c]}</td>'
                            for c in ("agree", "differ", "checks", "beyond"))
            label = f"<strong>{section}</strong>" if section == "all" else section
            body.append(f"<tr><td>{label}</td><td>{_symbols(r['topic'])}</td>{cells}</tr>")
        return (f'{_CSS}<div class="repro"><table class="tally"><thead><tr><th>§</th><th>topic</th>{head}'
                f'</tr></thead><tbody>{"".join(body)}</tbody></table></div>')

    def differences_html(self) -> str:
        """Each cause (letter, title, explanation, chapter) followed by its differing claims."""
        if not self.causes:
            return '<div class="repro"><p>Every claim of the paper agrees with ours.</p></div>'
        blocks = []
        for letter, cause, rows in self.causes:
            where = (f' <a class="muted" href="{chapter_link(cause.chapter)}">ch. {_chapter(cause.chapter)}</a>'
                     if cause.chapter else "")
            key_anchor = f'<span id="cause-{cause.key}"></span>' if cause.key else ""
            blocks.append(f'<p class="cause" id="cause-{letter}">{key_anchor}<strong>{letter}. {_symbols(cause.title)}'
                          f'</strong> ({len(rows)})</p><p>{_symbols(cause.explanation)}{where}</p>'
                          + self._tables(rows, verdict=False))
        return f'<div class="repro">{"".join(blocks)}</div>'

    def agreements_html(self) -> str:
        """The claims that agree, one table per section."""
        blocks = []
        for s in self.sections():
            rows = self.frame[(self.frame.kind == "agree") & (self.frame.section == s)]
            if len(rows):
                blocks.append(f'<p class="cause"><strong>{s}</strong> {_symbols(self._topic(s))} ({len(rows)})</p>'
                              + self._tables(rows, verdict=False))
        return f'<div class="repro">{"".join(blocks)}</div>'

    def checks_html(self) -> str:
        """Our own diagnostics, with the cause each explains and their verdicts."""
        return self._kind_html("check", "No checks recorded.")

    def beyond_html(self) -> str:
        """Results beyond the paper, with the verdict of our own test where there is one."""
        return self._kind_html("beyond", "No results beyond the paper are recorded yet.")

    def _kind_html(self, kind: str, empty: str) -> str:
        rows = self.frame[self.frame.kind == kind]
        return f'<div class="repro">{self._tables(rows, verdict=True) if len(rows) else f"<p>{empty}</p>"}</div>'

    def notes_html(self) -> str:
        """The numbered notes."""
        items = "".join(f'<li id="note-{n}">{_symbols(text)}</li>' for text, n in self.notes.items())
        return f'<div class="repro"><ol class="notes">{items}</ol></div>' if items else ""

    def landing_html(self, page: str = "notebooks/reproduction.html") -> str:
        """The tally and the summary for another page (the book's landing page): every link points to
        ``page``, the reproduction page's URL relative to that page."""
        return (self.tally_html() + self.summary_html(page)
                + f'<div class="repro"><p><a href="{html.escape(page)}">Every claim, with its evidence</a></p></div>')

    def summary_html(self, page: str = "") -> str:
        """The page's findings in a few sentences, with the counts; links to the causes go to
        ``page`` (the reproduction page's URL, "" on the page itself)."""
        t = self.tally().loc["all"]
        n_paper = t["agree"] + t["differ"]
        filed = [(letter, c, rows) for letter, c, rows in self.causes if c.key]
        unfiled = sum(len(rows) for _, c, rows in self.causes if not c.key)
        causes = "; ".join(f'<a href="{html.escape(page)}#cause-{letter}">{letter}</a>: {_symbols(c.title)} ({len(rows)})'
                           for letter, c, rows in filed)
        repeated = sum(len(a) for a in self.frame.also)
        parts = [f"The chapters record <strong>{n_paper}</strong> distinct statements of the paper: "
                 f"<strong>{t['agree']}</strong> agree with ours and <strong>{t['differ']}</strong> differ."]
        if causes:
            parts.append(f"They have {_count(len(filed), 'cause', 'causes')}: {causes}.")
        if unfiled:
            parts.append(f"{_count(unfiled, 'difference has', 'differences have')} no cause filed yet.")
        if repeated:
            parts.append(f"{_count(repeated, 'statement is', 'statements are')} checked in a second chapter "
                         "and counted once.")
        parts.append(f"{_count(t['checks'], 'row is a check', 'rows are checks')} of our own (not counted), and "
                     f"{_count(t['beyond'], 'result goes', 'results go')} beyond the paper.")
        return f'<div class="repro"><p>{" ".join(parts)}</p></div>'

    def _tables(self, rows: pd.DataFrame, verdict: bool) -> str:
        numeric, text = rows[rows.numeric], rows[~rows.numeric]
        out = ""
        if len(numeric):
            head = ('<th>claim</th><th class="num">paper</th><th class="num">ours</th>'
                    '<th class="num">Δ <span class="muted">(tol.)</span></th>' + ("<th>✓</th>" if verdict else ""))
            body = "".join(
                f'<tr><td class="claim">{self._claim_cell(r)}</td>'
                f'<td class="num" data-label="paper">{_number(r["paper"])}</td>'
                f'<td class="num" data-label="ours">{_number(r["ours"])}</td>'
                f'<td class="num{" differ" if r["kind"] == "differ" else ""}" data-label="Δ">'
                f'{_percent(r["rel_diff"])} <span class="tol">({_tolerance(r)})</span></td>'
                + (self._verdict_cell(r) if verdict else "") + "</tr>"
                for _, r in numeric.iterrows())
            out += f'<table class="claims"><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>'
        if len(text):
            paper = any(p is not None for p in text.paper)  # no paper column where the paper states none
            head = ("<th>claim</th>" + ("<th>paper</th>" if paper else "") + "<th>ours</th>"
                    + ("<th>✓</th>" if verdict else ""))
            body = "".join(
                f'<tr><td class="claim">{self._claim_cell(r)}</td>'
                + (f'<td class="text" data-label="paper">{"—" if r["paper"] is None else _number(r["paper"])}</td>'
                   if paper else "")
                + f'<td class="text" data-label="ours">{_number(r["ours"])}</td>'
                + (self._verdict_cell(r) if verdict else "") + "</tr>"
                for _, r in text.iterrows())
            widths = '<col style="width:48%"><col style="width:21%">' if paper else '<col style="width:55%">'
            out += (f'<table class="claims text"><colgroup>{widths}<col></colgroup>'
                    f'<thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>')
        return out

    def _claim_cell(self, r: pd.Series) -> str:
        links = [f'<a href="{chapter_link(r["notebook"], r["anchor"])}">{_symbols(r["quantity"])}</a>']
        if r["note"]:
            n = self.notes[r["note"]]
            links.append(f'<sup><a href="#note-{n}">{n}</a></sup>')
        chapters = [f'<a href="{chapter_link(r["notebook"], r["anchor"])}">ch. {_chapter(r["notebook"])}</a>']
        chapters += [f'<a href="{chapter_link(nb, anchor)}">{_chapter(nb)}</a>' for nb, anchor in r["also"]]
        extra = ""
        if r["kind"] in _CAUSE_WORD and (shown := self.cause_of(r["cause"])):
            extra = f', {_CAUSE_WORD[r["kind"]]} <a href="#cause-{shown[0]}">{shown[0]}</a>'
        return f'{"".join(links)} <span class="muted">({", ".join(chapters)}{extra})</span>'

    @staticmethod
    def _verdict_cell(r: pd.Series) -> str:
        mark = {True: "✓", False: '<span class="differ">✗</span>'}.get(r["verdict"], "—")
        return f'<td data-label="✓">{mark}</td>'


def _count(n: int, one: str, many: str) -> str:
    return f"{n} {one if n == 1 else many}"


def _chapter(notebook: str) -> str:
    """The chapter number of a notebook name ("02_hopf_analysis" -> "2"), or the name itself."""
    m = re.match(r"(\d+)_", notebook)
    return str(int(m[1])) if m else notebook


_BOX_CSS = """<style>
.chapter-box { border-left: 4px solid var(--pst-color-primary, #0a7d91); padding: 0.4em 0.8em;
  margin: 0.6em 0 1em; background: var(--pst-color-surface, #f5f7f9); }
.chapter-box .differ { color: var(--pst-color-danger, #b71c1c); font-weight: 600; }
</style>"""


def chapter_box(claims: Sequence, paper_figures: Sequence[str] = (), page: str = "reproduction.html") -> str:
    """A chapter's verdict in one line of HTML: the paper figures it redraws, how many of the
    paper's statements it checks agree and differ, the cause of each difference, and how many of
    its results go beyond the paper.

    Parameters
    ----------
    claims : the chapter's recorded claims (``Recorder.claims``: :class:`~.results.Claim` objects);
        checks of our own and results beyond the paper are not counted.
    paper_figures : the labels of the paper figures the chapter redraws ("2a", "8b"), in order.
    page : URL of the reproduction page relative to the chapter; each cause links to its anchor
        there (``#cause-<key>``), "cause not filed" to the page.

    Returns
    -------
    str : a ``<div class="chapter-box">`` (with its style sheet) for :class:`IPython.display.HTML`.
    """
    if isinstance(paper_figures, str):
        raise TypeError("paper_figures must be a sequence of figure labels, not one string")
    known = {c.key: c for c in CAUSES}
    statements = [c for c in claims if not c.check and not c.beyond_paper]
    agree = sum(1 for c in statements if c.verdict())
    differ = [c for c in statements if not c.verdict()]
    unknown = sorted({c.cause for c in differ if c.cause and c.cause not in known})
    if unknown:
        raise ValueError(f"claims name causes that CAUSES lacks: {', '.join(unknown)}")
    parts = []
    if paper_figures:
        word = "Fig." if len(paper_figures) == 1 else "Figs."
        parts.append(f"<strong>Redraws</strong> paper {word} {html.escape(', '.join(paper_figures))}.")
    else:
        parts.append("<strong>Redraws</strong> no figure of the paper.")
    if statements:
        text = (f"<strong>{_count(len(statements), 'statement', 'statements')} of the paper</strong>: "
                f"{_count(agree, 'agrees', 'agree')}")
        if differ:
            causes = dict.fromkeys(c.cause for c in differ)  # in order, each once
            why = "; ".join(
                f'<a href="{html.escape(page)}#cause-{key}">{_symbols(known[key].title)}</a>' if key
                else f'<a href="{html.escape(page)}">cause not filed</a>' for key in causes)
            text += f', <span class="differ">{_count(len(differ), "differs", "differ")}</span> ({why})'
        parts.append(text + ".")
    else:
        parts.append("No statement of the paper is checked here.")
    beyond = sum(1 for c in claims if c.beyond_paper)
    if beyond:
        parts.append(f"{_count(beyond, 'result goes', 'results go')} beyond the paper.")
    parts.append(f'<a href="{html.escape(page)}">Reproduction page</a>.')
    return f'{_BOX_CSS}<div class="chapter-box">{" ".join(parts)}</div>'
