"""Throughput of the SUMO session core (no ROS): simulated seconds per wall second.

Runs the default scenario to the end of the CAV's segment, once with SUMO driving the
CAV (``krauss``) and once in ``external`` mode with a trivial responder that answers
every step (lockstep) with a clipped gap-keeping acceleration.  Start-up (file
generation + SUMO load) is timed separately from stepping.

    PYTHONPATH=src/sumo_bridge:src/ecolc_controller python bench/bench_sumo_session.py [--seeds 5]
"""

from __future__ import annotations

import argparse
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

from sumo_bridge.scenario import load_scenario
from sumo_bridge.sim import SumoSession

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _util import machine, write_section  # noqa: E402


def trivial_responder(ego) -> float:
    """Keep a 1.5 s time gap to the leader, else cruise at 14 m/s."""
    if ego.has_leader and math.isfinite(ego.gap_m):
        desired = 2.5 + 1.5 * ego.speed_mps
        a = 0.3 * (ego.gap_m - desired) + 0.6 * (ego.leader_speed_mps - ego.speed_mps)
    else:
        a = 0.5 * (14.0 - ego.speed_mps)
    return max(-4.5, min(2.6, a))


def run_once(mode: str, seed: int, root: Path) -> dict:
    scenario = load_scenario(None, {"seed": seed})
    session = SumoSession(scenario, root / f"{mode}-{seed}", cav_mode=mode)
    t0 = time.perf_counter()
    session.start()
    t1 = time.perf_counter()
    steps = 0
    with session:
        while not session.done:
            r = session.step()
            steps += 1
            if mode == "external" and r.ego is not None:
                session.apply_accel(trivial_responder(r.ego))
        sim_s = session.time_s
        summary = session.summary()
    t2 = time.perf_counter()
    return {"startup_s": t1 - t0, "step_wall_s": t2 - t1, "sim_s": sim_s, "steps": steps,
            "overrides": summary["overrides"], "rate": sim_s / (t2 - t1)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="runs per mode (seeds 1..N)")
    args = ap.parse_args(argv)
    res = {"seeds": args.seeds, "machine": machine()}
    with tempfile.TemporaryDirectory(prefix="bench-sumo-") as tmp:
        for mode in ("krauss", "external"):
            runs = [run_once(mode, seed, Path(tmp)) for seed in range(1, args.seeds + 1)]
            rates = [r["rate"] for r in runs]
            total_sim = sum(r["sim_s"] for r in runs)
            total_wall = sum(r["step_wall_s"] for r in runs)
            print(f"{mode:9s} runs={len(runs)} simulated={total_sim:.1f} s "
                  f"steps/run={statistics.mean(r['steps'] for r in runs):.0f} "
                  f"sim-s per wall-s: mean {total_sim / total_wall:.0f} "
                  f"(min {min(rates):.0f}, max {max(rates):.0f}); "
                  f"per step {1e3 * total_wall / sum(r['steps'] for r in runs):.3f} ms; "
                  f"start-up {statistics.mean(r['startup_s'] for r in runs):.2f} s/run"
                  + (f"; overrides/run {statistics.mean(r['overrides'] for r in runs):.1f}"
                     if mode == "external" else ""))
            res[mode] = {"sim_seconds_per_wall_second": total_sim / total_wall, "min": min(rates), "max": max(rates),
                         "ms_per_step": 1e3 * total_wall / sum(r["steps"] for r in runs),
                         "startup_s": statistics.mean(r["startup_s"] for r in runs), "runs": runs}
    write_section("bench_sumo_session", res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
