"""ecolc_predictor.predictor_inputs: the V2V merge by vehicle id and the oracle's lane
changes by step (no rclpy)."""
from __future__ import annotations

import math

from ecolc_model.lane_change import LaneChangeEvent
from ecolc_model.reports import V2VReport
from ecolc_predictor.predictor_inputs import FutureLaneChanges, V2VInput, merge_v2v


def rep(vid, t_s, x):
    return V2VReport(vid, 0, x, 10.0, 0.0, t_s, False, math.nan, math.nan)


def test_a_second_array_of_the_step_is_merged_by_vehicle_newest_wins():
    first, merged = merge_v2v(None, V2VInput(5.0, (rep("a", 5.0, 100.0), rep("b", 5.0, 200.0))))
    assert not merged
    both, merged = merge_v2v(first, V2VInput(5.0, (rep("b", 5.0, 210.0), rep("c", 5.0, 300.0))))
    assert merged and both.stamp_s == 5.0
    assert [(r.vehicle_id, r.position_m) for r in both.reports] == [("a", 100.0), ("b", 210.0), ("c", 300.0)]
    # an older report of a vehicle does not replace its newer one
    again, _ = merge_v2v(both, V2VInput(5.0, (rep("a", 4.5, 90.0),)))
    assert [(r.vehicle_id, r.position_m) for r in again.reports][0] == ("a", 100.0)
    later, merged = merge_v2v(both, V2VInput(5.5, (rep("d", 5.5, 400.0),)))
    assert not merged and [r.vehicle_id for r in later.reports] == ["d"]


def test_future_lane_changes_by_step_to_the_millisecond_kept_five_seconds():
    ev = LaneChangeEvent(12.0, 300.0, 0, 1, 10.0, "v1", 1.0)
    fut = FutureLaneChanges()
    assert fut.at(10.0) == ([], True)                    # none came: no lane changes, and say so
    fut.add(10.0, [ev])
    assert fut.at(10.0004) == ([ev], False)              # the same millisecond
    assert fut.at(11.0) == ([], True)
    fut.add(11.0, [])
    assert fut.at(11.0) == ([], False)                   # came, with no lane change in it
    fut.add(15.0, [])
    assert fut.at(10.0) == ([ev], False)                 # 5 s before the newest: still kept
    fut.add(15.001, [])
    assert fut.at(10.0) == ([], True)
