"""V2V report validation: every bad kind of report is dropped and counted."""
import math

import pytest

from ecolc_model.report_filter import ReportFilter, ReportLimits
from ecolc_model.reports import V2VReport

LIMITS = ReportLimits(corridor_length_m=850.0, n_lanes=2)


def rep(vid="cv1", lane=1, x=100.0, v=10.0, a=0.0, t=10.0, leader=True, gap=20.0, vl=9.0):
    return V2VReport(vid, lane, x, v, a, t, leader, gap, vl)


@pytest.mark.parametrize("report, reason", [
    (rep(x=math.nan), "nonfinite"),
    (rep(v=math.inf), "nonfinite"),
    (rep(t=math.nan), "nonfinite"),
    (rep(lane=2), "lane_out_of_range"),
    (rep(lane=-1), "lane_out_of_range"),
    (rep(x=-1.0), "outside_corridor"),
    (rep(x=851.0), "outside_corridor"),
    (rep(v=-0.1), "speed_out_of_range"),
    (rep(v=80.0), "speed_out_of_range"),
    (rep(a=-30.0), "accel_out_of_range"),
    (rep(t=11.0), "future_stamp"),
    (rep(t=8.0), "stale"),
])
def test_bad_report_is_dropped_with_its_reason(report, reason):
    f = ReportFilter(LIMITS)
    accepted, batch = f.filter([report], now_s=10.0)
    assert accepted == []
    assert batch == {reason: 1}
    assert f.rejected[reason] == 1


def test_good_report_is_accepted_and_converted():
    f = ReportFilter(LIMITS)
    accepted, batch = f.filter([rep()], now_s=10.2)
    assert not batch
    (r,) = accepted
    assert (r.vehicle_id, r.lane, r.position_m, r.speed_mps, r.gap_m, r.leader_speed_mps) == \
        ("cv1", 1, 100.0, 10.0, 20.0, 9.0)
    assert r.leader_usable


def test_duplicate_and_out_of_order_are_dropped():
    f = ReportFilter(LIMITS)
    f.filter([rep(t=10.0)], now_s=10.0)
    accepted, batch = f.filter([rep(t=10.0), rep(t=9.5, x=95.0)], now_s=10.5)
    assert accepted == []
    assert batch == {"duplicate": 1, "out_of_order": 1}
    accepted, batch = f.filter([rep(t=10.5, x=105.0)], now_s=10.5)
    assert len(accepted) == 1 and not batch


def test_impossible_jump_is_rejected_but_a_plausible_move_is_not():
    f = ReportFilter(LIMITS)
    f.filter([rep(t=10.0, x=100.0, v=10.0)], now_s=10.0)
    # 0.5 s at <= 10 m/s (+ braking/accel bound) cannot cover 200 m
    _, batch = f.filter([rep(t=10.5, x=300.0, v=10.0)], now_s=10.5)
    assert batch == {"implausible_jump": 1}
    # moving backwards beyond the margin is impossible too
    _, batch = f.filter([rep(t=11.0, x=80.0, v=10.0)], now_s=11.0)
    assert batch == {"implausible_jump": 1}
    accepted, batch = f.filter([rep(t=11.5, x=115.0, v=10.0)], now_s=11.5)
    assert len(accepted) == 1 and not batch


def test_bad_leader_part_is_dropped_but_own_state_kept():
    f = ReportFilter(LIMITS)
    accepted, batch = f.filter([rep(gap=math.nan), rep(vid="cv2", gap=-3.0), rep(vid="cv3", vl=99.0)],
                               now_s=10.0)
    assert batch == {"leader_dropped": 3}
    assert [r.has_leader for r in accepted] == [False, False, False]
    assert all(math.isnan(r.gap_m) for r in accepted)


def test_history_is_forgotten_so_memory_stays_bounded():
    f = ReportFilter(LIMITS)
    for i in range(100):
        f.filter([rep(vid=f"v{i}", t=float(i))], now_s=float(i))
    assert f.n_tracked <= LIMITS.forget_after_s + 1
