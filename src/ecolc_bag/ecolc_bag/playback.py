"""When the replay sends each message of a bag (no rclpy; wall times are arguments).

One pass over a bag at ``rate`` (0: as fast as possible). In a bag that records
``/clock`` (every ecolc run) each message is due at the simulation time of the latest
``/clock`` before it (:class:`ecolc_bag.sim_time.SimTimeline`), divided by ``rate``; in
a bag without, at its recorded ``log_time`` delta divided by ``rate``. Both count from
the first message, which is due at once. Time spent paused moves the schedule (it is
not counted). A replay that publishes ``/clock`` for a bag without one sends the bag
time reached every ``clock_period_s`` of wall time while it waits (never past the next
message's log time), and each message's log time before the message; for a bag with
``/clock`` it sends the recorded simulation time each time it changes.
"""
from __future__ import annotations

from typing import Optional

from .sim_time import CLOCK_TOPIC, SimTimeline


class PlaybackSchedule:
    """The wall-clock schedule of one pass (``sim_clock``: the bag records /clock)."""

    def __init__(self, rate: float, sim_clock: bool, clock_period_s: float) -> None:
        self.rate = float(rate)
        self.clock_period_s = float(clock_period_s)
        self.timeline: Optional[SimTimeline] = SimTimeline() if sim_clock else None
        self.start_wall_s: Optional[float] = None   # wall time of the first message (paused time added)
        self.first_log_ns: Optional[int] = None
        self.last_clock_wall_s = 0.0                 # when the log-time clock was last sent

    @staticmethod
    def topics_to_read(wanted: set[str], sim_clock: bool) -> set[str]:
        """A recorded /clock paces the replay even when it is not replayed itself."""
        return wanted | ({CLOCK_TOPIC} if sim_clock else set())

    def arrive(self, topic: str, data: bytes) -> bool:
        """The next message of the bag was read; True when it is a /clock that moved
        the simulation time."""
        return self.timeline.advance(topic, data) if self.timeline is not None else False

    def begin(self, log_time_ns: int, now_s: float, paused_s: float) -> None:
        """The message is taken at ``now_s`` after ``paused_s`` paused: the first one
        starts the schedule, a later pause moves it."""
        if self.start_wall_s is None:
            self.start_wall_s, self.first_log_ns = now_s, log_time_ns
        else:
            self.start_wall_s += paused_s

    def due_s(self, log_time_ns: int) -> Optional[float]:
        """Wall time the message is due (None: rate 0, at once)."""
        if self.rate <= 0.0:
            return None
        elapsed_s = (self.timeline.elapsed_s() if self.timeline is not None
                     else (log_time_ns - self.first_log_ns) * 1e-9)
        return self.start_wall_s + elapsed_s / self.rate

    def paused(self, paused_s: float) -> None:
        """A pause while waiting for a message moves the schedule."""
        self.start_wall_s += paused_s

    def log_clock_due(self, now_s: float, log_time_ns: int) -> Optional[int]:
        """Bag without /clock, while waiting: the bag time [ns] to send as /clock now
        (one ``clock_period_s`` after the last, never past the waited message's
        ``log_time_ns``), else None."""
        if self.timeline is not None or now_s - self.last_clock_wall_s < self.clock_period_s:
            return None
        self.last_clock_wall_s = now_s
        bag_ns = self.first_log_ns + int((now_s - self.start_wall_s) * self.rate * 1e9)
        return min(bag_ns, log_time_ns)

    def wait_s(self, due_s: float, now_s: float, publishes_clock: bool) -> float:
        """How long to wait before looking again: until due, at most one clock period
        while a log-time clock is sent."""
        wait_s = due_s - now_s
        if publishes_clock and self.timeline is None:
            wait_s = min(wait_s, self.clock_period_s)
        return wait_s

    def clock_for_message(self, log_time_ns: int, moved: bool) -> Optional[int]:
        """The /clock [ns] to send just before the message: its log time (bag without
        /clock; call :meth:`log_clock_sent` after sending it), the recorded simulation
        time when it moved, else None."""
        if self.timeline is None:
            return log_time_ns
        return self.timeline.sim_ns if moved else None

    def log_clock_sent(self, now_s: float) -> None:
        """The log-time clock was sent at ``now_s``: the next one is due a period later."""
        self.last_clock_wall_s = now_s
