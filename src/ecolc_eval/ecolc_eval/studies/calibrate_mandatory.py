"""Calibrate the mandatory lane-change model per world, on its own calibration seeds.

    python -m ecolc_eval.studies.calibrate_mandatory [--worlds lane_drop on_ramp] [--seeds 601-640]
                                             [--runs-dir runs/mandatory_calibration]   (seeds: LO-HI[,LO-HI])
                                             [--out results/mandatory_calibration.json] [--record-only]

Per world (``scenarios/<world>.yaml``, its own demand, 70 % MPR):

1. records eco-lc runs on :data:`CALIBRATION_SEEDS` (601-640; never the evaluation seeds
   1-20 nor the world study's 401-500) with the evaluation runner, which passes the
   scenario's lane ends to the predictor (``ecolc_system.run_graph.road_node_params``);
   one run at a time (:mod:`ecolc_eval.studies.lc_runs`);
2. replays the predictor's cycle over them (:mod:`ecolc_eval.studies.lc_replay`, open loop) and
   scores the in-front cut-ins as the lane-change calibration does (recall of SUMO's true
   cut-ins 2-6 s ahead, precision of the predicted ones, +-2 s, +-1 cell):

   * *before*: the shipped predictor without lane ends (what the vehicle side knew before);
   * the fit (``FIT_SEEDS``, 601-630): a grid over :data:`SEARCH` (lcStrategic, the urgency's
     gap relief, the lookahead speed's floor) with the mandatory changes' probabilities at 1,
     best in-front F1, ties (a world without true cut-ins in front) broken by the F1 of the
     predicted mandatory changes against every true merge out of the ending lane (SUMO's
     ``lane_changes.json``); then their probabilities = the measured precision of the CVs'
     and the located vehicles' mandatory predictions against those merges;
   * *after*: the fitted model with the world's lane ends, on the fit seeds and on the
     held-out ``HELDOUT_SEEDS`` (631-640), which chose nothing.

   A world whose lanes all continue on the vehicle side's grid (``on_ramp``: the ramp joins
   lane 0 through a junction) has no lane end: its *after* is its *before* (measured, not
   assumed) and nothing is fitted there.
3. writes ``results/mandatory_calibration.json``: seeds, conditions, n, before/after per
   split, the fitted parameters per world, the changes predicted into a lane past its end.
"""
from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
from pathlib import Path
from typing import Dict, List, Sequence

CALIBRATION_SEEDS = tuple(range(601, 641))
FIT_SEEDS = tuple(range(601, 631))
HELDOUT_SEEDS = tuple(range(631, 641))
EVALUATION_SEEDS = tuple(range(1, 21))
WORLD_STUDY_SEEDS = tuple(range(401, 501))
WORLDS = ("lane_drop", "on_ramp")
MPR = 0.7
#: the recordings' controller runs SLSQP: the SQP solver of the recording's base stalled on
#: lane_drop seed 602 (every solve to its 30 s lockstep limit); the calibration needs the
#: predictor's inputs and SUMO's lane changes, which the solver only shapes through the CAV's
#: own trajectory, so the recorded runs stay reproducible with it
RECORDING_NODE_PARAMS = {"ControllerNode": {"mpc.solver": "slsqp"}}
#: the grid of the fit (CPU: a replay of one run costs ~1-2 s here)
SEARCH = {"mandatory_strategic": (0.5, 1.0, 2.0), "mandatory_gap_relief": (0.0, 2.0),
          "mandatory_min_lookahead_speed_mps": (0.0, 8.0)}
SCORE_KEYS = ("in_front_precision", "in_front_recall", "in_front_f1", "true_cut_ins", "anticipated",
              "predicted_in_front", "confirmed", "runs", "predicted_mandatory_cv", "confirmed_mandatory_cv",
              "predicted_mandatory_located", "confirmed_mandatory_located", "predicted_into_lane_past_end",
              "median_lead_s")


def _check_seeds(seeds: Sequence[int]) -> None:
    reserved = set(EVALUATION_SEEDS) | set(WORLD_STUDY_SEEDS)
    if set(seeds) & reserved:
        raise ValueError(f"calibration seeds must not include the evaluation seeds 1-20 or the world "
                         f"study's 401-500: {sorted(set(seeds) & reserved)}")


def scenario_path(world: str) -> Path:
    from ecolc_common.checkout import project_root

    return project_root() / "scenarios" / f"{world}.yaml"


def world_volume_vphpl(world: str) -> float:
    """The world's own per-lane volume (its scenario's first lane)."""
    from sumo_bridge.scenario import load_scenario

    return float(load_scenario(scenario_path(world)).demand.volumes_vphpl[0])


def record(world: str, seeds: Sequence[int], runs_dir: Path) -> List[Path]:
    from ecolc_eval.studies.lc_runs import RecordedRunSpec, run_all, run_ok

    _check_seeds(seeds)
    vol = world_volume_vphpl(world)
    specs = [RecordedRunSpec(f"s{s}", s, "eco-lc", MPR, vol, dict(RECORDING_NODE_PARAMS)) for s in seeds]
    dirs = run_all(specs, runs_dir / world, workers=1, scenario_path=str(scenario_path(world)))
    return [d for d in dirs if run_ok(d)]


def _score(runs, lc, road, world_road, seeds) -> dict:
    """In-front cut-in scores (``SCORE_KEYS``) and, under ``mandatory``, the predicted
    mandatory changes against every true change out of an ending lane (the same lead
    window and tolerances; recall of SUMO's merges, precision of the predicted ones)."""
    from ecolc_eval.studies.lc_replay import Counts, in_front_scores, replay

    chosen = [r for r in runs if r.seed in set(seeds)]
    total, mand = Counts(), Counts()
    for run in chosen:
        pred = replay(run, lc, road=road, world_road=world_road)
        c = in_front_scores(pred.in_front, run.cut_ins, run.cell_length_m)
        c.cut_in_cycles, c.cycles, c.into_lane_past_end = pred.cut_in_cycles, pred.n_cycles, pred.into_lane_past_end
        total.add(c)
        # the true merges: out of a lane that ends (front bumper; in_front_scores adds the length)
        merges = [{"time_s": e["time_s"], "position_m": e["position_m"] - lc.vehicle_length_m}
                  for e in run.lane_changes if math.isfinite(world_road.end_m(int(e["from_lane"])))]
        mand.add(in_front_scores(pred.mandatory, merges, run.cell_length_m))
    out = total.as_dict()
    m = mand.as_dict()
    return {**{k: out[k] for k in SCORE_KEYS},
            "mandatory": {"true_merges": m["true_cut_ins"], "anticipated": m["anticipated"],
                          "predicted": m["predicted_in_front"], "confirmed": m["confirmed"],
                          "recall": m["in_front_recall"], "precision": m["in_front_precision"],
                          "f1": m["in_front_f1"], "predicted_cv": m["predicted_mandatory_cv"],
                          "confirmed_cv": m["confirmed_mandatory_cv"],
                          "predicted_located": m["predicted_mandatory_located"],
                          "confirmed_located": m["confirmed_mandatory_located"]}}


def _precision(predicted: int, confirmed: int, fallback: float) -> float:
    return round(confirmed / predicted, 3) if predicted else fallback


def calibrate_world(world: str, runs: list) -> dict:
    """Before / fit / after of one world (module docstring) over its loaded runs."""
    from dataclasses import replace

    from ecolc_model.params import LaneChangeParams
    from ecolc_system.run_graph import scenario_road_layout
    from ecolc_model.road_layout import RoadLayout

    world_road = scenario_road_layout(scenario_path(world))
    base = LaneChangeParams()
    fit_seeds = sorted({r.seed for r in runs} & set(FIT_SEEDS))
    held_seeds = sorted({r.seed for r in runs} & set(HELDOUT_SEEDS))
    before = {split: _score(runs, base, RoadLayout(), world_road, seeds)
              for split, seeds in (("fit", fit_seeds), ("heldout", held_seeds))}
    doc: Dict[str, object] = {"lane_ends": world_road.items() if not world_road.empty else [],
                              "fit_seeds": fit_seeds, "heldout_seeds": held_seeds, "before": before}
    if world_road.empty:
        doc["after"] = {split: _score(runs, base, world_road, world_road, seeds)
                        for split, seeds in (("fit", fit_seeds), ("heldout", held_seeds))}
        doc["fitted"] = None
        doc["note"] = "no lane of the vehicle side's grid ends in this world: the mandatory model is inactive"
        return doc
    trace = []
    best, best_key, best_sc = None, None, None
    certain = replace(base, mandatory_probability=1.0, mandatory_probability_located=1.0)
    for values in itertools.product(*SEARCH.values()):
        point = dict(zip(SEARCH, values))
        cand = replace(certain, **point)
        sc = _score(runs, cand, world_road, world_road, fit_seeds)
        trace.append({**point, **sc})
        # objective: in-front F1, then (a world without true cut-ins in front) the merges' F1
        key = (sc["in_front_f1"], sc["mandatory"]["f1"])
        if best is None or key > best_key:
            best, best_key, best_sc = cand, key, sc
    m = best_sc["mandatory"]
    fitted = replace(best, mandatory_probability=_precision(m["predicted_cv"], m["confirmed_cv"], 1.0),
                     mandatory_probability_located=_precision(m["predicted_located"], m["confirmed_located"], 1.0))
    doc["fitted"] = {k: getattr(fitted, k) for k in (*SEARCH, "mandatory_probability",
                                                      "mandatory_probability_located")}
    doc["after"] = {split: _score(runs, fitted, world_road, world_road, seeds)
                    for split, seeds in (("fit", fit_seeds), ("heldout", held_seeds))}
    doc["search_trace"] = trace
    return doc


def _seed_range(text: str) -> tuple:
    """Seeds from ``LO-HI[,LO-HI...]`` (a single seed is ``S``)."""
    seeds = []
    for part in text.split(","):
        lo, _, hi = part.strip().partition("-")
        seeds += range(int(lo), int(hi or lo) + 1)
    return tuple(sorted(set(seeds)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--worlds", nargs="+", default=list(WORLDS), choices=WORLDS)
    ap.add_argument("--seeds", default=f"{CALIBRATION_SEEDS[0]}-{CALIBRATION_SEEDS[-1]}",
                    help="calibration seeds LO-HI[,LO-HI...], within 601-640")
    ap.add_argument("--runs-dir", default="runs/mandatory_calibration")
    ap.add_argument("--out", default="results/mandatory_calibration.json")
    ap.add_argument("--record-only", action="store_true")
    args = ap.parse_args(argv)
    seeds = _seed_range(args.seeds)
    _check_seeds(seeds)
    if not set(seeds) <= set(CALIBRATION_SEEDS):
        raise SystemExit(f"--seeds must lie within {CALIBRATION_SEEDS[0]}-{CALIBRATION_SEEDS[-1]}")
    from ecolc_eval.studies.lc_replay import load_run

    out = Path(args.out)
    doc = json.loads(out.read_text()) if out.is_file() else {}
    doc.update({"command": "python -m ecolc_eval.studies.calibrate_mandatory " + " ".join(argv if argv is not None
                                                                                else sys.argv[1:]),
                "calibration_seeds": list(CALIBRATION_SEEDS), "fit_seeds": list(FIT_SEEDS),
                "heldout_seeds": list(HELDOUT_SEEDS), "never_used": "evaluation seeds 1-20, world study 401-500",
                "condition": {"controller": "eco-lc (recording)", "recording_node_params": RECORDING_NODE_PARAMS,
                              "mpr": MPR, "volume": "the world's own"},
                "objective": "in-front cut-in F1, lead 2-6 s, +-2 s, +-1 cell (ecolc_eval.studies.lc_replay)",
                "replay": "open loop over the recorded inputs; before = the predictor without lane ends"})
    worlds = doc.setdefault("worlds", {})
    for world in args.worlds:
        t0 = time.monotonic()
        dirs = record(world, seeds, Path(args.runs_dir))
        print(f"{world}: {len(dirs)} of {len(seeds)} runs ok ({time.monotonic() - t0:.0f} s)", flush=True)
        if args.record_only:
            continue
        runs = [load_run(d) for d in dirs]
        worlds[world] = {**calibrate_world(world, runs), "runs_ok": len(dirs),
                         "wall_time_s": round(time.monotonic() - t0, 1)}
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(doc, indent=1) + "\n")
        print(json.dumps({world: {k: worlds[world][k] for k in ("before", "after", "fitted")}}, indent=1),
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
