"""A small /diagnostics publisher: counters and a level per node.

Each node keeps named counters (reports dropped as NaN, stale, duplicated, ...)
and a current level with a message; ``publish()`` sends them as one
``diagnostic_msgs/DiagnosticStatus`` so ``rqt_robot_monitor`` or a bag reader
sees why a node degraded.
"""
from __future__ import annotations

import re
import time
from collections import Counter
from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

# DiagnosticStatus levels as ints (the message class defines them as one-byte bytes).
OK = 0
WARN = 1
ERROR = 2
STALE = 3


_NUMBER = re.compile(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?")


#: A status already logged is not logged again for this long [s, wall time]: a node that
#: flaps between two states (fallback <-> optimal in a degraded real-time run, 2-4 times
#: a second) logs each once per window, then how many changes it left out.
REPEAT_WINDOW_S = 10.0


class StatusLog:
    """Which status changes deserve a log line: a change of level, or a kind of message
    not seen since the level last changed. The kind is the message with its numbers
    replaced by ``#`` ("gap 3.1 m" and "gap 2.9 m" are one kind). Kinds seen are
    forgotten on a level change, so a fault that comes back after recovery is logged
    again - unless that same (level, kind) was logged less than ``window_s`` ago: then
    the change is suppressed and counted (:meth:`take_suppressed`), and once the window
    has passed :meth:`flush_due` says the current status should be logged (so the log
    never ends on a state the node has left). Times are the caller's (wall, seconds)."""

    def __init__(self, level: int = OK, message: str = "ok", window_s: float = REPEAT_WINDOW_S):
        self.level = level
        self.window_s = window_s
        self._seen: set[str] = {self.kind(message)}
        self._logged_at: dict[tuple[int, str], float] = {}
        self._last_line_s = -float("inf")
        self.suppressed = 0          # changes left out since the last line
        self.suppressed_total = 0

    @staticmethod
    def kind(message: str) -> str:
        return _NUMBER.sub("#", message)

    def changed(self, level: int, message: str, now_s: float = 0.0) -> bool:
        kind = self.kind(message)
        if level != self.level:
            self.level, self._seen = level, {kind}
        elif kind in self._seen:
            return False
        else:
            self._seen.add(kind)
        last = self._logged_at.get((level, kind))
        if last is not None and now_s - last < self.window_s:
            self.suppressed += 1
            self.suppressed_total += 1
            return False
        self._logged_at[(level, kind)] = self._last_line_s = now_s
        return True

    def flush_due(self, now_s: float) -> bool:
        """Changes were suppressed since the last line, and a window has passed: log
        the current status now (then it counts as logged)."""
        if not self.suppressed or now_s - self._last_line_s < self.window_s:
            return False
        self._last_line_s = now_s
        return True

    def take_suppressed(self) -> int:
        """Changes suppressed since the last line (and reset the count)."""
        n, self.suppressed = self.suppressed, 0
        return n


class DiagnosticsReporter:
    """Counters + level of one node, published on ``/diagnostics``."""

    def __init__(self, node, hardware_id: str = "ecolc", clock: Callable[[], float] = time.monotonic):
        from ecolc_common.qos import DATA_QOS

        self._node = node
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", DATA_QOS)
        self._name = f"{node.get_name()}"
        self._hardware_id = hardware_id
        self.counters: Counter[str] = Counter()
        self.values: dict[str, str] = {}
        self.level = OK
        self.message = "ok"
        self._status_log = StatusLog(OK, "ok")
        self._clock = clock

    def count(self, key: str, n: int = 1) -> None:
        self.counters[key] += n

    def set(self, key: str, value) -> None:
        self.values[key] = str(value)

    def set_level(self, level: int, message: str) -> None:
        """Set the current level and message (published on every ``publish``).

        Logged once per status change (:class:`StatusLog`): a new level, or a message
        not yet seen since the level last changed. A node that alternates between two
        fallback reasons step by step logs each reason once, not every step; one that
        flaps between levels logs each status at most once per ``REPEAT_WINDOW_S``,
        with the count of the changes it left out (also ``status_changes_suppressed``
        on /diagnostics)."""
        if self._status_log.changed(level, message, self._clock()):
            self._log_status(level, message)
        self.level, self.message = level, message

    def _log_status(self, level: int, message: str) -> None:
        suppressed = self._status_log.take_suppressed()
        text = f"status: {message}" + (f" ({suppressed} status changes not logged since the last line)"
                                       if suppressed else "")
        # rclpy ties one severity to each call site, hence one call per level.
        log = self._node.get_logger()
        if level == OK:
            log.info(text)
        elif level == WARN:
            log.warning(text)
        else:
            log.error(text)

    def publish(self, stamp=None) -> DiagnosticArray:
        if self._status_log.flush_due(self._clock()):
            self._log_status(self.level, self.message)
        if self._status_log.suppressed_total:
            self.values["status_changes_suppressed"] = str(self._status_log.suppressed_total)
        array = DiagnosticArray()
        if stamp is not None:
            array.header.stamp = stamp
        status = DiagnosticStatus(level=bytes([self.level]), name=self._name,
                                  message=self.message, hardware_id=self._hardware_id)
        status.values = [KeyValue(key=k, value=str(v)) for k, v in sorted(self.counters.items())]
        status.values += [KeyValue(key=k, value=v) for k, v in sorted(self.values.items())]
        array.status = [status]
        self._pub.publish(array)
        return array
