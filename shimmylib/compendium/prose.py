"""Numbers for the chapters' prose: how a computed number is compared and written in a sentence.

The chapters glue these (``myst_nb.glue``) into their Markdown, so that no number is typed there.
"""

from __future__ import annotations

import math
import numbers
from collections import Counter
from collections.abc import Sequence

__all__ = ["count_words", "relative_difference_percent", "scientific_tex", "split_words"]

_WORDS = ("zero", "one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten",
          "eleven", "twelve")


def relative_difference_percent(ours: float, paper: float) -> float:
    """``100 |ours / paper - 1|``: how far ``ours`` is from ``paper``, in per cent of it.

    >>> round(relative_difference_percent(-0.0255, -0.025), 6)
    2.0
    """
    if paper == 0:
        raise ValueError("paper must be nonzero to compare with it in per cent")
    return 100.0 * abs(ours / paper - 1.0)


def scientific_tex(value: float, digits: int = 2) -> str:
    r"""``value`` in scientific notation as LaTeX mathematics, for ``{glue:md}``.

    A mantissa of one is left out; ``digits`` are the significant digits of the mantissa.

    >>> scientific_tex(1e-10), scientific_tex(-3.25e-5), scientific_tex(0.0)
    ('$10^{-10}$', '$-3.2 \\times 10^{-5}$', '$0$')
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
        raise ValueError(f"value must be a finite real number, got {value!r}")
    if isinstance(digits, bool) or not isinstance(digits, int) or digits < 1:
        raise ValueError(f"digits must be a positive integer, got {digits!r}")
    if value == 0:
        return "$0$"
    mantissa, exponent = f"{float(value):.{digits - 1}e}".split("e")
    mantissa, exponent = float(mantissa), int(exponent)
    power = f"10^{{{exponent}}}"
    if abs(mantissa) == 1:
        return f"${'-' if mantissa < 0 else ''}{power}$"
    return f"${mantissa:g} \\times {power}$"


def count_words(n: int) -> str:
    """A count as a sentence writes it: a word from zero to twelve, digits above.

    >>> count_words(0), count_words(4), count_words(12), count_words(13)
    ('zero', 'four', 'twelve', '13')
    """
    if isinstance(n, bool) or not isinstance(n, numbers.Integral) or n < 0:
        raise ValueError(f"n must be a nonnegative integer, got {n!r}")
    return _WORDS[n] if n < len(_WORDS) else str(int(n))


def split_words(kinds: Sequence[str]) -> str:
    """How ``kinds`` (one word per item, for example its status) split, as a phrase.

    One item gives its kind; several of one kind give "both" or "all" and their count; mixed
    kinds give each kind's count, in the order the kinds first appear.

    >>> split_words(["supercritical"]), split_words(["jump"] * 2), split_words(["jump"] * 3)
    ('supercritical', 'both jump', 'all three jump')
    >>> split_words(["subcritical", "supercritical", "subcritical"])
    'two subcritical and one supercritical'
    """
    if isinstance(kinds, str) or not kinds or not all(isinstance(k, str) and k for k in kinds):
        raise ValueError(f"kinds must be a nonempty sequence of words, got {kinds!r}")
    counts = Counter(kinds)
    if len(counts) > 1:
        parts = [f"{count_words(n)} {kind}" for kind, n in counts.items()]
        return ", ".join(parts[:-1]) + " and " + parts[-1]
    (kind, n), = counts.items()
    if n == 1:
        return kind
    return f"both {kind}" if n == 2 else f"all {count_words(n)} {kind}"
