"""ecolc_model.signal: the one signal-plan type (phase intervals, state at a time, validity, red periods)."""
from __future__ import annotations

import math

import pytest

from ecolc_model.signal import GREEN, RED, YELLOW, PhaseInterval, SpatInfo


def test_state_at_uses_half_open_intervals_and_none_outside():
    spat = SpatInfo(400.0, (PhaseInterval(RED, 0.0, 10.0), PhaseInterval(GREEN, 10.0, 40.0),
                            PhaseInterval(YELLOW, 40.0, 43.0)))
    assert [spat.state_at(t) for t in (0.0, 9.999, 10.0, 39.9, 40.0, 43.0, -1.0)] == \
        [RED, RED, GREEN, GREEN, YELLOW, None, None]
    assert SpatInfo(400.0).state_at(5.0) is None          # no phase known


def test_validity_and_state_names():
    assert SpatInfo(400.0, (PhaseInterval(RED, 0.0, 10.0),)).is_valid()
    assert not SpatInfo(math.nan, ()).is_valid()
    assert not SpatInfo(400.0, (PhaseInterval(RED, 10.0, 5.0),)).is_valid()
    assert not SpatInfo(400.0, (PhaseInterval(RED, 0.0, math.inf),)).is_valid()
    with pytest.raises(ValueError, match="phase state"):
        PhaseInterval("amber", 0.0, 1.0)


def test_intervals_and_red_periods_for_the_traffic_model():
    spat = SpatInfo(400.0, (PhaseInterval(GREEN, 0.0, 10.0), PhaseInterval(YELLOW, 10.0, 13.0),
                            PhaseInterval(RED, 13.0, 40.0)), stamp_s=2.0)
    assert spat.intervals == ((GREEN, 0.0, 10.0), (YELLOW, 10.0, 13.0), (RED, 13.0, 40.0))
    assert spat.red_intervals() == ((10.0, 13.0), (13.0, 40.0))   # yellow counts as red there
    assert spat.stamp_s == 2.0 and math.isnan(SpatInfo(400.0).stamp_s)


def test_the_spat_reader_gives_the_same_type():
    from ecolc_common import spat_conv

    assert not hasattr(spat_conv, "SpatIntervals")   # one name for the one type
