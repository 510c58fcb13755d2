"""A small /diagnostics publisher: counters and a level per node.

Each node keeps named counters (reports dropped as NaN, stale, duplicated, ...)
and a current level with a message; ``publish()`` sends them as one
``diagnostic_msgs/DiagnosticStatus`` so ``rqt_robot_monitor`` or a bag reader
sees why a node degraded.
"""
from __future__ import annotations

from collections import Counter

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

# DiagnosticStatus levels as ints (the message class defines them as one-byte bytes).
OK = 0
WARN = 1
ERROR = 2
STALE = 3


class DiagnosticsReporter:
    """Counters + level of one node, published on ``/diagnostics``."""

    def __init__(self, node, hardware_id: str = "ecolc"):
        from ecolc_common.qos import DATA_QOS

        self._node = node
        self._pub = node.create_publisher(DiagnosticArray, "/diagnostics", DATA_QOS)
        self._name = f"{node.get_name()}"
        self._hardware_id = hardware_id
        self.counters: Counter[str] = Counter()
        self.values: dict[str, str] = {}
        self.level = OK
        self.message = "ok"

    def count(self, key: str, n: int = 1) -> None:
        self.counters[key] += n

    def set(self, key: str, value) -> None:
        self.values[key] = str(value)

    def set_level(self, level: int, message: str) -> None:
        """Set the current level; a change of level or message is logged once."""
        if (level, message) != (self.level, self.message):
            # rclpy ties one severity to each call site, hence one call per level.
            log = self._node.get_logger()
            if level == OK:
                log.info(f"status: {message}")
            elif level == WARN:
                log.warning(f"status: {message}")
            else:
                log.error(f"status: {message}")
        self.level, self.message = level, message

    def publish(self, stamp=None) -> DiagnosticArray:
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
