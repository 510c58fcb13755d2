"""How SUMO's drivers enter a lane, and the ramped entrant model fitted to it.

    python -m ecolc_eval.studies.entrant_fit [--seeds 601 ... 640] [--workers 1]
                                     [--runs-dir runs/entrant_fit] [--out results/entrant_fit.json]

Calibration seeds only: the evaluation seeds 1-20 and the world study's 401-500 are
refused. Each seed runs eco-nolc (the default scenario, 70 % MPR, 1300 veh/h/lane,
lockstep, the shipped defaults) with its ground truth recorded. Every true lane change on
the corridor (``/sim/ground_truth``: a vehicle whose lane differs from its previous step)
with a moving vehicle behind it in the target lane (the *follower*, bumper-to-bumper gap at
most :data:`MAX_GAP_M`) and :data:`WINDOW_S` of the entrant's track after it in that lane
is one *entry*:

* gap at entry ``g0``, entrant speed ``v_e``, follower speed ``v_f``;
* the entrant's acceleration after entry: the least-squares constant ``a`` of
  ``x_e(tau) - x_e(0) - v_e tau = a tau^2 / 2`` over its track, tau in (0, WINDOW_S];
* the ramp the entry asks for: with the follower holding its entry speed, the gap is
  ``g(tau) = g0 + (x_e(tau) - x_e(0)) - v_f tau``; under the ramped requirement
  ``d_min + h_min min(1, tau / T) v_f`` (``ecolc_controller.cut_in_entry``) such a follower
  needs no braking iff ``T >= h_min v_f tau / (g(tau) - d_min)`` at every tau where the
  full requirement is not met. ``T_entry`` is the largest of these over the window (0 when
  the full headway holds throughout; infinite when the gap falls to d_min or below, where
  no ramp spares the follower braking).

The fit uses the *demanding* entries into the CAV's lane (:data:`CAV_LANE`, the entries the
CAV can meet; the slow lane's are mostly cars entering in front of a bus), those with
``T_entry > 0`` (the full headway is short at some time of the window: the entries for
which the entrant model matters; most speed-gain changes in front of a slower follower ask
nothing): ``entrant_accel_mps2`` = their median ``a``, ``entrant_headway_ramp_s`` = their
median ``T_entry`` (infinite ones counted as the longest): under that ramp half of them ask
a follower that holds its speed for no braking at all. All entries, the demanding ones per
target lane, and those whose follower is the CAV are summarised beside them.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Iterable, List, Mapping, Sequence

import numpy as np

from ecolc_common.cli import entry_point
from ecolc_controller.mpc_params import MpcParams
from ecolc_eval.studies.calibrate_lc import EVALUATION_SEEDS
from ecolc_eval.studies.lc_closed_loop import MPR, VOLUME_VPHPL

#: calibration seeds of the fit (disjoint from the evaluation's and the world study's)
CALIBRATION_SEEDS = tuple(range(601, 641))
#: seeds the fit never sees: the evaluation seeds and the world study's
REFUSED_SEEDS = frozenset(EVALUATION_SEEDS) | frozenset(range(401, 501))
#: the entrant's track used after entry [s] (the MPC's horizon)
WINDOW_S = 10.0
#: followers farther behind than this (bumper to bumper) do not have to react [m]
MAX_GAP_M = 60.0
#: a follower slower than this is queued, not following [m/s]
MIN_FOLLOWER_SPEED_MPS = 1.0
#: the CAV's lane in the default scenario (``controlled_cav``: the last CV of lane 1; it keeps its lane)
CAV_LANE = 1
#: the scenario's vehicle length [m] (every type of the default scenario)
VEHICLE_LENGTH_M = 5.0
#: the MPC's eqdmin values (d_min, h_min)
GAP_MIN_M = MpcParams().gap_min_m
HEADWAY_S = MpcParams().time_headway_min_s


def fit_accel_mps2(tau_s: np.ndarray, dx_m: np.ndarray, v0_mps: float) -> float:
    """Least-squares constant acceleration of ``dx = v0 tau + a tau^2 / 2``."""
    q = 0.5 * tau_s ** 2
    return float(np.dot(q, dx_m - v0_mps * tau_s) / np.dot(q, q))


def ramp_needed_s(tau_s: np.ndarray, gap_m: np.ndarray, v_follower_mps: float,
                  gap_min_m: float = GAP_MIN_M, headway_s: float = HEADWAY_S) -> float:
    """The shortest ramp under which a follower holding ``v_follower_mps`` needs no
    braking for the gaps ``gap_m`` at ``tau_s`` (module docstring); inf when none does."""
    full = gap_min_m + headway_s * v_follower_mps
    short = gap_m < full - 1e-9
    if not np.any(short):
        return 0.0
    if np.any(gap_m[short] <= gap_min_m):
        return math.inf
    return float(np.max(headway_s * v_follower_mps * tau_s[short] / (gap_m[short] - gap_min_m)))


def entries_of_run(truth, max_gap_m: float = MAX_GAP_M, window_s: float = WINDOW_S) -> List[dict]:
    """Every entry (module docstring) of one run's ground truth
    (:class:`ecolc_eval.studies.lc_diagnose.RecordedTruth`; each entry from the step that first shows
    the lane change)."""
    out = []
    times = np.asarray(truth.times)
    for vid, changes in truth.changes.items():
        for change in changes:
            t, to_lane, x_e = truth.shown_s(change), change.to_lane, change.position_m
            step = truth.at(t)
            behind = [(p, v, fid) for fid, (lane, p, v) in step.items() if lane == to_lane and p < x_e and fid != vid]
            if not behind:
                continue
            x_f, v_f, fid = max(behind)
            g0 = x_e - VEHICLE_LENGTH_M - x_f
            if g0 > max_gap_m or v_f < MIN_FOLLOWER_SPEED_MPS:
                continue
            i0 = int(np.searchsorted(times, t - 1e-6))
            track = []
            for j in range(i0 + 1, len(times)):
                if times[j] - t > window_s + 1e-9:
                    break
                s = truth.steps[j].get(vid)
                if s is None or s[0] != to_lane:
                    break
                track.append((times[j] - t, s[1] - x_e))
            if not track or track[-1][0] < window_s - 1e-9:
                continue
            tau, dx = np.array([p[0] for p in track]), np.array([p[1] for p in track])
            v_e = float(step[vid][2])
            gap = g0 + dx - v_f * tau
            ramp = ramp_needed_s(tau, gap, float(v_f))
            out.append({"time_s": float(t), "vehicle_id": vid, "follower_id": fid, "to_lane": int(to_lane),
                        "gap_m": float(g0),
                        "entrant_speed_mps": v_e, "follower_speed_mps": float(v_f),
                        "accel_mps2": fit_accel_mps2(tau, dx, v_e),
                        "ramp_needed_s": ramp if math.isfinite(ramp) else None})   # None: no ramp suffices
    return out


def _quantiles(values: Iterable[float]) -> dict:
    v = np.asarray(list(values), dtype=float)
    if v.size == 0:
        return {"n": 0}
    return {"n": int(v.size), "median": float(np.median(v)), "p10": float(np.percentile(v, 10)),
            "p90": float(np.percentile(v, 90)), "min": float(np.min(v)), "mean": float(np.mean(v))}


def summarize(entries: Sequence[Mapping]) -> dict:
    """Distributions of the entries' gap, speeds, acceleration and needed ramp."""
    ramps = np.array([math.inf if e["ramp_needed_s"] is None else e["ramp_needed_s"] for e in entries])

    def q(p: float):   # a sample value (inf where the quantile is an infinite one), None when empty
        if not ramps.size:
            return None
        v = float(np.percentile(ramps, p, method="inverted_cdf"))
        return v if math.isfinite(v) else None
    return {"n": len(entries),
            "gap_m": _quantiles(e["gap_m"] for e in entries),
            "entrant_speed_mps": _quantiles(e["entrant_speed_mps"] for e in entries),
            "follower_speed_mps": _quantiles(e["follower_speed_mps"] for e in entries),
            "accel_mps2": _quantiles(e["accel_mps2"] for e in entries),
            # quantiles as sample values; None: no ramp suffices there (or no entries)
            "ramp_needed_s": {"median": q(50), "p25": q(25), "p75": q(75),
                              "share_zero": float(np.mean(ramps == 0.0)) if ramps.size else None,
                              "share_no_ramp_suffices": float(np.mean(np.isinf(ramps))) if ramps.size else None}}


def demanding(entries: Sequence[Mapping]) -> list:
    """The entries that ask for more than the full headway at some time (``T_entry > 0``)."""
    return [e for e in entries if e["ramp_needed_s"] is None or e["ramp_needed_s"] > 0.0]


def fit_population(entries: Sequence[Mapping]) -> list:
    """The demanding entries into the CAV's lane."""
    return demanding([e for e in entries if e["to_lane"] == CAV_LANE])


def fit(entries: Sequence[Mapping]) -> dict:
    """The ramped entrant's parameters: median acceleration and median needed ramp of
    :func:`fit_population`."""
    s = summarize(fit_population(entries))
    return {"entrant_accel_mps2": s["accel_mps2"].get("median"),
            "entrant_headway_ramp_s": s["ramp_needed_s"]["median"]}


@entry_point
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ecolc_eval.studies.entrant_fit", description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", type=int, nargs="*", default=list(CALIBRATION_SEEDS))
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--runs-dir", default="runs/entrant_fit")
    ap.add_argument("--out", default="results/entrant_fit.json")
    args = ap.parse_args(argv)
    bad = sorted(set(args.seeds) & REFUSED_SEEDS)
    if bad:
        ap.error(f"seeds {bad} are evaluation or world-study seeds; fit on calibration seeds only")
    from ecolc_eval.studies.lc_diagnose import RecordedTruth
    from ecolc_eval.studies.lc_runs import RecordedRunSpec, run_all, run_ok

    root = Path(args.runs_dir)
    specs = [RecordedRunSpec(f"eco-nolc/s{s}", s, "eco-nolc", MPR, VOLUME_VPHPL, {}, True) for s in args.seeds]
    run_all(specs, root, workers=args.workers)
    entries, seeds_used = [], []
    for s in args.seeds:
        d = root / "eco-nolc" / f"s{s}"
        if not run_ok(d):
            continue
        seeds_used.append(s)
        entries += [dict(e, seed=s) for e in entries_of_run(RecordedTruth(d))]
    cav = [e for e in entries if e["follower_id"] == "cav"]
    doc = {"command": "python -m ecolc_eval.studies.entrant_fit " + " ".join(argv if argv is not None else sys.argv[1:]),
           "seeds": seeds_used, "controller": "eco-nolc", "mpr": MPR, "volume_vphpl": VOLUME_VPHPL,
           "window_s": WINDOW_S, "max_gap_m": MAX_GAP_M, "gap_min_m": GAP_MIN_M, "headway_s": HEADWAY_S,
           "fit": fit(entries), "fit_population": summarize(fit_population(entries)),
           "demanding_entries": summarize(demanding(entries)),
           "all_entries": summarize(entries), "cav_follower": summarize(cav),
           "by_target_lane": {str(lane): summarize(demanding([e for e in entries if e["to_lane"] == lane]))
                              for lane in sorted({e["to_lane"] for e in entries})},
           "entries": entries}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(doc, indent=1) + "\n")
    print(json.dumps({k: doc[k] for k in ("fit", "fit_population", "cav_follower")}, indent=1))
    print(f"wrote {args.out}: {len(entries)} entries ({len(cav)} in front of the CAV) on {len(seeds_used)} seeds")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
