"""ecolc_model.preceding: the one preceding-trajectory type of predictor and controller."""
from __future__ import annotations

import math

import numpy as np
import pytest

from ecolc_model.preceding import (SOURCE_MEASURED_LEADER, SOURCE_NONE, SOURCE_PREDICTED_CUT_IN,
                                   PrecedingTrajectory)


def test_sources_give_presence_and_sampling_skips_absent_samples():
    nan = math.nan
    p = PrecedingTrajectory.from_sources([0.0, 1.0, 2.0, 3.0], [nan, 20.0, 30.0, 40.0], [nan, 10.0, 10.0, 10.0],
                                         [nan, 1.0, 1.5, 2.0], [SOURCE_NONE] + [SOURCE_PREDICTED_CUT_IN] * 3)
    assert p.present.tolist() == [False, True, True, True] and p.source.dtype == np.uint8
    assert p.is_finite()
    x, v, s, present = p.sample(np.array([0.5, 1.5, 4.0]))
    assert present.tolist() == [False, True, True]
    assert x[1] == pytest.approx(25.0) and x[2] == pytest.approx(50.0)   # after the end: at the last speed
    assert s[2] == 2.0


def test_presence_given_wins_and_sizes_are_checked():
    p = PrecedingTrajectory([0.0, 1.0], [5.0, 15.0], [10.0, 10.0], [1.0, 1.0], present=[True, True],
                            source=[SOURCE_NONE, SOURCE_MEASURED_LEADER])
    assert p.present.tolist() == [True, True]
    with pytest.raises(ValueError, match="source"):
        PrecedingTrajectory([0.0, 1.0], [5.0, 15.0], [10.0, 10.0], [1.0, 1.0], source=[SOURCE_NONE])
    with pytest.raises(ValueError, match="empty"):
        PrecedingTrajectory([], [], [], [])


def test_the_source_codes_are_the_message_s():
    from ecolc_msgs.msg import PrecedingTrajectory as Msg

    assert (SOURCE_NONE, SOURCE_MEASURED_LEADER, SOURCE_PREDICTED_CUT_IN) == (0, 1, 2)
    assert (Msg.SOURCE_NONE, Msg.SOURCE_MEASURED_LEADER, Msg.SOURCE_PREDICTED_CUT_IN) == (0, 1, 2)
