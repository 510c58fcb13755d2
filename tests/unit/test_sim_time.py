"""ecolc_bag.sim_time: the simulation time of a bag's messages from its /clock."""
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock

from ecolc_bag.sim_time import SimTimeline, clock_ns_from_cdr


def clock_cdr(sec: int, nanosec: int) -> bytes:
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = sec, nanosec
    return serialize_message(msg)


def test_clock_cdr_is_read_without_rclpy():
    assert clock_ns_from_cdr(clock_cdr(12, 500_000_000)) == 12_500_000_000
    assert clock_ns_from_cdr(b"\x00\x00\x00\x00" + (3).to_bytes(4, "big") + (7).to_bytes(4, "big")) == 3_000_000_007


def test_each_message_has_the_latest_clock_before_it():
    line = SimTimeline()
    assert not line.advance("/v2v", b"") and line.elapsed_s() == 0.0       # before the first /clock
    assert line.advance("/clock", clock_cdr(100, 0))
    assert not line.advance("/ego/state", b"") and line.elapsed_s() == 0.0
    assert line.advance("/clock", clock_cdr(100, 500_000_000)) and line.elapsed_s() == 0.5
    assert not line.advance("/clock", clock_cdr(100, 500_000_000))          # repeated: no move
    assert line.sim_ns == 100_500_000_000
