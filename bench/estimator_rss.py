#!/usr/bin/env python3
"""RSS of a standalone estimator process fed with recorded SUMO steps (not in ``make bench``).

Separates the estimator's memory from the rest of the soak: one SUMO run of the default
scenario (Krauss, no ROS) is recorded, then replayed over and over into an
``ecolc_estimator estimator`` process (``tools/run``, own DDS domain), in lockstep on its
``/traffic/estimate``, for ``--sim-hours`` of simulated time, either

* ``--clock restart``: every replay starts at the recording's first stamp again (the
  clock jumps back, as between the soak's episodes; the estimator starts a new filter),
* ``--clock continuous``: the stamps keep increasing (a vehicle that drives on).

Prints the process's RSS every half simulated hour.

    python bench/estimator_rss.py [--clock restart|continuous] [--sim-hours 2]
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _graph import NodeProcesses, vehicle_params  # noqa: E402


def record_steps(seed: int):
    """The steps of a Krauss run of the default scenario, and its signal's intersection id."""
    from sumo_bridge.scenario import load_scenario
    from sumo_bridge.sim import SumoSession

    steps = []
    scenario = load_scenario(None, {"seed": seed})
    with tempfile.TemporaryDirectory(prefix="estimator-rss-") as tmp:
        with SumoSession(scenario, Path(tmp), cav_mode="krauss") as session:
            while not session.done:
                steps.append(session.step())
    return steps, scenario.signal.intersection_id


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clock", choices=("restart", "continuous"), default="restart")
    ap.add_argument("--sim-hours", type=float, default=2.0)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    import psutil
    import rclpy
    from rclpy.node import Node
    from rosgraph_msgs.msg import Clock

    from ecolc_common.qos import CLOCK_QOS, DATA_QOS
    from ecolc_common.timeconv import to_time_msg
    from ecolc_system.domain_lease import lease_domain
    from ecolc_msgs.msg import EgoState, SPaT, TrafficState, V2VArray
    from sumo_bridge import convert

    steps, intersection_id = record_steps(args.seed)
    episode_s = steps[-1].time_s
    step_s = steps[1].time_s - steps[0].time_s
    with lease_domain(hint=13) as lease, tempfile.TemporaryDirectory(prefix="estimator-rss-") as tmp, \
            NodeProcesses(lease.domain_id, Path(tmp)) as procs:
        proc = procs.start("estimator", vehicle_params()["estimator"])
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=lease.domain_id)
        node = Node("estimator_rss_feeder", context=context)
        executor = rclpy.executors.SingleThreadedExecutor(context=context)
        executor.add_node(node)
        last = {"t": None}
        node.create_subscription(TrafficState, "/traffic/estimate",
                                 lambda m: last.__setitem__("t", m.header.stamp.sec + m.header.stamp.nanosec * 1e-9),
                                 DATA_QOS)
        pubs = {"clock": node.create_publisher(Clock, "/clock", CLOCK_QOS),
                "v2v": node.create_publisher(V2VArray, "/v2v", DATA_QOS),
                "ego": node.create_publisher(EgoState, "/ego/state", DATA_QOS),
                "spat": node.create_publisher(SPaT, "/spat", DATA_QOS)}
        while pubs["v2v"].get_subscription_count() < 1 or node.count_publishers("/traffic/estimate") < 1:
            executor.spin_once(timeout_sec=0.1)
        time.sleep(1.0)
        ps = psutil.Process(proc.pid)
        sim_s, k, next_report, timeouts = 0.0, 0, 0.0, 0
        while sim_s < args.sim_hours * 3600.0:
            r = steps[k % len(steps)]
            t = r.time_s + (k // len(steps)) * episode_s if args.clock == "continuous" else r.time_s
            pubs["clock"].publish(Clock(clock=to_time_msg(t)))
            if r.spat is not None:
                pubs["spat"].publish(convert.spat_msg(r, intersection_id, t))
            if r.ego is not None:
                pubs["ego"].publish(convert.ego_state_msg(r.ego, "cav", t))
            v2v = convert.v2v_array_msg(r.v2v, t)
            for rep in v2v.reports:
                rep.stamp = to_time_msg(t)
            pubs["v2v"].publish(v2v)
            deadline = time.monotonic() + 5.0
            while last["t"] is None or abs(last["t"] - t) > 1e-6:
                executor.spin_once(timeout_sec=0.05)
                if time.monotonic() > deadline:
                    timeouts += 1
                    break
            k += 1
            sim_s += step_s
            if sim_s >= next_report:
                print(f"{args.clock}: {sim_s / 3600:5.2f} simulated h, estimator RSS "
                      f"{ps.memory_info().rss / 2**20:6.1f} MB", flush=True)
                next_report += 1800.0
        print(f"{args.clock}: {sim_s / 3600:5.2f} simulated h, estimator RSS {ps.memory_info().rss / 2**20:6.1f} MB "
              f"({k // len(steps)} replays of {episode_s:.0f} s, {timeouts} steps without an estimate)")
        executor.shutdown()
        node.destroy_node()
        context.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
