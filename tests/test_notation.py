"""One notation for the paper's symbols across the book: the cubic stiffness is typeset
``k_\\mathrm{nl}`` (an upright subscript, as the paper prints it) in every notebook's prose, captions and
code, and in every string the library draws into a figure or writes into a table."""

import json
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
#: Spellings of k_nl that break the one style: an italic TeX subscript (also doubled in an f-string) or
#: Unicode subscript letters beside MathJax.
OTHER_SPELLINGS = re.compile(r"k_\{\{?nl\}\}?|kₙₗ|ₙₗ")


def other_spellings(text: str) -> list[str]:
    """The spellings of ``k_nl`` in ``text`` that are not ``k_\\mathrm{nl}``."""
    return OTHER_SPELLINGS.findall(text)


def _notebook_text(path: Path) -> str:
    """Every cell's source and metadata (captions live there) of a notebook, outputs excluded."""
    nb = json.loads(path.read_text(encoding="utf-8"))
    return "\n".join("".join(c["source"]) + json.dumps(c.get("metadata", {}), ensure_ascii=False)
                     for c in nb["cells"])


@pytest.mark.parametrize("text, found", [(r"$k_{nl} = 0$", ["k_{nl}"]), ('f"$k_{{nl}}$"', ["k_{{nl}}"]),
                                         ("kₙₗ = 0", ["kₙₗ"]), (r"$k_\mathrm{nl}$, k_nl", [])])
def test_other_spellings_are_found(text, found):
    assert other_spellings(text) == found


@pytest.mark.parametrize("path", sorted((ROOT / "notebooks").glob("*.ipynb"))
                         + sorted((ROOT / "shimmylib" / "compendium").rglob("*.py")), ids=lambda p: p.name)
def test_the_cubic_stiffness_is_written_one_way(path):
    text = _notebook_text(path) if path.suffix == ".ipynb" else path.read_text(encoding="utf-8")
    assert not other_spellings(text), f"{path.relative_to(ROOT)}: write k_\\mathrm{{nl}}"
