#!/usr/bin/env python3
"""Closed-loop lockstep throughput of the whole graph, and node memory over a long run.

Throughput = simulated seconds per wall second of the bridge's stepping (from SUMO
loaded to the CAV through: the bridge's own ``sim_seconds_per_wall_second``), default
scenario, eco-lc, seeds 1..N:

* in-process: bridge + estimator + predictor + controller in one process
  (:func:`ecolc_system.run_graph.run_scenario`, what ``make demo`` and the evaluation
  run; no recorder); also with start-up (process-internal: node creation, SUMO load);
* multi-process: every node in its own process (as ``bench_latency.py`` runs them).

References in the same run, same seeds: ``SumoSession`` alone with a constant command
(no ROS) and the bridge node with a trivial responder in-process
(``bench_bridge_lockstep``), i.e. what SUMO and the ROS plumbing cost without the
vehicle nodes.

Memory: RSS (psutil, every few seconds) of each node process over a long run - the
soak runner (``soak.py``: vehicle nodes in long-lived processes, consecutive episodes,
the bridge hosted by this process) for ``--rss-sim-s`` simulated seconds; start / end /
max and the slope in MB per simulated hour (whole run and second half).

Target: >= 10x real time.  ``--profile`` adds a cProfile of one in-process run (top
functions by own time).

    python bench/bench_throughput.py [--seeds 3] [--rss-sim-s 900] [--profile]
"""
from __future__ import annotations

import argparse
import cProfile
import io
import os
import pstats
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _graph import print_rss  # noqa: E402
from _util import machine, machine_line, write_section  # noqa: E402

TARGET_X = 10.0


def in_process(seed: int, run_dir: Path, domain_id: int) -> dict:
    from ecolc_system.run_graph import run_scenario

    cpu0 = time.process_time()
    run = run_scenario(None, "eco-lc", run_dir, record=False, overrides={"seed": seed}, domain_id=domain_id)
    cpu_s = time.process_time() - cpu0
    b = run.summary.get("bridge", {})
    return {"rate": b.get("sim_seconds_per_wall_second"), "sim_s": b.get("sim_time_s"),
            "rate_with_startup": b.get("sim_time_s", 0.0) / run.wall_time_s, "lockstep_timeouts": b.get("lockstep_timeouts"),
            "cpu_s": cpu_s, "sim_s_per_cpu_s": b.get("sim_time_s", 0.0) / cpu_s}


def multi_process(seed: int, run_dir: Path, domain_id: int) -> dict:
    from bench_latency import run_graph

    r = run_graph(domain_id, run_dir, {"seed": seed})
    b = r["summary"].get("bridge", {})
    return {"rate": b.get("sim_seconds_per_wall_second"), "sim_s": b.get("sim_time_s"),
            "rate_with_startup": b.get("sim_time_s", 0.0) / r["wall_s"], "lockstep_timeouts": b.get("lockstep_timeouts"),
            "cpu_s": r["node_cpu_s"], "sim_s_per_cpu_s": b.get("sim_time_s", 0.0) / r["node_cpu_s"]}


def references(seed: int, run_dir: Path) -> dict:
    from bench_bridge_lockstep import run_bridge, run_session_only

    ov = {"seed": seed}
    return {"session_only": run_session_only(ov, run_dir / "session")["sim_seconds_per_wall_second"],
            "bridge_responder": run_bridge(ov, run_dir / "bridge")["sim_seconds_per_wall_second"]}


def _summ(rows: list[dict], key: str = "rate") -> dict:
    vals = [r[key] for r in rows if r.get(key)]
    return {"mean": statistics.mean(vals) if vals else None, "min": min(vals, default=None),
            "max": max(vals, default=None), "runs": rows}


def profile_in_process(run_dir: Path, domain_id: int, top: int = 30) -> str:
    """cProfile of one in-process run, all threads (the graph spins in a thread of its
    own: each new thread starts its own profiler on its first event)."""
    import threading

    profiles = []

    def start_in_thread(*_):
        prof = cProfile.Profile()
        profiles.append(prof)
        prof.enable()          # replaces this hook for the rest of the thread

    main_prof = cProfile.Profile()
    threading.setprofile(start_in_thread)
    main_prof.enable()
    try:
        in_process(1, run_dir, domain_id)
    finally:
        main_prof.disable()
        threading.setprofile(None)
    out = io.StringIO()
    stats = pstats.Stats(main_prof, stream=out)
    for prof in profiles:
        try:
            stats.add(prof)
        except TypeError:      # a profiler that saw nothing
            pass
    stats.sort_stats("tottime").print_stats(top)
    return out.getvalue()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--rss-sim-s", type=float, default=900.0, help="simulated seconds of the memory run")
    ap.add_argument("--rss-volume", type=float, default=1300.0, help="veh/h/lane of the memory run")
    ap.add_argument("--profile", action="store_true", help="cProfile one in-process run")
    args = ap.parse_args(argv)
    from ecolc_system.domain_lease import lease_domain
    from soak import run_soak

    info = machine()
    print(f"closed-loop lockstep throughput, default scenario, eco-lc, seeds 1..{args.seeds}; {machine_line(info)}")
    res = {"seeds": args.seeds}
    with lease_domain(hint=3) as lease, tempfile.TemporaryDirectory(prefix="bench-throughput-") as tmp:
        tmp = Path(tmp)
        seeds = range(1, args.seeds + 1)
        res["in_process"] = _summ([in_process(s, tmp / f"in-{s}", lease.domain_id) for s in seeds])
        res["multi_process"] = _summ([multi_process(s, tmp / f"mp-{s}", lease.domain_id) for s in seeds])
        refs = [references(s, tmp / f"ref-{s}") for s in seeds]
        res["reference_session_only"] = _summ(refs, "session_only")
        res["reference_bridge_responder"] = _summ(refs, "bridge_responder")
        t0 = time.monotonic()
        soak = run_soak(args.rss_sim_s, args.rss_volume, tmp / "rss", domain_id=lease.domain_id,
                        log=lambda *a, **k: None)
        res["long_run"] = {k: soak[k] for k in ("sim_time_s", "wall_time_s", "sim_seconds_per_wall_second", "rss",
                                                "crashes", "node_exit_codes_on_stop", "volume_vphpl")}
        res["long_run"]["episodes"] = len(soak["episodes"])
        res["long_run"]["rss_samples"] = soak["rss_samples"]
        res["long_run"]["elapsed_s"] = time.monotonic() - t0
        if args.profile:
            res["profile_in_process"] = profile_in_process(tmp / "profile", lease.domain_id)

    fmt = lambda s: f"{s['mean']:6.1f}x  (min {s['min']:.1f}, max {s['max']:.1f})"  # noqa: E731
    print(f"  in-process graph (4 nodes, 1 process)       {fmt(res['in_process'])}  "
          f"with start-up {_summ(res['in_process']['runs'], 'rate_with_startup')['mean']:.1f}x")
    print(f"  multi-process graph (4 node processes)      {fmt(res['multi_process'])}  "
          f"with start-up {_summ(res['multi_process']['runs'], 'rate_with_startup')['mean']:.1f}x")
    for key, label in (("in_process", "in-process"), ("multi_process", "multi-process")):
        c = _summ(res[key]["runs"], "sim_s_per_cpu_s")
        print(f"    {label:14s} CPU use: {c['mean']:.1f} simulated s per CPU s (all processes, incl. start-up; "
              f"the upper bound of the rate on one free core)")
    print(f"  reference: bridge + trivial responder       {fmt(res['reference_bridge_responder'])}")
    print(f"  reference: SumoSession alone (no ROS)       {fmt(res['reference_session_only'])}")
    worst = min(res["in_process"]["min"], res["multi_process"]["min"])
    print(f"  target >= {TARGET_X:.0f}x real time: {'met' if worst >= TARGET_X else 'NOT met'} "
          f"(slowest run {worst:.1f}x)")
    lr = res["long_run"]
    print(f"  memory over a long run: {lr['sim_time_s']:.0f} s simulated ({lr['episodes']} episodes at "
          f"{lr['volume_vphpl']:.0f} veh/h/lane) in {lr['wall_time_s']:.0f} s wall "
          f"({lr['sim_seconds_per_wall_second']:.1f}x), crashes {len(lr['crashes'])}")
    print_rss(lr["rss"], indent="    ")
    if args.profile:
        print(res["profile_in_process"])
    info_end = machine()
    print(f"  load average at the end: {machine_line(info_end)}")
    res.update(machine_start=info, machine_end=info_end, target_x=TARGET_X, target_met=bool(worst >= TARGET_X))
    write_section("bench_throughput", res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
