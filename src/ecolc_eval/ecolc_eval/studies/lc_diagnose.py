"""Why in-front lane-change predictions are false: each predicted in-front
change of a replay (:mod:`ecolc_eval.studies.lc_replay`) classified against the recorded ground
truth (``/sim/ground_truth`` of the bag), and each missed true cut-in against what the
predictor said about that vehicle.

    python -m ecolc_eval.studies.lc_diagnose [--runs-dir runs/lc_calibration] [--seeds 101 ...]
                                     [--param name=value ...] [--out FILE]

Calibration seeds only (>= 101; the evaluation seeds 1-20 are refused). Per predicted
in-front change (cycle stamp t0, predicted time t, position x, lanes a -> b): the true
vehicle it refers to (the CV of that id, else the true vehicle of lane a nearest to the
event's position at t0 moved back by its speed, within ``MATCH_M``), then one class:

* ``confirmed``: a true cut-in within the scoring tolerances (the score's hit);
* ``no_vehicle``: no true vehicle of lane a near the located one (an occupancy artefact);
* ``changed_late`` / ``changed_early``: the vehicle changed to lane b, outside the ±2 s
  window;
* ``changed_elsewhere``: it changed to lane b within the window but it was not a true
  cut-in in front of the CAV (behind the CAV, ahead of its leader, or another cell);
* ``never_changed``: it did not change within 10 s of t0.

With features per prediction (lead, CV or located, true speed, its true own-lane gap and
the true gaps in lane b at t0), so precision can be read per feature bucket.
"""
from __future__ import annotations

import argparse
import bisect
import json
import math
from collections import Counter, defaultdict
from pathlib import Path
from typing import Dict, List, Sequence

from ecolc_model.lane_change_truth import TrueLaneChange
from ecolc_eval.studies.lc_replay import LEAD_MAX_S, LEAD_MIN_S, TOL_CELLS, TOL_S, _near, load_run, replay

MATCH_M = 10.0
NEVER_S = 10.0


class RecordedTruth:
    """A bag's ground truth per step: time -> {id: (lane, position, speed)}; its lane
    changes per id (:class:`~ecolc_model.lane_change_truth.TrueLaneChange`, dated to the
    middle of their step, ``half_step_s`` before the stamp of the step that shows them)."""

    def __init__(self, run_dir: Path) -> None:
        from rclpy.serialization import deserialize_message

        from ecolc_bag.bag_reader import BagReader
        from ecolc_msgs.msg import GroundTruth

        self.times: List[float] = []
        self.cv_ids: set = set()
        self.steps: List[Dict[str, tuple]] = []
        for m in BagReader(Path(run_dir) / "bag").messages(topics=["/sim/ground_truth"]):
            msg = deserialize_message(m.data, GroundTruth)
            t = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            self.times.append(t)
            self.steps.append({v.vehicle_id: (int(v.lane), float(v.position_m), float(v.speed_mps))
                               for v in msg.vehicles})
            self.cv_ids.update(v.vehicle_id for v in msg.vehicles if v.vehicle_type == 1)
        self.half_step_s = 0.5 * (self.times[1] - self.times[0]) if len(self.times) > 1 else 0.25
        self.changes: Dict[str, List[TrueLaneChange]] = defaultdict(list)
        last: Dict[str, int] = {}
        for t, step in zip(self.times, self.steps):
            for vid, (lane, x, v) in step.items():
                if vid in last and last[vid] != lane:
                    self.changes[vid].append(TrueLaneChange(t - self.half_step_s, x, last[vid], lane, v, vid))
                last[vid] = lane

    def shown_s(self, change: TrueLaneChange) -> float:
        """The stamp of the step whose ground truth first shows ``change``."""
        return change.time_s + self.half_step_s

    def at(self, t: float) -> Dict[str, tuple]:
        i = bisect.bisect_left(self.times, t - 1e-6)
        return self.steps[min(i, len(self.steps) - 1)] if self.steps else {}


def neighbours(step: Dict[str, tuple], lane: int, x: float, skip: str = "", length_m: float = 5.0,
               min_gap_m: float = 2.5) -> tuple:
    """((gap, speed) to the leader, (gap, speed) of the follower) in ``lane`` around a
    vehicle with front bumper x, gaps net of the minimum gap as SUMO's lane changer
    compares them with the secure gaps (None where there is no such vehicle)."""
    lead = foll = None
    for vid, (l, p, v) in step.items():
        if l != lane or vid == skip:
            continue
        if p >= x and (lead is None or p < lead[0]):
            lead = (p, v, vid)
        elif p < x and (foll is None or p > foll[0]):
            foll = (p, v, vid)
    lg = None if lead is None else (lead[0] - length_m - x - min_gap_m, lead[1], lead[2])
    fg = None if foll is None else (x - length_m - foll[0] - min_gap_m, foll[1], foll[2])
    return lg, fg


def secure_gap(v_f: float, v_l: float, tau_s: float, b: float = 4.5) -> float:
    """Krauss secure gap (SUMO MSCFModel::getSecureGap, continuous approximation)."""
    return max(0.0, v_f * tau_s + (v_f * v_f - v_l * v_l) / (2.0 * b))


def tau_of(vid: str, cv_ids) -> float:
    return 1.0 if vid == "cav" or vid not in cv_ids else 0.9


def gap_ratios(truth: "RecordedTruth", cv_ids, t: float, vid: str, to_lane: int) -> tuple:
    """(leader gap / secure gap, follower gap / secure gap) for ``vid`` changing to
    ``to_lane`` in the true state at time t (inf where there is no such neighbour)."""
    step = truth.at(t)
    if vid not in step:
        return None
    _lane, x, v = step[vid]
    lg, fg = neighbours(step, to_lane, x, skip=vid)
    rl = math.inf if lg is None else lg[0] / max(secure_gap(v, lg[1], tau_of(vid, cv_ids)), 0.1)
    rf = math.inf if fg is None else fg[0] / max(secure_gap(fg[1], v, tau_of(fg[2], cv_ids)), 0.1)
    return rl, rf


def _gaps(step: Dict[str, tuple], lane: int, x: float, length_m: float = 5.0) -> tuple:
    """(gap to the leader, gap from the follower) in ``lane`` around front position x."""
    ahead = [p for (l, p, _v) in step.values() if l == lane and p > x + 1e-6]
    behind = [p for (l, p, _v) in step.values() if l == lane and p < x - 1e-6]
    lead = (min(ahead) - length_m - x) if ahead else math.inf
    foll = (x - length_m - max(behind)) if behind else math.inf
    return lead, foll


def classify(run, truth: RecordedTruth, in_front: Sequence[tuple], events_meta: Sequence[dict]) -> List[dict]:
    dx = run.cell_length_m
    out = []
    for p, meta in zip(in_front, events_meta):
        t0, t_ev, x_ev = p[0], p[1], p[2]
        a, b, vid = meta["from_lane"], meta["to_lane"], meta["vehicle_id"]
        step = truth.at(t0)
        rec = {"t0": t0, "lead_s": t_ev - t0, "cv": bool(vid), "probability": p[3] if len(p) > 3 else 1.0}
        hit = any(_near(t_ev, x_ev, float(c["time_s"]), float(c["position_m"]) + 5.0, dx, TOL_S, TOL_CELLS)
                  for c in run.cut_ins)
        if vid and vid in step:
            true_id = vid
        else:
            x0 = x_ev - meta["speed_mps"] * (t_ev - t0)
            cands = [(abs(px - x0), i) for i, (l, px, _v) in step.items() if l == a]
            true_id = min(cands)[1] if cands and min(cands)[0] <= MATCH_M else None
        rec["true_id"] = true_id
        if true_id is not None:
            lane, x, v = step[true_id]
            rec["true_speed"] = v
            rec["own_gap"] = _gaps(step, lane, x)[0]
            rec["target_lead_gap"], rec["target_foll_gap"] = _gaps(step, b, x)
        if true_id is not None:
            r = gap_ratios(truth, truth.cv_ids, t_ev, true_id, b)
            if r is not None:
                rec["lead_ratio_at_t"], rec["foll_ratio_at_t"] = r
        if hit:
            cls = "confirmed"
        elif true_id is None:
            cls = "no_vehicle"
        else:
            ch = [c for c in truth.changes.get(true_id, [])
                  if c.to_lane == b and t0 - 1.0 <= truth.shown_s(c) <= t0 + NEVER_S]
            if not ch:
                cls = "never_changed"
            else:
                tc = truth.shown_s(ch[0])
                if tc > t_ev + TOL_S:
                    cls = "changed_late"
                elif tc < t_ev - TOL_S:
                    cls = "changed_early"
                else:
                    cls = "changed_elsewhere"
                rec["true_change_minus_predicted_s"] = tc - t_ev
        rec["class"] = cls
        out.append(rec)
    return out


def replay_with_meta(run, lc):
    """:func:`lc_replay.replay` plus, per in-front event, its lanes, id and speed."""
    from ecolc_predictor.predictor_cycle import PredictorCycle

    pred = replay(run, lc)
    # a second pass for the metadata (same deterministic cycle)
    cycle = PredictorCycle(lc_params=lc)
    meta: List[dict] = []
    t_ego = [c.ego.time_s for c in run.cycles if c.ego is not None]
    t_start = (min(t_ego) - 10.0) if t_ego else math.inf
    for c in run.cycles:
        if c.est.t_s < t_start - 1e-9:
            continue
        res = cycle.run(c.est, c.v2v, c.v2v_stamp_s, c.ego, spat=c.spat)
        if res.prediction is None:
            continue
        for ev, f in zip(res.prediction.events, res.prediction.in_front_of_ego):
            if f:
                meta.append({"from_lane": ev.from_lane, "to_lane": ev.to_lane, "vehicle_id": ev.vehicle_id,
                             "speed_mps": ev.speed_mps})
    assert len(meta) == len(pred.in_front)
    return pred, meta


def missed(run, in_front: Sequence[tuple]) -> List[dict]:
    """True cut-ins not anticipated, with the nearest in-front prediction in time."""
    dx = run.cell_length_m
    out = []
    for c in run.cut_ins:
        t, x = float(c["time_s"]), float(c["position_m"]) + 5.0
        ok = [p for p in in_front if LEAD_MIN_S - 1e-9 <= t - p[0] <= LEAD_MAX_S + 1e-9
              and _near(p[1], p[2], t, x, dx, TOL_S, TOL_CELLS)]
        if ok:
            continue
        close = [p for p in in_front if abs(p[1] - t) <= 4.0 and abs(p[2] - x) <= 3 * dx]
        out.append({"time_s": t, "vehicle_id": c.get("vehicle_id"), "gap_m": c.get("gap_m"),
                    "any_in_front_nearby": len(close),
                    "best_lead_s": max((t - p[0] for p in close), default=None)})
    return out


def main(argv=None) -> int:
    from ecolc_eval.studies.calibrate_lc import EVALUATION_SEEDS
    from ecolc_model.params import LaneChangeParams

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs-dir", default="runs/lc_calibration")
    ap.add_argument("--seeds", type=int, nargs="*", default=list(range(101, 131)))
    ap.add_argument("--param", action="append", default=[], help="LaneChangeParams field=value")
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    assert not set(args.seeds) & set(EVALUATION_SEEDS), "diagnosis is for calibration seeds only"
    kw = {}
    for item in args.param:
        k, v = item.split("=", 1)
        kw[k] = json.loads(v) if v[:1] in "-0123456789.tf[" else v
    lc = LaneChangeParams(**kw)
    recs, miss, accepted = [], [], []
    for s in args.seeds:
        d = Path(args.runs_dir) / f"s{s}"
        if not (d / "summary.json").is_file():
            continue
        run = load_run(d)
        truth = RecordedTruth(d)
        pred, meta = replay_with_meta(run, lc)
        for r in classify(run, truth, pred.in_front, meta):
            r["seed"] = s
            recs.append(r)
        for vid, chs in truth.changes.items():
            for c in chs:
                # the state of the step before the change (SUMO decided on it)
                accepted.append(gap_ratios(truth, truth.cv_ids, truth.shown_s(c) - 0.5, vid, c.to_lane))
        for m in missed(run, pred.in_front):
            m["seed"] = s
            miss.append(m)
    cls = Counter(r["class"] for r in recs)
    ratios = [x for x in accepted if x is not None]
    if ratios:
        import numpy as np
        m = np.array([min(a, b) for a, b in ratios])
        summary_acc = {"n": len(m), "min_ratio_quantiles": {q: float(np.quantile(m, q)) for q in (0.01, 0.05, 0.1, 0.25, 0.5)}}
    else:
        summary_acc = {}
    summary = {"params": kw, "predicted_in_front": len(recs), "classes": dict(cls),
               "missed_true_cut_ins": len(miss),
               "missed_with_any_prediction_nearby": sum(1 for m in miss if m["any_in_front_nearby"]),
               "true_changes_gap_over_secure_gap": summary_acc}

    def bucket(name, fn):
        b = defaultdict(lambda: [0, 0])
        for r in recs:
            k = fn(r)
            b[k][0] += 1
            b[k][1] += r["class"] == "confirmed"
        summary[name] = {str(k): {"n": n, "precision": round(h / n, 3)} for k, (n, h) in sorted(b.items())}

    bucket("by_lead_s", lambda r: int(r["lead_s"]))
    bucket("by_cv", lambda r: r["cv"])
    def b10(x):
        return int(min(x, 50.0) // 10) * 10

    bucket("by_target_foll_gap_m", lambda r: b10(r.get("target_foll_gap", -10.0)))
    bucket("by_target_lead_gap_m", lambda r: b10(r.get("target_lead_gap", -10.0)))
    bucket("by_own_gap_m", lambda r: b10(r.get("own_gap", -10.0)))
    bucket("by_true_gap_ratio_at_predicted_time",
           lambda r: round(min(min(r.get("lead_ratio_at_t", -1.0), r.get("foll_ratio_at_t", -1.0)), 2.0) * 4) / 4)
    bucket("by_true_speed_mps", lambda r: int(r.get("true_speed", -1.0) // 3) * 3)
    print(json.dumps(summary, indent=1))
    if args.out:
        Path(args.out).write_text(json.dumps({"summary": summary, "predictions": recs, "missed": miss},
                                             indent=1, default=float) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
