#!/usr/bin/env python3
"""CPU share of the bridge in real-time mode (it used to poll at 1 kHz).

Runs the bridge executable as its own process (``tools/run sumo_bridge bridge``) in
``clock_mode:=realtime`` with SUMO driving the CAV (``cav_mode:=krauss``) on the
default scenario, and reports its CPU time (user + system, from ``getrusage`` of the
child, SUMO's start-up included) over its wall time. Target: under 10 % of a core
at 1x. Reference in the same run: the bridge in lockstep without a controller
(krauss, nothing to wait for) - the CPU the simulation itself costs.

    python bench/bench_bridge_realtime.py [--factor 4.0] [--end-s 135]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _util import machine, machine_line, repo_path, write_section  # noqa: E402


def run_bridge(run_dir: Path, domain_id: int, *params: str) -> dict:
    """One bridge process; its wall time, CPU time and summary."""
    cmd = [str(repo_path("tools", "run")), "sumo_bridge", "bridge", "--ros-args", "-p", "cav_mode:=krauss",
           "-p", f"run_dir:={run_dir}", *sum((["-p", p] for p in params), [])]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.monotonic()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                   env=dict(os.environ, ROS_DOMAIN_ID=str(domain_id)))
    wall = time.monotonic() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    summary = json.loads((run_dir / "summary.json").read_text())
    return {"wall_s": wall, "cpu_s": cpu, "cpu_share_of_a_core": cpu / wall, "sim_time_s": summary["bridge"]["sim_time_s"],
            "steps": summary["bridge"]["steps"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--factor", type=float, default=4.0, help="realtime_factor (1.0: about 136 s wall)")
    ap.add_argument("--end-s", type=float, default=None, help="simulation.end_s override (default: the scenario's)")
    args = ap.parse_args(argv)
    from ecolc_system.domain_lease import lease_domain

    info = machine()
    print(f"bench_bridge_realtime: factor {args.factor}; {machine_line(info)}", flush=True)
    extra = [f"overrides:=[\"simulation.end_s={args.end_s}\"]"] if args.end_s else []
    with lease_domain(hint=17) as lease, tempfile.TemporaryDirectory() as tmp:
        rt = run_bridge(Path(tmp) / "rt", lease.domain_id, "clock_mode:=realtime",
                        f"realtime_factor:={args.factor}", *extra)
        ref = run_bridge(Path(tmp) / "ls", lease.domain_id, "clock_mode:=lockstep", *extra)
    print(f"realtime x{args.factor}: {rt['cpu_s']:.2f} s CPU in {rt['wall_s']:.1f} s wall = "
          f"{100 * rt['cpu_share_of_a_core']:.1f} % of a core ({rt['sim_time_s']:.1f} s simulated)")
    print(f"lockstep (reference, the simulation's own cost): {ref['cpu_s']:.2f} s CPU in {ref['wall_s']:.1f} s wall")
    res = {"realtime": rt, "lockstep_reference": ref, "realtime_factor": args.factor, "machine": info}
    write_section("bench_bridge_realtime", res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
