"""sumo_bridge.lockstep: the bridge's stepping decisions on hand-built sequences of
answers and wall times (no rclpy, no SUMO, no sleeping: the wall times are arguments)."""
from __future__ import annotations

import math

import pytest

from sumo_bridge.lockstep import (STEP_TIMER_S, WAIT_TIMER_S, Lockstep, RealtimePacer, StepClock, Tick,
                                  stamp_ns)


def test_stamps_are_rounded_nanoseconds():
    assert stamp_ns(12.5) == 12_500_000_000
    assert stamp_ns(0.1 + 0.2) == 300_000_000          # 0.30000000000000004 s: the same stamp
    assert stamp_ns(0.0) == 0


def test_the_step_advances_when_its_last_answer_arrives_in_time():
    ls = Lockstep(timeout_s=1.0)
    ls.expect("command", 10.0, now_s=100.0)
    ls.expect("estimate", 10.0, now_s=100.0)
    assert ls.waiting and ls.missing == {"command", "estimate"}
    assert ls.answer("estimate", stamp_ns(10.0)) is False        # the command is still missing
    assert ls.expire(100.5) is None                               # 0.5 s of 1 s: still waiting
    assert ls.wait_left_s(100.25) == pytest.approx(0.75)
    assert ls.answer("command", stamp_ns(10.0)) is True           # the last one: advance now
    assert not ls.waiting and ls.wait_left_s(100.3) == math.inf
    assert ls.expire(200.0) is None                                # nothing awaited, nothing expires


def test_a_missing_answer_times_out_after_the_timeout_and_names_what_is_missing():
    ls = Lockstep(timeout_s=1.0)
    for kind in ("prediction", "command", "estimate"):
        ls.expect(kind, 20.0, now_s=50.0)
    assert ls.answer("command", stamp_ns(20.0)) is False
    assert ls.expire(50.999) is None
    assert ls.wait_left_s(50.999) == pytest.approx(0.001)
    assert ls.expire(51.0) == ("estimate", "prediction")          # sorted, the wait is over
    assert not ls.waiting and ls.missing == set()
    assert ls.answer("estimate", stamp_ns(20.0)) is False         # too late: changes nothing


def test_a_forced_expiry_ends_the_wait_at_once():
    ls = Lockstep(timeout_s=60.0)
    ls.expect("command", 3.0, now_s=0.0)
    assert ls.expire(0.0, force=True) == ("command",)


def test_duplicate_late_and_foreign_answers_change_nothing():
    ls = Lockstep(timeout_s=1.0)
    ls.expect("command", 5.0, now_s=0.0)
    ls.expect("estimate", 5.0, now_s=0.0)
    assert ls.is_older(stamp_ns(4.5)) and not ls.is_older(stamp_ns(5.0)) and not ls.is_older(stamp_ns(5.5))
    assert ls.answer("command", stamp_ns(4.5)) is False           # late: an older step's command
    assert ls.answer("command", stamp_ns(5.5)) is False           # a newer stamp is not this step's
    assert ls.missing == {"command", "estimate"}
    assert ls.answer("command", stamp_ns(5.0)) is False
    assert ls.answer("command", stamp_ns(5.0)) is False           # duplicate: still waits for the estimate
    assert ls.answer("prediction", stamp_ns(5.0)) is False        # not awaited at all
    assert ls.missing == {"estimate"}
    assert ls.answer("estimate", stamp_ns(5.0)) is True
    assert ls.answer("estimate", stamp_ns(5.0)) is False          # a duplicate after the advance
    assert not ls.is_older(stamp_ns(1.0))                          # nothing awaited: nothing is late


def test_the_wait_restarts_with_each_step():
    ls = Lockstep(timeout_s=1.0)
    ls.expect("command", 0.5, now_s=10.0)
    assert ls.answer("command", stamp_ns(0.5))
    ls.expect("command", 1.0, now_s=10.8)
    assert ls.expire(11.5) is None                                 # 0.7 s since this step's wait began
    assert ls.expire(11.8) == ("command",)


def test_the_pacer_steps_once_per_period_with_half_a_period_of_slack():
    p = RealtimePacer(period_s=0.5)
    p.restart(100.0)
    assert p.due(100.0) and p.next_s == 100.5
    assert not p.due(100.2)                                        # 0.3 s early: sleeps on
    assert p.due(100.25) and p.next_s == 101.0                    # 0.25 s early: within the slack
    assert p.due(101.1) and p.next_s == 101.5                     # a late timer: the grid holds


def test_the_pacer_drops_a_backlog_of_more_than_a_second():
    p = RealtimePacer(period_s=0.1)
    p.restart(0.0)
    assert p.due(0.0)
    assert p.due(5.0) and p.next_s == pytest.approx(4.0)          # 5 s behind: keep 1 s of it
    steps = 0
    while p.due(5.0):
        steps += 1
    # the steps due at 4.0, 4.1, ..., 5.0 (the kept second and the one due now), then it waits
    assert steps == 11 and p.next_s == pytest.approx(5.1)


def test_lockstep_clock_advances_unless_answers_are_awaited():
    clock = StepClock("lockstep", step_s=0.5, realtime_factor=1.0, timeout_s=1.0)
    clock.start(0.0)
    assert clock.tick(0.0) == Tick(True)
    assert clock.timer_period_s() == STEP_TIMER_S
    clock.lockstep.expect("command", 0.5, now_s=0.0)
    assert clock.timer_period_s() == WAIT_TIMER_S
    assert clock.tick(0.5) == Tick(False)
    assert clock.tick(1.0) == Tick(True, ("command",))            # timed out: counted, then advance
    clock.lockstep.expect("command", 1.0, now_s=1.0)
    assert clock.tick(1.01, wait_expired=True) == Tick(True, ("command",))


def test_realtime_clock_paces_at_the_factor():
    clock = StepClock("realtime", step_s=0.5, realtime_factor=4.0, timeout_s=1.0)
    assert clock.idle_period_s() == clock.timer_period_s() == 0.125
    clock.start(10.0)
    ticks = [clock.tick(10.0 + k * 0.025).advance for k in range(11)]   # 0 ... 0.25 s, timer at 25 ms
    # due at 10.0, then from 10.0625 (10.125 - half a period) and 10.1875 on
    assert ticks == [True, False, False, True, False, False, False, False, True, False, False]
