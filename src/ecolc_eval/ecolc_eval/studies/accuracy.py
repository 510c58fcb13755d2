"""Accuracy of estimation and prediction against SUMO, as JSON.

    python -m ecolc_eval.studies.accuracy [--quick] [--out results/accuracy.json] [--jobs N]

Rclpy-free: each run drives :class:`sumo_bridge.sim.SumoSession` (Krauss drivers,
the CAV driven by SUMO) and the cores the nodes wrap - ``EstimatorCore`` (UKF),
``TrafficPredictorCore`` (LC model), ``ecolc_model.cell_model.rollout`` (the PW model
the predictor core runs) - see :mod:`ecolc_eval.studies.accuracy_run`. Helpers (truth on
cells, RMSE, lane-change matching) are in :mod:`ecolc_eval.studies.accuracy_metrics`.

What is measured (definitions, also written into the JSON):

(a) The paper's Table tablestateperf. Scenario: the shipped default (2 lanes, signal
    at 500 m, 57 cells of 15 m per lane) with vehicles departing over the whole
    simulated time (200 s) so the corridor carries traffic throughout, 70 % MPR,
    (departures over the first 190 s), seeds 1..10 with the six flow sets
    800-2000 veh/h/lane in turn (the paper:
    "ten random scenarios including various flow volumes"). Every 1 s from t = 20 s
    to t = 190 s the UKF estimate is rolled out 10 s (10 steps of 1 s) with the
    standard PW model (rho_LC = 0, the paper's baseline) and with the modified PW
    model whose rho_LC / V_LC are the lane changes SUMO actually performed during
    those 10 s (eq. rhoLCestimation via ``events_to_lane_change_density``). Each
    predicted state at t0 + k (k = 1..10) is compared with the truth at that time:
    density = vehicles per cell (front bumpers), speed = mean speed of the vehicles
    in the cell (cells without a vehicle are left out of the speed RMSE).
    "All cells": every cell of both lanes (comm_range is unlimited in the scenario,
    so the CAV hears every CV: the whole corridor is its connectivity range).
    "LC cells": for every true lane change in the window, the cell of its position
    in its source and in its target lane, at the predicted states from the step in
    which it happens to the end of the horizon ("next step": only the state right
    after it). RMSE pooled over all samples of a seed; mean and std over seeds.
(b) LC prediction: the predictor core (LC model, memory carried between calls) runs
    every 1 s on the estimate for each threshold; a predicted event matches a true
    lane change of the same direction within +-1 cell and +-2 s (see
    ``MatchResult`` for precision, recall, timing error and lead time).
(c) Estimation: RMSE of the UKF estimate (every 0.5 s from t = 20 s) against the
    truth for MPR 10-100 %, at 1300 veh/h/lane, beside the constant 0.02 veh/m prior.

``--quick``: 3 seeds, thresholds 1.5/2.5/3.5, MPRs 10/40/70/100 % (a few minutes).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, dataclass
from multiprocessing import get_context
from pathlib import Path
from typing import Dict, List, Sequence

import numpy as np

from ecolc_common.cli import UserError, entry_point
from ecolc_estimator.ukf_core import UKFParams
from ecolc_eval.studies.accuracy_metrics import (MatchResult, MatchTolerance, SquaredError, improvement_pct,
                                         mean_population_std)
from ecolc_eval.studies.accuracy_run import AccuracyRun, RunResult, RunSpec
from ecolc_model.params import CellModelParams, LaneChangeParams

#: The paper's Table tablestateperf: (quantity, cells) -> (standard PW, modified PW).
PAPER_TABLE = {
    ("density_veh_per_cell", "all_cells"): (0.49, 0.465),
    ("density_veh_per_cell", "lc_cells"): (0.76, 0.61),
    ("speed_mps", "all_cells"): (3.89, 3.82),
    ("speed_mps", "lc_cells"): (3.06, 2.93),
}
FLOW_SETS_VPHPL = (800.0, 1000.0, 1300.0, 1500.0, 1800.0, 2000.0)


@dataclass(frozen=True)
class AccuracyConfig:
    """Sizes of one accuracy measurement."""

    seeds: Sequence[int] = tuple(range(1, 11))
    volumes_vphpl: Sequence[float] = FLOW_SETS_VPHPL
    mpr: float = 0.7
    end_s: float = 200.0
    thresholds: Sequence[float] = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5)
    mprs: Sequence[float] = (0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0)
    mpr_seeds: Sequence[int] = tuple(range(1, 11))
    mpr_volume_vphpl: float = 1300.0
    mode: str = "full"

    @staticmethod
    def quick() -> "AccuracyConfig":
        return AccuracyConfig(seeds=(1, 2, 3), thresholds=(1.5, 2.5, 3.5), mprs=(0.1, 0.4, 0.7, 1.0),
                              mpr_seeds=(1, 2, 3), mode="quick")

    def table_specs(self) -> List[RunSpec]:
        return [RunSpec(seed=s, mpr=self.mpr, volume_vphpl=self.volumes_vphpl[i % len(self.volumes_vphpl)],
                        end_s=self.end_s, demand_window_s=self.end_s - 10.0, thresholds=tuple(self.thresholds))
                for i, s in enumerate(self.seeds)]

    def mpr_specs(self) -> List[RunSpec]:
        return [RunSpec(seed=s, mpr=m, volume_vphpl=self.mpr_volume_vphpl, end_s=self.end_s,
                        demand_window_s=self.end_s - 10.0, predict=False)
                for m in self.mprs for s in self.mpr_seeds]


def _run_spec(spec: RunSpec) -> RunResult:
    """Worker entry point (module level so a process pool can pickle it)."""
    return AccuracyRun(spec).run()


def run_all(specs: Sequence[RunSpec], jobs: int = 1, progress=None) -> List[RunResult]:
    """Run the specs one after another (``jobs`` = 1: libsumo allows one session per
    process) or on a spawn process pool of ``jobs`` workers; results in spec order."""
    if jobs <= 1:
        out = []
        for i, spec in enumerate(specs):
            out.append(_run_spec(spec))
            if progress:
                progress(i + 1, len(specs), spec)
        return out
    with ProcessPoolExecutor(max_workers=jobs, mp_context=get_context("spawn")) as pool:
        out = []
        for i, res in enumerate(pool.map(_run_spec, specs)):
            out.append(res)
            if progress:
                progress(i + 1, len(specs), specs[i])
        return out


# ----------------------------------------------------------------------------- reduction

def _pooled(errs: Sequence[SquaredError]) -> float:
    acc = SquaredError()
    for e in errs:
        acc.merge(e)
    return acc.rmse


def _stat(errs: Sequence[SquaredError]) -> Dict[str, float]:
    st = mean_population_std(e.rmse for e in errs)
    st["pooled"] = _pooled(errs)
    st["per_seed"] = [e.rmse for e in errs]
    return st


def table_section(results: Sequence[RunResult]) -> Dict:
    """Part (a): the paper's Table tablestateperf beside ours."""
    out: Dict = {"n_runs": len(results), "seeds": [r.spec.seed for r in results],
                 "volumes_vphpl": [r.spec.volume_vphpl for r in results],
                 "n_predictions": sum(r.n_predictions for r in results),
                 "n_true_lane_changes": sum(r.n_true_lane_changes for r in results),
                 "n_lc_cell_samples": sum(r.n_lc_cell_samples for r in results),
                 "mean_vehicles_on_corridor": mean_population_std(r.n_vehicles_mean for r in results)}
    variants = AccuracyRun.VARIANTS
    fields = {("density_veh_per_cell", "all_cells"): "density_all", ("density_veh_per_cell", "lc_cells"): "density_lc",
              ("density_veh_per_cell", "lc_cells_next_step"): "density_lc_next",
              ("speed_mps", "all_cells"): "speed_all", ("speed_mps", "lc_cells"): "speed_lc",
              ("speed_mps", "lc_cells_next_step"): "speed_lc_next"}
    tbl: Dict = {}
    for (qty, cells), attr in fields.items():
        row = {v: _stat([getattr(r.prediction[v], attr) for r in results]) for v in variants}
        base, mod = row["standard_pw"]["mean"], row["modified_pw_true_lc"]["mean"]
        row["improvement_pct"] = improvement_pct(base, mod)
        if (qty, cells) in PAPER_TABLE:
            pb, pm = PAPER_TABLE[(qty, cells)]
            row["paper"] = {"standard_pw": pb, "modified_pw": pm, "improvement_pct": improvement_pct(pb, pm)}
        tbl.setdefault(qty, {})[cells] = row
    out["table"] = tbl
    K = len(results[0].prediction["standard_pw"].density_by_step) if results else 0
    out["by_horizon_step"] = {
        "horizon_s": [float(k + 1) for k in range(K)],
        **{f"density_{v}": [_pooled([r.prediction[v].density_by_step[k] for r in results]) for k in range(K)]
           for v in ("standard_pw", "modified_pw_true_lc")},
        **{f"speed_{v}": [_pooled([r.prediction[v].speed_by_step[k] for r in results]) for k in range(K)]
           for v in ("standard_pw", "modified_pw_true_lc")},
    }
    out["estimation_at_prediction_runs"] = {
        "density_veh_per_cell": _stat([r.estimation_density for r in results]),
        "speed_mps": _stat([r.estimation_speed for r in results]),
        "constant_prior_density_veh_per_cell": _stat([r.prior_density for r in results]),
    }
    return out


def lc_section(results: Sequence[RunResult], thresholds: Sequence[float], tol: MatchTolerance) -> Dict:
    """Part (b): LC prediction precision / recall / timing per threshold."""
    rows = []
    for th in thresholds:
        total = MatchResult()
        per_seed = []
        for r in results:
            m = r.lc_match.get(th)
            if m is None:
                continue
            total.merge(m)
            per_seed.append(m.summary())
        row = {"threshold": th, **total.summary(),
               "precision_per_seed": mean_population_std(s["precision"] for s in per_seed),
               "recall_per_seed": mean_population_std(s["recall"] for s in per_seed)}
        rows.append(row)
    return {"tolerance": {"cells": tol.cells, "time_s": tol.time_s},
            "n_true_lane_changes": sum(r.n_true_lane_changes for r in results),
            "by_threshold": rows}


def mpr_section(results: Sequence[RunResult]) -> List[Dict]:
    """Part (c): estimation RMSE per MPR."""
    by_mpr: Dict[float, List[RunResult]] = {}
    for r in results:
        by_mpr.setdefault(r.spec.mpr, []).append(r)
    rows = []
    for mpr in sorted(by_mpr):
        rs = by_mpr[mpr]
        d = _stat([r.estimation_density for r in rs])
        p = _stat([r.prior_density for r in rs])
        rows.append({"mpr": mpr, "seeds": [r.spec.seed for r in rs],
                     "density_veh_per_cell": {"ukf": d, "constant_prior": p,
                                              "ratio_to_prior": d["mean"] / p["mean"] if p["mean"] else math.nan},
                     "speed_mps": {"ukf": _stat([r.estimation_speed for r in rs])},
                     "wall_s_estimator_per_step": float(np.mean([r.wall_s["estimator"] / max(r.sim_steps, 1)
                                                                 for r in rs]))})
    return rows


def _clean(obj):
    """JSON-safe copy: NaN/inf -> None, numpy scalars -> Python."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        f = float(obj)
        return f if math.isfinite(f) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def definitions() -> Dict[str, str]:
    return {
        "scenario": "shipped default scenario (2 lanes, signal at 500 m, Krauss drivers, CAV driven by SUMO) with "
                    "vehicles departing over the simulated time but its last 10 s; volumes per run as listed",
        "truth_density": "vehicles per cell (front bumper in the 15 m cell)",
        "truth_speed": "mean speed of the vehicles in the cell; cells without a vehicle excluded from speed RMSE",
        "all_cells": "both lanes x 57 cells: the whole corridor (comm range unlimited: every CV is heard)",
        "lc_cells": "cell of each true lane change in its source and target lane, at the predicted states from "
                    "the step in which it happens to the end of the 10 s horizon",
        "lc_cells_next_step": "the same cells, only the predicted state right after the lane change",
        "horizon_steps": "t0 + 1 s ... t0 + 10 s, t0 every 1 s from 20 s to end - 10 s",
        "modified_pw_true_lc": "modified PW with rho_LC from SUMO's actual lane changes in the window "
                               "(eq. rhoLCestimation, paper transfer rho_LC = alpha/dx)",
        "modified_pw_true_lc_one_vehicle": "as above, transfer 'one_vehicle' (each lane change moves exactly "
                                           "one vehicle whatever its speed; not the paper)",
        "standard_pw": "standard PW (rho_LC = 0), the paper's baseline",
        "estimate": "UKF estimate (EstimatorCore) at t0 from the V2V reports and the CAV's own report",
        "lc_match": "same direction, |cell difference| <= 1, |time difference| <= 2 s",
        "estimation_rmse": "UKF estimate every 0.5 s from t = 20 s vs truth, all cells",
        "signal": "estimator and predictor get the fixed-time plan's red intervals (yellow = red) from t = 0; "
                  "checked against the session's SPaT",
    }


def build_document(cfg: AccuracyConfig, table_results, mpr_results, argv, wall_s: float) -> Dict:
    tol = MatchTolerance()
    doc = {
        "mode": cfg.mode,
        "full": cfg.mode == "full",
        "command": "python -m ecolc_eval.studies.accuracy " + " ".join(argv),
        "wall_time_s": wall_s,
        "host": {"python": platform.python_version(), "machine": platform.machine(),
                 "cpu_count": os.cpu_count()},
        "config": {k: list(v) if isinstance(v, (list, tuple)) else v for k, v in asdict(cfg).items()},
        "definitions": definitions(),
        "parameters": {"cell_model": asdict(CellModelParams()), "ukf": asdict(UKFParams()),
                       "lane_change": asdict(LaneChangeParams())},
    }
    if table_results:
        doc["prediction_rmse"] = table_section(table_results)
        doc["lane_change_prediction"] = lc_section(table_results, cfg.thresholds, tol)
        doc["spat_check"] = {"checked": sum(r.spat_checked for r in table_results),
                             "mismatches": sum(r.spat_mismatches for r in table_results)}
        doc["wall_s_per_run"] = {k: float(np.mean([r.wall_s[k] for r in table_results]))
                                 for k in table_results[0].wall_s}
    if mpr_results:
        doc["estimation_rmse_vs_mpr"] = mpr_section(mpr_results)
    return _clean(doc)


def _parse(argv):
    ap = argparse.ArgumentParser(prog="python -m ecolc_eval.studies.accuracy", description=__doc__.split("\n\n")[0])
    ap.add_argument("--quick", action="store_true", help="3 seeds, 3 thresholds, 4 MPRs")
    ap.add_argument("--out", default="results/accuracy.json", help="JSON file to write")
    ap.add_argument("--jobs", type=int, default=1, help="worker processes (default 1; the machine is shared)")
    ap.add_argument("--seeds", type=int, help="number of seeds (1..N) for (a)/(b) and (c)")
    ap.add_argument("--end-s", type=float, help="simulated time per run [s]")
    ap.add_argument("--volumes", type=float, nargs="+", help="veh/h/lane of (a)/(b), in turn over the seeds")
    ap.add_argument("--thresholds", type=float, nargs="+", help="LC thresholds of (b)")
    ap.add_argument("--mprs", type=float, nargs="*", help="MPRs of (c) (none: skip (c))")
    ap.add_argument("--skip-table", action="store_true", help="skip (a) and (b)")
    ap.add_argument("--quiet", action="store_true")
    return ap.parse_args(argv)


def config_from_args(args) -> AccuracyConfig:
    cfg = AccuracyConfig.quick() if args.quick else AccuracyConfig()
    kw = asdict(cfg)
    if args.seeds:
        kw["seeds"] = kw["mpr_seeds"] = tuple(range(1, args.seeds + 1))
    if args.end_s:
        kw["end_s"] = args.end_s
    if args.thresholds:
        kw["thresholds"] = tuple(args.thresholds)
    if args.volumes:
        kw["volumes_vphpl"] = tuple(args.volumes)
    if args.mprs is not None:
        kw["mprs"] = tuple(args.mprs)
    if args.skip_table:
        kw["seeds"] = ()
    if any(getattr(args, k) for k in ("seeds", "end_s", "thresholds", "volumes")) or args.mprs is not None or args.skip_table:
        kw["mode"] = ("quick-custom" if args.quick else "custom")
    return AccuracyConfig(**kw)


def check_scenarios(specs) -> None:
    """Every run's scenario loads (before any run starts): else one :class:`UserError`
    with every distinct problem (a ``--mprs 1.5`` names ``demand.mpr``)."""
    from sumo_bridge.scenario import ScenarioError, load_scenario

    problems = []
    for spec in specs:
        try:
            load_scenario(spec.scenario, overrides=spec.overrides())
        except ScenarioError as exc:
            problems += [p for p in exc.problems if p not in problems]
    if problems:
        raise UserError(problems=problems)


@entry_point
def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parse(argv)
    cfg = config_from_args(args)
    check_scenarios(cfg.table_specs() + cfg.mpr_specs())
    t0 = time.perf_counter()

    def progress(i, n, spec):
        if not args.quiet:
            print(f"[{time.perf_counter() - t0:7.1f} s] run {i}/{n}: seed {spec.seed} mpr {spec.mpr:.1f} "
                  f"{spec.volume_vphpl:.0f} veh/h/lane{' (estimation only)' if not spec.predict else ''}",
                  file=sys.stderr, flush=True)

    table_results = run_all(cfg.table_specs(), args.jobs, progress)
    mpr_results = run_all(cfg.mpr_specs(), args.jobs, progress)
    doc = build_document(cfg, table_results, mpr_results, argv, time.perf_counter() - t0)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(out.suffix + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    tmp.replace(out)
    if not args.quiet:
        print(format_summary(doc), flush=True)
        print(f"wrote {out} in {doc['wall_time_s']:.0f} s", flush=True)
    return 0


def format_summary(doc: Dict) -> str:
    """A short text table of the JSON (ours beside the paper's)."""
    lines = []
    pr = doc.get("prediction_rmse")
    if pr:
        lines.append("prediction RMSE (mean over seeds)    standard PW   modified PW (true LC)   paper std -> mod")
        for qty, rows in pr["table"].items():
            for cells, row in rows.items():
                paper = row.get("paper")
                ptxt = f"{paper['standard_pw']:.3f} -> {paper['modified_pw']:.3f}" if paper else ""
                s, m = row["standard_pw"]["mean"], row["modified_pw_true_lc"]["mean"]
                imp = row["improvement_pct"]
                lines.append(f"  {qty:22s} {cells:20s} {_f(s)}        {_f(m)} ({_f(imp, 1)} %)      {ptxt}")
    lc = doc.get("lane_change_prediction")
    if lc:
        lines.append(f"LC prediction vs {lc['n_true_lane_changes']} true lane changes (precision / recall / timing)")
        for row in lc["by_threshold"]:
            lines.append(f"  threshold {row['threshold']:.1f}: P {_f(row['precision'])}  R {_f(row['recall'])}  "
                         f"(any {_f(row['recall_any'])})  dt {_f(row['timing_error_s_mean'], 2)} s  "
                         f"n_pred {row['n_predicted']}")
    for row in doc.get("estimation_rmse_vs_mpr", []):
        d = row["density_veh_per_cell"]
        lines.append(f"estimation MPR {row['mpr']:.1f}: density {_f(d['ukf']['mean'])} veh/cell (prior "
                     f"{_f(d['constant_prior']['mean'])}), speed {_f(row['speed_mps']['ukf']['mean'])} m/s")
    return "\n".join(lines)


def _f(x, nd=3) -> str:
    return "  nan" if x is None or (isinstance(x, float) and not math.isfinite(x)) else f"{x:.{nd}f}"


if __name__ == "__main__":
    sys.exit(main())
