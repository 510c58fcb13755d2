"""ecolc_estimator.estimator_cycle: when the estimator runs a cycle and with which reports
(pure functions of stamps, no rclpy)."""
from __future__ import annotations

import math

from ecolc_estimator.estimator_cycle import COUNT, CYCLE, WARN, EstimatorCycle
from ecolc_model.reports import V2VReport


def rep(vid, t_s, x=100.0):
    return V2VReport(vid, 0, x, 10.0, 0.0, t_s, False, math.nan, math.nan)


def cycles(actions):
    return [(a.t_s, sorted(r.vehicle_id for r in a.reports)) for a in actions if a.kind == CYCLE]


def counts(actions):
    return [a.text for a in actions if a.kind == COUNT]


def test_an_ego_state_received_first_joins_the_cycle_of_its_stamp_once():
    tr = EstimatorCycle(period_s=0.1, ego_tolerance_s=0.25)
    assert tr.on_ego(rep("cav", 10.0)) == []
    assert cycles(tr.on_v2v(10.0, [rep("a", 10.0)], rx_s=10.0)) == [(10.0, ["a", "cav"])]
    assert tr.ego_used_s == 10.0 and tr.last_cycle_s == 10.0
    # 10.0 is within the tolerance of 10.1 but was used already: not again, and no wait
    assert cycles(tr.on_v2v(10.1, [rep("a", 10.1)], rx_s=10.1)) == [(10.1, ["a"])]
    assert tr.n_ego_waits == 0


def test_an_array_before_its_ego_state_is_held_and_released_by_it():
    tr = EstimatorCycle(period_s=0.5, ego_wait_s=0.05)
    tr.on_ego(rep("cav", 10.5))
    assert tr.on_v2v(11.0, [rep("a", 11.0)], rx_s=11.0) == []       # 10.5 is too old: wait for 11.0
    assert tr.held_s == 11.0 and tr.n_ego_waits == 1
    assert counts(tr.on_v2v(11.0, [rep("b", 11.0)], rx_s=11.0)) == ["v2v_arrays_merged"]
    assert tr.held_s == 11.0
    assert cycles(tr.on_ego(rep("cav", 11.0))) == [(11.0, ["a", "b", "cav"])]
    assert tr.held_s is None


def test_an_ego_state_within_the_tolerance_releases_and_joins():
    tr = EstimatorCycle(period_s=0.5, ego_wait_s=1.0, ego_tolerance_s=0.25)
    tr.on_ego(rep("cav", 13.0))
    tr.on_v2v(13.5, [rep("a", 13.5)], rx_s=13.5)
    assert tr.held_s == 13.5
    assert tr.on_ego(rep("cav", 13.2)) == []                       # 0.3 s older: not recent enough
    assert cycles(tr.on_ego(rep("cav", 13.3))) == [(13.5, ["a", "cav"])]
    assert tr.ego_used_s == 13.3


def test_the_wait_times_out_into_a_cycle_without_the_ego_state():
    tr = EstimatorCycle(period_s=0.5, ego_wait_s=0.05)
    tr.on_ego(rep("cav", 11.0))
    tr.on_v2v(11.5, [rep("a", 11.5)], rx_s=11.5)
    out = tr.on_wait_timeout()
    assert [a.kind for a in out] == [COUNT, WARN, CYCLE]
    assert counts(out) == ["ego_state_late"] and cycles(out) == [(11.5, ["a"])]
    assert tr.on_wait_timeout() == []                               # nothing held any more
    # ego states stopped: 11.0 is within two periods of 12.0, so 12.0 waits once more ...
    assert tr.on_v2v(12.0, [rep("a", 12.0)], rx_s=12.0) == [] and tr.n_ego_waits == 2
    # ... and an array of a later step releases it first, then 12.5 runs without waiting (11.0 too old)
    out = tr.on_v2v(12.5, [rep("a", 12.5)], rx_s=12.5)
    assert cycles(out) == [(12.0, ["a"]), (12.5, ["a"])] and tr.n_ego_waits == 2


def test_no_wait_when_ego_wait_is_zero():
    tr = EstimatorCycle(period_s=0.5, ego_wait_s=0.0)
    tr.on_ego(rep("cav", 10.5))
    assert cycles(tr.on_v2v(11.0, [rep("a", 11.0)], rx_s=11.0)) == [(11.0, ["a"])]


def test_schedule_skips_counts_and_restarts():
    tr = EstimatorCycle(period_s=0.5)
    assert counts(tr.on_v2v(-1.0, [], rx_s=0.0)) == ["v2v_arrays_negative_stamp"]
    assert cycles(tr.on_v2v(20.0, [], rx_s=20.0)) == [(20.0, [])]
    assert counts(tr.on_v2v(20.0, [], rx_s=20.0)) == ["v2v_arrays_after_cycle"]
    assert tr.on_v2v(20.2, [], rx_s=20.2) == []                      # same period: skipped silently
    assert counts(tr.on_v2v(19.5, [], rx_s=20.2)) == ["v2v_arrays_out_of_order"]
    assert cycles(tr.on_v2v(20.5, [], rx_s=20.5)) == [(20.5, [])]
    assert cycles(tr.on_v2v(1.0, [], rx_s=1.0)) == [(1.0, [])]       # > 2 s back: a restart runs


def test_ticks_run_predict_only_cycles_after_three_silent_periods():
    tr = EstimatorCycle(period_s=0.5)
    assert tr.on_tick(0.0) == []                                     # no sim time yet
    assert tr.on_tick(5.0) == [] and tr.first_clock_s == 5.0
    assert tr.on_tick(6.0) == []
    assert cycles(tr.on_tick(6.5)) == [(6.5, [])]
    assert tr.on_tick(7.5) == []                                     # 1 s after that cycle
    tr.on_v2v(8.0, [rep("a", 8.0)], rx_s=8.0)
    assert tr.on_tick(9.0) == [] and cycles(tr.on_tick(9.5)) == [(9.5, [])]
