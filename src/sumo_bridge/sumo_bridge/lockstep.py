"""When the bridge takes its next simulation step (no rclpy; wall times are arguments).

Two clock modes (docs/architecture.md, Clocking):

* ``lockstep``: after publishing step *k* the bridge awaits the answers stamped with
  step *k*'s time (the controller's command, the estimator's estimate, on its grid the
  predictor's prediction). It advances as soon as the last one arrives, or, when one is
  missing after ``timeout_s`` of wall time, advances anyway: the timeout is counted and
  the last command holds. Answers stamped with any other time (duplicates of a step
  already answered, late answers of an older step) change nothing.
* ``realtime``: a step is due every ``step_s / realtime_factor`` wall seconds. The
  stepping timer fires once per such period; half a period of slack absorbs its jitter
  without skipping a step, and a bridge more than a second behind drops the backlog
  instead of racing to catch up.

:class:`Lockstep` holds the awaited answers, :class:`RealtimePacer` the wall time of the
next real-time step, :class:`StepClock` combines them into the stepping timer's decision
(:meth:`StepClock.tick`) and period (:meth:`StepClock.timer_period_s`).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional

from ecolc_common.schedule import on_grid

CLOCK_MODES = ("lockstep", "realtime")

#: Period of the stepping timer [s]: 1 ms while the timer paces the steps (lockstep
#: steps that wait for nobody), 50 ms while a lockstep step waits for its answers - the
#: answer's callback advances at once, the timer only checks the timeout then (polling
#: at 1 kHz cost a third of a core while waiting).
STEP_TIMER_S = 0.001
WAIT_TIMER_S = 0.05

#: Largest backlog [s of wall time] a real-time bridge keeps: further behind, it drops it.
MAX_BACKLOG_S = 1.0


def stamp_ns(t_s: float) -> int:
    """A simulation time [s] as the integer nanoseconds of the messages' stamps."""
    return int(round(t_s * 1e9))


def msg_stamp_ns(stamp) -> int:
    """The integer nanoseconds of a ``builtin_interfaces/Time`` stamp."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class Lockstep:
    """The answers a lockstep step still awaits, and since when (wall time)."""

    def __init__(self, timeout_s: float) -> None:
        self.timeout_s = float(timeout_s)
        self.awaiting_ns: Optional[int] = None   # stamp of the step whose answers we wait for
        self.missing: set[str] = set()           # kinds still missing: "command", "estimate", ...
        self._since_s = 0.0

    @property
    def waiting(self) -> bool:
        return self.awaiting_ns is not None

    def expect(self, kind: str, t_s: float, now_s: float) -> None:
        """The step at simulation time ``t_s`` awaits an answer of ``kind``."""
        self.awaiting_ns = stamp_ns(t_s)
        self.missing.add(kind)
        self._since_s = now_s

    def answer(self, kind: str, stamp: int) -> bool:
        """An answer of ``kind`` stamped ``stamp`` [ns] arrived; True when it was the
        last one the awaited step missed (the bridge advances now)."""
        if self.awaiting_ns is None or stamp != self.awaiting_ns:
            return False
        self.missing.discard(kind)
        if self.missing:
            return False
        self.awaiting_ns = None
        return True

    def is_older(self, stamp: int) -> bool:
        """``stamp`` [ns] belongs to a step before the awaited one (a late answer)."""
        return self.awaiting_ns is not None and stamp < self.awaiting_ns

    def wait_left_s(self, now_s: float) -> float:
        """Wall time left before the awaited answers time out [s] (inf: none awaited)."""
        if self.awaiting_ns is None:
            return math.inf
        return max(0.0, self.timeout_s - (now_s - self._since_s))

    def expire(self, now_s: float, force: bool = False) -> Optional[tuple[str, ...]]:
        """The missing answers, sorted, when the wait has timed out at ``now_s`` (or
        ``force``: the caller decided it has), and the wait is over; None while the
        wait goes on or when nothing is awaited."""
        if self.awaiting_ns is None:
            return None
        if not force and now_s - self._since_s < self.timeout_s:
            return None
        missing = tuple(sorted(self.missing))
        self.awaiting_ns = None
        self.missing.clear()
        return missing


class RealtimePacer:
    """Wall time of the next real-time step, one ``period_s`` after the previous one."""

    def __init__(self, period_s: float, now_s: float = 0.0) -> None:
        self.period_s = float(period_s)
        self.next_s = now_s

    def restart(self, now_s: float) -> None:
        """The first step is due at ``now_s``."""
        self.next_s = now_s

    def due(self, now_s: float) -> bool:
        """True (and the following step scheduled) when a step is due at ``now_s``."""
        if now_s < self.next_s - 0.5 * self.period_s:
            return False
        self.next_s = max(self.next_s + self.period_s, now_s - MAX_BACKLOG_S)
        return True


@dataclass(frozen=True)
class Tick:
    """What the stepping timer does now: advance or not, and which awaited answers
    timed out first (empty: none)."""

    advance: bool
    timed_out: tuple[str, ...] = ()


class StepClock:
    """The stepping decision of one bridge: lockstep waits, then real-time pacing.

    In lockstep a step awaits the command when the CAV is on the road and ``command``
    (the controller drives it), the estimate when ``estimate``, and the prediction on
    the grid of ``prediction_period_s`` (None: never)."""

    def __init__(self, clock_mode: str, step_s: float, realtime_factor: float, timeout_s: float,
                 command: bool = False, estimate: bool = False, prediction_period_s: Optional[float] = None) -> None:
        if clock_mode not in CLOCK_MODES:
            raise ValueError(f"clock_mode '{clock_mode}' is not one of {', '.join(CLOCK_MODES)}")
        self.realtime = clock_mode == "realtime"
        self.lockstep = Lockstep(timeout_s)
        self.pacer = RealtimePacer(step_s / realtime_factor) if self.realtime else None
        self._command, self._estimate, self._prediction_period_s = command, estimate, prediction_period_s

    def stepped(self, t_s: float, ego_present: bool, now_s: float) -> tuple[str, ...]:
        """The step at simulation time ``t_s`` was published: the answers it awaits
        (lockstep only; none in real time)."""
        if self.realtime:
            return ()
        kinds = tuple(kind for due, kind in (
            (self._command and ego_present, "command"), (self._estimate, "estimate"),
            (self._prediction_period_s is not None and on_grid(t_s, self._prediction_period_s), "prediction"))
            if due)
        for kind in kinds:
            self.lockstep.expect(kind, t_s, now_s)
        return kinds

    def start(self, now_s: float) -> None:
        """SUMO is running: the first step is due now."""
        if self.pacer is not None:
            self.pacer.restart(now_s)

    def tick(self, now_s: float, wait_expired: bool = False) -> Tick:
        """The stepping timer fired at ``now_s`` (``wait_expired``: the awaited answers
        count as timed out now)."""
        timed_out: tuple[str, ...] = ()
        if self.lockstep.waiting:
            expired = self.lockstep.expire(now_s, force=wait_expired)
            if expired is None:
                return Tick(False)
            timed_out = expired
        if self.pacer is not None and not self.pacer.due(now_s):
            return Tick(False, timed_out)
        return Tick(True, timed_out)

    def idle_period_s(self) -> float:
        """Stepping timer period while no answer is awaited: one step period in real
        time, :data:`STEP_TIMER_S` in lockstep."""
        return self.pacer.period_s if self.pacer is not None else STEP_TIMER_S

    def timer_period_s(self) -> float:
        """Stepping timer period now: :data:`WAIT_TIMER_S` while answers are awaited."""
        return WAIT_TIMER_S if self.lockstep.waiting else self.idle_period_s()
