#!/usr/bin/env python3
"""Benchmark of the estimation and prediction cores.

Prints, for the default scenario (2 lanes x 57 cells of 15 m):

* one UKF update (predict 0.5 s + update with this step's V2V reports):
  - ``default``: TrafficUKF as shipped (vectorised, one filterpy filter per lane),
  - ``joint``: vectorised, one filterpy filter over all 228 states,
  - ``reference``: filterpy's stock per-sigma-point loops (process model called
    once per sigma point, hx likewise, stock unscented_transform), over all 228
    states (457 sigma points) - the straightforward implementation,
  - ``reference-lanes``: the same stock loops per lane (like-for-like with default),
  all measured in the same run on the same inputs, with the ratios;
* one 10 s prediction (1 s steps) with the lane-change model, beside the
  standard-PW rollout (no LC model) measured in the same run.

Targets: <= 5 ms median for each of the two operations.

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

from ecolc_estimator.ukf_core import TrafficUKF  # noqa: E402
from ecolc_model import cell_model as cm  # noqa: E402
from ecolc_model.grid import interp_field  # noqa: E402
from ecolc_model.lane_change import LaneChangePredictor  # noqa: E402
from ecolc_model.params import CellModelParams, LaneChangeParams  # noqa: E402
from ecolc_model.reports import VehicleReport  # noqa: E402

N_LANES, N_CELLS, DT_EST = 2, 57, 0.5
P = CellModelParams()
SIGNAL = cm.SignalTiming(33, tuple((20.0 + 42.0 * k, 42.0 + 42.0 * k) for k in range(40)))


def _truth(n_steps: int):
    """Synthetic ground truth from the cell model: a red/green signal at 500 m, a
    slow stretch in lane 0 (bus), 1300 veh/h/lane inflow."""
    rho = np.full((N_LANES, N_CELLS), 0.024)
    v = np.full((N_LANES, N_CELLS), 15.0)
    out = []
    for i in range(n_steps):
        rho, v = cm.step(rho, v, DT_EST, P, signal=SIGNAL, t_s=i * DT_EST,
                         inflow_rho=0.024, inflow_v=15.0)
        v = v.copy()
        v[0, 12:16] = np.minimum(v[0, 12:16], 8.0)
        out.append((rho, v))
    return out


def _reports(rng, rho, v, n_cv):
    reps = []
    for k in range(n_cv):
        lane = int(rng.integers(0, N_LANES))
        x = float(rng.uniform(0.0, N_CELLS * P.cell_length_m - 30.0))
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
        "joint": TrafficUKF(N_LANES, N_CELLS, P, lane_blocks=False),
        "reference": TrafficUKF(N_LANES, N_CELLS, P, lane_blocks=False, vectorised=False),
        "reference-lanes": TrafficUKF(N_LANES, N_CELLS, P, vectorised=False),
    }
    fast_modes = ("default", "joint")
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
    err_rho = float(np.sqrt(np.mean((ukf.rho - truth[-1][0]) ** 2)) * P.cell_length_m)
    err_v = float(np.sqrt(np.mean((ukf.v - truth[-1][1]) ** 2)))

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
              "joint": "joint   (vectorised, one filter,       n=228, 457 sigma pts)",
              "reference": "reference: filterpy per-sigma loops,   n=228, 457 sigma pts",
              "reference-lanes": "reference: filterpy per-sigma loops, per lane (2 x 114)"}
    for name in modes:
        r = res[name]
        ratio = r["median_ms"] / d
        print(f"  {labels[name]:66s} median {r['median_ms']:8.2f} ms  p99 {r['p99_ms']:8.2f} ms"
              f"  cpu {r['cpu_median_ms']:8.2f} ms  (n={r['n']:3d}, {ratio:5.1f}x default)")
    print(f"  estimate vs synthetic truth after {args.steps + warm} steps: "
          f"density RMSE {err_rho:.3f} veh/cell, speed RMSE {err_v:.2f} m/s")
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
    res["config"] = {"n_lanes": N_LANES, "n_cells": N_CELLS, "dt_s": DT_EST, "cvs": args.cvs,
                     "blas_threads": args.blas_threads, "load_average": load}
    res["machine"] = machine()
    res["targets_met"] = {"ukf_update_median_5ms": ok_u, "prediction_median_5ms": ok_p}
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(res, fh, indent=2)
    write_section("bench_estimation", res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
