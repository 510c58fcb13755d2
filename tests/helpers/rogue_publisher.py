"""A rogue publisher in its own OS process (the attacker of docs/fault_injection.md), on ROS_DOMAIN_ID.

    python tests/helpers/rogue_publisher.py --count N [--commands] [--v2v]
        [--wait-for TOPIC=NODE ...]

Publishes, on ``/ego/accel_cmd``, full-throttle ``AccelCommand``s (2.6 m/s^2) and/or,
on ``/v2v``, ``V2VArray``s with one phantom stopped car in the CAV's lane, each stamped
with the latest ``/clock`` (the step the graph is in: the worst case for a lockstep
bridge), one per ``/clock`` tick, ``N`` of each. Unsigned (it has no key).

Protocol on stdout (one line each, flushed): ``ready`` once its publishers exist;
``matched`` once every ``NODE`` of ``--wait-for`` subscribes to its ``TOPIC`` and the
publisher of that topic has matched them all (DDS match, not a sleep); ``sent <commands> <arrays>``
after the last message; then it idles until SIGTERM/SIGINT or stdin closes.
"""
from __future__ import annotations

import argparse
import sys
import threading

import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from ecolc_common.qos import CLOCK_QOS, DATA_QOS
from ecolc_msgs.msg import AccelCommand, V2VArray, V2VReport


def say(text: str) -> None:
    print(text, flush=True)


class Rogue(Node):
    def __init__(self, count: int, commands: bool, v2v: bool, wait_for: list[str]):
        super().__init__("rogue_publisher")
        self.count = count
        self.wait_for = list(wait_for)
        self.pubs = {}
        if commands:
            self.pubs["/ego/accel_cmd"] = self.create_publisher(AccelCommand, "/ego/accel_cmd", DATA_QOS)
        if v2v:
            self.pubs["/v2v"] = self.create_publisher(V2VArray, "/v2v", DATA_QOS)
        self.sent = {topic: 0 for topic in self.pubs}
        self.matched = False
        self.done = False
        self.create_subscription(Clock, "/clock", self.on_clock, CLOCK_QOS)
        self.create_timer(0.02, self.check_match)

    def check_match(self) -> None:
        if self.matched:
            return
        for topic, pub in self.pubs.items():
            wanted = {node for t, _, node in (w.partition("=") for w in self.wait_for) if t == topic}
            subs = {i.node_name for i in self.get_subscriptions_info_by_topic(topic)}
            if not wanted <= subs or pub.get_subscription_count() < len(wanted):
                return
        self.matched = True
        say("matched")

    def on_clock(self, msg: Clock) -> None:
        if not self.matched or self.done:
            return
        stamp = msg.clock
        if "/ego/accel_cmd" in self.pubs:
            cmd = AccelCommand(accel_mps2=2.6, plan_dt_s=0.5, planned_accel_mps2=[2.6],
                               mode=AccelCommand.MODE_OPTIMAL)
            cmd.header.stamp = stamp
            self.pubs["/ego/accel_cmd"].publish(cmd)
            self.sent["/ego/accel_cmd"] += 1
        if "/v2v" in self.pubs:
            phantom = V2VReport(vehicle_id="phantom", lane=0, position_m=300.0, speed_mps=0.0, accel_mps2=0.0,
                                stamp=stamp, has_leader=False, gap_m=float("nan"), leader_speed_mps=float("nan"))
            arr = V2VArray(reports=[phantom])
            arr.header.stamp = stamp
            self.pubs["/v2v"].publish(arr)
            self.sent["/v2v"] += 1
        if min(self.sent.values()) >= self.count:
            self.done = True
            say(f"sent {self.sent.get('/ego/accel_cmd', 0)} {self.sent.get('/v2v', 0)}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--count", type=int, required=True)
    ap.add_argument("--commands", action="store_true")
    ap.add_argument("--v2v", action="store_true")
    ap.add_argument("--wait-for", nargs="*", default=[])
    args = ap.parse_args(argv)
    rclpy.init()
    node = Rogue(args.count, args.commands, args.v2v, args.wait_for)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    stop = threading.Event()
    threading.Thread(target=lambda: (sys.stdin.read(), stop.set()), daemon=True).start()
    say("ready")
    try:
        while not stop.is_set() and rclpy.ok():
            executor.spin_once(timeout_sec=0.05)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
