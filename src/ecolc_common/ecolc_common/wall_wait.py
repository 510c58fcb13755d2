"""A message held for at most a wall-clock time: the nodes' waits for a peer's input.

Under ``use_sim_time`` the ROS clock stands still while a lockstep step waits, so a wait
is limited on the steady clock (the estimator's wait for an ego state, the predictor's for
its step's inputs, the controller's for a prediction): :meth:`WallWait.hold` keeps a message and starts a
one-shot timer of ``wait_s`` that calls ``on_timeout``; :meth:`WallWait.take` ends the
wait (the timer is cancelled and destroyed) and returns the message. A polling timer
instead cost about 4 % of a core while idle.
"""
from __future__ import annotations

from typing import Any, Callable

from rclpy.clock import Clock, ClockType


class WallWait:
    """One held message and the one-shot steady-clock timer that limits its wait."""

    def __init__(self, node, wait_s: float, on_timeout: Callable[[], None], callback_group=None):
        self._node, self.wait_s, self._on_timeout, self._group = node, float(wait_s), on_timeout, callback_group
        self.held: Any = None
        self._timer = None

    def hold(self, msg: Any) -> None:
        """Hold ``msg`` (a held one must have been taken first) and start the limit."""
        self.take()
        self.held = msg
        self._timer = self._node.create_timer(self.wait_s, self._on_timeout, callback_group=self._group,
                                              clock=Clock(clock_type=ClockType.STEADY_TIME))

    def take(self) -> Any:
        """The held message (None if none); the wait and its timer end."""
        held, self.held = self.held, None
        if self._timer is not None:
            self._timer.cancel()
            self._node.destroy_timer(self._timer)
            self._timer = None
        return held
