"""What notebooks record for the reproduction page, and how the page reads it back.

Each executed notebook records *claims*: a number the paper states, the value we computed, and the
tolerance within which we call them in agreement. Claims are written to one JSON file per notebook
(``<results dir>/<notebook>.json``), atomically, so a half-written file is never read. The
reproduction page (:mod:`shimmylib.compendium.reproduction`) collects every file. Nothing on that
page is typed by hand.

Each claim is stored with its :meth:`Claim.verdict` (``"verdict"``), so that a reader without this
module (a sweep's results table, :func:`shimmylib.compendium.sweep.results_table`) has it;
:func:`load_claims` recomputes it and refuses a file whose stored verdict contradicts its fields.

When a claim is recorded inside a Jupyter kernel, the recording cell also gets a tiny invisible HTML
output, ``<span id="claim-...">`` (:func:`claim_anchor`), so that the reproduction page can link each
row to the cell that made it.

The results directory is ``$SHIMMYLIB_RESULTS`` if set, else ``./results``.
"""

from __future__ import annotations

import enum
import hashlib
import json
import math
import os
import re
from dataclasses import asdict, dataclass, fields
from pathlib import Path

from ..engines.intervals import IntervalSet
from ..runtime.cache import atomic_write_text

__all__ = ["Claim", "Recorder", "results_dir", "claim_anchor", "load_claims", "tolerance_text"]


def results_dir() -> Path:
    """Directory holding the recorded claims (``$SHIMMYLIB_RESULTS`` or ``./results``)."""
    return Path(os.environ.get("SHIMMYLIB_RESULTS", "results"))


@dataclass(frozen=True)
class Claim:
    """One statement of the paper (or of ours), checked.

    Attributes
    ----------
    section
        The paper's section the claim belongs to (``"4.1"``), or any label for claims beyond it.
    quantity
        What is compared, unique within a notebook (recording the same quantity again replaces it).
    paper, ours
        The paper's value and ours; numbers, or text for a qualitative claim.
    rel_tol, abs_tol
        Agreement as in :func:`math.isclose` when both values are numbers.
    agrees
        An explicit verdict (from a computed test); required when a value is not a number.
    note
        What we found and where the evidence is; the reproduction page shows it as a footnote.
    beyond_paper
        A result the paper does not state (another tyre model, a wider range). ``paper`` is
        then None, or a number of the paper given for comparison. Such claims are tallied on their
        own, never as agreements or differences with the paper; ``agrees``, if given, is the verdict
        of our own test, and with ``paper`` None and no ``agrees`` there is no verdict (None).
    check
        A diagnostic of ours, not a statement of the paper: the explanation of a difference (a
        model variant that reproduces the paper's number) or a cross-check between two methods. Shown
        apart as a check and never counted as an agreement.
    cause
        The key of the cause (in :data:`shimmylib.compendium.reproduction.CAUSES`) this claim is
        filed under on the reproduction page when it differs, or, for a ``check``, the cause it
        explains; empty for none (a difference is then shown as "cause not filed"). The recording call
        is the only place that files a claim; the page refuses a key that ``CAUSES`` lacks.
    """

    section: str
    quantity: str
    paper: float | str | None
    ours: float | str | None
    rel_tol: float = 0.0
    abs_tol: float = 0.0
    agrees: bool | None = None
    note: str = ""
    beyond_paper: bool = False
    check: bool = False
    cause: str = ""

    def verdict(self) -> bool | None:
        """Whether ours agrees with the paper (or passes our own test); None only for a claim
        ``beyond_paper`` with nothing to compare with. Raises ValueError for an ill-formed claim."""
        if self.agrees is not None:
            return bool(self.agrees)
        if self.beyond_paper and self.paper is None:
            return None
        if not isinstance(self.paper, (int, float)) or not isinstance(self.ours, (int, float)):
            raise ValueError(f"claim {self.quantity!r}: numeric values or an explicit verdict needed")
        if not math.isfinite(self.ours):
            return False
        return math.isclose(self.ours, self.paper, rel_tol=self.rel_tol, abs_tol=self.abs_tol)


def claim_anchor(quantity: str) -> str:
    """The HTML id of a claim's recording cell: ``claim-<slug>-<hash>``, stable for a given ``quantity``.

    >>> claim_anchor("k_nl = 0: left fold of cycles V")
    'claim-k-nl-0-left-fold-of-cycles-v-5d9635'
    """
    slug = re.sub(r"[^a-z0-9]+", "-", quantity.lower()).strip("-")[:48].rstrip("-")
    return f"claim-{slug}-{hashlib.sha1(quantity.encode()).hexdigest()[:6]}"


class Recorder:
    """Collects the claims of one notebook and writes them on every :meth:`claim` call.

    >>> import tempfile
    >>> rec = Recorder("01_wheel_stability", directory=tempfile.mkdtemp())
    >>> rec.claim("3.1", "lower end of the unstable range", paper=0.225, ours=0.2247, rel_tol=5e-3).verdict()
    True
    """

    def __init__(self, notebook: str, directory: Path | str | None = None):
        self.notebook = notebook
        self.path = Path(directory or results_dir()) / f"{notebook}.json"
        self.claims: list[Claim] = []
        self.values: dict[str, object] = {}

    def claim(self, section: str, quantity: str, paper, ours, *, rel_tol: float = 0.0,
              abs_tol: float = 0.0, agrees: bool | None = None, note: str = "",
              beyond_paper: bool = False, check: bool = False, cause: str = "") -> Claim:
        """Record (or replace, by ``quantity``) one claim and return it with its verdict checked.

        The fields are those of :class:`Claim`. In a Jupyter kernel the cell also gets the claim's
        anchor (an empty ``<span>`` with the id :func:`claim_anchor` gives).
        """
        c = Claim(section, quantity, _plain(paper), _plain(ours), rel_tol, abs_tol,
                  None if agrees is None else bool(agrees), note, bool(beyond_paper), bool(check), cause)
        c.verdict()  # fail now, in the notebook, if the claim is ill-formed
        self.claims = [k for k in self.claims if k.quantity != quantity] + [c]
        self._write()
        _emit_anchor(claim_anchor(quantity))
        return c

    def value(self, name: str, value) -> None:
        """Record a named value (not a paper claim) for other pages or sweeps to read."""
        self.values[name] = _plain(value)
        self._write()

    def _write(self) -> None:
        payload = {"notebook": self.notebook, "claims": [asdict(c) | {"verdict": c.verdict()}
                                                         for c in self.claims],
                   "values": self.values}
        atomic_write_text(self.path, json.dumps(payload, indent=1, sort_keys=True))


def _emit_anchor(anchor: str) -> None:
    """Display ``<span id=anchor>`` as an HTML-only output, in a Jupyter kernel only (else nothing)."""
    try:
        from IPython import get_ipython
        from IPython.display import publish_display_data
    except ImportError:  # pragma: no cover - IPython is part of the notebook environment
        return
    if getattr(get_ipython(), "kernel", None) is not None:
        publish_display_data({"text/html": f'<span id="{anchor}"></span>'})


def _plain(x):
    """Convert NumPy scalars to Python numbers, enum members to their name and interval sets to
    lists of ``[lo, hi]`` pairs (in dicts too), for JSON.

    >>> import enum, numpy as np
    >>> _plain(np.float64(0.5)), _plain(enum.Enum("Kind", "JUMP EDGE").EDGE), _plain("jump")
    (0.5, 'EDGE', 'jump')
    >>> _plain({"0.0": IntervalSet([(1.0, 2.0)])})
    {'0.0': [[1.0, 2.0]]}
    """
    if isinstance(x, enum.Enum):
        return x.name
    if isinstance(x, IntervalSet):
        return [list(piece) for piece in x]
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if hasattr(x, "item") and getattr(x, "shape", None) == ():
        return x.item()
    return x


_CLAIM_FIELDS = [f.name for f in fields(Claim)]


def load_claims(directory: Path | str | None = None) -> list[dict]:
    """Every recorded claim, each a dict with the :class:`Claim` fields plus ``notebook``, ``verdict``
    (:meth:`Claim.verdict`) and ``anchor``.

    Files written before a field existed are read with that field's default (``beyond_paper`` and
    ``check`` False, ``cause`` empty), and without a stored ``"verdict"``; other keys that are not
    fields are dropped. Raises ValueError, naming the file and the claim, for a claim that lacks a
    required field or whose stored verdict is not the one its fields give (a file edited by hand, or
    written under another rule).
    """
    rows = []
    for path in sorted(Path(directory or results_dir()).glob("*.json")):
        data = json.loads(path.read_text())
        for c in data.get("claims", []):
            try:
                claim = Claim(**{k: c[k] for k in _CLAIM_FIELDS if k in c})
            except TypeError as err:
                raise ValueError(f"{path}: a claim lacks a required field ({err})") from None
            verdict = claim.verdict()
            if "verdict" in c and c["verdict"] != verdict:
                raise ValueError(f"{path}: claim {claim.quantity!r} stores verdict {c['verdict']!r}, but its "
                                 f"values and tolerances give {verdict!r}")
            rows.append(asdict(claim) | {"notebook": data["notebook"], "verdict": verdict,
                                         "anchor": claim_anchor(claim.quantity)})
    return rows


def tolerance_text(row: dict) -> str:
    """The tolerance of a claim (a :func:`load_claims` row) in words: "0.5% rel.", "qualitative", ..."""
    if row.get("agrees") is not None and not row.get("rel_tol") and not row.get("abs_tol"):
        return "qualitative"
    if not isinstance(row.get("paper"), (int, float)):
        return ""
    parts = []
    if row.get("rel_tol"):
        parts.append(f"{row['rel_tol']:.1%} rel.")
    if row.get("abs_tol"):
        parts.append(f"{row['abs_tol']:g} abs.")
    return " or ".join(parts) or "exact"
