#!/usr/bin/env python3
"""Where one evaluation run's wall time goes: imports, files, netconvert, nodes, SUMO, loop.

Runs ``ecolc_eval.runner.single_run.run`` in this process ``--runs`` times on one configuration
(default: eco-lc, seed 1, the default scenario: 70 % MPR, 1300 veh/h/lane, threshold
2.5) with timing wrappers around the steps of a run (they call the original, nothing
else), and prints one column per run. Run 1 is what a fresh process per run pays
(imports included); runs 2.. are what a persistent worker pays per episode
(:mod:`ecolc_eval.worker`). Phases:

* imports - ``rclpy``, the bridge, the node graph and the vehicle nodes, libsumo (run 1);
* graph context - ``rclpy.init`` of the run's own context (``InProcessGraph``);
* node construction - every node's constructor (DDS participant, publishers, ...);
* bridge start wait - bridge created to its SUMO session starting (the start delay);
* run files - scenario files + routes (``generate_run_files``) without netconvert;
* netconvert - the network (a child process; cached per geometry when the network
  cache is on: then it is the cache look-up);
* SUMO load - ``libsumo.start`` and the signal/corridor queries;
* first step answered - first step published to second step (discovery of the
  bridge's topics by the vehicle nodes, the first estimate/prediction/solve);
* loop - the rest of the steps until the bridge finishes;
* teardown - bridge finished to ``run_scenario`` returning (summary, node destruction);
* other - the rest of ``single_run.run`` (domain lease, metrics.json).

The CPU rows (this process's CPU time, all threads) are what the wall time would be
on an otherwise idle core: on a shared machine they move much less than wall times.
Run it under another checkout's environment to measure that checkout's code (the
wrappers use only functions both have).

    python bench/bench_run_startup.py [--runs 3] [--controller eco-lc] [--seed 1] [--no-save]

The numbers are merged into ``results/bench.json`` (section ``bench_run_startup``, with
the folder of the ``ecolc_eval`` package measured) unless ``--no-save``.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

PHASES = ("imports", "graph context", "node construction", "bridge start wait", "run files",
          "netconvert", "SUMO load", "first step answered", "loop", "teardown", "other")


class Clock:
    """Phase durations of the current run, by name."""

    def __init__(self):
        self.runs: list[dict] = []
        self.now: dict = defaultdict(float)
        self.marks: dict = {}

    def add(self, phase: str, dt_s: float) -> None:
        self.now[phase] += dt_s

    def new_run(self) -> None:
        self.now, self.marks = defaultdict(float), {}
        self.runs.append(self.now)


CLOCK = Clock()


def wrap(owner, name: str, phase: str, after=None):
    """Replace ``owner.name`` with a version that adds its wall time to ``phase``."""
    original = getattr(owner, name)

    def timed(*args, **kwargs):
        t0 = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            CLOCK.add(phase, time.perf_counter() - t0)
            if after:
                after(time.perf_counter())

    setattr(owner, name, timed)
    return original


def instrument() -> float:
    """Import what a run imports (timed) and put the timing wrappers in place."""
    t0 = time.perf_counter()
    import rclpy  # noqa: F401
    import sumo_bridge.node as bridge_node
    import ecolc_system.run_graph  # noqa: F401
    import ecolc_estimator.node  # noqa: F401
    import ecolc_predictor.node  # noqa: F401
    import ecolc_controller.node  # noqa: F401
    import libsumo  # noqa: F401
    imports_s = time.perf_counter() - t0

    from ecolc_system import graph as graph_module
    from sumo_bridge import run_files, sim

    wrap(graph_module.InProcessGraph, "__init__", "graph context")
    original_add = graph_module.InProcessGraph.add

    def add(self, factory, *args, **kwargs):
        t0 = time.perf_counter()
        node = original_add(self, factory, *args, **kwargs)
        CLOCK.add("node construction", time.perf_counter() - t0)
        if factory is bridge_node.SumoBridge:
            CLOCK.marks["bridge_created"] = time.perf_counter()
        return node

    graph_module.InProcessGraph.add = add
    original_start = bridge_node.SumoBridge._start_session

    def start_session(self):
        t0 = time.perf_counter()
        CLOCK.add("bridge start wait", t0 - CLOCK.marks.get("bridge_created", t0))
        original_start(self)
        CLOCK.marks["session_started"] = time.perf_counter()
        CLOCK.marks["session_started_cpu"] = time.process_time()

    bridge_node.SumoBridge._start_session = start_session
    wrap(run_files, "_run_netconvert", "netconvert")
    original_generate = run_files.generate_run_files

    def generate(*args, **kwargs):
        t0 = time.perf_counter()
        before = CLOCK.now["netconvert"]
        try:
            return original_generate(*args, **kwargs)
        finally:
            CLOCK.add("run files", time.perf_counter() - t0 - (CLOCK.now["netconvert"] - before))

    run_files.generate_run_files = generate
    sim.generate_run_files = generate
    wrap(sim.SumoSession, "_load_sumo", "SUMO load")
    original_advance = bridge_node.SumoBridge._advance

    def advance(self):
        now = time.perf_counter()
        steps = self.counts.steps
        if steps == 1:
            CLOCK.marks["second_step"] = now
        original_advance(self)
        if steps == 0:
            CLOCK.marks["first_step_done"] = time.perf_counter()

    bridge_node.SumoBridge._advance = advance
    original_finish = bridge_node.SumoBridge._finish

    def finish(self, *args, **kwargs):
        if not self.finished:
            CLOCK.marks["finish"] = time.perf_counter()
            CLOCK.marks["finish_cpu"] = time.process_time()
        return original_finish(self, *args, **kwargs)

    bridge_node.SumoBridge._finish = finish
    from ecolc_system import run_graph
    original_run = run_graph.run_scenario

    def run_scenario(*args, **kwargs):
        try:
            return original_run(*args, **kwargs)
        finally:
            CLOCK.marks["returned"] = time.perf_counter()

    run_graph.run_scenario = run_scenario
    return imports_s


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--controller", default="eco-lc")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--network-cache", choices=("on", "off", "default"), default="default",
                        help="force the network cache on or off (ECOLC_NET_CACHE)")
    parser.add_argument("--no-save", action="store_true", help="do not write results/bench.json")
    args = parser.parse_args()
    if args.network_cache == "off":
        os.environ["ECOLC_NET_CACHE"] = "off"
    elif args.network_cache == "on":
        os.environ["ECOLC_NET_CACHE"] = tempfile.mkdtemp(prefix="ecolc-net-bench-")
    from _util import machine, machine_line, write_section

    c0 = time.process_time()
    imports_s = instrument()
    imports_cpu_s = time.process_time() - c0
    from ecolc_eval.runner import single_run
    from ecolc_eval.runner.run_config import RunConfig
    from sumo_bridge.scenario import default_scenario_path

    node_params = ({"PredictorNode": {"lane_change.threshold": 2.5}}
                   if args.controller == "eco-lc" else {})
    config = RunConfig(scenario_path=str(default_scenario_path()), seed=args.seed,
                       controller=args.controller, mpr=0.7, volume_vphpl=1300,
                       node_params=node_params)
    totals, energies, cpu = [], [], []
    with tempfile.TemporaryDirectory(prefix="ecolc-startup-") as tmp:
        for k in range(args.runs):
            CLOCK.new_run()
            if k == 0:
                CLOCK.add("imports", imports_s)
            t0, c0 = time.perf_counter(), time.process_time()
            code = single_run.run(config, Path(tmp) / f"run{k}")
            total, total_cpu = time.perf_counter() - t0, time.process_time() - c0
            m = CLOCK.marks
            CLOCK.add("first step answered", m["second_step"] - m["first_step_done"] + 0.0)
            CLOCK.add("loop", m["finish"] - m["session_started"] - CLOCK.now["first step answered"])
            CLOCK.add("teardown", m["returned"] - m["finish"])
            known = sum(v for key, v in CLOCK.now.items() if key not in ("imports",))
            CLOCK.now["other"] = max(total - known, 0.0)
            totals.append(total + (imports_s if k == 0 else 0.0))
            cpu.append((m["finish_cpu"] - m["session_started_cpu"],
                        total_cpu + (imports_cpu_s if k == 0 else 0.0)))
            doc = json.loads((Path(tmp) / f"run{k}" / "metrics.json").read_text())
            energies.append(doc["metrics"].get("energy_battery_consumed_J"))
            if code != 0:
                print(f"run {k + 1} failed: exit {code} {doc.get('error')}")
    print(f"# {machine_line()}; {config.label()}; network cache "
          f"{os.environ.get('ECOLC_NET_CACHE', 'default')}")
    header = "| phase | " + " | ".join(f"run {k + 1} [s]" for k in range(args.runs)) + " |"
    print(header)
    print("|" + " --- |" * (args.runs + 1))
    for phase in PHASES:
        print(f"| {phase} | " + " | ".join(f"{run.get(phase, 0.0):.2f}" for run in CLOCK.runs) + " |")
    print("| **total in process** | " + " | ".join(f"{t:.2f}" for t in totals) + " |")
    print("| CPU of the loop (all threads) | " + " | ".join(f"{c[0]:.2f}" for c in cpu) + " |")
    print("| CPU in total (all threads) | " + " | ".join(f"{c[1]:.2f}" for c in cpu) + " |")
    print("energy_battery_consumed_J per run:", energies)
    if not args.no_save:
        import ecolc_eval

        write_section("bench_run_startup", {
            "machine": machine(), "config": config.to_dict(),
            "ecolc_eval": str(Path(ecolc_eval.__file__).resolve().parent),
            "phases_s": [dict(run) for run in CLOCK.runs], "total_s": totals,
            "cpu_loop_total_s": cpu, "energy_battery_consumed_J": energies})
    return 0


if __name__ == "__main__":
    sys.exit(main())
