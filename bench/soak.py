#!/usr/bin/env python3
"""Soak: hours of simulated time through the whole graph, watching memory and safety.

How the hour is made (the CAV leaves the 850 m corridor ~2-3 min after it enters, and
libsumo has no way to bring it back): **consecutive episodes in long-lived processes**.

* The vehicle nodes - ``ecolc_estimator estimator``, ``ecolc_predictor predictor``,
  ``ecolc_controller controller`` - are started once, each in its own process
  (``tools/run ...``), and live through the whole soak. Between episodes they see
  the clock restart, which they handle as a restarted bag (the estimator and
  predictor start afresh, the controller re-plans); their memory is exercised for
  the full simulated time.
* This process hosts the bridge: one new ``SumoBridge`` node (and SUMO session) per
  episode, in the same long-lived process, so libsumo start / close is soaked too,
  plus a probe node. Its RSS is reported as ``bridge``.
* Episode k: the default scenario with seed k, ``--volume`` veh/h/lane in both lanes
  for a 200 s demand window (sustained traffic, not the paper's 50 s burst; at
  2000 veh/h/lane the signal - 20 s green in 42 s - is oversaturated, queues build),
  the CAV is the connected vehicle of lane 1 that departs about mid-window
  (``controlled_cav.index_from_end``), so there is dense traffic ahead of and behind
  it all the way; an episode ends when the CAV has left the segment (or at 900 s).
  Episodes run until ``--sim-hours`` of simulated time are done.

The command gate is on (README "Trust at the vehicle interface"): one per-launch key
signs the controller's commands and the bridges' V2V arrays; every episode's bridge
verifies them. Reported (and written to ``results/soak.json``): crashes (node processes that
exited, bridge errors), RSS per process over time (start / end / max, slope in MB per
simulated hour, psutil every ``--sample-s`` wall seconds), collisions (SUMO, all
vehicles, and those with the CAV), red-light violations (the CAV crossing the stop
line while the SPaT of the step before says red; yellow crossings are counted apart),
command modes and fallback reasons, lockstep timeouts, SUMO interventions on the
command, the gate's rejected commands (should be 0), safe-action steps and timeouts,
wall time.

    python bench/soak.py [--sim-hours 1] [--volume 2000] [--keep DIR]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _graph import (NodeProcesses, Probe, RssSampler, bridge_params, print_rss, rss_report,  # noqa: E402
                    vehicle_params, work_dir)
from _util import machine, machine_line, repo_path, stats  # noqa: E402

SOAK_JSON = repo_path("results", "soak.json")
WINDOW_S = 200.0
CAV_DEPART_FRACTION = 0.5      # the CAV departs about this far into the demand window
EPISODE_END_S = 900.0


def episode_overrides(seed: int, volume_vphpl: float, mpr: float = 0.7) -> dict:
    """Scenario overrides of one soak episode (module docstring)."""
    # connected vehicles of lane 1 that depart after the CAV (the CAV counts as one)
    after = (1.0 - CAV_DEPART_FRACTION) * WINDOW_S * volume_vphpl / 3600.0 * mpr
    return {"seed": seed, "demand.volumes_vphpl": [volume_vphpl, volume_vphpl], "demand.window_s": WINDOW_S,
            "demand.mpr": mpr, "controlled_cav.index_from_end": int(round(after)),
            "simulation.end_s": EPISODE_END_S}


def _bridge(graph, run_dir: Path, overrides: dict, auth: dict):
    """A new bridge node for one episode in this process (same parameters as the eco graph,
    the command gate on with the soak's key)."""
    from rclpy.parameter import Parameter

    from sumo_bridge.node import SumoBridge

    params = bridge_params(run_dir, overrides, start_delay_s=1.0, **auth)
    return graph.add(SumoBridge, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()])


def _episode_record(seed: int, summary: dict, wall_s: float) -> dict:
    b = summary.get("bridge", {})
    keys = ("cav_state", "sim_time_s", "collisions", "cav_collisions", "overrides", "commanded_steps", "stops",
            "min_gap_m", "min_ttc_s", "travel_time_s", "energy_road_load_J", "lane_changes_in_front", "error")
    rec = {k: summary.get(k) for k in keys}
    if rec["sim_time_s"] is None:          # no session summary (SUMO failed): the bridge's own count
        rec["sim_time_s"] = float(b.get("sim_time_s") or 0.0)
        rec["error"] = rec["error"] or summary.get("summary_error") or "no session summary"
    g = summary.get("gate", {})
    rec.update(gate_authenticated=g.get("authenticated"), commands_rejected=g.get("commands_rejected", {}),
               safe_action_steps=g.get("safe_action_steps", {}), command_timeouts=g.get("command_timeouts"),
               foreign_publisher_alarms=g.get("foreign_publisher_alarms"))
    rec.update(seed=seed, wall_s=round(wall_s, 2), lockstep_timeouts=b.get("lockstep_timeouts"),
               steps=b.get("steps"), commands_received=b.get("commands_received"),
               sim_seconds_per_wall_second=b.get("sim_seconds_per_wall_second"))
    return rec


def run_soak(sim_s: float, volume_vphpl: float, work: Path, *, domain_id: int, sample_s: float = 5.0,
             first_seed: int = 1, log=print) -> dict:
    """Run episodes until ``sim_s`` simulated seconds are done; return the figures."""
    from ecolc_system.graph import InProcessGraph
    from ecolc_system.run_graph import auth_node_params, new_launch_key

    work = Path(work)
    work.mkdir(parents=True, exist_ok=True)
    # one launch of the vehicle nodes, one key: the gate is on in every episode
    auth = auth_node_params(new_launch_key(work))
    episodes, crashes = [], []
    done = {"sim_s": 0.0}
    t_start = time.monotonic()
    with InProcessGraph(domain_id=domain_id) as graph, \
            NodeProcesses(domain_id, work / "logs") as procs:
        probe = graph.add(Probe.create)
        for name, params in vehicle_params(auth["EstimatorNode"], auth["PredictorNode"],
                                           auth["ControllerNode"]).items():
            procs.start(name, params)
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and not all(
                probe.count_publishers(t) >= 1 for t in ("/ego/accel_cmd", "/traffic/estimate", "/traffic/prediction")):
            time.sleep(0.1)
        sampler = RssSampler(lambda: {"bridge": os.getpid(), **procs.pids()},
                             lambda: done["sim_s"] + probe.stats.sim_time_s(), period_s=sample_s).start()
        seed = first_seed
        try:
            while done["sim_s"] < sim_s - 1e-6:
                dead = procs.exited()
                if dead:
                    crashes.append({"at_sim_s": done["sim_s"], "exited": dead})
                    log(f"soak: node process(es) ended: {dead}; stopping")
                    break
                run_dir = work / f"episode-{seed:03d}"
                t0 = time.monotonic()
                bridge = _bridge(graph, run_dir, episode_overrides(seed, volume_vphpl), auth["SumoBridge"])
                # not ``bridge.finished``: that is set before the summary exists
                graph.spin_until(lambda: bridge.summary is not None or bool(procs.exited()),
                                 timeout_s=3600.0, poll_s=0.05)
                if not bridge.finished:
                    bridge.interrupt()    # a node process ended: the episode cannot go on
                graph.spin_until(lambda: bridge.summary is not None, timeout_s=30.0, poll_s=0.05)
                summary = bridge.summary or {}
                graph.remove(bridge)
                probe.stats.end_episode()
                rec = _episode_record(seed, summary, time.monotonic() - t0)
                episodes.append(rec)
                if rec["error"] or bridge.exit_code:
                    crashes.append({"at_sim_s": done["sim_s"], "seed": seed, "bridge_error": rec["error"]})
                    log(f"soak: episode {seed}: bridge error: {rec['error']}")
                done["sim_s"] += float(rec["sim_time_s"] or 0.0)
                rss = sampler.sample()["rss_mb"]
                log(f"soak: episode {seed:3d}: {rec['sim_time_s']:6.1f} s sim in {rec['wall_s']:5.1f} s wall, "
                    f"CAV {rec['cav_state']}, collisions {rec['collisions']}, timeouts {rec['lockstep_timeouts']}; "
                    f"total {done['sim_s'] / 3600:.3f} sim h; RSS MB " +
                    ", ".join(f"{k} {v:.0f}" for k, v in sorted(rss.items())), flush=True)
                shutil.rmtree(run_dir / "sumo", ignore_errors=True)   # generated SUMO files
                seed += 1
        except KeyboardInterrupt:
            # Ctrl-C / SIGINT: stop after the episodes done so far and still report them
            # (the interrupted episode is not counted)
            log(f"soak: interrupted after {done['sim_s'] / 3600:.3f} sim h; reporting what is done")
        finally:
            sampler.stop()
            wall_s = time.monotonic() - t_start
            probe_stats = probe.stats.snapshot()
            probe_stats["latency"] = {"all": stats([v for v, _ in probe.stats.latency_s]),
                                      "replan_steps": stats([v for v, rp in probe.stats.latency_s if rp])}
            exit_codes = procs.stop_all()
    return {"sim_time_s": done["sim_s"], "wall_time_s": wall_s,
            "sim_seconds_per_wall_second": done["sim_s"] / wall_s if wall_s > 0 else math.nan,
            "episodes": episodes, "crashes": crashes, "node_exit_codes_on_stop": exit_codes,
            "probe": probe_stats, "rss": rss_report(sampler.samples), "rss_samples": sampler.samples,
            "volume_vphpl": volume_vphpl, "episode_overrides_example": episode_overrides(first_seed, volume_vphpl)}


def totals(res: dict) -> dict:
    """Sums over the episodes and the verdicts."""
    eps = res["episodes"]
    s = lambda k: sum(int(e.get(k) or 0) for e in eps)  # noqa: E731
    finite = lambda k: [e[k] for e in eps if isinstance(e.get(k), (int, float)) and math.isfinite(e[k])]  # noqa: E731
    p = res["probe"]
    t = {"episodes": len(eps), "cav_done": sum(e.get("cav_state") == "done" for e in eps),
         "collisions": s("collisions"), "cav_collisions": s("cav_collisions"),
         "red_light_violations": p["red_light_violations"], "stop_line_crossings": p["stop_line_crossings"],
         "fallback_commands": p["modes"].get("fallback", 0), "commands": p["commands"], "modes": p["modes"],
         "lockstep_timeouts": s("lockstep_timeouts"), "sumo_overrides": s("overrides"),
         "commanded_steps": s("commanded_steps"), "min_gap_m": min(finite("min_gap_m"), default=math.nan),
         "min_ttc_s": min(finite("min_ttc_s"), default=math.nan), "crashes": len(res["crashes"])}
    rejected, safe = {}, {}
    for e in eps:
        for k, n in (e.get("commands_rejected") or {}).items():
            rejected[k] = rejected.get(k, 0) + n
        for k, n in (e.get("safe_action_steps") or {}).items():
            safe[k] = safe.get(k, 0) + n
    t.update(gate_on=all(e.get("gate_authenticated") for e in eps), commands_rejected=rejected,
             safe_action_steps=safe, command_timeouts=s("command_timeouts"),
             foreign_publisher_alarms=s("foreign_publisher_alarms"))
    growth = {k: v["slope_second_half_mb_per_sim_hour"] for k, v in res["rss"].items()}
    t["verdict"] = {"no_crash": not res["crashes"] and all(c == 0 for c in res["node_exit_codes_on_stop"].values()),
                    "no_collision": t["collisions"] == 0, "no_red_light_violation": t["red_light_violations"] == 0,
                    "no_rejected_command": not rejected,
                    "rss_slope_second_half_mb_per_sim_hour": growth}
    return t


def print_report(res: dict, t: dict) -> None:
    print(f"soak: {res['sim_time_s'] / 3600:.3f} h simulated in {res['wall_time_s'] / 60:.1f} min wall "
          f"({res['sim_seconds_per_wall_second']:.1f}x real time), {t['episodes']} episodes "
          f"({t['cav_done']} with the CAV through), {res['volume_vphpl']:.0f} veh/h/lane")
    print(f"  crashes {t['crashes']}; node exit codes on stop {res['node_exit_codes_on_stop']}")
    print(f"  collisions {t['collisions']} (with the CAV {t['cav_collisions']}); red-light violations "
          f"{t['red_light_violations']}; stop-line crossings by state {t['stop_line_crossings']}")
    print(f"  commands {t['commands']}: modes {t['modes']}; lockstep timeouts {t['lockstep_timeouts']}; "
          f"SUMO interventions {t['sumo_overrides']} of {t['commanded_steps']} commanded steps; "
          f"min gap {t['min_gap_m']:.2f} m, min TTC {t['min_ttc_s']:.2f} s")
    print(f"  command gate on: {t['gate_on']}; rejected commands {t['commands_rejected'] or 0}; safe-action steps "
          f"{t['safe_action_steps'] or 0}; command timeouts {t['command_timeouts']}; "
          f"foreign-publisher alarms {t['foreign_publisher_alarms']}")
    if res["probe"]["fallback_reasons"]:
        print("  fallback reasons (numbers replaced by #):")
        for reason, n in res["probe"]["fallback_reasons"].items():
            print(f"    {n:5d}  {reason}")
    print("  RSS per process (psutil):")
    print_rss(res["rss"], indent="    ")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sim-hours", type=float, default=1.0)
    ap.add_argument("--volume", type=float, default=2000.0, help="veh/h/lane in both lanes")
    ap.add_argument("--sample-s", type=float, default=5.0, help="RSS sampling period [wall s]")
    ap.add_argument("--keep", metavar="DIR", help="keep episode folders and node logs in DIR")
    ap.add_argument("--out", default=str(SOAK_JSON), help="result JSON (default results/soak.json)")
    args = ap.parse_args(argv)
    from ecolc_system.domain_lease import lease_domain

    info = machine()
    print(f"soak: {args.sim_hours} h simulated at {args.volume:.0f} veh/h/lane; {machine_line(info)}", flush=True)
    with lease_domain(hint=11) as lease, work_dir(args.keep, "soak-") as tmp:
        res = run_soak(args.sim_hours * 3600.0, args.volume, Path(tmp), domain_id=lease.domain_id,
                       sample_s=args.sample_s)
    t = totals(res)
    res.update(totals=t, machine_start=info, machine_end=machine(), sim_hours_requested=args.sim_hours)
    print_report(res, t)
    print(f"  load average at the end: {machine_line(res['machine_end'])}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(res, indent=2, default=float) + "\n", encoding="utf-8")
    print(f"  written to {out}")
    v = t["verdict"]
    return 0 if v["no_crash"] and v["no_collision"] and v["no_red_light_violation"] else 1


if __name__ == "__main__":
    sys.exit(main())
