"""The controller node over DDS: an ego state on the re-plan grid waits for the
prediction of its stamp, at most ``prediction_wait_s`` of wall time."""
from __future__ import annotations

import math
import time
from collections import defaultdict

import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from diagnostic_msgs.msg import DiagnosticArray
from ecolc_common.qos import CLOCK_QOS, LOSSLESS_QOS
from ecolc_common.timeconv import to_seconds, to_time_msg
from ecolc_controller.node import ControllerNode
from ecolc_msgs.msg import AccelCommand, EgoState

pytestmark = [pytest.mark.dds]


class Peer(Node):
    """Publishes /clock and /ego/state; keeps the commands and /diagnostics."""

    def __init__(self, **kwargs):
        super().__init__("controller_peer", **kwargs)
        self.clock = self.create_publisher(Clock, "/clock", CLOCK_QOS)
        self.ego = self.create_publisher(EgoState, "/ego/state", LOSSLESS_QOS)
        self.msgs = defaultdict(list)
        for topic, t in (("/ego/accel_cmd", AccelCommand), ("/diagnostics", DiagnosticArray)):
            self.create_subscription(t, topic, lambda m, k=topic: self.msgs[k].append((time.monotonic(), m)),
                                     LOSSLESS_QOS)

    def send(self, t_s: float) -> float:
        self.clock.publish(Clock(clock=to_time_msg(t_s)))
        msg = EgoState(vehicle_id="cav", lane=1, position_m=100.0 + 10.0 * t_s, speed_mps=10.0, accel_mps2=0.0,
                       has_leader=False, gap_m=math.nan, leader_speed_mps=math.nan)
        msg.header.stamp = to_time_msg(t_s)
        self.ego.publish(msg)
        return time.monotonic()

    def diag_at(self, t_s: float) -> dict | None:
        """The controller's diagnostic values published with stamp ``t_s``, if any."""
        for _, array in self.msgs["/diagnostics"]:
            if to_seconds(array.header.stamp) == t_s:
                for status in array.status:
                    if status.name == "ecolc_controller":
                        return {kv.key: kv.value for kv in status.values}
        return None

    def diag(self) -> dict:
        values = {}
        for _, array in self.msgs["/diagnostics"]:
            for status in array.status:
                if status.name == "ecolc_controller":
                    values = {kv.key: kv.value for kv in status.values}
        return values


def test_missing_prediction_is_waited_for_then_the_engagement_filter_answers(ros_graph):
    wait_s = 1.0   # long against DDS delivery on a loaded machine, short for the suite
    node = ros_graph.add(ControllerNode, parameter_overrides=[Parameter("use_sim_time", value=True),
                                                              Parameter("prediction_wait_s", value=wait_s)])
    peer = ros_graph.add(Peer)
    # both ways: the peer's /clock and /ego/state reach the controller, its commands
    # and diagnostics reach the peer
    assert not ros_graph.wait_matched(), "controller and peer matched"
    sent = peer.send(10.0)                     # on the 1 s grid: waits for /traffic/prediction
    assert ros_graph.spin_until(lambda: len(peer.msgs["/ego/accel_cmd"]) >= 1, 30.0)
    received, cmd = peer.msgs["/ego/accel_cmd"][0]
    # it waited (a lower bound holds under any load; how promptly it answers after the
    # wait is a timing property, not checked here)
    assert received - sent >= wait_s - 0.05, received - sent
    # no prediction has ever come (engagement): the CAV keeps its speed inside the safe
    # set, no reflex brake of the safe law
    assert to_seconds(cmd.header.stamp) == 10.0 and cmd.mode == AccelCommand.MODE_HOLD
    assert "engaging: no prediction yet" in cmd.reason and cmd.accel_mps2 == 0.0
    assert ros_graph.spin_until(lambda: peer.diag().get("prediction_wait_timeouts") == "1", 30.0)

    peer.send(10.5)                            # off the grid: answered at once, nothing waits
    assert ros_graph.spin_until(lambda: len(peer.msgs["/ego/accel_cmd"]) >= 2, 30.0)
    assert to_seconds(peer.msgs["/ego/accel_cmd"][1][1].header.stamp) == 10.5
    assert node._wait.held is None and node._wait._timer is None
    # the answer's own diagnostics (stamped 10.5): no second wait timed out
    assert ros_graph.spin_until(lambda: peer.diag_at(10.5) is not None, 30.0)
    assert peer.diag_at(10.5).get("prediction_wait_timeouts") == "1"
