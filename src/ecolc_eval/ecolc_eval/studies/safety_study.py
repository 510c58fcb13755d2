"""The controller's safety study: interventions, paired energy and time, stops and speed,
the seeds where eco loses most, and the pairs the power analysis asks for.

Reads a sweep's runs file (``sweep --output``) with one run per (controller, seed) at
one grid point and prints (and with ``--json`` writes) the numbers the study reports:

* per controller: runs, safety interventions per run by cause, the share of runs with
  none among the runs without a lane change in front of the CAV, stops, minimum speed;
* paired comparisons (per-seed change in %, mean, 95 % CI, seed-to-seed sd, n) of the
  road-load energy and the travel time: eco-nolc vs krauss, eco-lc vs eco-nolc;
* the five seeds where eco-nolc loses most against Krauss;
* pairs needed for a 95 % CI of +-2 and +-3 percentage points at the measured sd.

    python -m ecolc_eval.studies.safety_study results/controller_study_runs.json
"""
from __future__ import annotations

import argparse
import json
import sys
from collections import Counter, defaultdict
from typing import Mapping, Sequence

from ecolc_common.cli import entry_point
from ecolc_eval.stats.analysis import paired_change
from ecolc_eval.stats.ci import mean_std
from ecolc_eval.stats.power import pairs_needed

ENERGY, TRAVEL = "energy_road_load_J", "travel_time_s"
COMPARISONS = (("eco-nolc", "krauss"), ("eco-lc", "eco-nolc"), ("eco-lc", "krauss"))


def by_controller(runs: Sequence[Mapping]) -> dict[str, dict[int, dict]]:
    """controller -> seed -> metrics, of the runs that finished with the segment done."""
    out: dict[str, dict[int, dict]] = defaultdict(dict)
    for run in runs:
        m = run.get("metrics") or {}
        if run.get("status") == "ok" and m.get("segment_completed"):
            out[run["config"]["controller"]][int(run["config"]["seed"])] = m
    return dict(out)


def controller_rows(table: Mapping[str, Mapping[int, Mapping]]) -> list[dict]:
    rows = []
    for ctrl, seeds in sorted(table.items()):
        ms = list(seeds.values())
        causes: Counter = Counter()
        for m in ms:
            causes.update(m.get("safety_interventions_by_cause") or {})
        quiet = [m for m in ms if not m.get("lane_changes_in_front")]
        clean = sum(1 for m in quiet if not m.get("safety_interventions"))
        rows.append({
            "controller": ctrl, "n": len(ms),
            "interventions_per_run": mean_std([float(m.get("safety_interventions") or 0) for m in ms]),
            "interventions_by_cause": dict(sorted(causes.items())),
            "runs_with_interventions": sum(1 for m in ms if m.get("safety_interventions")),
            "runs_without_cut_in": len(quiet),
            "clean_share_without_cut_in": (clean / len(quiet)) if quiet else None,
            "stops": mean_std([float(m.get("stops") or 0) for m in ms]),
            "min_speed_mps": mean_std([float(m["min_speed_mps"]) for m in ms
                                       if m.get("min_speed_mps") is not None]),
            "energy_kJ": mean_std([m[ENERGY] / 1000.0 for m in ms if m.get(ENERGY) is not None]),
        })
    return rows


def comparisons(table: Mapping[str, Mapping[int, Mapping]]) -> list[dict]:
    rows = []
    for treat, base in COMPARISONS:
        if treat not in table or base not in table:
            continue
        e = paired_change(table[treat], table[base], ENERGY)
        t = paired_change(table[treat], table[base], TRAVEL)
        worst = sorted(zip(e["change_pct"], e["seeds"]), reverse=True)[:5]
        rows.append({"treatment": treat, "baseline": base,
                     "energy": {k: e[k] for k in ("mean", "std", "n", "ci95")},
                     "travel_time": {k: t[k] for k in ("mean", "std", "n", "ci95")},
                     "worst_seeds": [{"seed": s, "energy_change_pct": round(c, 2)} for c, s in worst],
                     "pairs_for_2pp": pairs_needed(e["std"], 2.0) if e["std"] else None,
                     "pairs_for_3pp": pairs_needed(e["std"], 3.0) if e["std"] else None})
    return rows


def _fmt(st: Mapping, digits: int = 2) -> str:
    if not st or st.get("mean") is None:
        return "-"
    return f"{st['mean']:.{digits}f} ± {st['std']:.{digits}f} (n={st['n']})"


def _ci(c: Mapping) -> str:
    lo, hi = c["ci95"] or (float("nan"), float("nan"))
    return f"{c['mean']:+.2f} % [{lo:+.2f}, {hi:+.2f}], sd {c['std']:.2f}, n={c['n']}"


def format_study(study: Mapping) -> str:
    lines = ["controller  interventions/run  runs with any  clean share (no cut-in)  stops  "
             "min speed [m/s]  energy [kJ]"]
    for r in study["controllers"]:
        share = r["clean_share_without_cut_in"]
        quiet = "-" if share is None else f"{100 * share:.0f} % of {r['runs_without_cut_in']}"
        lines.append(f"{r['controller']:<10}  {_fmt(r['interventions_per_run'])}  "
                     f"{r['runs_with_interventions']}/{r['n']}  {quiet}  "
                     f"{_fmt(r['stops'])}  {_fmt(r['min_speed_mps'])}  {_fmt(r['energy_kJ'], 1)}")
        if r["interventions_by_cause"]:
            lines.append(f"            by cause: {r['interventions_by_cause']}")
    for c in study["comparisons"]:
        lines.append(f"{c['treatment']} vs {c['baseline']}: energy {_ci(c['energy'])}; "
                     f"travel time {_ci(c['travel_time'])}; pairs for +-2 pp: {c['pairs_for_2pp']}, "
                     f"+-3 pp: {c['pairs_for_3pp']}")
        lines.append("    worst seeds: " + ", ".join(f"{w['seed']} ({w['energy_change_pct']:+.1f} %)"
                                                       for w in c["worst_seeds"]))
    return "\n".join(lines)


def study(runs: Sequence[Mapping]) -> dict:
    table = by_controller(runs)
    return {"controllers": controller_rows(table), "comparisons": comparisons(table)}


@entry_point
def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("runs", help="a sweep's runs file (sweep --output)")
    ap.add_argument("--json", help="also write the study as JSON here")
    args = ap.parse_args(argv)
    with open(args.runs) as fh:
        result = study(json.load(fh))
    print(format_study(result))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(result, fh, indent=2)
            fh.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
