"""Numbers for the chapters' prose (compendium.prose)."""

import math

import pytest

from shimmylib.compendium import prose


def test_relative_difference_percent_is_exact_and_refuses_a_zero_reference():
    assert prose.relative_difference_percent(3.0, 2.0) == 50.0
    assert prose.relative_difference_percent(-0.02, -0.025) == pytest.approx(20.0, rel=1e-12)
    with pytest.raises(ValueError, match="paper"):
        prose.relative_difference_percent(1.0, 0.0)


@pytest.mark.parametrize("value, digits, tex", [
    (1e-10, 2, "$10^{-10}$"), (1e-8, 1, "$10^{-8}$"), (-1e3, 2, "$-10^{3}$"),
    (3.25e-5, 3, r"$3.25 \times 10^{-5}$"), (0.00099999, 2, "$10^{-3}$"), (0.0, 2, "$0$")])
def test_scientific_tex_writes_mantissa_and_power(value, digits, tex):
    assert prose.scientific_tex(value, digits) == tex


def test_scientific_tex_refuses_what_it_cannot_write():
    for bad in (math.nan, math.inf, "1e-3", True):
        with pytest.raises(ValueError, match="value"):
            prose.scientific_tex(bad)
    with pytest.raises(ValueError, match="digits"):
        prose.scientific_tex(1.0, 0)


@pytest.mark.parametrize("n, word", [(0, "zero"), (1, "one"), (2, "two"), (5, "five"),
                                     (12, "twelve"), (13, "13"), (250, "250")])
def test_count_words_writes_small_counts_as_words_and_large_ones_as_digits(n, word):
    assert prose.count_words(n) == word


def test_count_words_refuses_what_is_not_a_count():
    for bad in (-1, 2.0, True, "2"):
        with pytest.raises(ValueError, match="n must"):
            prose.count_words(bad)


@pytest.mark.parametrize("kinds, phrase", [
    (["supercritical"], "supercritical"),
    (["supercritical", "supercritical"], "both supercritical"),
    (["jump"] * 3, "all three jump"),
    (["jump"] * 14, "all 14 jump"),
    (["sub", "super"], "one sub and one super"),
    (["a", "b", "a", "c"], "two a, one b and one c")])
def test_split_words_says_how_the_kinds_split(kinds, phrase):
    assert prose.split_words(kinds) == phrase


def test_split_words_refuses_an_empty_or_unworded_list():
    for bad in ([], "jump", ["jump", ""], [1, 2]):
        with pytest.raises(ValueError, match="kinds"):
            prose.split_words(bad)
