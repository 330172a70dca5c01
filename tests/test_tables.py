"""The book's tables: digits that tell values apart, words for flags, the paper's symbols, no truncation."""

import enum
import math

import numpy as np
import pandas as pd
import pytest

from shimmylib.compendium.tables import book_table, cell_text, notation


class Stop(enum.Enum):
    REACHED_EQUILIBRIUM = 1
    BAUTIN = 2


def test_significant_digits_tell_close_values_apart():
    assert cell_text(0.01393) != cell_text(0.01394)
    assert (cell_text(0.01393), cell_text(-0.00021337), cell_text(89.7120)) == ("0.01393", "-0.0002134", "89.71")
    assert cell_text(np.float64(-0.0002201)) == "-0.0002201"  # l1 at the two Hopf points


def test_flags_and_missing_values_are_words():
    assert [cell_text(v) for v in (True, np.bool_(False), Stop.REACHED_EQUILIBRIUM, None, math.nan, math.inf,
                                   np.int64(37))] == ["yes", "no", "reached equilibrium", "—", "—", "∞", "37"]


def test_notation_writes_the_papers_symbols_and_leaves_other_words():
    assert notation("k_nl < -0.02504") == r"$k_\mathrm{nl}$ < -0.02504"
    assert notation("upwind1, model, k_nl*") == r"upwind1, model, $k_\mathrm{nl}^*$"
    assert notation("$k_a$ already") == "$k_a$ already"
    with pytest.raises(TypeError, match="text"):
        notation(3)


def test_book_table_keeps_long_text_whole_and_shows_a_named_index():
    long = "yaw moment of inertia of the wheel about its centre of mass, non-dimensional as in the paper"
    frame = pd.DataFrame({"value": [0.5], "meaning": [long]}, index=pd.Index(["I_z"], name="symbol"))
    md = book_table(frame).data
    lines = md.splitlines()
    assert lines[0] == "| symbol | value | meaning |" and lines[1] == "|---|---|---|"
    assert lines[2] == f"| $I_z$ | 0.5 | {long} |"  # no "..." anywhere
    assert "| a \\| b |" in book_table(pd.DataFrame({"x": ["a | b"]})).data
    assert book_table(pd.DataFrame({"x": [1.0]})).data.splitlines()[0] == "| x |"  # a range index is not shown


def test_bad_arguments_name_themselves():
    with pytest.raises(TypeError, match="frame"):
        book_table([1, 2])
    with pytest.raises(ValueError, match="digits"):
        cell_text(1.0, digits=0)


def test_the_index_keeps_its_digits_and_the_columns_round():
    frame = pd.DataFrame({"LIM": [0.123456, 0.2]}, index=pd.MultiIndex.from_tuples(
        [("paper", -0.05926), ("paper", -0.04421)], names=["model", "k_nl"]))
    lines = book_table(frame, digits=3).data.splitlines()
    assert lines[0] == r"| model | $k_\mathrm{nl}$ | LIM |"
    assert lines[2:] == ["| paper | -0.05926 | 0.123 |", "| paper | -0.04421 | 0.2 |"]


def test_the_plain_text_of_a_table_is_the_table():
    table = book_table(pd.DataFrame({"x": [0.01393]}))
    assert repr(table) == table.data == "| x |\n|---|\n| 0.01393 |"
    assert table._repr_markdown_() == table.data


def test_enum_words_keep_the_capitals_of_names():
    assert cell_text(Stop.BAUTIN) == "Bautin"
