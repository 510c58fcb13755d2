"""ecolc_model.reports: one V2V report type from the SUMO session to the cores; its
column view for the models."""
from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np

from ecolc_model.reports import V2VReport, VehicleReport, report_columns


def test_the_report_filter_has_no_report_type_of_its_own():
    from ecolc_model import report_filter

    assert not hasattr(report_filter, "ReceivedReport")


def test_from_msg_takes_any_object_with_the_fields_and_the_given_stamp():
    msg = SimpleNamespace(vehicle_id="cv1", lane=1, position_m=12, speed_mps=3, accel_mps2=-1,
                          has_leader=1, gap_m=20, leader_speed_mps=4)
    r = V2VReport.from_msg(msg, 7.5)
    assert r == V2VReport("cv1", 1, 12.0, 3.0, -1.0, 7.5, True, 20.0, 4.0)
    assert isinstance(r.position_m, float) and r.has_leader is True


def test_report_columns_keep_placeable_reports_and_tell_free_from_dropped_leaders():
    reps = [VehicleReport("a", 0, 10.0, 5.0, True, 20.0, 4.0),
            VehicleReport("b", 1, 30.0, 6.0),                          # no leader in range: free
            VehicleReport("c", 1, 50.0, 7.0, leader_dropped=True),     # leader part dropped: not free
            VehicleReport("d", 2, 70.0, 7.0),                          # lane out of range
            VehicleReport("e", 0, math.nan, 7.0)]                      # no position
    cols = report_columns(reps, n_lanes=2)
    assert list(cols.vehicle_id) == ["a", "b", "c"]
    assert cols.leader_usable.tolist() == [True, False, False]
    assert cols.free.tolist() == [False, True, False]
    assert np.array_equal(cols.lane, [0, 1, 1])
