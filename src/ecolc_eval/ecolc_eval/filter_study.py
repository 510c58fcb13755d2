"""Dense vs banded (localized) traffic UKF against SUMO truth, paired by seed, as JSON.

    python -m ecolc_eval.filter_study --seeds 301-320 --grid --out results/filter_calibration.json
    python -m ecolc_eval.filter_study --seeds 1-20 --out results/filter_evaluation.json

Each seed is one estimation-only accuracy run (:class:`ecolc_eval.accuracy_run.AccuracyRun`,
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
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import asdict, replace
from multiprocessing import get_context
from typing import Dict, List, Sequence, Tuple

from ecolc_common.cli import UserError, entry_point
from ecolc_estimator.ukf_core import UKFParams
from ecolc_eval.accuracy import FLOW_SETS_VPHPL
from ecolc_eval.accuracy_metrics import SquaredError
from ecolc_eval.accuracy_run import AccuracyRun, RunSpec
from ecolc_eval.analysis import paired_change

DENSE = "dense"


def configurations(grid: bool) -> Dict[str, UKFParams]:
    """Name -> UKF settings: the dense reference, the banded filter with the shipped
    localization defaults, and with ``grid`` the variants the defaults were chosen from."""
    banded = UKFParams(filter_form="banded")
    out = {DENSE: UKFParams(), "banded": banded}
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


def spec_for(seed: int, index: int) -> RunSpec:
    return RunSpec(seed=seed, mpr=0.7, volume_vphpl=FLOW_SETS_VPHPL[index % len(FLOW_SETS_VPHPL)],
                   end_s=200.0, demand_window_s=190.0, predict=False)


def _run(job: Tuple[int, int, Tuple[Tuple[str, UKFParams], ...]]) -> Dict[str, Dict]:
    seed, index, configs = job
    out = {}
    for name, params in configs:
        res = AccuracyRun(spec_for(seed, index), ukf_params=params).run()
        out[name] = {"density": [res.estimation_density.sum_sq, res.estimation_density.n],
                     "speed": [res.estimation_speed.sum_sq, res.estimation_speed.n],
                     "density_rmse_veh_per_cell": res.estimation_density.rmse,
                     "speed_rmse_mps": res.estimation_speed.rmse,
                     "estimator_wall_s": res.wall_s["estimator"]}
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
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--out", default="", help="write the JSON here (default: stdout)")
    args = ap.parse_args(argv)
    seeds = _seeds(args.seeds)
    if not seeds:
        raise UserError("no seeds")
    configs = configurations(args.grid)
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
              f"  estimator {row['estimator_wall_s_per_run_mean']:.2f} s/run", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
