"""What a change of the vehicle's arithmetic did to the reference numbers: the same runs
(identical configurations and seeds) made by two versions of the code, compared pair by pair.

    python -m ecolc_eval.studies.reference_change --old RUNS.json ... --new RUNS.json ...
                                          [--out results/arithmetic_change.json]
                                          [--report results/REPORT.md] [--title TEXT]

``RUNS.json`` are sweep outputs (``python -m ecolc_eval.sweep GRID --output RUNS.json``).
A run at the headline point (70 % MPR, 1300 veh/h/lane, no scenario override) belongs to
a *setting*: ``paper`` (the paper's controller, ``mpc.energy_objective: paper``),
``shipped`` (no node parameters: the shipped defaults), or none (left out).
Krauss runs start no vehicle node, so one Krauss run per seed serves both settings, and
the arithmetic cannot change it (checked: a Krauss run that differs is reported).

Two readings, each with its 95 % CI (:mod:`ecolc_eval.stats.ci`) and n:

* per setting and controller, the per-seed change new vs old of each metric, and how
  many seeds are bit-for-bit equal;
* per headline comparison (:data:`HEADLINES`), the per-seed relative change treatment
  vs baseline under the old code and under the new, and the paired difference new − old
  in percentage points: whether a conclusion moved.

``--report`` writes the section "What the new arithmetic changed" into that REPORT.md
(replaced on a rerun; kept by ``make reproduce`` as a hand-written section).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Iterable, Mapping, Sequence

from ecolc_common.cli import entry_point
from ecolc_eval.stats.ci import mean_ci
from ecolc_eval.report.markdown import md_table, replace_section
from ecolc_eval.runner.metrics import write_json_atomic

METRICS = ("energy_road_load_J", "energy_road_load_dissipated_J", "travel_time_s")
METRIC_NAMES = {"energy_road_load_J": "segment traction", "energy_road_load_dissipated_J":
                "at equal boundary states", "travel_time_s": "travel time"}
#: (setting, treatment, baseline): the comparisons REPORT.md's first paragraph and its
#: "Paper vs ours" table lead with.
HEADLINES = (("shipped", "eco-nolc", "krauss"), ("shipped", "eco-lc", "eco-nolc"),
             ("shipped", "eco-lc", "krauss"), ("paper", "eco-nolc", "krauss"),
             ("paper", "eco-lc", "eco-nolc"))
SECTION_HEAD = "### What the new arithmetic changed"


def setting_of(config: Mapping) -> str | None:
    """``paper``, ``shipped`` or None for one run's configuration (see the module text)."""
    if config.get("controller") in ("krauss", "glosa"):
        return "any"
    params = config.get("node_params") or {}
    if config.get("overrides") or float(config.get("mpr", 0)) != 0.7 \
            or float(config.get("volume_vphpl", 0)) != 1300.0:
        return None                     # the headline point only: 70 % MPR, 1300 veh/h/lane
    if (params.get("ControllerNode") or {}).get("mpc.energy_objective") == "paper":
        return "paper"
    return "shipped" if not params else None


def index_runs(records: Iterable[Mapping]) -> dict:
    """{(setting, controller, seed): metrics} of the finished runs with a setting."""
    out: dict = {}
    for rec in records:
        if rec.get("status") != "ok":
            continue
        cfg = rec["config"]
        setting = setting_of(cfg)
        if setting is None:
            continue
        out[(setting, cfg["controller"], int(cfg["seed"]))] = rec["metrics"]
    return out


def load_runs(paths: Sequence[str]) -> dict:
    runs: dict = {}
    for path in paths:
        runs.update(index_runs(json.loads(Path(path).read_text())))
    return runs


def _lookup(runs: Mapping, setting: str, controller: str, seed: int):
    return runs.get((setting, controller, seed)) or runs.get(("any", controller, seed))


def _pct(a: float, b: float) -> float:
    return 100.0 * (a / b - 1.0)


def controller_changes(old: Mapping, new: Mapping) -> list[dict]:
    """Per setting and controller: the change new vs old, seed by seed."""
    rows = []
    for setting, controller in sorted({(s, c) for s, c, _ in new}):
        seeds = sorted(k for s, c, k in new if (s, c) == (setting, controller)
                       and (s, c, k) in old)
        if not seeds:
            continue
        row = {"setting": setting, "controller": controller, "n": len(seeds),
               "seeds_equal": sum(1 for k in seeds if all(
                   old[(setting, controller, k)].get(m) == new[(setting, controller, k)].get(m)
                   for m in METRICS))}
        for m in METRICS:
            row[m] = mean_ci([_pct(new[(setting, controller, k)][m], old[(setting, controller, k)][m])
                               for k in seeds])
        rows.append(row)
    return rows


def comparison_changes(old: Mapping, new: Mapping,
                       headlines: Sequence[tuple[str, str, str]] = HEADLINES) -> list[dict]:
    """Per headline comparison: old and new per-seed change and their paired difference."""
    rows = []
    for setting, treatment, baseline in headlines:
        seeds = sorted({k for s, c, k in new if (s, c) == (setting, treatment)})
        usable = [k for k in seeds
                  if all(_lookup(runs, setting, ctrl, k) is not None
                         for runs in (old, new) for ctrl in (treatment, baseline))]
        if len(usable) < 2:
            continue
        row = {"setting": setting, "treatment": treatment, "baseline": baseline, "n": len(usable)}
        for m in METRICS:
            change = {}
            for name, runs in (("old", old), ("new", new)):
                change[name] = [_pct(_lookup(runs, setting, treatment, k)[m],
                                     _lookup(runs, setting, baseline, k)[m]) for k in usable]
            row[m] = {"old": mean_ci(change["old"]), "new": mean_ci(change["new"]),
                      "new_minus_old_pp": mean_ci([b - a for a, b in zip(change["old"], change["new"])])}
        rows.append(row)
    return rows


def fmt(entry: Mapping, signed: bool = True) -> str:
    if not entry or entry.get("mean") is None:
        return "-"
    spec = "+.2f" if signed else ".2f"
    if entry.get("ci95") is None:
        return f"{entry['mean']:{spec}}"
    low, high = entry["ci95"]
    return f"{entry['mean']:{spec}} [{low:{spec}}, {high:{spec}}]"


def section_text(doc: Mapping, title: str) -> str:
    """The REPORT.md section of one comparison document."""
    ctrl_rows = [[r["setting"], r["controller"], r["n"], r["seeds_equal"],
                  *(fmt(r[m]) for m in METRICS)] for r in doc["controllers"]]
    cmp_rows = []
    for r in doc["comparisons"]:
        for m in METRICS:
            e = r[m]
            cmp_rows.append([r["setting"], f"{r['treatment']} vs {r['baseline']}", METRIC_NAMES[m],
                             fmt(e["old"]), fmt(e["new"]), fmt(e["new_minus_old_pp"]), r["n"]])
    return "\n".join([
        SECTION_HEAD, "", title, "",
        f"Command: `{doc['command']}`.", "",
        "Per run, new vs old on identical seeds (per-seed change in %, mean [95 % CI]):", "",
        md_table(["setting", "controller", "n", "seeds bit-equal",
                  *(f"{METRIC_NAMES[m]} [%]" for m in METRICS)], ctrl_rows), "",
        "Headline comparisons under the old and the new code (per-seed change treatment vs "
        "baseline in %, mean [95 % CI]) and the paired difference new − old in percentage "
        "points:", "",
        md_table(["setting", "comparison", "measure", "old", "new", "new − old [pp]", "n"], cmp_rows),
        ""])


@entry_point
def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--old", nargs="+", required=True, help="runs files made by the old code")
    ap.add_argument("--new", nargs="+", required=True, help="runs files made by the new code")
    ap.add_argument("--out", default="results/arithmetic_change.json")
    ap.add_argument("--report", default=None, help="REPORT.md to write the section into")
    ap.add_argument("--title", default="The same runs made by the old and the new code.")
    args = ap.parse_args(argv)
    old, new = load_runs(args.old), load_runs(args.new)
    krauss_moved = sorted(k for s, c, k in new if c == "krauss" and ("any", c, k) in old
                          and any(old[("any", c, k)].get(m) != new[(s, c, k)].get(m) for m in METRICS))
    doc = {"command": "python -m ecolc_eval.studies.reference_change " + " ".join(
               ["--old", *args.old, "--new", *args.new]),
           "controllers": controller_changes(old, new), "comparisons": comparison_changes(old, new),
           "krauss_seeds_that_differ": krauss_moved}
    write_json_atomic(Path(args.out), doc)
    text = section_text(doc, args.title)
    if args.report:
        path = Path(args.report)
        path.write_text(replace_section(path.read_text(), SECTION_HEAD, text))
    print(text)
    if krauss_moved:
        print(f"warning: Krauss runs differ between the two codes on seeds {krauss_moved}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
