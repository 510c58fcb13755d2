#!/usr/bin/env python3
"""Per-stage cost on inputs recorded from SUMO runs, and how it grows with cells.

Stages (the core call each node makes per cycle):

* estimator cycle  - ``EstimatorCore.cycle``: report validation + UKF predict + update;
* predictor cycle  - ``TrafficPredictorCore.predict``: 10 s rollout with the
  lane-change model, predicted lane changes, preceding-vehicle trajectory;
* controller solve - ``ControllerCore.step`` on re-planning steps (MPC solve +
  supervisor check); ``solve`` is the SLSQP part alone (``MpcResult.solve_time_s``).

Inputs: the whole eco-lc graph is run once in-process, in lockstep, on each corridor,
with recording wrappers on those three methods (they store the arguments and call the
original, nothing else). Afterwards the recorded calls are replayed, in order, into
fresh cores in a quiet loop and timed, so that the numbers contain no executor,
DDS or SUMO time. The cores are deterministic, so the replay reproduces the run.

Corridors:

* ``default``  - the shipped scenario: 2 lanes x 57 cells (850 m), 1300 veh/h/lane;
* ``3lane-2km`` - 3 lanes, 150 m + 350 m + 1500 m = 2000 m (3 x 134 cells), the same
  per-lane volume, a 150 s demand window so the corridor fills up.

References measured in the same run, on the same inputs:

* UKF: filterpy's stock per-sigma-point loops (``TrafficUKF(vectorised=False)``,
  per lane like the shipped filter) on a subset of cycles, each started from the
  shipped filter's state at that cycle, beside the vectorised filter on the same
  subset (both UKF predict + update only);
* predictor: the standard PW rollout (``lane_change_model=False``, the paper's
  baseline) on every recorded input;
* MPC: SLSQP with finite-difference derivatives (``gradients="fd"``) beside the
  analytic ones on a subset of the recorded MPC problems (same warm starts;
  ``bench_mpc.time_solves``).

    python bench/bench_stages.py [--ref-cycles 8] [--ref-solves 30] [--only default]
"""
from __future__ import annotations

import argparse
import copy
import dataclasses
import math
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _util import fmt, machine, machine_line, stats, timed, write_section  # noqa: E402

CORRIDORS = {
    "default": {"overrides": {}, "estimator": {}},
    "3lane-2km": {
        "overrides": {"geometry.lanes": 3, "geometry.after_signal_m": 1500.0,
                      "demand.volumes_vphpl": [1300.0, 1300.0, 1300.0], "demand.slow_share": [0.15, 0.0, 0.0],
                      "demand.window_s": 150.0, "simulation.end_s": 600.0},
        "estimator": {"n_lanes": 3, "corridor_length_m": 2000.0},
    },
}
SKIP_FIRST = 3   # cycles not counted (first-call allocations, filter start-up)


# --------------------------------------------------------------------------- recording
class Recorder:
    """Wraps a method on its class so that every call's (instance, args, kwargs) is kept."""

    def __init__(self, cls, name: str):
        self.cls, self.name, self.calls = cls, name, []
        self._orig = getattr(cls, name)

    def __enter__(self):
        orig, calls = self._orig, self.calls

        def wrapper(inst, *args, **kwargs):
            calls.append((inst, copy.deepcopy(args), copy.deepcopy(kwargs)))
            return orig(inst, *args, **kwargs)

        setattr(self.cls, self.name, wrapper)
        return self

    def __exit__(self, *exc):
        setattr(self.cls, self.name, self._orig)


def record_run(corridor: str, seed: int, run_dir: Path):
    """Run the eco-lc graph on ``corridor``; return the recorded stage calls."""
    from ecolc_controller.controller_core import ControllerCore
    from ecolc_estimator.estimator_core import EstimatorCore
    from ecolc_predictor.predictor_core import TrafficPredictorCore
    from ecolc_system.run_graph import run_scenario

    spec = CORRIDORS[corridor]
    with Recorder(EstimatorCore, "cycle") as est, Recorder(TrafficPredictorCore, "predict") as pred, \
            Recorder(ControllerCore, "step") as ctrl:
        run = run_scenario(None, "eco-lc", run_dir, record=False, overrides={"seed": seed, **spec["overrides"]},
                           node_params={"EstimatorNode": spec["estimator"]})
    if run.exit_code != 0:
        raise RuntimeError(f"{corridor}: the recording run failed: {run.summary.get('error')}")
    return est.calls, pred.calls, ctrl.calls, run.summary


# --------------------------------------------------------------------------- timing
def time_estimator(calls, n_ref: int) -> dict:
    """Replay the estimator cycles; UKF reference (filterpy loops) on ``n_ref`` of them."""
    from ecolc_estimator.estimator_core import EstimatorCore
    from ecolc_estimator.ukf_core import TrafficUKF

    live = calls[0][0]
    core = EstimatorCore(live.grid, live.cell_params, live.ukf_params, live.limits, live.period_s)
    mk = lambda vec: TrafficUKF(live.grid.n_lanes, core.n_cells, live.cell_params, live.ukf_params,  # noqa: E731
                                origin_m=live.grid.origin_m, vectorised=vec)
    fast_ukf, ref_ukf = mk(True), mk(False)
    # reference cycles: evenly spread over the run, with V2V measurements
    with_reports = [i for i, (_, a, _) in enumerate(calls) if i >= SKIP_FIRST and len(a[1]) > 0]
    step = max(1, len(with_reports) // max(n_ref, 1))
    ref_idx = set(with_reports[step // 2::step][:n_ref])
    wall, cpu, n_reports, n_meas = [], [], [], []
    ukf_fast, ukf_ref = [], []
    for i, (_, args, kwargs) in enumerate(calls):
        t_s, reports = args[0], args[1]
        signal = args[2] if len(args) > 2 else kwargs.get("signal")
        if i in ref_idx:
            snap = (core.ukf.rho.copy(), core.ukf.v.copy(), core.ukf.P.copy())
            accepted, _ = copy.deepcopy(core.filter).filter(reports, now_s=t_s)
            dt = core.period_s if core.last_t_s is None else t_s - core.last_t_s
        est, w, c = timed(lambda: core.cycle(t_s, reports, signal))
        if i >= SKIP_FIRST:
            wall.append(w), cpu.append(c), n_reports.append(len(reports)), n_meas.append(est.n_measurements)
        if i in ref_idx:
            for ukf, out in ((fast_ukf, ukf_fast), (ref_ukf, ukf_ref)):
                ukf.reset(*snap)
                _, w, _ = timed(lambda: (ukf.predict(dt, signal=signal, t_s=t_s - dt), ukf.update(accepted)))
                out.append(w)
    n = len(n_reports)
    return {"cycle": stats(wall, cpu), "ukf_vectorised_subset": stats(ukf_fast),
            "ukf_reference_filterpy_loops_subset": stats(ukf_ref),
            "reports_per_cycle_mean": sum(n_reports) / n if n else 0.0,
            "measurements_per_cycle_mean": sum(n_meas) / n if n else 0.0,
            "n_lanes": live.grid.n_lanes, "n_cells_per_lane": core.n_cells,
            "n_states": 2 * live.grid.n_lanes * core.n_cells}


def time_predictor(calls) -> dict:
    """Replay the predictor cycles with the LC model and, beside, the standard PW rollout."""
    from ecolc_predictor.predictor_core import TrafficPredictorCore

    live = calls[0][0]
    cores = {"lc": TrafficPredictorCore(live.cell_params, live.lc_params, live.settings, live.origin_m),
             "standard_pw": TrafficPredictorCore(live.cell_params, live.lc_params,
                                                 dataclasses.replace(live.settings, lane_change_model=False),
                                                 live.origin_m)}
    times = {k: ([], []) for k in cores}
    events = []
    for i, (_, args, kwargs) in enumerate(calls):
        for name, core in cores.items():
            out, w, c = timed(lambda: core.predict(*args, **kwargs))
            if i >= SKIP_FIRST:
                times[name][0].append(w), times[name][1].append(c)
                if name == "lc":
                    events.append(len(out.events))
    return {"cycle_lc": stats(*times["lc"]), "reference_standard_pw": stats(*times["standard_pw"]),
            "lc_events_per_cycle_mean": sum(events) / len(events) if events else 0.0}


def capture_mpc_problems(core) -> list:
    """Make ``core``'s MPC append (input, warm start) of every solve to the returned list."""
    instances = []
    solve = core.mpc.solve

    def capturing_solve(inp, *a, **kw):
        instances.append((inp, core.mpc.warm_start(inp.time_s)))
        return solve(inp, *a, **kw)

    core.mpc.solve = capturing_solve
    return instances


def time_controller(calls, n_ref: int) -> dict:
    """Replay the controller steps; FD-gradient reference on ``n_ref`` recorded MPC problems."""
    import numpy as np

    from bench_mpc import time_solves
    from ecolc_controller.controller_core import ControllerCore

    live = calls[0][0]
    core = ControllerCore(live.mpc.params, live.supervisor.params)
    instances = capture_mpc_problems(core)
    step_w, step_c, solve_s, hold_w, modes = [], [], [], [], {}
    for i, (_, args, kwargs) in enumerate(calls):
        out, w, c = timed(lambda: core.step(*args, **kwargs))
        modes[out.decision.mode] = modes.get(out.decision.mode, 0) + 1
        if i < SKIP_FIRST:
            continue
        if out.result is not None:
            step_w.append(w), step_c.append(c), solve_s.append(out.result.solve_time_s)
        else:
            hold_w.append(w)
    instances = instances[SKIP_FIRST:]
    pick = np.linspace(0, len(instances) - 1, min(n_ref, len(instances))).round().astype(int)
    subset = [instances[k] for k in sorted(set(pick.tolist()))]
    params = dataclasses.replace(live.mpc.params, timeout_s=60.0)   # let the reference converge
    t_an, _, it_an, ok_an = time_solves(subset, params, "analytic")
    t_fd, _, it_fd, ok_fd = time_solves(subset, params, "fd")
    return {"replan_step": stats(step_w, step_c), "solve": stats(solve_s), "hold_step": stats(hold_w),
            "modes": modes,
            "subset_analytic": {**stats(t_an), "iterations_mean": float(it_an.mean()), "usable": ok_an},
            "reference_finite_differences_subset": {**stats(t_fd), "iterations_mean": float(it_fd.mean()),
                                                    "usable": ok_fd}}


# --------------------------------------------------------------------------- report
def _ratio(a: dict, b: dict) -> float:
    return a["median_ms"] / b["median_ms"] if a.get("n") and b.get("n") and b["median_ms"] > 0 else math.nan


def print_corridor(name: str, r: dict) -> None:
    e, p, c = r["estimator"], r["predictor"], r["controller"]
    print(f"-- {name}: {e['n_lanes']} lanes x {e['n_cells_per_lane']} cells = {e['n_lanes'] * e['n_cells_per_lane']}"
          f" cells ({e['n_states']} UKF states); {r['sim_time_s']:.0f} s simulated, "
          f"{e['reports_per_cycle_mean']:.1f} reports and {e['measurements_per_cycle_mean']:.1f} "
          f"scalar measurements per estimator cycle, {p['lc_events_per_cycle_mean']:.1f} LC events per prediction")
    print(f"   estimator cycle                 {fmt(e['cycle'])}  cpu {e['cycle']['cpu_median_ms']:.2f} ms")
    print(f"     UKF predict+update, subset    {fmt(e['ukf_vectorised_subset'])}")
    print(f"     reference filterpy loops      {fmt(e['ukf_reference_filterpy_loops_subset'])}  "
          f"({_ratio(e['ukf_reference_filterpy_loops_subset'], e['ukf_vectorised_subset']):.1f}x)")
    print(f"   predictor cycle (LC model)      {fmt(p['cycle_lc'])}  cpu {p['cycle_lc']['cpu_median_ms']:.2f} ms")
    print(f"     reference standard PW rollout {fmt(p['reference_standard_pw'])}  "
          f"(LC / PW {_ratio(p['cycle_lc'], p['reference_standard_pw']):.1f}x)")
    print(f"   controller re-plan step         {fmt(c['replan_step'])}  (modes {c['modes']})")
    print(f"     of which SLSQP solve          {fmt(c['solve'])}")
    print(f"     hold step (no solve)          {fmt(c['hold_step'])}")
    print(f"     subset, analytic gradients    {fmt(c['subset_analytic'])}")
    print(f"     reference finite differences  {fmt(c['reference_finite_differences_subset'])}  "
          f"({_ratio(c['reference_finite_differences_subset'], c['subset_analytic']):.1f}x)")


def growth(results: dict) -> dict:
    """Median-cost ratio between the corridors beside the cell ratio (and the exponent)."""
    if not {"default", "3lane-2km"} <= results.keys():
        return {}
    a, b = results["default"], results["3lane-2km"]
    cells = lambda r: r["estimator"]["n_lanes"] * r["estimator"]["n_cells_per_lane"]  # noqa: E731
    cell_ratio = cells(b) / cells(a)
    rows = {"estimator cycle": ("estimator", "cycle"), "UKF (vectorised)": ("estimator", "ukf_vectorised_subset"),
            "UKF reference (filterpy loops)": ("estimator", "ukf_reference_filterpy_loops_subset"),
            "predictor cycle (LC)": ("predictor", "cycle_lc"),
            "standard PW rollout": ("predictor", "reference_standard_pw"),
            "controller solve": ("controller", "solve")}
    out = {"cells": [cells(a), cells(b)], "cell_ratio": cell_ratio}
    for label, (stage, key) in rows.items():
        ratio = _ratio(b[stage][key], a[stage][key])
        out[label] = {"ratio": ratio, "exponent": math.log(ratio) / math.log(cell_ratio) if ratio > 0 else math.nan}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ref-cycles", type=int, default=8, help="estimator cycles timed with filterpy's loops")
    ap.add_argument("--ref-solves", type=int, default=30, help="MPC problems solved with finite differences")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--only", choices=tuple(CORRIDORS), help="one corridor only")
    args = ap.parse_args(argv)
    info = machine()
    print(f"stage benchmark: inputs recorded from an eco-lc run (seed {args.seed}) per corridor; "
          f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; {machine_line(info)}")
    results = {}
    with tempfile.TemporaryDirectory(prefix="bench-stages-") as tmp:
        for name in ([args.only] if args.only else CORRIDORS):
            t0 = time.monotonic()
            est, pred, ctrl, summary = record_run(name, args.seed, Path(tmp) / name)
            rec_s = time.monotonic() - t0
            results[name] = {"estimator": time_estimator(est, args.ref_cycles), "predictor": time_predictor(pred),
                             "controller": time_controller(ctrl, args.ref_solves),
                             "sim_time_s": summary.get("sim_time_s", math.nan), "recording_wall_s": rec_s,
                             "calls": {"estimator": len(est), "predictor": len(pred), "controller": len(ctrl)}}
            print_corridor(name, results[name])
    g = growth(results)
    if g:
        print(f"-- growth from {g['cells'][0]} to {g['cells'][1]} cells (x{g['cell_ratio']:.2f}): median cost ratio"
              " (exponent k in cost ~ cells^k)")
        for label, v in g.items():
            if isinstance(v, dict):
                print(f"   {label:32s} x{v['ratio']:6.2f}  (k = {v['exponent']:.2f})")
        print("   (the MPC does not see the cells: its cost changes only with the traffic it meets)")
    info_end = machine()
    print(f"load average at the end: {machine_line(info_end)}")
    write_section("bench_stages", {"corridors": results, "growth": g, "machine_start": info,
                                   "machine_end": info_end, "seed": args.seed})
    return 0


if __name__ == "__main__":
    sys.exit(main())
