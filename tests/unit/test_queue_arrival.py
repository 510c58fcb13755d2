"""ecolc_controller.queue_arrival: vehicles ahead from cell densities, queue clearance by hand."""
import math

import numpy as np
import pytest

from ecolc_controller.queue_arrival import LaneDensity, QueueParams, queue_clear_time_s, vehicles_between


def test_vehicles_between_counts_partial_cells_pro_rata():
    lane = LaneDensity(0.0, 15.0, np.array([0.1, 0.13, 0.13, np.nan, 0.02]))
    # cell 0 from 7.5 m (half: 0.75), cells 1-2 whole (3.9), NaN cell none, cell 4 to 70 m (0.2)
    assert vehicles_between(lane, 7.5, 70.0) == pytest.approx(0.75 + 3.9 + 0.2)
    assert vehicles_between(lane, 70.0, 60.0) == 0.0
    assert vehicles_between(None, 0.0, 60.0) == 0.0


def test_queue_clear_time_by_hand():
    p = QueueParams()
    assert queue_clear_time_s(80.0, 0.0, p) == 80.0
    # 6 standing vehicles: L = 6 / 0.13 = 46.15 m > v0^2/(2 a) = 43.27 m
    # t = 80 + 46.15/10.14 + 46.15/15 + 15/5.2 = 80 + 4.551 + 3.077 + 2.885
    assert queue_clear_time_s(80.0, 6.0, p) == pytest.approx(90.513, abs=1e-3)
    # 2 vehicles: L = 15.38 m, still accelerating: sqrt(2 L / a) = 3.440 s
    assert queue_clear_time_s(80.0, 2.0, p) == pytest.approx(80.0 + 15.385 / 10.14 + 3.440, abs=1e-3)
    assert queue_clear_time_s(80.0, math.nan, p) == 80.0
