"""Conversions between ROS time messages and float seconds (no rclpy import)."""
import math

from builtin_interfaces.msg import Time


def to_time_msg(t_s: float) -> Time:
    """``builtin_interfaces/Time`` for ``t_s`` seconds (t_s >= 0, finite)."""
    if not math.isfinite(t_s) or t_s < 0.0:
        raise ValueError(f"time must be finite and >= 0, got {t_s}")
    sec = int(math.floor(t_s))
    nanosec = int(round((t_s - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec, nanosec = sec + 1, nanosec - 1_000_000_000
    return Time(sec=sec, nanosec=nanosec)


def to_seconds(stamp: Time) -> float:
    """Float seconds of a ``builtin_interfaces/Time``."""
    return stamp.sec + stamp.nanosec * 1e-9
