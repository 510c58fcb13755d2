"""Dense vs banded (localized) traffic UKF against SUMO truth, paired by seed, as JSON.

    python -m ecolc_eval.studies.filter_study --seeds 301-320 --grid --out results/filter_calibration.json
    python -m ecolc_eval.studies.filter_study --seeds 1-20 --out results/filter_evaluation.json

Each seed is one estimation-only accuracy run (:class:`ecolc_eval.studies.accuracy_run.AccuracyRun`,
the cores the estimator node wraps): the default scenario, 70 % MPR, 200 s with
departures over the first 190 s, the volume of the seed's place in the flow sets
800-2000 veh/h/lane (as the accuracy table); density RMSE [veh/cell] and speed RMSE
[m/s] of the estimate every 0.5 s from t = 20 s. Every filter configuration sees the
same SUMO run (SUMO is deterministic per seed). Reported per configuration: the RMSEs
pooled over all seeds' samples, their ratio to the dense filter's, the paired per-seed
change in % (mean, 95 % CI, n) and the estimator's CPU per run.

``--grid`` adds the localization grid the defaults were chosen from (band, group and
halo cells) and two spread variants; choose on calibration seeds (301-320), never on
the evaluation seeds 1-20, then report those with the chosen defaults only.
"""
from __future__ import annotations

import argparse
import contextlib
import json
import math
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, replace
from multiprocessing import get_context
from typing import Dict, List, Sequence, Tuple

import numpy as np

from ecolc_common.cli import UserError, entry_point
from ecolc_estimator.ukf_core import UKFParams
from ecolc_eval.studies.accuracy import FLOW_SETS_VPHPL
from ecolc_eval.studies.accuracy_metrics import SquaredError
from ecolc_eval.studies.accuracy_run import AccuracyRun, RunSpec
from ecolc_eval.stats.analysis import paired_change

DENSE = "dense"


#: configurations run with another valid square root of P (see :func:`rotated_square_root`)
ROTATED = " rotated root"


def configurations(grid: bool, spread: bool = False) -> Dict[str, UKFParams]:
    """Name -> UKF settings: the dense reference, the banded filter with the shipped
    localization defaults, with ``grid`` the variants the defaults were chosen from, and
    with ``spread`` the spread and square-root variants of both filters."""
    banded = UKFParams(filter_form="banded")
    out = {DENSE: UKFParams(), "banded": banded}
    if spread:
        out["banded kappa100"] = replace(banded, kappa=100.0)
        out[DENSE + ROTATED] = UKFParams()
        out["banded" + ROTATED] = banded
    if grid:
        for band in (2, 3, 4, 6):
            for halo in sorted({band, band + 2}):
                for group in (4, 8):
                    out[f"banded b{band} h{halo} g{group}"] = replace(
                        banded, band_cells=band, analysis_halo_cells=halo, analysis_cells=group)
        # spread: the local dimension at the defaults is 2 (4 + 2 + 1) = 14; kappa = 100 puts
        # the points at sqrt(114) sigma as in the dense filter, alpha = 0.5 at half the default
        out["banded kappa100"] = replace(banded, kappa=100.0)
        out["banded alpha0.5 beta-wc0"] = replace(banded, alpha=0.5, beta=None)
    return out


@contextlib.contextmanager
def rotated_square_root():
    """Both filters take another valid square root of P while active: the two sigma-point
    columns of every cell (its density and its speed column of the Cholesky factor L) are
    replaced by their sum and difference over sqrt(2), i.e. L R with R block-diagonal and
    orthogonal, so (L R)(L R)^T = P and the banded factor keeps its band. A filter whose
    estimate changed with it depends on the choice of root, which the unscented transform
    leaves open (the measure of the clamps' effect at the points' spread)."""
    from ecolc_estimator import banded_ukf, batched_ukf

    dense_sqrt, banded_cols = batched_ukf.RobustSqrt.__call__, banded_ukf.BandedTrafficUKF._cholesky_columns

    def dense(self, a):
        u = dense_sqrt(self, a)              # rows: columns of L; rho rows 0..C-1, v rows C..2C-1
        c = u.shape[0] // 2
        out = np.empty_like(u)
        out[:c], out[c:] = (u[:c] + u[c:]) / math.sqrt(2.0), (u[:c] - u[c:]) / math.sqrt(2.0)
        return out

    def banded(self):
        low = banded_cols(self)              # (..., s, t): t = the cell's rho / v column
        out = np.empty_like(low)
        out[..., 0], out[..., 1] = ((low[..., 0] + low[..., 1]) / math.sqrt(2.0),
                                    (low[..., 0] - low[..., 1]) / math.sqrt(2.0))
        return out

    batched_ukf.RobustSqrt.__call__, banded_ukf.BandedTrafficUKF._cholesky_columns = dense, banded
    try:
        yield
    finally:
        batched_ukf.RobustSqrt.__call__, banded_ukf.BandedTrafficUKF._cholesky_columns = dense_sqrt, banded_cols


def spec_for(seed: int, index: int) -> RunSpec:
    return RunSpec(seed=seed, mpr=0.7, volume_vphpl=FLOW_SETS_VPHPL[index % len(FLOW_SETS_VPHPL)],
                   end_s=200.0, demand_window_s=190.0, predict=False)


@contextlib.contextmanager
def recorded_estimates(out: list, t_first_s: float):
    """Append (vehicles per cell, speed) of every estimate from ``t_first_s`` on to ``out``."""
    from ecolc_estimator.estimator_core import EstimatorCore

    cycle = EstimatorCore.cycle

    def recording(self, t_s, reports, signal=None):
        est = cycle(self, t_s, reports, signal)
        if t_s >= t_first_s - 1e-9:
            out.append((est.rho_veh_per_m * self.cell_params.cell_length_m, est.v_mps))
        return est

    EstimatorCore.cycle = recording
    try:
        yield
    finally:
        EstimatorCore.cycle = cycle


def _rms_change(a: list, b: list) -> Tuple[float, float]:
    """RMS difference of two estimate sequences: (density [veh/cell], speed [m/s])."""
    d = np.array([x[0] - y[0] for x, y in zip(a, b)])
    v = np.array([x[1] - y[1] for x, y in zip(a, b)])
    return float(np.sqrt(np.mean(d ** 2))), float(np.sqrt(np.mean(v ** 2)))


def _run(job: Tuple[int, int, Tuple[Tuple[str, UKFParams], ...]]) -> Dict[str, Dict]:
    seed, index, configs = job
    out: Dict[str, Dict] = {}
    estimates: Dict[str, list] = {}
    for name, params in configs:
        spec = spec_for(seed, index)
        estimates[name] = []
        with contextlib.ExitStack() as stack:
            stack.enter_context(recorded_estimates(estimates[name], spec.t_first_estimate_s))
            if name.endswith(ROTATED):
                stack.enter_context(rotated_square_root())
            res = AccuracyRun(spec, ukf_params=params).run()
        out[name] = {"density": [res.estimation_density.sum_sq, res.estimation_density.n],
                     "speed": [res.estimation_speed.sum_sq, res.estimation_speed.n],
                     "density_rmse_veh_per_cell": res.estimation_density.rmse,
                     "speed_rmse_mps": res.estimation_speed.rmse,
                     "estimator_wall_s": res.wall_s["estimator"]}
    for name in out:
        base = name[:-len(ROTATED)] if name.endswith(ROTATED) else DENSE
        if name != DENSE and base in estimates:
            dd, dv = _rms_change(estimates[name], estimates[base])
            out[name].update({"change_vs": base, "change_density_rms_veh_per_cell": dd, "change_speed_rms_mps": dv})
    return out


def summarise(per_seed: Dict[int, Dict[str, Dict]], names: Sequence[str]) -> Dict[str, Dict]:
    """Pooled RMSE, ratio to the dense filter's and paired per-seed change of each configuration."""
    out: Dict[str, Dict] = {}
    pooled: Dict[str, Dict[str, float]] = {}
    for name in names:
        row: Dict = {}
        for key in ("density", "speed"):
            acc = SquaredError()
            for seed in per_seed:
                s, n = per_seed[seed][name][key]
                acc.merge(SquaredError(s, n))
            row[f"{key}_rmse_pooled"] = acc.rmse
        pooled[name] = row
        by_seed = {s: per_seed[s][name] for s in per_seed}
        ref = {s: per_seed[s][DENSE] for s in per_seed}
        for key, field in (("density", "density_rmse_veh_per_cell"), ("speed", "speed_rmse_mps")):
            row[f"{key}_ratio_to_dense"] = row[f"{key}_rmse_pooled"] / pooled[DENSE][f"{key}_rmse_pooled"] \
                if DENSE in pooled else None
            ch = paired_change(by_seed, ref, field)
            row[f"{key}_paired_change_pct"] = {k: ch[k] for k in ("mean", "std", "n", "ci95")}
        row["estimator_wall_s_per_run_mean"] = sum(r["estimator_wall_s"] for r in by_seed.values()) / len(by_seed)
        if all("change_vs" in r for r in by_seed.values()):
            row["estimate_change_vs"] = next(iter(by_seed.values()))["change_vs"]
            for key in ("change_density_rms_veh_per_cell", "change_speed_rms_mps"):
                row[key + "_mean_over_seeds"] = sum(r[key] for r in by_seed.values()) / len(by_seed)
        out[name] = row
    return out


def _seeds(text: str) -> List[int]:
    out: List[int] = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out.extend(range(int(lo), int(hi or lo) + 1))
    return out


@entry_point
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", default="301-320", help="seeds, e.g. 301-320 or 1-20")
    ap.add_argument("--grid", action="store_true", help="also the localization grid and spread variants")
    ap.add_argument("--spread", action="store_true",
                    help="also the spread variant (kappa = 100) and both filters with a rotated square root")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default="", help="write the JSON here (default: stdout)")
    args = ap.parse_args(argv)
    seeds = _seeds(args.seeds)
    if not seeds:
        raise UserError("no seeds")
    configs = configurations(args.grid, args.spread)
    items = tuple(configs.items())
    jobs = [(s, i, items) for i, s in enumerate(seeds)]
    if args.jobs > 1:
        with ProcessPoolExecutor(args.jobs, mp_context=get_context("spawn")) as ex:
            results = list(ex.map(_run, jobs))
    else:
        results = [_run(j) for j in jobs]
    per_seed = dict(zip(seeds, results))
    doc = {"what": __doc__.split("\n\n")[2].strip(), "seeds": seeds,
           "configurations": {k: {f: v for f, v in asdict(p).items()
                                  if f in ("filter_form", "band_cells", "analysis_cells", "analysis_halo_cells",
                                           "alpha", "beta", "kappa")} for k, p in configs.items()},
           "summary": summarise(per_seed, list(configs)), "per_seed": {str(s): r for s, r in per_seed.items()}}
    text = json.dumps(doc, indent=2)
    if args.out:
        with open(args.out, "w", encoding="utf-8") as fh:
            fh.write(text + "\n")
    else:
        print(text)
    for name, row in doc["summary"].items():
        print(f"{name:28s} density {row['density_rmse_pooled']:.4f} ({row['density_ratio_to_dense']:.3f}x)"
              f"  speed {row['speed_rmse_pooled']:.3f} ({row['speed_ratio_to_dense']:.3f}x)"
              f"  estimator {row['estimator_wall_s_per_run_mean']:.2f} s/run"
              + (f"  estimate change vs {row['estimate_change_vs']}: density "
                 f"{row['change_density_rms_veh_per_cell_mean_over_seeds']:.4f} veh/cell, speed "
                 f"{row['change_speed_rms_mps_mean_over_seeds']:.3f} m/s" if "estimate_change_vs" in row else ""),
              file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
