"""Feature specifications' timing (toolsub.experiments.shape_features.step_seconds)."""

from __future__ import annotations

import pytest

from toolsub.experiments import shape_features
from toolsub.features.descriptors import DescriptorStep


@pytest.fixture
def timings(monkeypatch):
    """``_timed`` replaced by fixed seconds per cloud, recording what was timed."""
    timed = []
    seconds = {"check_cloud": 0.01, "esf": 0.5, "d2": 0.2, "cues": 0.1}

    def fake(what, function, quick):
        name = what[0] if isinstance(what, tuple) else what["parts"][0]
        timed.append(name)
        return seconds[name]

    monkeypatch.setattr(shape_features, "_timed", fake)
    return timed


def test_a_step_of_blocks_costs_its_blocks_with_the_cloud_checked_once(timings):
    step = DescriptorStep(parts=("esf", "d2", "cues"), draws=2)
    assert shape_features.step_seconds(step) == pytest.approx(0.5 + 0.2 + 0.1 - 2 * 0.01)
    assert sorted(timings) == ["check_cloud", "cues", "d2", "esf"]
    one = DescriptorStep(parts=("d2",), draws=2)
    assert shape_features.step_seconds(one) == pytest.approx(0.2)   # a block alone: as timed


def test_steps_are_timed_on_every_third_test_cloud(monkeypatch):
    seen = {}

    def clouds(count=None, stride=1):
        seen["args"] = (count, stride)
        return [None] * 10

    monkeypatch.setattr(shape_features, "_test_clouds", clouds)
    monkeypatch.setattr(shape_features, "_STEP_SECONDS", {})
    shape_features._timed(("something",), lambda c: None, quick=False)
    assert seen["args"] == (None, shape_features.TIMED_CLOUD_STRIDE) == (None, 3)
    shape_features._timed(("something",), lambda c: None, quick=True)
    assert seen["args"] == (shape_features.QUICK_TIMED_CLOUDS, 1)
