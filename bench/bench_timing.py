"""Timing properties that the tests no longer bound (they raced stalls on a loaded box).

The tests check what must hold under any load (order, content, lower bounds, that a
wait happened or did not); how long things take is measured here, beside the target
each test used to assert:

* replay of a 4 s bag at rate 8 (target: about 0.5 s, at most 2.5 s) and at rate 0
  (no waiting: well under 2.5 s), resume to ``done`` (``test_bag.py``);
* the controller's answer to an ego state on the re-plan grid without a prediction
  (target: ``prediction_wait_s`` + at most 1 s) and off the grid (target: at once,
  well under ``prediction_wait_s``), send to receipt over DDS (``test_controller_wait.py``);
* a second, fully cached call of ``run_sweep`` (target: under 5 s, ``test_sweep.py``)
  with ``--sweep`` (runs two tiny SUMO runs first, about a minute).

    python bench/bench_timing.py [--repeats 5] [--sweep]
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _util import fmt, machine, machine_line, stats, write_section  # noqa: E402


def replay_times(repeats: int) -> dict:
    from rclpy.node import Node
    from rclpy.qos import QoSProfile
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    from ecolc_bag.bag_writer import BagWriter
    from ecolc_bag.replay_node import Replay
    from ecolc_system.graph import InProcessGraph

    out = {}
    with tempfile.TemporaryDirectory() as tmp, InProcessGraph() as graph:
        bag = Path(tmp) / "timed"
        with BagWriter(bag) as writer:
            writer.add_topic("/timed", "std_msgs/msg/String")
            for k in range(11):   # 4.0 s of recorded time
                writer.write("/timed", serialize_message(String(data=str(k))),
                             log_time_ns=1_000_000_000_000 + k * 400_000_000)
        received = []
        node = graph.add(Node, "bench_replay_sink")
        node.create_subscription(String, "/timed", lambda m: received.append(m.data), QoSProfile(depth=1000))
        for rate in (8.0, 0.0):
            samples = []
            for _ in range(repeats):
                received.clear()
                replay = graph.add(Replay, bag=str(bag), rate=rate, start_paused=True)
                assert graph.spin_until(lambda: all(n >= 1 for n in replay.subscription_counts().values()), 30.0)
                t0 = time.monotonic()
                replay.resume()
                assert replay.wait_done(60.0)
                samples.append(time.monotonic() - t0)
                graph.spin_until(lambda: len(received) == 11, 30.0)
                graph.remove(replay)
            out[f"rate_{rate:g}"] = stats(samples)
    return out


def controller_times(repeats: int, wait_s: float = 1.0) -> dict:
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from rosgraph_msgs.msg import Clock

    from ecolc_common.qos import CLOCK_QOS, LOSSLESS_QOS
    from ecolc_common.timeconv import to_time_msg
    from ecolc_controller.node import ControllerNode
    from ecolc_msgs.msg import AccelCommand, EgoState
    from ecolc_system.graph import InProcessGraph

    on_grid, off_grid = [], []
    with InProcessGraph() as graph:
        graph.add(ControllerNode, parameter_overrides=[Parameter("use_sim_time", value=True),
                                                       Parameter("prediction_wait_s", value=wait_s)])
        peer = graph.add(Node, "bench_controller_peer")
        clock = peer.create_publisher(Clock, "/clock", CLOCK_QOS)
        ego = peer.create_publisher(EgoState, "/ego/state", LOSSLESS_QOS)
        got = []
        peer.create_subscription(AccelCommand, "/ego/accel_cmd", lambda m: got.append(time.monotonic()), LOSSLESS_QOS)
        assert not graph.wait_matched(), "controller and peer matched"

        def send(t_s: float) -> float:
            clock.publish(Clock(clock=to_time_msg(t_s)))
            msg = EgoState(vehicle_id="cav", lane=1, position_m=100.0 + 10.0 * t_s, speed_mps=10.0,
                           accel_mps2=0.0, has_leader=False, gap_m=math.nan, leader_speed_mps=math.nan)
            msg.header.stamp = to_time_msg(t_s)
            n = len(got)
            sent = time.monotonic()
            ego.publish(msg)
            assert graph.spin_until(lambda: len(got) > n, 30.0)
            return got[-1] - sent

        for i in range(repeats):
            t = 10.0 + 2.0 * i
            on_grid.append(send(t))          # waits for a prediction that never comes
            off_grid.append(send(t + 0.5))   # answered at once
    return {"prediction_wait_s": wait_s, "on_grid": stats(on_grid), "off_grid": stats(off_grid)}


def cached_sweep_time() -> dict:
    from ecolc_eval.runner.run_config import RunConfig
    from ecolc_eval.sweep import run_sweep
    from sumo_bridge.scenario import default_scenario_path

    configs = [RunConfig(scenario_path=str(default_scenario_path()), seed=s, controller="krauss",
                         volume_vphpl=400, overrides={"simulation.end_s": 60.0}) for s in (101, 102)]
    with tempfile.TemporaryDirectory() as tmp:
        run_sweep(configs, tmp, workers=1, progress=False)
        t0 = time.monotonic()
        again = run_sweep(configs, tmp, progress=False)
        took = time.monotonic() - t0
    assert all(o.cached for o in again)
    return stats([took])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--sweep", action="store_true", help="also time a cached sweep (runs SUMO)")
    args = parser.parse_args()
    info = machine()
    print(machine_line(info))
    res = {"machine": info, "replay": replay_times(args.repeats), "controller": controller_times(args.repeats)}
    print(f"replay 4 s bag at rate 8 (target ~500 ms, < 2500): {fmt(res['replay']['rate_8'])}")
    print(f"replay 4 s bag at rate 0 (target < 2500 ms):       {fmt(res['replay']['rate_0'])}")
    print(f"controller on grid, no prediction (target wait + < 1000 ms): {fmt(res['controller']['on_grid'])}")
    print(f"controller off grid (target << wait):                        {fmt(res['controller']['off_grid'])}")
    if args.sweep:
        res["cached_sweep"] = cached_sweep_time()
        print(f"cached sweep of 2 runs (target < 5000 ms): {fmt(res['cached_sweep'])}")
    print(json.dumps(res, default=float))
    write_section("bench_timing", res)


if __name__ == "__main__":
    main()
