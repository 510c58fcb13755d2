"""ecolc_model.signal: the one signal-plan type (phase intervals, state at a time, validity)."""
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


def test_the_bridge_and_the_controller_share_the_type():
    from ecolc_controller import mpc_types
    from sumo_bridge import records

    assert records.PhaseInterval is mpc_types.PhaseInterval is PhaseInterval
    assert mpc_types.SpatInfo is SpatInfo
