"""Closed-loop per-event LC metrics and eco-lc vs eco-nolc energy on the evaluation seeds.

    python -m ecolc_eval.studies.lc_closed_loop [--workers 1] [--runs-dir runs/lc_eval]
                                       [--calibration results/lc_calibration.json]
                                       [--variants paper lc2013 eco-nolc] [--label NAME]

Runs, on the evaluation seeds 1-20 at 1300 veh/h/lane and 70 % MPR (the node graph in
lockstep; recorded runs are bags, kept in ``--runs-dir`` and not run again):

* ``paper``: ``eco-lc`` with the paper's LC model (``lane_change.variant: paper``,
  threshold 2.5);
* ``lc2013``: ``eco-lc`` with the lc2013 parameters of the calibration JSON (``fitted``,
  fitted by ``python -m ecolc_eval.studies.calibrate_lc`` on seeds >= 101); its run folder is named
  after those parameters (``lc2013-<hash>``), so a new calibration gets new runs;
* ``eco-nolc``: the paper's baseline (no LC model).

Writes ``closed_loop`` into the calibration JSON: under ``runs[<label>]`` per variant the
in-front recall, precision, median lead, false in-front predictions per run, cycles with a
predicted cut-in as leader (the scoring of :mod:`ecolc_eval.studies.lc_replay` applied to the
predictions the predictor published in the run), the true cut-ins in front per run, and the
paired road-load energy / travel-time change against eco-nolc (mean, std, 95 % CI, n).
Nothing is fitted here. (The eco-oracle ceiling is ``ecolc_eval.studies.oracle_replay``.)
"""
from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import sys
import time
from pathlib import Path

from ecolc_eval.stats.analysis import paired_change
from ecolc_eval.studies.calibrate_lc import EVALUATION_SEEDS

VOLUME_VPHPL, MPR = 1300.0, 0.7
VARIANTS = ("paper", "lc2013", "eco-nolc")


def _bag_predictions(run_dir: Path) -> dict:
    """In-front predicted changes and planned cut-in cycles from a run's bag."""
    from rclpy.serialization import deserialize_message

    from ecolc_bag.bag_reader import BagReader
    from ecolc_msgs.msg import PrecedingTrajectory, TrafficPrediction

    in_front, cycles, cut_in_cycles, events = [], 0, 0, 0
    src = PrecedingTrajectory.SOURCE_PREDICTED_CUT_IN
    for m in BagReader(Path(run_dir) / "bag").messages(topics=["/traffic/prediction"]):
        msg = deserialize_message(m.data, TrafficPrediction)
        stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
        cycles += 1
        events += len(msg.lane_changes)
        in_front += [(stamp, float(e.time_s), float(e.position_m), float(getattr(e, "probability", 1.0)),
                      bool(getattr(e, "vehicle_id", "")))
                     for e in msg.lane_changes if e.in_front_of_ego]
        planned = src in bytes(msg.preceding.source)
        cut_in = getattr(msg, "cut_in", None)
        if cut_in is not None:
            planned = planned or src in bytes(cut_in.source) or len(cut_in.time_s) > 0
        cut_in_cycles += int(planned)
    return {"in_front": in_front, "cycles": cycles, "cut_in_cycles": cut_in_cycles, "events": events}


def event_metrics(run_dirs, min_probability: float = 0.0) -> dict:
    from ecolc_eval.studies.lc_replay import Counts, in_front_scores

    total = Counts()
    for d in run_dirs:
        summary = json.loads((Path(d) / "summary.json").read_text())
        p = _bag_predictions(d)
        c = in_front_scores(p["in_front"], summary.get("cut_ins", []), min_probability=min_probability)
        c.cut_in_cycles, c.cycles = p["cut_in_cycles"], p["cycles"]
        total.add(c)
    return total.as_dict()


def _summaries(dirs: dict, incomplete: list) -> dict:
    out = {}
    for seed, d in dirs.items():
        if not (Path(d) / "metrics.json").is_file():
            continue
        m = json.loads((Path(d) / "metrics.json").read_text())
        if m.get("status") == "ok":
            s = m["summary"]
            if s.get("travel_time_s") is None or s.get("energy_road_load_J") is None:
                incomplete.append({"run": str(d), "cav_state": s.get("cav_state"), "sim_time_s": s.get("sim_time_s")})
                continue          # the CAV did not complete the segment
            out[seed] = {"energy_road_load_J": float(s["energy_road_load_J"]),
                         "travel_time_s": float(s["travel_time_s"]), "wall_time_s": float(m["wall_time_s"]),
                         "cut_ins": len(s.get("cut_ins", []))}
    return out


def write_report_section(cal: dict, report: str = "results/REPORT.md") -> None:
    """Replace (or append) only this issue's LC-prediction section of REPORT.md (the oracle
    is reported by ``ecolc_eval.studies.oracle_replay``)."""
    from ecolc_eval.report.markdown import replace_section
    from ecolc_eval.report.report_md import LC_SECTION_HEAD, lc_prediction_section

    path = Path(report)
    text = path.read_text() if path.is_file() else ""
    path.write_text(replace_section(text, LC_SECTION_HEAD, lc_prediction_section(cal)))


def lc2013_node_params(fitted: dict) -> dict:
    params = {f"lane_change.{k}": v for k, v in fitted.items()}
    params["lane_change.variant"] = "lc2013"
    return params


def run_folder(name: str, node_params: dict) -> str:
    """``paper`` / ``eco-nolc``; ``lc2013-<hash of its parameters>``."""
    if name != "lc2013":
        return name
    digest = hashlib.sha1(json.dumps(node_params, sort_keys=True).encode()).hexdigest()[:8]
    return f"lc2013-{digest}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--runs-dir", default="runs/lc_eval")
    ap.add_argument("--calibration", default="results/lc_calibration.json")
    ap.add_argument("--seeds", type=int, nargs="*", default=list(EVALUATION_SEEDS))
    ap.add_argument("--variants", nargs="*", default=list(VARIANTS), choices=VARIANTS)
    ap.add_argument("--label", default="latest", help="key under closed_loop.runs for these results")
    ap.add_argument("--no-run", action="store_true", help="score the runs already in --runs-dir only")
    ap.add_argument("--report", action="store_true", help="also rewrite the LC section of results/REPORT.md")
    args = ap.parse_args(argv)
    from ecolc_eval.studies.lc_runs import RecordedRunSpec, run_all

    assert not set(args.seeds) - set(EVALUATION_SEEDS), "closed-loop scoring is for the evaluation seeds"
    cal_path = Path(args.calibration)
    cal = json.loads(cal_path.read_text())
    defs = {
        "paper": ("eco-lc", {"PredictorNode": {"lane_change.variant": "paper", "lane_change.threshold": 2.5}}, True),
        "lc2013": ("eco-lc", {"PredictorNode": lc2013_node_params(cal["fitted"]["lc2013"])}, True),
        "eco-nolc": ("eco-nolc", {}, False),
    }
    wanted = list(dict.fromkeys(args.variants))
    folders = {n: run_folder(n, defs[n][1].get("PredictorNode", {})) for n in wanted}
    wall0 = time.monotonic()
    specs = [RecordedRunSpec(f"{folders[n]}/s{seed}", seed, defs[n][0], MPR, VOLUME_VPHPL, defs[n][1], defs[n][2])
             for seed in args.seeds for n in wanted]
    print(f"{len(specs)} evaluation runs into {args.runs_dir}", flush=True)
    if not args.no_run:
        run_all(specs, Path(args.runs_dir), workers=min(2, args.workers))
    wall_runs = time.monotonic() - wall0
    root = Path(args.runs_dir)
    incomplete: list = []
    dirs = {n: {s: root / folders[n] / f"s{s}" for s in args.seeds} for n in wanted}
    summaries = {n: _summaries(d, incomplete) for n, d in dirs.items()}
    base = summaries.get("eco-nolc") or _summaries({s: root / "eco-nolc" / f"s{s}" for s in args.seeds}, incomplete)
    out = {}
    for n in wanted:
        entry = {"run_folder": folders[n], "controller": defs[n][0], "node_params": defs[n][1],
                 "runs_completed": len(summaries[n]),
                 "true_cut_ins_in_front_per_run": (statistics.fmean([v["cut_ins"] for v in summaries[n].values()])
                                                   if summaries[n] else None),
                 "wall_time_s_per_run": (statistics.fmean([v["wall_time_s"] for v in summaries[n].values()])
                                         if summaries[n] else None)}
        if defs[n][2]:
            entry["events"] = event_metrics([dirs[n][s] for s in sorted(summaries[n])])
        if n != "eco-nolc" and base:
            entry["vs_eco-nolc"] = {k: {kk: vv for kk, vv in paired_change(summaries[n], base, k).items()}
                                    for k in ("energy_road_load_J", "travel_time_s")}
        out[n] = entry
    closed = cal.setdefault("closed_loop", {})
    closed.setdefault("runs", {})[args.label] = {
        "command": "python -m ecolc_eval.studies.lc_closed_loop " + " ".join(argv if argv is not None else sys.argv[1:]),
        "seeds": list(args.seeds), "volume_vphpl": VOLUME_VPHPL, "mpr": MPR,
        "scoring": "in front of the CAV, lead 2-6 s, +-2 s, +-1 cell (ecolc_eval.studies.lc_replay)",
        "variants": out, "incomplete_runs_excluded": incomplete, "wall_time_s": round(wall_runs, 1)}
    cal_path.write_text(json.dumps(cal, indent=1) + "\n")
    if args.report:
        write_report_section(cal)
    brief = {n: {"events": {k: e.get("events", {}).get(k) for k in
                            ("in_front_recall", "in_front_precision", "false_in_front_per_run", "median_lead_s")},
                 "cut_ins_per_run": e["true_cut_ins_in_front_per_run"],
                 "energy": {k: e.get("vs_eco-nolc", {}).get("energy_road_load_J", {}).get(k)
                            for k in ("mean", "ci95", "n")}} for n, e in out.items()}
    print(json.dumps(brief, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
