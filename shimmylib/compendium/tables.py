"""The book's tables: significant digits, the paper's symbols, words for flags, nothing truncated.

:func:`book_table` turns a :class:`pandas.DataFrame` into a Markdown table for the chapters: the
book renders it as MyST, so ``$k_\\mathrm{nl}$`` in a header or a cell is typeset by MathJax, the
theme pads its cells and lets a wide table scroll inside its column instead of being cut (at phone
width too), and no cell is shortened with "..." as pandas' HTML display does past 50 characters.
:func:`notation` writes the library's names of the paper's quantities (``k_nl``, ``c_a``, ``V_H``,
``l1``) as the paper writes them.
"""

from __future__ import annotations

import enum
import math
import numbers
import re

import numpy as np
import pandas as pd
from IPython.display import Markdown

__all__ = ["SYMBOLS", "INDEX_DIGITS", "notation", "cell_text", "BookTable", "book_table"]

#: Significant digits of an index value (it names a row, such as a k_nl of the grid): all it has.
INDEX_DIGITS = 6

#: The library's names of the paper's quantities and their symbols (MathJax).
SYMBOLS = {
    "k_nl": r"k_\mathrm{nl}", "k_a": "k_a", "c_a": "c_a", "I_a": "I_a", "I_z": "I_z",
    "c_psi": r"c_\psi", "k_psi": r"k_\psi", "sigma0": r"\sigma_0", "sigma": r"\sigma",
    "v_max": r"v_{\max}", "v_min": r"v_{\min}", "V_H": "V_H", "V": "V", "e": "e",
    "gamma": r"\gamma", "zeta_a": r"\zeta_a", "omega": r"\omega", "l1": r"\ell_1", "rho": r"\rho",
    "psi": r"\psi", "phi": r"\varphi", "alpha": r"\alpha", "t_final": r"t_\mathrm{final}",
}
# longest names first, so that k_nl is not read as k; a name stands alone (not inside a word)
_NAME = re.compile(r"(?<![\w$\\])(" + "|".join(sorted(map(re.escape, SYMBOLS), key=len, reverse=True))
                   + r")(\*?)(?![\w$])")


#: Names that keep their capital when an enum member is written in words (BAUTIN -> "Bautin").
_PROPER = {"bautin": "Bautin", "hopf": "Hopf", "neimark": "Neimark", "sacker": "Sacker"}


def notation(text: str) -> str:
    """``text`` with each library name of a paper quantity written as its symbol in ``$...$``.

    >>> notation("k_nl < -0.025")
    '$k_\\\\mathrm{nl}$ < -0.025'
    >>> notation("l1 (k_nl = 0), upwind1, V_H")
    '$\\\\ell_1$ ($k_\\\\mathrm{nl}$ = 0), upwind1, $V_H$'
    """
    if not isinstance(text, str):
        raise TypeError(f"text must be a str, got {type(text).__name__}")
    return _NAME.sub(lambda m: f"${SYMBOLS[m[1]]}{'^*' if m[2] else ''}$", text)


def cell_text(value, digits: int = 4) -> str:
    """One table cell as words: numbers to ``digits`` significant digits, booleans as yes/no, an
    enum member by its name in words (``REACHED_EQUILIBRIUM`` -> "reached equilibrium"), a missing
    value as "—", text through :func:`notation`; a "|" is escaped for Markdown."""
    if isinstance(digits, bool) or not isinstance(digits, int) or digits < 1:
        raise ValueError(f"digits must be a positive integer, got {digits!r}")
    if isinstance(value, (bool, np.bool_)):
        text = "yes" if value else "no"
    elif isinstance(value, enum.Enum):
        text = " ".join(_PROPER.get(w, w) for w in value.name.lower().split("_"))
    elif value is None or (isinstance(value, numbers.Real) and math.isnan(value)):
        text = "—"
    elif isinstance(value, numbers.Integral):
        text = str(int(value))
    elif isinstance(value, numbers.Real):
        text = "∞" if value == math.inf else "−∞" if value == -math.inf else f"{float(value):.{digits}g}"
    else:
        text = notation(str(value))
    return text.replace("|", r"\|")


class BookTable(Markdown):
    """A Markdown table whose plain-text form is the table itself (not an object repr), so that
    nbval's ``nbval-check-output`` compares its cells."""

    def __repr__(self) -> str:
        return self.data


def book_table(frame: pd.DataFrame, digits: int = 4, index: bool = True) -> BookTable:
    """``frame`` as a Markdown table for the book (see the module docstring).

    Parameters
    ----------
    frame : the table; its index (several levels for a MultiIndex) becomes the first columns when
        ``index`` is true and it is named or not a plain range.
    digits : significant digits of every number in the columns (4 tells c_a = 0.01393 from 0.01394);
        the index identifies rows (a k_nl of the grid, -0.05926) and keeps :data:`INDEX_DIGITS`.
    index : whether to show the index.

    Returns
    -------
    BookTable
        An :class:`IPython.display.Markdown` whose ``repr`` is the Markdown text.
    """
    if not isinstance(frame, pd.DataFrame):
        raise TypeError(f"frame must be a pandas DataFrame, got {type(frame).__name__}")
    shown, n_index = frame, 0
    plain_index = isinstance(frame.index, pd.RangeIndex) and frame.index.name is None
    if index and not plain_index:
        shown, n_index = frame.reset_index(), frame.index.nlevels
    header = [cell_text(str(c), digits) for c in shown.columns]
    rows = [[cell_text(v, INDEX_DIGITS if j < n_index else digits) for j, v in enumerate(row)]
            for row in shown.itertuples(index=False, name=None)]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return BookTable("\n".join(lines))
