#!/usr/bin/env python3
"""End-to-end latency over DDS, every node in its own process (lockstep).

Processes on a private DDS domain, each started as a user would
(``tools/run <pkg> <exe> --ros-args --params-file ...``): ``sumo_bridge bridge``
(lockstep, ``cav_mode external``, waiting for the command, the estimate and - on the
1 s grid - the prediction of each step), ``ecolc_estimator estimator``,
``ecolc_predictor predictor``, ``ecolc_controller controller``, with the parameters
:func:`ecolc_system.run_graph.run_scenario` gives them in lockstep (generous wall
limits, so a slow step is measured, not cut short by a fallback). A probe node in this process subscribes
``/spat``, ``/ego/state``, ``/v2v`` and ``/ego/accel_cmd`` and takes receive times:

    latency(step) = rx(/ego/accel_cmd stamped t) - first rx(/spat, /ego/state or /v2v stamped t)

i.e. from the bridge publishing the step's inputs to the command for that step being
received (by the probe; the bridge receives it at the same moment, one DDS hop).
Re-plan steps (t on the 1 s grid: estimator -> predictor -> MPC solve -> command) and
hold steps (controller answers from its plan) are shown apart. SUMO's own step time is
not part of it (the bridge steps after the command arrived).

Reference in the same run: the bridge with a trivial responder process
(``bench/_responder.py``: answers each ``/ego/state`` at once) - the DDS + rclpy floor
of the same round trip.

Target: p99 <= 50 ms.

    python bench/bench_latency.py [--seeds 3] [--ref-seeds 1]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _graph import NodeProcesses, Probe, bridge_params, vehicle_params, work_dir  # noqa: E402
from _util import REPO, fmt, machine, machine_line, stats, write_section  # noqa: E402

TARGET_P99_MS = 50.0


def _wait_for(node, topics_pub: dict, timeout_s: float) -> bool:
    """Wait until each topic has at least the given number of publishers."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if all(node.count_publishers(t) >= n for t, n in topics_pub.items()):
            return True
        time.sleep(0.1)
    return False


def run_graph(domain_id: int, run_dir: Path, overrides: dict, responder: bool = False,
              timeout_s: float = 900.0) -> dict:
    """One multi-process run; returns the probe's latencies, the bridge summary, timings."""
    from ecolc_system.graph import InProcessGraph

    cpu0 = _children_cpu_s()
    with InProcessGraph(domain_id=domain_id) as graph, \
            NodeProcesses(domain_id, run_dir / "logs") as procs:
        probe = graph.add(Probe.create, hops=True)
        t0 = time.monotonic()
        if responder:
            procs.start("responder", cmd=[sys.executable, str(REPO / "bench" / "_responder.py")])
            ready = _wait_for(probe, {"/ego/accel_cmd": 1}, 60.0)
            bparams = bridge_params(run_dir / "bridge", overrides, wait_for_estimate=False, wait_for_prediction=False)
        else:
            for name, params in vehicle_params().items():
                procs.start(name, params)
            ready = _wait_for(probe, {"/ego/accel_cmd": 1, "/traffic/estimate": 1, "/traffic/prediction": 1}, 60.0)
            bparams = bridge_params(run_dir / "bridge", overrides)
        if not ready:
            raise RuntimeError(f"nodes did not come up (logs in {run_dir / 'logs'}): {procs.exited()}")
        procs.start("bridge", bparams)
        code = _wait_bridge(procs, timeout_s)
        wall_s = time.monotonic() - t0
        time.sleep(0.3)   # the last command's sample
        crashed = {k: v for k, v in procs.exited().items() if k != "bridge"}
        if crashed:
            raise RuntimeError(f"node process(es) ended during the run: {crashed} (logs in {run_dir / 'logs'})")
        summary_path = run_dir / "bridge" / "summary.json"
        summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
        snap = probe.stats.snapshot()
        lat = list(probe.stats.latency_s)
        hops = list(probe.stats.hops_s)
    if code != 0:
        raise RuntimeError(f"bridge exited with {code} (log {run_dir / 'logs' / 'bridge.log'})")
    return {"latency": lat, "hops": hops, "summary": summary, "probe": snap, "wall_s": wall_s, "crashed": crashed,
            "node_cpu_s": _children_cpu_s() - cpu0}


def _children_cpu_s() -> float:
    """User + system CPU of this process's ended (waited-for) children so far."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _wait_bridge(procs: NodeProcesses, timeout_s: float) -> int | None:
    """Wait for the bridge to exit; stop early when another node process ended (the
    lockstep bridge would wait for it step after step)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        code = procs.wait("bridge", 0.5)
        if code is not None:
            return code
        if any(name != "bridge" for name in procs.exited()):
            procs.stop("bridge")
            return procs.procs["bridge"].returncode
    procs.stop("bridge")
    return None


def _summarise(runs: list[dict]) -> dict:
    lat = [x for r in runs for x in r["latency"]]
    bridge = [r["summary"].get("bridge", {}) for r in runs]
    hops = [h for r in runs for h in r["hops"]]
    return {"all": stats([v for v, _ in lat]), "replan_steps": stats([v for v, rp in lat if rp]),
            "replan_hops": {"inputs_to_estimate": stats([h[0] for h in hops]),
                            "estimate_to_prediction": stats([h[1] for h in hops]),
                            "prediction_to_command": stats([h[2] for h in hops])},
            "hold_steps": stats([v for v, rp in lat if not rp]),
            "lockstep_timeouts": sum(b.get("lockstep_timeouts", 0) for b in bridge),
            "commands": sum(r["probe"]["commands"] for r in runs),
            "unmatched_commands": sum(r["probe"]["unmatched_commands"] for r in runs),
            "modes": _add([r["probe"]["modes"] for r in runs]),
            "sim_seconds_per_wall_second": [b.get("sim_seconds_per_wall_second") for b in bridge],
            "crashed_nodes": [r["crashed"] for r in runs if r["crashed"]]}


def _add(dicts):
    out = {}
    for d in dicts:
        for k, v in d.items():
            out[k] = out.get(k, 0) + v
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3, help="default-scenario runs of the eco-lc graph (seeds 1..N)")
    ap.add_argument("--ref-seeds", type=int, default=1, help="runs with the trivial responder")
    ap.add_argument("--keep", metavar="DIR", help="keep the run folders and node logs in DIR")
    args = ap.parse_args(argv)
    from ecolc_system.domain_lease import lease_domain

    info = machine()
    print(f"end-to-end latency over DDS, one process per node, lockstep; {machine_line(info)}")
    with lease_domain(hint=7) as lease, work_dir(args.keep, "bench-latency-") as tmp:
        eco = [run_graph(lease.domain_id, Path(tmp) / f"eco-{s}", {"seed": s}) for s in range(1, args.seeds + 1)]
        ref = [run_graph(lease.domain_id, Path(tmp) / f"ref-{s}", {"seed": s}, responder=True)
               for s in range(1, args.ref_seeds + 1)]
    res = {"eco_lc_graph": _summarise(eco), "reference_trivial_responder": _summarise(ref),
           "domain_id": lease.domain_id, "seeds": args.seeds}
    e, r = res["eco_lc_graph"], res["reference_trivial_responder"]
    print(f"  eco-lc graph (bridge, estimator, predictor, controller: 4 processes), {args.seeds} seeds, "
          f"{e['commands']} commands, {e['lockstep_timeouts']} lockstep timeouts, modes {e['modes']}")
    print(f"    all steps        {fmt(e['all'])}  max {e['all'].get('max_ms', float('nan')):.2f} ms")
    print(f"    re-plan steps    {fmt(e['replan_steps'])}   (estimate -> prediction -> MPC solve -> command)")
    print(f"    hold steps       {fmt(e['hold_steps'])}   (controller answers from its plan)")
    h = e["replan_hops"]
    print("    re-plan hops: inputs -> estimate " + fmt(h["inputs_to_estimate"]))
    print("                  estimate -> prediction " + fmt(h["estimate_to_prediction"]))
    print("                  prediction -> command " + fmt(h["prediction_to_command"]))
    print(f"  reference: bridge + trivial responder process, {args.ref_seeds} seed(s)")
    print(f"    all steps        {fmt(r['all'])}")
    p99 = e["all"].get("p99_ms", float("inf"))
    print(f"  target p99 <= {TARGET_P99_MS:.0f} ms: {'met' if p99 <= TARGET_P99_MS else 'NOT met'} ({p99:.2f} ms)")
    info_end = machine()
    print(f"  load average at the end: {machine_line(info_end)}")
    res.update(machine_start=info, machine_end=info_end, target_p99_ms=TARGET_P99_MS,
               target_met=bool(p99 <= TARGET_P99_MS))
    write_section("bench_latency", res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
