"""Settings dataclasses that check their own fields (engines.presets), and the presets and criteria
of the chapters that use them: a setting out of range is refused naming the class and the field, a
bad quality is named."""

from __future__ import annotations

import dataclasses
import math

import pytest

from shimmylib.analyses import continuation_study, hopf, integrity, integrity_study, stability, torus_study, tuning
from shimmylib.analyses import limit_cycles as lc
from shimmylib.engines.dynamics.classify import ClassifySettings
from shimmylib.engines.presets import FRACTION, INTERVAL, POSITIVE, Checked, each, integer, positive, setting


@dataclasses.dataclass(frozen=True)
class Example(Checked):
    count: int = setting(integer(2, 10))
    share: float = setting(FRACTION, 0.5)
    box: float = setting(positive(finite=False), math.inf)
    steps: tuple[float, ...] = setting(each(POSITIVE), (1.0, 2.0))
    window: tuple[float, float] = setting(INTERVAL, (1.0, 2.0))
    label: str = "free"  # no rule: not checked


@pytest.mark.parametrize("change, error, match", [
    ({"count": 1}, ValueError, r"Example.count must be an integer in \[2, 10\], got 1"),
    ({"count": 11}, ValueError, "Example.count"), ({"count": 2.0}, TypeError, "Example.count"),
    ({"count": True}, TypeError, "Example.count"),
    ({"share": 1.5}, ValueError, "Example.share must be positive and at most 1"),
    ({"share": 0.0}, ValueError, "Example.share"), ({"share": "half"}, TypeError, "Example.share"),
    ({"box": -math.inf}, ValueError, "Example.box"), ({"box": math.nan}, ValueError, "Example.box"),
    ({"steps": ()}, ValueError, "Example.steps must be a non-empty tuple"),
    ({"steps": (1.0, -1.0)}, ValueError, "Example.steps"),
    ({"window": (2.0, 1.0)}, ValueError, "Example.window must be an interval"),
    ({"window": (0.0, 1.0)}, ValueError, "Example.window"),
    ({"window": 1.0}, ValueError, "Example.window must be an interval"),
])
def test_each_rule_refuses_a_bad_setting_naming_the_class_and_field(change, error, match):
    with pytest.raises(error, match=match):
        Example(**{"count": 5, **change})


def test_good_settings_pass_unchanged_and_a_field_without_rule_is_not_checked():
    e = Example(count=10, share=1.0, label=None)
    assert (e.count, e.share, e.box, e.steps, e.window, e.label) == (10, 1.0, math.inf, (1.0, 2.0), (1.0, 2.0), None)
    with pytest.raises(TypeError):
        Example()  # a setting without default must be given
    with pytest.raises(ValueError, match="Example.count"):
        dataclasses.replace(e, count=0)  # replace checks again


#: The settings classes that check every field.
FULLY_CHECKED = (continuation_study.Criteria, integrity_study.Criteria, torus_study.Criteria,
                 stability.ChartResolution, tuning.TuningPreset, hopf.HopfPreset, integrity.Quality, lc.CyclePreset)


@pytest.mark.parametrize("cls", FULLY_CHECKED, ids=lambda c: f"{c.__module__}.{c.__qualname__}")
def test_every_field_of_the_chapters_settings_has_a_rule(cls):
    assert issubclass(cls, Checked)
    assert [f.name for f in dataclasses.fields(cls) if not f.metadata] == []


@pytest.mark.parametrize("table, lookup", [(lc.PRESETS, lc.preset), (integrity.QUALITY, integrity.preset),
                                           (tuning.PRESETS, tuning.preset), (hopf.PRESETS, hopf.preset),
                                           (stability.CHART_RESOLUTION, stability.chart_resolution)])
def test_a_table_of_presets_is_read_by_quality_and_a_bad_quality_is_named(table, lookup):
    assert all(lookup(q) is table[q] for q in table)
    with pytest.raises(ValueError, match=r"quality must be one of \['book', 'paper', 'test'\], got 'draft'"):
        lookup("draft")


def test_the_cycle_presets_check_across_fields_and_refuse_unknown_overrides():
    book = lc.preset("book")
    with pytest.raises(ValueError, match=r"ds \(0.5\) must not exceed ds_max"):
        dataclasses.replace(book, ds=0.5)
    with pytest.raises(ValueError, match="CyclePreset.amplitude0 must be positive and at most 0.1"):
        dataclasses.replace(book, amplitude0=2 * lc.MAX_AMPLITUDE0)
    with pytest.raises(ValueError, match="CyclePreset.ncol"):
        dataclasses.replace(book, ncol=0)


def test_the_classifier_settings_keep_their_rules():
    with pytest.raises(ValueError, match="t_record must hold at least 16 samples"):
        ClassifySettings(t_record=0.1, dt_sample=0.02)
    with pytest.raises(ValueError, match="ClassifySettings.min_points"):
        ClassifySettings(min_points=15)
    assert ClassifySettings(bound=math.inf, max_steps=10**9).bound == math.inf  # no box, a large budget
    with pytest.raises(ValueError, match="ClassifySettings.bound"):
        ClassifySettings(bound=0.0)
