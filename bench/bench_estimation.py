#!/usr/bin/env python3
"""Benchmark of the estimation and prediction cores.

Prints, for the default scenario (2 lanes x 57 cells of 15 m):

* one UKF update (predict 0.5 s + update with this step's V2V reports):
  - ``default``: TrafficUKF as shipped (vectorised, one filterpy filter per lane),
  - ``banded``: the localized filter (``ukf.filter_form: banded``, BandedTrafficUKF),
  - ``joint``: vectorised, one filterpy filter over all 228 states,
  - ``reference``: filterpy's stock per-sigma-point loops (process model called
    once per sigma point, hx likewise, stock unscented_transform), over all 228
    states (457 sigma points) - the straightforward implementation,
  - ``reference-lanes``: the same stock loops per lane (like-for-like with default),
  all measured in the same run on the same inputs, with the ratios;
* one 10 s prediction (1 s steps) with the lane-change model, beside the
  standard-PW rollout (no LC model) measured in the same run;
* the update's cost against the number of cells, dense and banded filter in the same
  run, on 2 x 57 (114), 2 x 100 (200), 3 x 90 (270) and 3 x 134 (402) cells (the
  3-lane 2 km corridor of bench_stages), with the same reports per cell; the growth
  exponent is the least-squares slope of log(CPU median) against log(cells).

Targets: <= 5 ms median for each of the two operations; the banded filter >= 1.8x
faster than the dense one at 2 x 57 cells, <= 8 ms per update at 402 cells, cost
growing as cells^<=1.1 from 114 to 402 cells.

BLAS threads: OpenBLAS is limited to one thread (set before numpy is imported)
unless ``--blas-threads`` says otherwise. The matrices here are small (114-228);
on a 2-core machine shared with other processes, a second BLAS thread mostly
adds contention (we measured 10-70x slower and erratic medians with 2 threads
while another process was busy).

Usage: PYTHONPATH=src/ecolc_model:src/ecolc_estimator python bench/bench_estimation.py
       [--steps 200] [--ref-steps 12] [--blas-threads 1] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import os
import sys


def _parse() -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=200, help="timed UKF steps per fast mode")
    ap.add_argument("--ref-steps", type=int, default=12, help="timed steps of the reference loops")
    ap.add_argument("--pred-runs", type=int, default=100, help="timed predictions")
    ap.add_argument("--cvs", type=int, default=29,
                    help="V2V reports per step (~70%% MPR of ~41 vehicles at 1300 veh/h/lane)")
    ap.add_argument("--scaling-steps", type=int, default=60, help="timed steps per size of the scaling part")
    ap.add_argument("--blas-threads", type=int, default=1)
    ap.add_argument("--json", default="", help="also write the numbers to this file")
    return ap.parse_args()


ARGS = _parse() if __name__ == "__main__" else None
if ARGS is not None:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[var] = str(ARGS.blas_threads)

_HERE = os.path.dirname(os.path.abspath(__file__))
for _pkg in ("ecolc_model", "ecolc_estimator"):
    _path = os.path.join(_HERE, "..", "src", _pkg)
    if _path not in sys.path:
        sys.path.insert(0, _path)

import numpy as np  # noqa: E402

sys.path.insert(0, _HERE)
from _util import machine, stats, timed, write_section  # noqa: E402

from ecolc_estimator.banded_ukf import BandedTrafficUKF  # noqa: E402
from ecolc_estimator.ukf_core import TrafficUKF, UKFParams  # noqa: E402
from ecolc_model import cell_model as cm  # noqa: E402
from ecolc_model.grid import interp_field  # noqa: E402
from ecolc_model.lane_change import LaneChangePredictor  # noqa: E402
from ecolc_model.params import CellModelParams, LaneChangeParams  # noqa: E402
from ecolc_model.reports import VehicleReport  # noqa: E402

N_LANES, N_CELLS, DT_EST = 2, 57, 0.5
P = CellModelParams()
SIGNAL = cm.SignalTiming(33, tuple((20.0 + 42.0 * k, 42.0 + 42.0 * k) for k in range(40)))


BANDED = UKFParams(filter_form="banded")
SIZES = ((2, 57), (2, 100), (3, 90), (3, 134))


def _truth(n_steps: int, n_lanes: int = N_LANES, n_cells: int = N_CELLS):
    """Synthetic ground truth from the cell model: a red/green signal at 500 m, a
    slow stretch in lane 0 (bus), 1300 veh/h/lane inflow."""
    rho = np.full((n_lanes, n_cells), 0.024)
    v = np.full((n_lanes, n_cells), 15.0)
    out = []
    for i in range(n_steps):
        rho, v = cm.step(rho, v, DT_EST, P, signal=SIGNAL, t_s=i * DT_EST,
                         inflow_rho=0.024, inflow_v=15.0)
        v = v.copy()
        v[0, 12:16] = np.minimum(v[0, 12:16], 8.0)
        out.append((rho, v))
    return out


def _reports(rng, rho, v, n_cv):
    n_lanes, n_cells = rho.shape
    reps = []
    for k in range(n_cv):
        lane = int(rng.integers(0, n_lanes))
        x = float(rng.uniform(0.0, n_cells * P.cell_length_m - 30.0))
        spd = max(0.0, float(interp_field(v, [lane], [x], 0.0, P.cell_length_m)[0]) + rng.normal(0, 0.5))
        dens = float(interp_field(rho, [lane], [x + 6.0], 0.0, P.cell_length_m)[0])
        spacing = 1.0 / max(dens, 1.0 / 60.0)
        reps.append(VehicleReport(f"cv{k}", lane, x, spd, True, spacing - 5.0, spd))
    return reps


def main() -> int:
    args = ARGS
    rng = np.random.default_rng(2024)
    warm = 40
    truth = _truth(warm + args.steps)
    reports = [_reports(rng, *truth[i], args.cvs) for i in range(len(truth))]

    modes = {
        "default": TrafficUKF(N_LANES, N_CELLS, P),
        "banded": BandedTrafficUKF(N_LANES, N_CELLS, P, BANDED),
        "joint": TrafficUKF(N_LANES, N_CELLS, P, lane_blocks=False),
        "reference": TrafficUKF(N_LANES, N_CELLS, P, lane_blocks=False, vectorised=False),
        "reference-lanes": TrafficUKF(N_LANES, N_CELLS, P, vectorised=False),
    }
    fast_modes = ("default", "banded", "joint")
    # warm-up: converge the fast filters; the reference filters start from the
    # default filter's state (copied block by block) so they time the same work
    for i in range(warm):
        for name in fast_modes:
            modes[name].step(DT_EST, reports[i], signal=SIGNAL, t_s=i * DT_EST)
    for name in ("reference", "reference-lanes"):
        modes[name].reset(modes["default"].rho, modes["default"].v, modes["default"].P)

    times = {name: [] for name in modes}
    cpu = {name: [] for name in modes}
    n_meas = []
    for s in range(args.steps):
        i = warm + s
        kw = dict(signal=SIGNAL, t_s=i * DT_EST)
        for name, ukf in modes.items():
            if name.startswith("reference") and s >= args.ref_steps:
                continue
            m, wall, used = timed(lambda: ukf.step(DT_EST, reports[i], **kw))
            times[name].append(wall)
            cpu[name].append(used)
            if name == "default":
                n_meas.append(m)

    ukf = modes["default"]
    err = {name: (float(np.sqrt(np.mean((modes[name].rho - truth[-1][0]) ** 2)) * P.cell_length_m),
                  float(np.sqrt(np.mean((modes[name].v - truth[-1][1]) ** 2)))) for name in ("default", "banded")}
    err_rho, err_v = err["default"]

    # ---------------------------------------------------------------- prediction
    rho0, v0 = ukf.rho, ukf.v
    last_reports = reports[-1]
    t_now = (warm + args.steps) * DT_EST
    predictor = LaneChangePredictor(P, LaneChangeParams())
    pred_t, pred_c, base_t, base_c, n_events = [], [], [], [], []
    for k in range(args.pred_runs + 3):
        out, w1, c1 = timed(lambda: predictor.predict(rho0, v0, t_now + k, reports=last_reports,
                                                       signal=SIGNAL, horizon_s=10.0, dt_s=1.0))
        _, w2, c2 = timed(lambda: cm.rollout(rho0, v0, P, horizon_s=10.0, dt_s=1.0,
                                              t0_s=t_now + k, signal=SIGNAL))
        if k >= 3:
            pred_t.append(w1)
            pred_c.append(c1)
            base_t.append(w2)
            base_c.append(c2)
            n_events.append(len(out.events))

    res = {name: stats(ts, cpu[name]) for name, ts in times.items()}
    res["prediction_lc"] = stats(pred_t, pred_c)
    res["prediction_standard_pw"] = stats(base_t, base_c)
    d = res["default"]["median_ms"]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"ecolc estimation benchmark: {N_LANES} lanes x {N_CELLS} cells, dt {DT_EST} s, "
          f"{args.cvs} V2V reports/step ({np.mean(n_meas):.0f} scalar measurements on average, "
          f"min {min(n_meas)}, max {max(n_meas)}), BLAS threads {args.blas_threads}, "
          f"{os.cpu_count()} CPUs, load average {load:.2f}")
    print("(wall-clock times; 'cpu' = CPU time of this process, i.e. without the time other"
          " processes held the cores)")
    print("one UKF update (predict + update):")
    labels = {"default": "default (vectorised, per-lane filters, n=114, 229 sigma pts each)",
              "banded": "banded  (localized: band 4, groups of 8, halo 4; 29 model states)",
              "joint": "joint   (vectorised, one filter,       n=228, 457 sigma pts)",
              "reference": "reference: filterpy per-sigma loops,   n=228, 457 sigma pts",
              "reference-lanes": "reference: filterpy per-sigma loops, per lane (2 x 114)"}
    for name in modes:
        r = res[name]
        ratio = r["median_ms"] / d
        print(f"  {labels[name]:66s} median {r['median_ms']:8.2f} ms  p99 {r['p99_ms']:8.2f} ms"
              f"  cpu {r['cpu_median_ms']:8.2f} ms  (n={r['n']:3d}, {ratio:5.1f}x default)")
    for name in ("default", "banded"):
        print(f"  {name} estimate vs synthetic truth after {args.steps + warm} steps: "
              f"density RMSE {err[name][0]:.3f} veh/cell, speed RMSE {err[name][1]:.2f} m/s")
    r, b = res["prediction_lc"], res["prediction_standard_pw"]
    print("one 10 s prediction (1 s steps):")
    print(f"  modified PW + lane-change model (LaneChangePredictor)   median {r['median_ms']:8.2f} ms"
          f"  p99 {r['p99_ms']:8.2f} ms  cpu {r['cpu_median_ms']:6.2f} ms"
          f"  (n={r['n']}, {np.mean(n_events):.1f} LC events)")
    print(f"  standard PW rollout, no LC model                       median {b['median_ms']:8.2f} ms"
          f"  p99 {b['p99_ms']:8.2f} ms  cpu {b['cpu_median_ms']:6.2f} ms")
    ok_u = res["default"]["median_ms"] <= 5.0
    ok_p = r["median_ms"] <= 5.0
    print(f"targets (wall-clock median <= 5 ms): UKF update {'met' if ok_u else 'NOT met'}, "
          f"prediction {'met' if ok_p else 'NOT met'}")
    scaling = _scaling(args)
    res["scaling"] = scaling
    speedup = res["default"]["cpu_median_ms"] / res["banded"]["cpu_median_ms"]
    big = scaling["sizes"][-1]
    ok_b = {"banded_speedup_1p8_at_2x57": speedup >= 1.8,
            "banded_8ms_at_402_cells": big["banded"]["median_ms"] <= 8.0,
            "banded_growth_exponent_1p1": scaling["exponent"]["banded"] <= 1.1}
    print(f"targets of the banded filter: >= 1.8x faster than dense at 2 x 57 (cpu medians): "
          f"{speedup:.2f}x {'met' if ok_b['banded_speedup_1p8_at_2x57'] else 'NOT met'}; <= 8 ms at "
          f"{big['cells']} cells: {big['banded']['median_ms']:.2f} ms "
          f"{'met' if ok_b['banded_8ms_at_402_cells'] else 'NOT met'}; growth <= cells^1.1: "
          f"cells^{scaling['exponent']['banded']:.2f} {'met' if ok_b['banded_growth_exponent_1p1'] else 'NOT met'}")
    res["config"] = {"n_lanes": N_LANES, "n_cells": N_CELLS, "dt_s": DT_EST, "cvs": args.cvs,
                     "blas_threads": args.blas_threads, "load_average": load}
    res["machine"] = machine()
    res["targets_met"] = {"ukf_update_median_5ms": ok_u, "prediction_median_5ms": ok_p, **ok_b}
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(res, fh, indent=2)
    write_section("bench_estimation", res)
    return 0


def _scaling(args) -> dict:
    """Dense and banded update (predict + update) against the number of cells, both filters
    on the same reports in the same run, interleaved step by step."""
    out = []
    warm = 20
    for n_lanes, n_cells in SIZES:
        rng = np.random.default_rng(99)
        truth = _truth(warm + args.scaling_steps, n_lanes, n_cells)
        n_cv = max(1, round(args.cvs * n_lanes * n_cells / (N_LANES * N_CELLS)))
        reports = [_reports(rng, *truth[i], n_cv) for i in range(len(truth))]
        filters = {"dense": TrafficUKF(n_lanes, n_cells, P),
                   "banded": BandedTrafficUKF(n_lanes, n_cells, P, BANDED)}
        times = {name: [] for name in filters}
        cpu = {name: [] for name in filters}
        for i in range(len(truth)):
            for name, f in filters.items():
                _, wall, used = timed(lambda: f.step(DT_EST, reports[i], signal=SIGNAL, t_s=i * DT_EST))
                if i >= warm:
                    times[name].append(wall)
                    cpu[name].append(used)
        row = {"lanes": n_lanes, "cells_per_lane": n_cells, "cells": n_lanes * n_cells, "cvs": n_cv}
        row.update({name: stats(times[name], cpu[name]) for name in filters})
        out.append(row)
    cells = np.log([r["cells"] for r in out])
    # CPU medians: on a shared machine the wall time of the larger sizes also holds the
    # time other processes had the core (both are printed)
    expo = {name: float(np.polyfit(cells, np.log([r[name]["cpu_median_ms"] for r in out]), 1)[0])
            for name in ("dense", "banded")}
    expo_wall = {name: float(np.polyfit(cells, np.log([r[name]["median_ms"] for r in out]), 1)[0])
                 for name in ("dense", "banded")}
    print("UKF update against the number of cells (same reports per cell; dense = TrafficUKF default):")
    for r in out:
        d, b = r["dense"], r["banded"]
        print(f"  {r['lanes']} x {r['cells_per_lane']:3d} = {r['cells']:3d} cells, {r['cvs']:3d} reports: "
              f"dense median {d['median_ms']:7.2f} ms (cpu {d['cpu_median_ms']:7.2f})  banded median "
              f"{b['median_ms']:6.2f} ms (cpu {b['cpu_median_ms']:6.2f})  {d['median_ms'] / b['median_ms']:5.1f}x")
    print(f"  growth exponent (log-log slope, {out[0]['cells']}-{out[-1]['cells']} cells, cpu medians): dense "
          f"{expo['dense']:.2f}, banded {expo['banded']:.2f} (wall medians: dense {expo_wall['dense']:.2f}, "
          f"banded {expo_wall['banded']:.2f})")
    return {"sizes": out, "exponent": expo, "exponent_wall": expo_wall}


if __name__ == "__main__":
    sys.exit(main())
