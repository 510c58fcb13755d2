"""The MPC's exact-Hessian SQP (``MpcParams.solver = "sqp"``) against SLSQP on the same problems.

Problems (input + warm start, as the controller had them):

* ``episodes``: the closed-loop episodes of ``bench_mpc.py`` (cruise, red approach,
  leader braking, cut-in; ``--episodes`` per kind), generated with SLSQP;
* ``recorded``: every MPC problem of one eco-lc run of the default corridor (SUMO,
  seed ``--seed``), recorded at ``ControllerCore``'s solver call as in ``bench_stages.py``
  (``--no-recorded`` skips it).

Each problem is solved by both solvers in alternation (SLSQP, SQP, SLSQP, ...; best
of ``--repeats`` wall times per solve, so both see the same load), with the controller's
parameters. Printed: per-solve p50 / p99 of both and their ratio (target <= 0.5 each),
the relative objective gap (SQP - SLSQP) / |SLSQP| (target <= 1e-6; SQP never worse),
status agreement, and the plan difference max |a_SQP - a_SLSQP| (all steps, and the
first command that the vehicle applies). Then the QP sub-problems of the SQP on the
episodes are timed with DAQP and, when installed, quadprog (how the QP solver was chosen).

With ``--reference REV`` the SQP of another revision (``git archive REV`` of
``src/ecolc_controller``, imported in this process under another name) is timed in the
same alternation (SLSQP, SQP, reference SQP, ...), and its plans are compared with this
checkout's float for float (a change that only removes overhead keeps them identical).

Run:  python bench/bench_sqp.py [--episodes 6] [--repeats 3] [--seed 1] [--no-recorded]
                                [--reference REV]
"""
from __future__ import annotations

import argparse
import dataclasses
import importlib
import importlib.util
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

_HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(_HERE))
from _util import REPO, machine, machine_line, stats, write_section  # noqa: E402

TARGET_RATIO = 0.5
TARGET_GAP = 1e-6


def episode_problems(n_episodes: int, seed: int):
    """bench_mpc.py's closed-loop episodes: [(input, warm start)], parameters."""
    from bench_mpc import episode
    from ecolc_controller.mpc_params import MpcParams

    params = MpcParams()
    rng = np.random.default_rng(seed)
    out = []
    for kind in ("cruise", "red_approach", "leader_braking", "cut_in"):
        for _ in range(n_episodes):
            out += episode(kind, rng, params)
    return out, params


def recorded_problems(seed: int):
    """Every MPC problem of an eco-lc run of the default corridor: [(input, warm start)], parameters."""
    from bench_stages import capture_mpc_problems, record_run
    from ecolc_controller.controller_core import ControllerCore

    with tempfile.TemporaryDirectory() as tmp:
        _, _, calls, _ = record_run("default", seed, Path(tmp) / "run")
    live = calls[0][0]
    core = ControllerCore(live.mpc.params, live.supervisor.params)
    out = capture_mpc_problems(core)
    for _, args, kwargs in calls:
        core.step(*args, **kwargs)
    return out, live.mpc.params


def reference_mpc_module(rev: str, into: Path):
    """``ecolc_controller.mpc`` of revision ``rev``, imported as ``ecolc_controller_reference.mpc``
    (its modules import each other relatively; ``ecolc_model`` is this checkout's)."""
    archive = subprocess.run(["git", "-C", str(REPO), "archive", rev, "src/ecolc_controller/ecolc_controller"],
                             check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(into)], input=archive, check=True)
    pkg = into / "src" / "ecolc_controller" / "ecolc_controller"
    name = "ecolc_controller_reference"
    spec = importlib.util.spec_from_file_location(name, pkg / "__init__.py", submodule_search_locations=[str(pkg)])
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return importlib.import_module(name + ".mpc")


def _same_plan(a, b) -> bool:
    """The same plan and objective, bit for bit."""
    return a.accels_mps2.tobytes() == b.accels_mps2.tobytes() and \
        np.float64(a.objective).tobytes() == np.float64(b.objective).tobytes() and a.status == b.status


def compare(problems, params, repeats: int, reference=None) -> dict:
    """Both solvers (and the reference revision's SQP, ``reference`` its ``mpc`` module) on
    every problem, alternating; per-problem best-of-``repeats`` times."""
    from ecolc_controller.mpc import EcoMpc

    solvers = {name: EcoMpc(dataclasses.replace(params, solver=name)) for name in ("slsqp", "sqp")}
    if reference is not None:
        solvers["sqp_reference"] = reference.EcoMpc(dataclasses.replace(params, solver="sqp"))
    t = {name: np.full(len(problems), np.inf) for name in solvers}
    res = {name: [None] * len(problems) for name in solvers}
    for _ in range(repeats):
        for i, (inp, guess) in enumerate(problems):
            for name, mpc in solvers.items():
                mpc.reset()
                if guess is not None:
                    mpc.remember(inp.time_s, guess)
                t0 = time.perf_counter()
                r = mpc.solve(inp)
                t[name][i] = min(t[name][i], time.perf_counter() - t0)
                res[name][i] = r
    f_ref = np.array([r.objective for r in res["slsqp"]])
    f_new = np.array([r.objective for r in res["sqp"]])
    both = np.isfinite(f_ref) & np.isfinite(f_new)
    gap = (f_new[both] - f_ref[both]) / np.maximum(np.abs(f_ref[both]), 1e-12)
    usable = {name: np.array([r.success or r.feasible for r in rs]) for name, rs in res.items()}
    plan = [np.max(np.abs(a.accels_mps2 - b.accels_mps2)) for a, b in zip(res["slsqp"], res["sqp"])
            if np.all(np.isfinite(a.accels_mps2)) and np.all(np.isfinite(b.accels_mps2))]
    first = [abs(a.accels_mps2[0] - b.accels_mps2[0]) for a, b in zip(res["slsqp"], res["sqp"])
             if np.isfinite(a.accels_mps2[0]) and np.isfinite(b.accels_mps2[0])]
    out = {"n": len(problems), "slsqp": stats(t["slsqp"]), "sqp": stats(t["sqp"]),
           "iterations_mean": {n: float(np.mean([r.iterations for r in rs])) for n, rs in res.items()},
           "usable": {n: int(u.sum()) for n, u in usable.items()},
           "usable_by_slsqp_only": int(np.sum(usable["slsqp"] & ~usable["sqp"])),
           "usable_by_sqp_only": int(np.sum(usable["sqp"] & ~usable["slsqp"])),
           "same_status": int(sum(a.status == b.status for a, b in zip(res["slsqp"], res["sqp"]))),
           "objective_gap_max": float(gap.max()) if gap.size else float("nan"),
           "objective_gap_min": float(gap.min()) if gap.size else float("nan"),
           "n_sqp_worse_than_1e-9": int(np.sum(gap > 1e-9)),
           "plan_diff_max_mps2": float(np.max(plan)) if plan else float("nan"),
           "plan_diff_median_mps2": float(np.median(plan)) if plan else float("nan"),
           "first_command_diff_max_mps2": float(np.max(first)) if first else float("nan")}
    out["ratio_p50"] = out["sqp"]["median_ms"] / out["slsqp"]["median_ms"]
    out["ratio_p99"] = out["sqp"]["p99_ms"] / out["slsqp"]["p99_ms"]
    if reference is not None:
        ref = out["sqp_reference"] = stats(t["sqp_reference"])
        out["reference_ratio_p50"] = ref["median_ms"] / out["slsqp"]["median_ms"]
        out["reference_ratio_p99"] = ref["p99_ms"] / out["slsqp"]["p99_ms"]
        out["plans_identical_to_reference"] = int(sum(_same_plan(a, b) for a, b in
                                                      zip(res["sqp"], res["sqp_reference"])))
    return out


def compare_qp_solvers(problems, params) -> dict:
    """The QP sub-problems the SQP solves on ``problems``, timed with DAQP (the solver it
    uses, cold and warm-started with the active set) and, if installed, quadprog
    (Goldfarb-Idnani; not a dependency: ``pip install quadprog`` to include it)."""
    import daqp

    from ecolc_controller import sqp
    from ecolc_controller.mpc import EcoMpc

    qps, real = [], daqp.solve

    def recording(h, f, a, bu, bl, *rest):
        qps.append((h.copy(), f.copy(), a.copy(), bu.copy(), bl.copy()))
        return real(h, f, a, bu, bl, *rest)

    mpc = EcoMpc(dataclasses.replace(params, solver="sqp"))
    sqp.daqp.solve = recording
    try:
        for inp, guess in problems:
            mpc.reset()
            if guess is not None:
                mpc.remember(inp.time_s, guess)
            mpc.solve(inp)
    finally:
        sqp.daqp.solve = real
    try:
        import quadprog
    except ImportError:
        quadprog = None
    t = {"daqp": [], "daqp_warm_active_set": [], "quadprog": []}
    diff, quadprog_failed = [], 0
    for h, f, a, bu, bl in qps:
        t0 = time.perf_counter()
        x, _, exitflag, info = real(h, f, a, bu, bl)
        if exitflag < 0:
            continue        # a trust region that cut the rows off (the SQP then drops it)
        t["daqp"].append(time.perf_counter() - t0)
        sense = np.where(info["lam"] != 0.0, 1, 0).astype(np.int32)
        t0 = time.perf_counter()
        real(h, f, a, bu, bl, sense)
        t["daqp_warm_active_set"].append(time.perf_counter() - t0)
        if quadprog is not None:
            t0 = time.perf_counter()
            full = np.vstack((np.eye(h.shape[0]), a))
            lo, up = bl < -1e29, bu > 1e29
            c = np.vstack((full[~lo], -full[~up])).T
            b = np.concatenate((bl[~lo], -bu[~up]))
            try:
                xq = quadprog.solve_qp(h, -f, c, b, 0)[0]
            except ValueError:      # "constraints are inconsistent" on a feasible QP
                quadprog_failed += 1
                continue
            t["quadprog"].append(time.perf_counter() - t0)
            diff.append(float(np.max(np.abs(xq - x))))
    return {"n_qps": len(t["daqp"]), **{k: stats(v) for k, v in t.items() if v},
            "max_solution_diff": max(diff) if diff else None,
            "quadprog_failed": quadprog_failed if quadprog is not None else None}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=6, help="bench_mpc episodes per kind")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--no-recorded", action="store_true", help="skip the problems recorded from a SUMO run")
    ap.add_argument("--reference", metavar="REV", help="also time the SQP of this git revision")
    args = ap.parse_args(argv)
    ref_dir = tempfile.TemporaryDirectory() if args.reference else None
    reference = reference_mpc_module(args.reference, Path(ref_dir.name)) if args.reference else None
    sets = {"episodes": episode_problems(args.episodes, args.seed)}
    if not args.no_recorded:
        sets["recorded"] = recorded_problems(args.seed)
    mach = machine()
    print(f"MPC solvers, SLSQP (reference) vs exact-Hessian SQP with DAQP, alternating, best of "
          f"{args.repeats}; {machine_line(mach)}")
    print("| problems | n | SLSQP p50 / p99 ms | SQP p50 / p99 ms | ratio p50 / p99 | iterations SLSQP / SQP "
          "| objective gap max (min) | usable SLSQP / SQP | plan diff max (median), first cmd max [m/s^2] |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    results = {}
    for name, (problems, params) in sets.items():
        r = results[name] = compare(problems, params, args.repeats, reference)
        print(f"| {name} | {r['n']} | {r['slsqp']['median_ms']:.2f} / {r['slsqp']['p99_ms']:.2f} | "
              f"{r['sqp']['median_ms']:.2f} / {r['sqp']['p99_ms']:.2f} | {r['ratio_p50']:.2f} / {r['ratio_p99']:.2f} | "
              f"{r['iterations_mean']['slsqp']:.1f} / {r['iterations_mean']['sqp']:.1f} | "
              f"{r['objective_gap_max']:.1e} ({r['objective_gap_min']:.1e}) | "
              f"{r['usable']['slsqp']} / {r['usable']['sqp']} | "
              f"{r['plan_diff_max_mps2']:.2e} ({r['plan_diff_median_mps2']:.1e}), {r['first_command_diff_max_mps2']:.1e} |")
    if reference is not None:
        for name in sets:
            r = results[name]
            print(f"{name}: SQP of {args.reference} p50 / p99 {r['sqp_reference']['median_ms']:.2f} / "
                  f"{r['sqp_reference']['p99_ms']:.2f} ms (ratio to SLSQP {r['reference_ratio_p50']:.2f} / "
                  f"{r['reference_ratio_p99']:.2f}); plans bit-identical to it: "
                  f"{r['plans_identical_to_reference']} of {r['n']}")
    qp = compare_qp_solvers(*sets["episodes"])
    line = ", ".join(f"{k} {qp[k]['median_ms']:.3f} / {qp[k]['p99_ms']:.3f}" for k in
                     ("daqp", "daqp_warm_active_set", "quadprog") if k in qp)
    print(f"QP sub-problems of the episodes ({qp['n_qps']}), p50 / p99 ms: {line}"
          + (f"; max |x_quadprog - x_daqp| {qp['max_solution_diff']:.1e}, quadprog failed on {qp['quadprog_failed']}"
             if qp["max_solution_diff"] is not None else " (quadprog not installed)"))
    results["qp_solvers"] = qp
    ok = all(r["ratio_p50"] <= TARGET_RATIO and r["ratio_p99"] <= TARGET_RATIO and r["objective_gap_max"] <= TARGET_GAP
             for name, r in results.items() if name in sets)
    print(f"targets (p50 and p99 <= {TARGET_RATIO} x SLSQP, objective gap <= {TARGET_GAP:g}): "
          f"{'met' if ok else 'NOT met'}")
    write_section("bench_sqp", {"machine": mach, "seed": args.seed, "repeats": args.repeats,
                                "reference": args.reference, **results,
                                "target_ratio": TARGET_RATIO, "target_gap": TARGET_GAP, "targets_met": ok})
    return 0


if __name__ == "__main__":
    sys.exit(main())
