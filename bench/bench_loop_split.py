#!/usr/bin/env python3
"""Where the CPU time of one evaluation run's lockstep loop goes: cores, node code,
SUMO, executor.

Runs ``ecolc_eval.runner.single_run.run`` in this process ``--runs`` times (default eco-lc,
seed 1, the default scenario: 70 % MPR, 1300 veh/h/lane, threshold 2.5) with thin
wrappers that add each call's *thread* CPU time (``time.thread_time``) to a row: the
algorithm cores (estimator cycle, predictor cycle, controller step), the nodes'
callbacks around them, SUMO's step, the bridge's message conversions, HMAC signing and
checking, every publish by topic. The graph's executor thread's own CPU time is taken
as a whole; what the callbacks do not account for is the executor's dispatch and the
messages' deserialisation into Python objects (``executor + take``). Run 1 includes the
first run's warm-up; runs 2.. are what a persistent worker pays.

A wrapper adds about a microsecond per call; the rows are inclusive (a callback's row
contains its core's). A method a checkout does not have is left out (the node modules
change; the row is then missing and its CPU time counts under ``executor + take``: e.g.
the estimator's timer, a lambda since its node was restructured, 6 ms per run before).

    python bench/bench_loop_split.py [--runs 2] [--controller eco-lc] [--executor events]

(py-spy cannot read this project's pyenv interpreter: "Failed to find python version
from target process"; cProfile in the executor thread inflates the Python-heavy cores
several-fold, so it tells what is called, this tells how much CPU it takes.)
"""
from __future__ import annotations

import argparse
import functools
import json
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

CPU: dict = defaultdict(float)
CALLS: dict = defaultdict(int)


def wrap(owner, name: str, label: str) -> None:
    original = getattr(owner, name, None)
    if original is None:
        return

    @functools.wraps(original)
    def timed(*args, **kwargs):
        t0 = time.thread_time()
        try:
            return original(*args, **kwargs)
        finally:
            CPU[label] += time.thread_time() - t0
            CALLS[label] += 1

    setattr(owner, name, timed)


def instrument() -> dict:
    """Put the wrappers in place; returns the executor thread's CPU holder."""
    import importlib

    import rclpy.publisher as rclpy_publisher

    from ecolc_common import msg_auth
    from ecolc_system import graph as graph_module
    from sumo_bridge import command_input, convert, sim
    from sumo_bridge import node as bridge_node

    nodes = {"ecolc_estimator.node": ("EstimatorNode", ("_on_v2v", "_on_ego", "_on_spat", "_on_timer")),
             "ecolc_predictor.node": ("PredictorNode", ("_on_v2v", "_on_spat", "_on_estimate")),
             "ecolc_controller.node": ("ControllerNode", ("_on_prediction", "_on_ego", "_on_spat"))}
    for module_name, (cls_name, methods) in nodes.items():
        cls = getattr(importlib.import_module(module_name), cls_name)
        for m in methods:
            wrap(cls, m, f"node {cls_name}.{m}")
    for m in ("_on_command", "_on_estimate", "_on_prediction", "poll"):
        wrap(bridge_node.SumoBridge, m, f"node SumoBridge.{m}")
    wrap(command_input.CommandInput, "check_publishers", "bridge graph detection (/ego/accel_cmd)")
    wrap(sim.SumoSession, "step", "SUMO step (SumoSession.step)")
    for module_name, cls_name, method, label in (
            ("ecolc_estimator.estimator_core", "EstimatorCore", "cycle", "core estimator cycle"),
            ("ecolc_predictor.predictor_cycle", "PredictorCycle", "run", "core predictor cycle"),
            ("ecolc_controller.controller_core", "ControllerCore", "step", "core controller step")):
        try:
            wrap(getattr(importlib.import_module(module_name), cls_name), method, label)
        except (ImportError, AttributeError):
            pass
    wrap(msg_auth.Signer, "sign", "HMAC sign")
    wrap(msg_auth.Verifier, "check", "HMAC check")
    for name in ("v2v_array_msg", "ground_truth_msg", "ego_state_msg", "spat_msg"):
        wrap(convert, name, f"bridge conversion {name}")
    publish = rclpy_publisher.Publisher.publish

    def counted_publish(self, msg):
        t0 = time.thread_time()
        try:
            return publish(self, msg)
        finally:
            CPU[f"publish {self.topic_name}"] += time.thread_time() - t0
            CALLS[f"publish {self.topic_name}"] += 1

    rclpy_publisher.Publisher.publish = counted_publish
    spin = {"cpu_s": 0.0}
    original_spin = graph_module.InProcessGraph._spin

    def timed_spin(self):
        t0 = time.thread_time()
        try:
            original_spin(self)
        finally:
            spin["cpu_s"] = time.thread_time() - t0

    graph_module.InProcessGraph._spin = timed_spin
    return spin


TOP_LEVEL = ("node ",)     # rows that are callbacks the executor calls (the rest nest in them)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=2)
    parser.add_argument("--controller", default="eco-lc")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--executor", default="events", choices=("events", "single"))
    args = parser.parse_args()
    from _util import machine_line

    spin = instrument()
    from ecolc_eval.runner import single_run
    from ecolc_eval.runner.run_config import RunConfig
    from sumo_bridge.scenario import default_scenario_path

    node_params = {"PredictorNode": {"lane_change.threshold": 2.5}} if args.controller == "eco-lc" else {}
    config = RunConfig(scenario_path=str(default_scenario_path()), seed=args.seed, controller=args.controller,
                       mpr=0.7, volume_vphpl=1300, node_params=node_params)
    runs = []
    with tempfile.TemporaryDirectory(prefix="ecolc-split-") as tmp:
        for k in range(args.runs):
            CPU.clear()
            CALLS.clear()
            t0, c0 = time.perf_counter(), time.process_time()
            single_run.run(config, Path(tmp) / f"run{k}", executor=args.executor)
            wall, cpu = time.perf_counter() - t0, time.process_time() - c0
            doc = json.loads((Path(tmp) / f"run{k}" / "metrics.json").read_text())
            callbacks = sum(v for key, v in CPU.items() if key.startswith(TOP_LEVEL))
            rows = dict(CPU)
            rows["executor + take (executor thread, outside callbacks)"] = spin["cpu_s"] - callbacks
            rows["executor thread in total"] = spin["cpu_s"]
            rows["process in total (all threads)"] = cpu
            runs.append({"wall_s": wall, "rows": rows, "calls": dict(CALLS),
                         "energy_road_load_J": doc["metrics"].get("energy_road_load_J")})
    print(f"# {machine_line()}; {config.label()}; executor {args.executor}")
    print("| CPU [s] | " + " | ".join(f"run {k + 1}" for k in range(len(runs))) + " | calls (last run) |")
    print("|" + " --- |" * (len(runs) + 2))
    keys = sorted(runs[-1]["rows"], key=lambda key: -runs[-1]["rows"][key])
    for key in keys:
        print(f"| {key} | " + " | ".join(f"{r['rows'].get(key, 0.0):.3f}" for r in runs)
              + f" | {runs[-1]['calls'].get(key, '')} |")
    print("| wall of the run | " + " | ".join(f"{r['wall_s']:.2f}" for r in runs) + " | |")
    print("energy_road_load_J per run:", [r["energy_road_load_J"] for r in runs])
    return 0


if __name__ == "__main__":
    sys.exit(main())
