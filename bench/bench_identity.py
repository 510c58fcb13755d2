#!/usr/bin/env python3
"""Identity check of the evaluation runner: the same configurations run by this checkout
and by a reference checkout (e.g. main's code before a runner change) in the same call,
every metric compared for exact equality.

    python bench/bench_identity.py [--reference DIR] [--seeds 1 2] [--workers 1]
                                   [--fresh-process-reference] [--reference-executor NAME]
                                   [--no-save]

``DIR`` is another checkout with its environment built (``make setup`` there); without
it (``make bench``) the reference is this checkout with a child process per run. Each side
runs ``python -m ecolc_eval.sweep GRID --workers N --cache <its own empty cache>`` under
its own ``tools/env.sh`` (with ``--fresh-process-reference`` the reference side starts a
child process per run, the runner before persistent workers; with
``--reference-executor events`` it runs its graphs over DDS on that rclpy executor,
``ECOLC_RUN_EXECUTOR``, instead of the runner's default loopback: without ``--reference``
this checks the loopback against the DDS graph). Configurations (default
scenario, 70 % MPR, 1300 veh/h/lane, lockstep): Krauss, eco-nolc and eco-lc (threshold
2.5) on each seed, and eco-lc on one more grid point (30 % MPR, 2000 veh/h/lane,
threshold 2.0) on the first seed. Every key of each run's ``metrics`` (energies, travel
time, stops, ...) must be equal, float for float; the table prints the road-load energy
of each run and the number of metrics that differ. Exit code 0 when all are identical,
1 otherwise. The result is merged into ``results/bench.json`` (``bench_identity``)
unless ``--no-save``.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from _util import REPO, machine, machine_line, write_section  # noqa: E402


def grids(seeds: list[int]) -> dict[str, dict]:
    """The sweep files of the check (name -> grid)."""
    return {
        "default": {"name": "identity-default", "scenario": "default",
                    "controllers": ["krauss", "eco-nolc", "eco-lc"], "seeds": seeds,
                    "mprs": [0.7], "volumes_vphpl": [1300],
                    "node_params": {"PredictorNode": {"lane_change.threshold": 2.5}}},
        "dense": {"name": "identity-dense", "scenario": "default", "controllers": ["eco-lc"],
                  "seeds": seeds[:1], "mprs": [0.3], "volumes_vphpl": [2000],
                  "node_params": {"PredictorNode": {"lane_change.threshold": 2.0}}},
    }


def run_side(checkout: Path, grid_files: list[Path], cache: Path, workers: int,
             fresh_process: bool, log: Path, executor: str | None = None) -> float:
    """Run the grids with ``checkout``'s code (``executor``: its runs' ``ECOLC_RUN_EXECUTOR``,
    None: the checkout's default); returns the wall time [s]."""
    t0 = time.monotonic()
    env = f"ECOLC_RUN_EXECUTOR={executor} " if executor else ""
    with open(log, "ab") as out:
        for grid in grid_files:
            cmd = (f"source {checkout}/tools/env.sh && cd {checkout} && {env}exec python -m ecolc_eval.sweep "
                   f"{grid} --workers {workers} --cache {cache} --no-progress"
                   + (" --fresh-process" if fresh_process else ""))
            subprocess.run(["bash", "-c", cmd], stdout=out, stderr=subprocess.STDOUT, check=False)
    return time.monotonic() - t0


def key_of(config: dict) -> str:
    """A run's configuration without what names the checkout (the scenario's path)."""
    return json.dumps({k: v for k, v in config.items() if k != "scenario_path"}, sort_keys=True)


def read_cache(cache: Path) -> dict[str, dict]:
    """configuration key -> metrics.json document of every run in ``cache``."""
    out = {}
    for path in sorted(cache.glob("*/metrics.json")):
        doc = json.loads(path.read_text())
        out[key_of(doc["config"])] = doc
    return out


def same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def compare(ref: dict[str, dict], new: dict[str, dict]) -> list[dict]:
    """One row per configuration of either side."""
    rows = []
    for key in sorted(set(ref) | set(new)):
        r, n = ref.get(key), new.get(key)
        config = json.loads(key)
        label = (f"{config.get('controller')} seed {config.get('seed')} mpr {config.get('mpr')} "
                 f"vol {config.get('volume_vphpl')}")
        if r is None or n is None or r.get("status") != "ok" or n.get("status") != "ok":
            rows.append({"run": label, "reference": (r or {}).get("status", "missing"),
                         "new": (n or {}).get("status", "missing"), "differ": None})
            continue
        rm, nm = r["metrics"], n["metrics"]
        differ = sorted(k for k in set(rm) | set(nm) if not same(rm.get(k), nm.get(k)))
        rows.append({"run": label, "energy_ref_J": rm.get("energy_road_load_J"),
                     "energy_new_J": nm.get("energy_road_load_J"), "n_metrics": len(set(rm) | set(nm)),
                     "differ": differ, "wall_ref_s": r.get("wall_time_s"), "wall_new_s": n.get("wall_time_s")})
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", type=Path, default=None,
                        help="the reference checkout (built); default: this one, a child process per run")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--fresh-process-reference", action="store_true",
                        help="the reference side starts a child process per run")
    parser.add_argument("--reference-executor", choices=("loopback", "events", "single"), default=None,
                        help="the reference side's ECOLC_RUN_EXECUTOR (e.g. events: the DDS graph)")
    parser.add_argument("--no-save", action="store_true", help="do not write results/bench.json")
    args = parser.parse_args()
    if args.reference is None:
        args.reference = REPO
        args.fresh_process_reference = args.fresh_process_reference or args.reference_executor is None
    reference = args.reference.resolve()
    if not (reference / "tools" / "env.sh").is_file():
        print(f"error: {reference}: no tools/env.sh (not a checkout)", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="ecolc-identity-") as tmp:
        tmp = Path(tmp)
        files = []
        for name, grid in grids(args.seeds).items():
            path = tmp / f"{name}.yaml"
            path.write_text(json.dumps(grid))      # JSON is YAML
            files.append(path)
        (tmp / "ref").mkdir()
        (tmp / "new").mkdir()
        wall_ref = run_side(reference, files, tmp / "ref", args.workers, args.fresh_process_reference,
                            tmp / "ref.log", executor=args.reference_executor)
        wall_new = run_side(REPO, files, tmp / "new", args.workers, False, tmp / "new.log")
        rows = compare(read_cache(tmp / "ref"), read_cache(tmp / "new"))
        if any(r["differ"] is None for r in rows):
            sys.stdout.write((tmp / "ref.log").read_text()[-3000:] + (tmp / "new.log").read_text()[-3000:])
    print(f"# {machine_line()}; reference {reference}"
          + (f" on ECOLC_RUN_EXECUTOR={args.reference_executor}" if args.reference_executor else "")
          + f"; this checkout {REPO}")
    print("| run | road-load energy, reference [J] | this checkout [J] | metrics compared | differing |")
    print("| --- | --- | --- | --- | --- |")
    for r in rows:
        if r["differ"] is None:
            print(f"| {r['run']} | {r['reference']} | {r['new']} | - | run failed or missing |")
        else:
            print(f"| {r['run']} | {r['energy_ref_J']!r} | {r['energy_new_J']!r} | {r['n_metrics']} | "
                  f"{len(r['differ'])}{': ' + ', '.join(r['differ']) if r['differ'] else ''} |")
    identical = bool(rows) and all(r["differ"] == [] for r in rows)
    print(f"identical: {identical} ({len(rows)} runs); sweep wall time reference {wall_ref:.1f} s, "
          f"this checkout {wall_new:.1f} s")
    if not args.no_save:
        write_section("bench_identity", {"machine": machine(), "reference": str(reference),
                                         "fresh_process_reference": args.fresh_process_reference,
                                         "reference_executor": args.reference_executor,
                                         "rows": rows, "identical": identical,
                                         "sweep_wall_s": {"reference": wall_ref, "new": wall_new}})
    return 0 if identical else 1


if __name__ == "__main__":
    sys.exit(main())
