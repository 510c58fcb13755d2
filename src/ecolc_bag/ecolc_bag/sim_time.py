"""Simulated time of a recorded run, read from its ``/clock`` (no rclpy import).

A bag of an ecolc run records the bridge's ``/clock`` (``rosgraph_msgs/Clock``, the
simulation time of each step) before the step's other messages. The replay paces and
stamps by that time, not by the recording's wall-clock log times: a lockstep run is
recorded far faster than real time, so its log times say nothing about the
simulation. :class:`SimTimeline` follows the bag in order and gives each message the
simulation time of the latest ``/clock`` at or before it (None before the first).
"""
from __future__ import annotations

import struct

CLOCK_TOPIC = "/clock"


def clock_ns_from_cdr(data: bytes) -> int:
    """The time [ns] in a serialized ``rosgraph_msgs/Clock`` (CDR: a 4-byte
    encapsulation header, whose second byte is 1 for little endian, then ``int32 sec``
    and ``uint32 nanosec``)."""
    if len(data) < 12:
        raise ValueError(f"not a serialized rosgraph_msgs/Clock: {len(data)} bytes")
    order = "<" if data[1] & 1 else ">"
    sec, nanosec = struct.unpack_from(order + "iI", data, 4)
    return sec * 1_000_000_000 + nanosec


class SimTimeline:
    """Simulation time of each message of a bag read in order."""

    def __init__(self):
        self.sim_ns: int | None = None      # of the latest /clock seen
        self.first_sim_ns: int | None = None

    def advance(self, topic: str, data: bytes) -> bool:
        """Feed the next message; True when it is a ``/clock`` that moved the time."""
        if topic != CLOCK_TOPIC:
            return False
        t = clock_ns_from_cdr(data)
        if self.first_sim_ns is None:
            self.first_sim_ns = t
        moved = t != self.sim_ns
        self.sim_ns = t
        return moved

    def elapsed_s(self) -> float:
        """Simulated seconds since the first ``/clock`` (0 before it)."""
        if self.sim_ns is None or self.first_sim_ns is None:
            return 0.0
        return (self.sim_ns - self.first_sim_ns) * 1e-9
