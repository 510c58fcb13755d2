"""Calibrate the lane-change model on seeds disjoint from the evaluation seeds.

    python -m ecolc_eval.studies.calibrate_lc [--workers 2] [--out results/lc_calibration.json]
                                     [--runs-dir runs/lc_calibration] [--rounds 1] [--record-only]

1. Records the calibration runs once (eco-lc with the default predictor, the node graph in
   lockstep, MCAP bag): seeds :data:`CALIBRATION_SEEDS` (101-140), volume and MPR cycling
   over :data:`VOLUMES_VPHPL` x :data:`MPRS` (seed s: volume ``VOLUMES[s % 3]``, MPR
   ``MPRS[(s // 3) % 3]``).
2. Replays only the predictor node's cycle (:mod:`ecolc_eval.studies.lc_replay`) over the recorded
   inputs for each candidate parameter set; objective: in-front cut-in F1 with a 2-6 s
   lead window (±2 s, ±1 cell). The fit seeds :data:`FIT_SEEDS` (101-130) fit the model:
   a coordinate search over :data:`SEARCH` from :data:`LC_BASE`, then the event
   probabilities (precision of the CVs' in-front predictions with lead < 3 s and >= 3 s,
   and the located vehicles' precision relative to the CVs'). The held-out seeds
   :data:`HELDOUT_SEEDS` (131-140), never used by the fit, choose the default: the
   variant (paper at its best fit threshold vs lc2013 fitted) and lc2013's decision
   threshold ``min_probability`` (the point of the curve :data:`MIN_PROBABILITIES` with
   the best held-out F1).
3. Writes ``results/lc_calibration.json``: ``calibration_seeds``, ``fit_seeds``,
   ``heldout_seeds``, ``evaluation_seeds``, the fitted parameters, both splits' scores,
   the curves over the decision thresholds on both splits (paper ``threshold``; lc2013
   ``speed_gain``, i.e. the speed-gain threshold 0.2 / speed_gain s, and
   ``min_probability``) and the search trace.
   The evaluation seeds 1-20 are never loaded here; ``python -m ecolc_eval.studies.lc_closed_loop``
   scores them afterwards with the chosen parameters (``closed_loop``).
"""
from __future__ import annotations

import argparse
import sys
import json
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Dict, List, Sequence

CALIBRATION_SEEDS = tuple(range(101, 141))
FIT_SEEDS = tuple(range(101, 131))
HELDOUT_SEEDS = tuple(range(131, 141))
EVALUATION_SEEDS = tuple(range(1, 21))
VOLUMES_VPHPL = (1000.0, 1300.0, 1600.0)
MPRS = (0.5, 0.7, 0.9)

# kept small: the machine is shared (a replay of 30 runs takes minutes of CPU here)
PAPER_THRESHOLDS = (1.0, 2.5)
#: start of the lc2013 search: SUMO's lcSpeedGain, the fitted lcAssertive of the previous
#: calibration for the predicted steps and SUMO's 1.0 at the first (measured) step, the
#: particles following their leaders (lc_diagnose: SUMO accepted its true changes at
#: follower gap >= 0.95 and leader gap >= 1.24 secure gaps with lcAssertive 1, seeds 101-109)
LC_BASE = {"variant": "lc2013", "threshold": 2.5, "speed_gain": 1.0, "assertive": 2.0,
           "assertive_first_step": 1.0, "blocked_holdoff_s": 2.0, "particle_motion": "krauss",
           "min_probability": 0.0}
# CPU: four sessions share the 2 cores (load ~11); a replay of one run costs ~1.5 s of CPU,
# so the search is the base and one alternative per decision the diagnosis raised
SEARCH = {"particle_motion": ("cell", "krauss"), "assertive": (2.0, 3.0)}
SPEED_GAINS: tuple = ()      # the lcSpeedGain curve of the previous calibration: results JSON history
MIN_PROBABILITIES = (0.0, 0.3, 0.45)


def condition(seed: int) -> tuple[float, float]:
    """(volume [veh/h/lane], MPR) of a calibration seed."""
    return VOLUMES_VPHPL[seed % 3], MPRS[(seed // 3) % 3]


def _specs(seeds: Sequence[int]):
    from ecolc_eval.studies.lc_runs import RecordedRunSpec

    assert not set(seeds) & set(EVALUATION_SEEDS), "calibration must not see the evaluation seeds"
    return [RecordedRunSpec(f"s{s}", s, "eco-lc", condition(s)[1], condition(s)[0]) for s in seeds]


# --------------------------------------------------------------------------- workers
_RUNS: Dict[str, list] = {}


def _load(dirs: List[str]) -> None:
    from ecolc_eval.studies.lc_replay import load_run

    _RUNS["runs"] = [load_run(Path(d)) for d in dirs]


def _score(lc_dict: dict, seeds: Sequence[int]) -> dict:
    from ecolc_eval.studies.lc_replay import score_runs
    from ecolc_model.params import LaneChangeParams

    runs = [r for r in _RUNS["runs"] if r.seed in set(seeds)]
    c = score_runs(runs, LaneChangeParams(**lc_dict))
    out = c.as_dict()
    out["_leads_s"] = c.leads_s
    return out


class Scorer:
    """Scores candidate parameter sets over the recorded runs, in up to two processes
    (each process loads the runs once)."""

    def __init__(self, dirs: List[str], workers: int) -> None:
        self.workers = max(1, min(2, int(workers)))
        self.pool = ProcessPoolExecutor(self.workers, initializer=_load, initargs=(dirs,))
        self.cache: Dict[tuple, dict] = {}

    def many(self, candidates: List[dict], seeds: Sequence[int]) -> List[dict]:
        keys = [(json.dumps(c, sort_keys=True), tuple(seeds)) for c in candidates]
        todo = [(k, c) for k, c in zip(keys, candidates) if k not in self.cache]
        futures = [(k, self.pool.submit(_score, c, seeds)) for k, c in todo]
        for k, f in futures:
            self.cache[k] = f.result()
        return [self.cache[k] for k in keys]

    def close(self) -> None:
        self.pool.shutdown()


def _public(score: dict) -> dict:
    return {k: v for k, v in score.items() if not k.startswith("_")}


def fit(scorer: Scorer, base: dict, seeds: Sequence[int] = FIT_SEEDS, rounds: int = 2) -> tuple[dict, list]:
    """Coordinate search of SEARCH from ``base`` maximising F1 on ``seeds`` (the fit
    seeds); returns (best, trace)."""
    best = dict(base)
    best_f1 = scorer.many([best], seeds)[0]["in_front_f1"]
    trace = [{"params": dict(best), "fit_f1": best_f1}]
    for _ in range(rounds):
        improved = False
        for name, values in SEARCH.items():
            cands = [{**best, name: v} for v in values]
            scores = scorer.many(cands, seeds)
            for c, s in zip(cands, scores):
                trace.append({"params": {name: c[name]}, "fit_f1": s["in_front_f1"]})
                if s["in_front_f1"] > best_f1 + 1e-12:
                    best, best_f1, improved = dict(c), s["in_front_f1"], True
        if not improved:
            break
    return best, trace


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=1, help="processes (at most 2)")
    ap.add_argument("--out", default="results/lc_calibration.json")
    ap.add_argument("--runs-dir", default="runs/lc_calibration")
    ap.add_argument("--rounds", type=int, default=1, help="rounds of the coordinate search (CPU: 1)")
    ap.add_argument("--record-only", action="store_true", help="record the calibration runs, do not fit")
    args = ap.parse_args(argv)
    from ecolc_eval.studies.lc_runs import run_all, run_ok

    wall0 = time.monotonic()
    # held-out runs first, then the fit seeds (a recording cut short still has both splits)
    specs = _specs(HELDOUT_SEEDS + tuple(s for s in CALIBRATION_SEEDS if s not in HELDOUT_SEEDS))
    print(f"recording {len(specs)} calibration runs (cached ones are kept) into {args.runs_dir}", flush=True)
    dirs = run_all(specs, Path(args.runs_dir), workers=min(2, args.workers))
    ok_dirs = [str(d) for d in dirs if run_ok(d)]
    wall_record = time.monotonic() - wall0
    print(f"{len(ok_dirs)} of {len(specs)} runs ok ({wall_record:.0f} s); fitting", flush=True)
    if args.record_only:
        return 0
    scorer = Scorer(ok_dirs, args.workers)
    fit_seeds = [sd for sd in FIT_SEEDS if any(Path(d).name == f"s{sd}" for d in ok_dirs)]
    held_seeds = [sd for sd in HELDOUT_SEEDS if any(Path(d).name == f"s{sd}" for d in ok_dirs)]
    try:
        # paper: the threshold curve (its one tunable), best threshold on the fit seeds
        paper_base = {"variant": "paper", "threshold": 2.5}
        paper_cands = [{**paper_base, "threshold": th} for th in PAPER_THRESHOLDS]
        paper_fit = scorer.many(paper_cands, fit_seeds)
        i_best = max(range(len(paper_cands)), key=lambda i: paper_fit[i]["in_front_f1"])
        paper_best = paper_cands[i_best]
        lc_best, trace = fit(scorer, dict(LC_BASE), fit_seeds, rounds=args.rounds)
        # event probabilities from the fit seeds (CVs near / far, located relative to CVs)
        lc_fit = scorer.many([lc_best], fit_seeds)[0]
        near = lc_fit["precision_cv_lead_below_3s"] or lc_fit["precision_lead_below_3s"] or 0.0
        far = lc_fit["precision_cv_lead_3s_plus"] or lc_fit["precision_lead_3s_plus"] or 0.0
        cv_prec = (lc_fit["confirmed"] - lc_fit["precision_located"] * lc_fit["predicted_located"]) / \
            max(1, lc_fit["predicted_in_front"] - lc_fit["predicted_located"]) \
            if lc_fit["precision_located"] is not None else None
        factor = (lc_fit["precision_located"] / cv_prec) if cv_prec else 1.0
        lc_prob = {**lc_best, "probability_near": round(near, 3), "probability_far": round(far, 3),
                   "probability_located_factor": round(min(factor, 1.0), 3)}
        # curves over the decision thresholds, both splits
        sg_cands = [{**lc_prob, "speed_gain": g} for g in SPEED_GAINS if g != lc_prob["speed_gain"]]
        mp_cands = [{**lc_prob, "min_probability": m} for m in MIN_PROBABILITIES]
        curves = {}
        for split, seeds in (("fit", fit_seeds), ("heldout", held_seeds)):
            curves[split] = {
                "paper_threshold": [{"threshold": c["threshold"], **_public(sc)}
                                    for c, sc in zip(paper_cands, scorer.many(paper_cands, seeds))],
                "lc2013_speed_gain": [{"speed_gain": c["speed_gain"], "threshold_s": 0.2 / c["speed_gain"],
                                       **_public(sc)} for c, sc in zip(sg_cands, scorer.many(sg_cands, seeds))]
                if sg_cands else [],
                "lc2013_min_probability": [{"min_probability": c["min_probability"], **_public(sc)}
                                           for c, sc in zip(mp_cands, scorer.many(mp_cands, seeds))]}
        # the default: by the held-out split only
        held_mp = curves["heldout"]["lc2013_min_probability"]
        j_best = max(range(len(held_mp)), key=lambda j: held_mp[j]["in_front_f1"])
        lc_final = {**lc_prob, "min_probability": MIN_PROBABILITIES[j_best]}
        held = scorer.many([paper_best, lc_final], held_seeds)
        fit_final = scorer.many([paper_best, lc_final], fit_seeds)
        default = "lc2013" if held[1]["in_front_f1"] > held[0]["in_front_f1"] else "paper"
    finally:
        scorer.close()
    lc_fitted = {k: v for k, v in lc_final.items() if k != "threshold"}
    doc = {
        "command": "python -m ecolc_eval.studies.calibrate_lc " + " ".join(argv if argv is not None else sys.argv[1:]),
        "calibration_seeds": list(CALIBRATION_SEEDS), "fit_seeds": fit_seeds,
        "heldout_seeds": held_seeds, "evaluation_seeds": list(EVALUATION_SEEDS),
        "conditions": {str(s): {"volume_vphpl": condition(s)[0], "mpr": condition(s)[1]}
                       for s in CALIBRATION_SEEDS},
        "recorded_with": "eco-lc, the default predictor of the recording commit, node graph in lockstep; "
                         "open-loop replay",
        "objective": "in-front cut-in F1, lead 2-6 s, +-2 s, +-1 cell",
        "chosen_by": "model parameters and event probabilities: fit seeds; variant and min_probability: "
                     "held-out seeds (best held-out F1)",
        "runs_ok": len(ok_dirs),
        "fitted": {"paper": {"threshold": paper_best["threshold"]}, "lc2013": lc_fitted},
        "scores": {
            "paper": {"fit": _public(fit_final[0]), "heldout": _public(held[0])},
            "lc2013": {"fit": _public(fit_final[1]), "heldout": _public(held[1])},
        },
        "default_variant": default,
        "threshold_curves": curves,
        "event_probability": {"near": near, "far": far, "located_factor": factor},
        "search_trace": trace,
        "wall_time_s": {"record": round(wall_record, 1), "total": round(time.monotonic() - wall0, 1)},
    }
    out = Path(args.out)
    old = json.loads(out.read_text()) if out.is_file() else {}
    if "closed_loop" in old:
        doc["closed_loop"] = old["closed_loop"]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(doc, indent=1) + "\n")
    print(json.dumps({"fitted": doc["fitted"], "default_variant": default, "scores": doc["scores"],
                      "heldout_f1": {"paper": held[0]["in_front_f1"], "lc2013": held[1]["in_front_f1"]},
                      "wall_time_s": doc["wall_time_s"]}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
