"""The stepping publisher of an open-loop replay (:class:`LockstepFeeder`).

It publishes the recorded inputs one step at a time and waits, before the next
step, until the vehicle-side nodes answered that step. One step goes out in phases:

1. ``/clock`` = the step time; wait until every node's ROS clock shows it
   (the clock is republished while waiting, as it is best effort);
2. ``/spat`` and ``/ego/state`` (to estimator and predictor), then a short settle
   time, because the estimator pairs a ``/v2v`` array with the ego state of the same
   stamp that it *already* holds;
3. ``/v2v``; wait for the estimate of this stamp and, on the prediction grid, the
   prediction;
4. the ego state to the controller, on its own topic (the controller is started with
   ``/ego/state`` remapped to :data:`CONTROLLER_EGO_TOPIC`); wait for its command.

Phase 4 after 3 means the controller finds the prediction of this step when the ego
state arrives, so its result never depends on how long the predictor took (its
``prediction_wait_s`` is a wall-clock limit). The closed loop gives the controller
the same inputs: the bridge waits for the command, which waits for the prediction.
Every wait has a timeout; a timeout is logged and reported, and the replay goes on.
"""
from __future__ import annotations

import threading
import time
from collections import Counter
from functools import partial

from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray
from ecolc_common.qos import CLOCK_QOS, DATA_QOS, LOSSLESS_QOS
from ecolc_msgs.msg import AccelCommand, EgoState, SPaT, TrafficPrediction, TrafficState, V2VArray
from ecolc_system.open_loop_bag import (CLOCK, COMMAND, DIAGNOSTICS, EGO, ESTIMATE, OUTPUT_KINDS, PREDICTION,
                                        SPAT, V2V, Step, stamp_ns)

#: Where the controller's ego state goes when it is sent after the prediction.
CONTROLLER_EGO_TOPIC = "/open_loop/controller/ego_state"
_INPUT_CLASSES = {CLOCK: Clock, SPAT: SPaT, EGO: EgoState, V2V: V2VArray}
_OUTPUT_CLASSES = {ESTIMATE: TrafficState, PREDICTION: TrafficPrediction, COMMAND: AccelCommand}


#: Node name of the feeder (the vehicle nodes' bound V2V source in an open-loop replay).
FEEDER_NODE = "ecolc_open_loop"


class LockstepFeeder(Node):
    """Publish recorded steps and track the outputs of each step by header stamp."""

    def __init__(self, *, clocks=(), settle_s: float = 0.02, defer_controller_ego: bool = True,
                 node_name: str = FEEDER_NODE, **kwargs):
        super().__init__(node_name, **kwargs)
        self.clocks = list(clocks)          # ROS clocks of the nodes fed (sim time)
        self.settle_s = float(settle_s)
        self.pubs = {topic: self.create_publisher(cls, topic, CLOCK_QOS if topic == CLOCK else DATA_QOS)
                     for topic, cls in _INPUT_CLASSES.items()}
        self.pub_controller_ego = (self.create_publisher(EgoState, CONTROLLER_EGO_TOPIC, DATA_QOS)
                                   if defer_controller_ego else None)
        self._cond = threading.Condition()
        self.received: dict[str, set[int]] = {kind: set() for kind in OUTPUT_KINDS}
        self.counts: Counter[str] = Counter()
        for kind, topic in OUTPUT_KINDS.items():
            self.create_subscription(_OUTPUT_CLASSES[topic], topic, partial(self._on_output, kind, topic),
                                     LOSSLESS_QOS)
        self.create_subscription(DiagnosticArray, DIAGNOSTICS, self._on_diagnostics, LOSSLESS_QOS, raw=True)

    # -- outputs -----------------------------------------------------------------------
    def _on_output(self, kind: str, topic: str, msg) -> None:
        with self._cond:
            self.received[kind].add(stamp_ns(msg.header.stamp))
            self.counts[topic] += 1
            self._cond.notify_all()

    def _on_diagnostics(self, _data) -> None:
        with self._cond:
            self.counts[DIAGNOSTICS] += 1

    def wait_outputs(self, kinds, t_ns: int, timeout_s: float) -> set[str]:
        """Wait until an output of each kind stamped ``t_ns`` arrived; the kinds still missing."""
        def missing():
            return {k for k in kinds if t_ns not in self.received[k]}

        with self._cond:
            self._cond.wait_for(lambda: not missing(), timeout=timeout_s)
            return missing()

    # -- inputs ------------------------------------------------------------------------
    def publish_clock(self, t_ns: int, timeout_s: float) -> bool:
        """Publish the clock and wait until every fed node's clock reached it."""
        clock = Clock(clock=Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000))
        deadline = time.monotonic() + timeout_s
        while True:
            self.pubs[CLOCK].publish(clock)
            resend = time.monotonic() + 0.05
            while time.monotonic() < resend:
                if all(c.now().nanoseconds == t_ns for c in self.clocks):
                    return True
                time.sleep(0.0005)
            if time.monotonic() > deadline:
                return False

    def feed(self, step: Step, expected: set[str], *, clock_last: bool = False,
             timeout_s: float = 10.0, command_timeout_s: float | None = None) -> set[str]:
        """Publish ``step`` in phases and wait for its ``expected`` outputs; returns what is missing.

        ``clock_last`` publishes the clock after the data (first step: otherwise the
        estimator's no-input timer could race the first ``/v2v`` on the clock jump).
        """
        t_ns = step.stamp_ns
        missing = set()
        if not clock_last and not self.publish_clock(t_ns, timeout_s):
            missing.add("clock")
        for m in step.of(SPAT):
            self.pubs[SPAT].publish(m.data)
        for m in step.of(EGO):
            self.pubs[EGO].publish(m.data)
        if step.has(EGO) or step.has(SPAT):
            time.sleep(self.settle_s)
        for m in step.of(V2V):
            self.pubs[V2V].publish(m.data)
        if clock_last and not self.publish_clock(t_ns, timeout_s):
            missing.add("clock")
        missing |= self.wait_outputs(expected - {"command"}, t_ns, timeout_s)
        if self.pub_controller_ego is not None:
            for m in step.of(EGO):
                self.pub_controller_ego.publish(m.data)
        if "command" in expected:
            missing |= self.wait_outputs({"command"}, t_ns, command_timeout_s or timeout_s)
        return missing

