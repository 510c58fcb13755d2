"""Graph detection over clean starts: does a node that joins the graph ever look foreign?

A child process (``python tests/helpers/clean_starts.py --child``) is the bound
sources of a clean graph: node ``sumo_bridge`` publishing ``/v2v`` and node
``ecolc_controller`` publishing ``/ego/accel_cmd``, on ``ROS_DOMAIN_ID``; it prints
``ready`` and lives until its stdin closes. :func:`watch_starts` starts it ``n`` times
and, while each one joins (until both bound names are listed, then 0.3 s more), polls
the topics' publishers every millisecond through :class:`SourceGate` bound to those
names, as the bridge, estimator and predictor do. It counts the alarms the gates raise
and, as the reference of the same run, the polls that listed a publisher without a name
yet (``_NODE_NAME_UNKNOWN_``): each such listing was an alarm before discovery
placeholders were told apart from foreign nodes.
"""
from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

TOPICS = {"/v2v": "sumo_bridge", "/ego/accel_cmd": "ecolc_controller"}
HERE = Path(__file__).resolve()


def child() -> int:
    import rclpy
    from rclpy.executors import SingleThreadedExecutor

    from ecolc_common.qos import DATA_QOS
    from ecolc_msgs.msg import AccelCommand, V2VArray

    rclpy.init()
    bridge, controller = rclpy.create_node("sumo_bridge"), rclpy.create_node("ecolc_controller")
    bridge.create_publisher(V2VArray, "/v2v", DATA_QOS)
    controller.create_publisher(AccelCommand, "/ego/accel_cmd", DATA_QOS)
    executor = SingleThreadedExecutor()
    for node in (bridge, controller):
        executor.add_node(node)
    print("ready", flush=True)
    import threading

    threading.Thread(target=lambda: (sys.stdin.read(), rclpy.try_shutdown()), daemon=True).start()
    try:
        executor.spin()
    except Exception:  # noqa: BLE001 - shut down from the stdin thread
        pass
    return 0


def watch_starts(n: int, domain_id: int, settle_s: float = 0.3, timeout_s: float = 60.0) -> dict:
    """``n`` clean starts of the child; returns ``alarms`` (raised by the gates),
    ``unknown_listings`` (polls that listed a nameless publisher), ``polls``, ``starts``."""
    import rclpy
    from rclpy.context import Context

    from ecolc_common.source_gate import UNKNOWN_NODE_NAME, SourceGate

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    watcher = rclpy.create_node("_clean_start_watcher", context=context)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1")
    out = {"starts": 0, "alarms": 0, "unknown_listings": 0, "polls": 0, "foreign": []}
    try:
        for _ in range(n):
            gates = {topic: SourceGate(topic, bound) for topic, bound in TOPICS.items()}
            proc = subprocess.Popen([sys.executable, str(HERE), "--child"], env=env, stdin=subprocess.PIPE,
                                    stdout=subprocess.PIPE, text=True)
            deadline, listed_at = time.monotonic() + timeout_s, None
            while time.monotonic() < deadline:
                complete = True
                for topic, gate in gates.items():
                    infos = watcher.get_publishers_info_by_topic(topic)
                    names = [(i.node_name, i.node_namespace) for i in infos]
                    out["unknown_listings"] += any(name == UNKNOWN_NODE_NAME for name, _ in names)
                    appeared, _ = gate.set_publishers(names)
                    out["foreign"] += appeared
                    complete = complete and any(name == gate.bound_node for name, _ in names)
                out["polls"] += 1
                if complete and listed_at is None:
                    listed_at = time.monotonic()
                if listed_at is not None and time.monotonic() - listed_at >= settle_s:
                    break
                time.sleep(0.001)
            else:
                raise TimeoutError("the child's publishers were not listed in time")
            out["alarms"] += sum(g.alarms for g in gates.values())
            out["starts"] += 1
            proc.stdin.close()
            proc.wait(timeout=30)
            while any(watcher.get_publishers_info_by_topic(t) for t in TOPICS) and time.monotonic() < deadline:
                time.sleep(0.01)     # gone from the graph before the next clean start
    finally:
        watcher.destroy_node()
        context.try_shutdown()
    return out


if __name__ == "__main__":
    if sys.argv[1:] == ["--child"]:
        sys.exit(child())
    print(watch_starts(int(sys.argv[1]) if len(sys.argv) > 1 else 3, int(os.environ.get("ROS_DOMAIN_ID", "77"))))
