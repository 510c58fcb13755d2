"""Predictor core with the compiled kernels against the numpy implementation it replaced.

The predictor's inputs are recorded from one eco-lc run of the default corridor
(2 x 57 cells, lane-change model on; the recording of ``bench_stages.py``). The recorded
``TrafficPredictorCore.predict`` calls are then replayed, in order, into a fresh core by
two child processes that alternate (``--rounds``): one with this checkout's ``src/``, one
with the ``src/`` of the reference revision (``--reference``, default the last revision
with the numpy cell model, interpolation and trajectory integration), extracted with
``git archive``. Both sides time every call (wall and CPU) after one warm-up pass, and
hash their outputs (densities, speeds, events, preceding and cut-in trajectories) so the
bench also says whether the two implementations give the same bits.

Target: median <= 1 ms per 10 s prediction with the lane-change model.

Run:  python bench/bench_predictor_kernel.py [--seed 1] [--rounds 3] [--reference REV]
"""
from __future__ import annotations

import argparse
import hashlib
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

_HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(_HERE))
from _util import REPO, machine, machine_line, stats, write_section  # noqa: E402

#: The numpy implementation of the cell model, the cell interpolation and the
#: preceding-vehicle integration (before the compiled kernels).
REFERENCE_REV = "fd952f9"
TARGET_MS = 1.0


def _digest(pred) -> str:
    h = hashlib.sha256()
    for a in (pred.times_s, pred.rho, pred.v):
        h.update(a.tobytes())
    for ev in pred.events:
        h.update(repr(tuple(ev.__dict__.values())).encode())
    for traj in (pred.preceding, pred.cut_in):
        if traj is not None:
            for a in (traj.position_m, traj.speed_mps, traj.sigma_m):
                h.update(a.tobytes())
    return h.hexdigest()


def replay(calls_file: Path, out_file: Path, passes: int) -> None:
    """(child) Replay the recorded calls ``passes`` times after one warm-up pass."""
    from ecolc_predictor.predictor_core import TrafficPredictorCore

    calls = pickle.loads(calls_file.read_bytes())
    cp, lp, settings, origin = calls["setup"]
    wall, cpu, digests = [], [], []
    for i in range(passes + 1):
        core = TrafficPredictorCore(cp, lp, settings, origin)
        for args, kwargs in calls["calls"]:
            c0, t0 = time.process_time(), time.perf_counter()
            pred = core.predict(*args, **kwargs)
            w, c = time.perf_counter() - t0, time.process_time() - c0
            if i == 0:
                digests.append(_digest(pred))
            else:
                wall.append(w), cpu.append(c)
    import ecolc_model.cell_model as cm
    out_file.write_bytes(pickle.dumps({"wall": wall, "cpu": cpu, "digests": digests, "module": cm.__file__}))


def _src_path(src: Path) -> str:
    return os.pathsep.join(str(p) for p in sorted(src.iterdir()) if p.is_dir())


def _run_side(src: Path, calls_file: Path, out_file: Path, passes: int) -> dict:
    env = dict(os.environ, PYTHONPATH=_src_path(src) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    subprocess.run([sys.executable, __file__, "--replay", str(calls_file), "--out", str(out_file),
                    "--passes", str(passes)], env=env, check=True)
    return pickle.loads(out_file.read_bytes())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--rounds", type=int, default=3, help="alternating reference / new replays")
    ap.add_argument("--passes", type=int, default=2, help="timed passes over the recording per replay")
    ap.add_argument("--reference", default=REFERENCE_REV, help="git revision of the reference")
    ap.add_argument("--replay", type=Path, help=argparse.SUPPRESS)
    ap.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.replay is not None:
        replay(args.replay, args.out, args.passes)
        return 0

    from bench_stages import record_run

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        _, pred_calls, _, _ = record_run("default", args.seed, tmp / "run")
        live = pred_calls[0][0]
        calls_file = tmp / "calls.pkl"
        calls_file.write_bytes(pickle.dumps({
            "setup": (live.cell_params, live.lc_params, live.settings, live.origin_m),
            "calls": [(a, k) for _, a, k in pred_calls]}))
        ref_src = tmp / "reference"
        ref_src.mkdir()
        archive = subprocess.run(["git", "-C", str(REPO), "archive", args.reference, "src"],
                                 check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(ref_src)], input=archive, check=True)
        sides = {"reference": (ref_src / "src", {"wall": [], "cpu": []}),
                 "compiled": (REPO / "src", {"wall": [], "cpu": []})}
        digests = {}
        for r in range(args.rounds):
            for name, (src, acc) in sides.items():
                out = _run_side(src, calls_file, tmp / f"{name}{r}.pkl", args.passes)
                acc["wall"] += out["wall"]
                acc["cpu"] += out["cpu"]
                digests[name] = out["digests"]
    res = {name: stats(acc["wall"], acc["cpu"]) for name, (_, acc) in sides.items()}
    same = digests["reference"] == digests["compiled"]
    n_calls = len(digests["compiled"])
    ratio = res["compiled"]["median_ms"] / res["reference"]["median_ms"]
    mach = machine()
    print(f"predictor core, {n_calls} recorded predictions (eco-lc, default corridor, seed {args.seed}), "
          f"{args.rounds} alternating rounds x {args.passes} passes; {machine_line(mach)}")
    print("| implementation | median ms | p99 ms | mean ms | CPU median ms |")
    print("| --- | --- | --- | --- | --- |")
    for name in ("reference", "compiled"):
        s = res[name]
        label = f"numpy ({args.reference})" if name == "reference" else "compiled kernels (this checkout)"
        print(f"| {label} | {s['median_ms']:.3f} | {s['p99_ms']:.3f} | {s['mean_ms']:.3f} | "
              f"{s.get('cpu_median_ms', float('nan')):.3f} |")
    print(f"ratio compiled / numpy (median): {ratio:.2f}; target median <= {TARGET_MS} ms: "
          f"{'met' if res['compiled']['median_ms'] <= TARGET_MS else 'NOT met'}")
    print(f"outputs bit-identical on all {n_calls} predictions: {same}")
    write_section("bench_predictor_kernel", {"machine": mach, "reference": args.reference, "n_predictions": n_calls,
                                             "numpy_reference": res["reference"], "compiled": res["compiled"],
                                             "ratio_median": ratio, "bit_identical": same,
                                             "target_median_ms": TARGET_MS})
    return 0


if __name__ == "__main__":
    sys.exit(main())
