"""ecolc_bag.playback: the replay's wall-clock schedule on hand-built message sequences
(no rclpy, no bag, no sleeping: the wall times are arguments)."""
from __future__ import annotations

import struct

import pytest

from ecolc_bag.playback import PlaybackSchedule
from ecolc_bag.sim_time import CLOCK_TOPIC


def clock_cdr(t_ns: int) -> bytes:
    """A serialized rosgraph_msgs/Clock (little-endian CDR)."""
    sec, nanosec = divmod(t_ns, 1_000_000_000)
    return b"\x00\x01\x00\x00" + struct.pack("<iI", sec, nanosec)


def test_a_bag_with_clock_is_paced_by_its_simulation_time():
    s = PlaybackSchedule(rate=4.0, sim_clock=True, clock_period_s=0.025)
    assert s.topics_to_read({"/v2v"}, sim_clock=True) == {"/v2v", CLOCK_TOPIC}
    # recorded in lockstep: log times 1 ms apart, simulation steps 0.5 s apart
    assert s.arrive(CLOCK_TOPIC, clock_cdr(10_000_000_000)) is True
    s.begin(log_time_ns=5_000_000, now_s=100.0, paused_s=0.0)
    assert s.due_s(5_000_000) == 100.0                         # the first message: at once
    assert s.clock_for_message(5_000_000, moved=True) == 10_000_000_000
    assert s.arrive("/v2v", b"") is False
    s.begin(6_000_000, now_s=100.001, paused_s=0.0)
    assert s.due_s(6_000_000) == 100.0                          # same step: due with its clock
    assert s.clock_for_message(6_000_000, moved=False) is None  # no new time: no clock
    assert s.arrive(CLOCK_TOPIC, clock_cdr(10_500_000_000)) is True
    s.begin(7_000_000, now_s=100.002, paused_s=0.0)
    assert s.due_s(7_000_000) == pytest.approx(100.125)         # 0.5 simulated s at rate 4
    assert s.log_clock_due(100.05, 7_000_000) is None           # sim clock: no log-time ticks
    assert s.wait_s(100.125, 100.05, publishes_clock=True) == pytest.approx(0.075)


def test_a_bag_without_clock_follows_its_log_times_and_pauses_move_the_schedule():
    s = PlaybackSchedule(rate=2.0, sim_clock=False, clock_period_s=0.1)
    assert s.topics_to_read({"/a"}, sim_clock=False) == {"/a"}
    s.begin(1_000_000_000, now_s=50.0, paused_s=0.0)
    s.begin(3_000_000_000, now_s=50.01, paused_s=0.0)
    assert s.due_s(3_000_000_000) == pytest.approx(51.0)        # 2 s of log time at rate 2
    s.paused(4.0)                                                # 4 s paused while waiting
    assert s.due_s(3_000_000_000) == pytest.approx(55.0)
    s.begin(5_000_000_000, now_s=56.0, paused_s=1.5)            # paused before the next one
    assert s.due_s(5_000_000_000) == pytest.approx(57.5)


def test_the_log_time_clock_ticks_once_a_period_and_never_passes_the_next_message():
    s = PlaybackSchedule(rate=1.0, sim_clock=False, clock_period_s=0.25)
    s.begin(2_000_000_000, now_s=10.0, paused_s=0.0)
    assert s.clock_for_message(2_000_000_000, moved=False) == 2_000_000_000
    s.log_clock_sent(10.0)
    assert s.log_clock_due(10.2, 3_000_000_000) is None                      # 0.2 s < one period
    assert s.log_clock_due(10.5, 3_000_000_000) == 2_500_000_000             # bag time reached
    assert s.log_clock_due(10.6, 3_000_000_000) is None                      # just sent
    assert s.log_clock_due(11.5, 3_000_000_000) == 3_000_000_000             # capped at the message
    assert s.wait_s(12.0, 11.5, publishes_clock=True) == 0.25                # wake for the next tick
    assert s.wait_s(12.0, 11.5, publishes_clock=False) == 0.5


def test_rate_zero_sends_everything_at_once():
    s = PlaybackSchedule(rate=0.0, sim_clock=True, clock_period_s=0.025)
    s.arrive(CLOCK_TOPIC, clock_cdr(0))
    s.begin(0, now_s=1.0, paused_s=0.0)
    assert s.due_s(0) is None
