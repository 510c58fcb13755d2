"""Periodic work aligned to ROS time (no rclpy import).

Estimator (0.5 s), predictor and controller (1 s) run their cycles on the grid
``t = n * period`` of ROS time, so that in lockstep the predictor's output for time
``t`` is exactly what the controller waits for at ``t``, whatever time the CAV
entered the corridor.
"""
import math

#: Stamps within this of a grid point count as on it [s].
TIME_EPS_S = 1e-6


def period_index(t_s: float, period_s: float) -> int:
    """Index ``n`` of the period ``[n p, (n+1) p)`` that contains ``t_s``."""
    return math.floor((t_s + TIME_EPS_S) / period_s)


def is_due(t_s: float, last_s: float | None, period_s: float) -> bool:
    """True if a cycle is due at ``t_s``: the first one, or ``t_s`` is in a later period
    than the last cycle. A time before the last cycle (clock restarted) is due too."""
    if last_s is None or t_s < last_s - TIME_EPS_S:
        return True
    return period_index(t_s, period_s) > period_index(last_s, period_s)


def on_grid(t_s: float, period_s: float) -> bool:
    """True if ``t_s`` is a grid point ``n * period_s``."""
    return abs(t_s - period_index(t_s, period_s) * period_s) <= TIME_EPS_S
