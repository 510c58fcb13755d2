"""REPORT.md's section on the oracle ceiling, from ``results/oracle.json``
(:mod:`ecolc_eval.studies.oracle_replay`)."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Mapping, Sequence

from ecolc_eval.report.markdown import fmt_num as _num, md_table

ORACLE_SECTION_HEAD = "### The ceiling: eco-oracle, told the true lane changes of the next 6 s"
#: the paper's eco-lc vs eco-nolc at 1300 veh/h/lane, 70 % MPR, threshold 2.5
PAPER_LC_GAIN_PCT = -9.2
METRIC_NAMES = {"energy_road_load_J": "road-load energy",
                "energy_road_load_dissipated_J": "road-load energy at equal boundary states",
                "travel_time_s": "travel time",
                "energy_mmpevem_J": "SUMO MMPEVEM energy"}


def _ci(c: Mapping) -> str:
    ci = c.get("ci95")
    return f"[{ci[0]:+.2f}, {ci[1]:+.2f}] %" if ci else "-"


def _wall(doc: Mapping) -> str:
    runs = doc.get("run_wall_time_s") or {}
    text = f"{_num(doc.get('wall_time_s'), '.0f')} s wall for the command, which reuses finished runs"
    if runs.get("n"):
        text += f"; {runs['n']} runs of {_num(runs.get('mean'), '.1f')} s wall each on average"
    return text


def _share(value: Any) -> str:
    return _num(value, ".2f")


def foresight_table(passes) -> str:
    rows = [[str(p["pass"]), p["told_by"], f"{p['identical_seeds']}/{p['n_seeds']}",
             f"{p['in_front_exact_seeds']}/{p['n_seeds']}", _share(p["lane_change_recall_mean"]),
             _share(p["lane_change_precision_mean"]), f"{p['cut_ins_foreseen']}/{p['cut_ins_lived']}",
             f"{p['cut_ins_told_that_happened']}/{p['cut_ins_told']}"] for p in passes]
    return md_table(["pass", "told by", "identical seeds", "in-front exact seeds", "LC recall (mean)",
                     "LC precision (mean)", "cut-ins lived that were told", "told cut-ins that happened"], rows)


def convergence_text(conv: Mapping | None) -> str:
    """How many seeds reached told = lived, and after how many passes."""
    if not conv:
        return ""
    k = conv.get("passes_to_convergence") or {}
    return (f"Told = lived on {conv['converged_seeds']}/{conv['n_seeds']} seeds within {conv['passes_run']} "
            f"passes (passes to convergence: mean {_num(k.get('mean'), '.2f')}, n {k.get('n', 0)}). ")


def comparison_table(readings: Mapping) -> str:
    rows = []
    for reading, r in readings.items():
        for key, name in METRIC_NAMES.items():
            c = r.get(key) or {}
            for comp in ("eco-oracle_vs_eco-nolc", "eco-lc_vs_eco-nolc", "eco-oracle_vs_eco-lc"):
                s = c.get(comp) or {}
                rows.append([reading, name, comp.replace("_vs_", " vs "), _num(s.get("mean"), "+.2f", " %"),
                             _num(s.get("std"), ".2f"), _ci(s), str(s.get("n", "-"))])
            if key.startswith("energy"):
                rows.append([reading, name, "capture ratio (eco-lc gain / oracle gain)",
                             _num(c.get("capture_ratio"), ".2f"), "", "", ""])
    return md_table(["oracle reading", "metric", "comparison", "mean", "std", "95 % CI", "n"], rows)


def verdict(readings: Mapping) -> str:
    """One plain sentence per reading on whether perfect foresight could reach the paper."""
    out = []
    for reading, r in readings.items():
        o = (r.get("energy_road_load_J") or {}).get("eco-oracle_vs_eco-nolc") or {}
        if not o.get("ci95"):
            out.append(f"{reading}: too few seeds for a CI.")
            continue
        lo, hi = o["ci95"]
        what = (f"eco-oracle vs eco-nolc {o['mean']:+.2f} % road-load energy (95 % CI [{lo:+.2f}, {hi:+.2f}] %, "
                f"n = {o['n']})")
        if hi < 0.0 and lo <= PAPER_LC_GAIN_PCT:
            out.append(f"{reading}: {what}: perfect foresight can reach the paper's {PAPER_LC_GAIN_PCT} %.")
        elif lo > 0.0:
            out.append(f"{reading}: {what}: perfect foresight costs energy with this controller (the CI lies above "
                       "zero), so no lane-change predictor can gain here, let alone reach the paper's "
                       f"{PAPER_LC_GAIN_PCT} %.")
        elif hi < 0.0:
            out.append(f"{reading}: {what}: perfect foresight saves energy, but less than the paper's "
                       f"{PAPER_LC_GAIN_PCT} % (the CI excludes it).")
        else:
            out.append(f"{reading}: {what}: the oracle itself does not gain significantly, so no lane-change "
                       f"predictor can reach the paper's {PAPER_LC_GAIN_PCT} % with this controller in this "
                       "scenario.")
    return "\n".join(f"- {v}" for v in out)


def load_docs(results_dir: Path | str = "results") -> list:
    """``oracle.json`` (the shipped setting) and any ``oracle_<setting>.json``, in that order."""
    paths = sorted(Path(results_dir).glob("oracle*.json"), key=lambda p: (p.name != "oracle.json", p.name))
    return [json.loads(p.read_text()) for p in paths]


def oracle_section(docs: Sequence[Mapping]) -> str:
    """The whole section: one block per setting's document."""
    head = ORACLE_SECTION_HEAD + "\n\n"
    if not docs:
        return head + "Missing: `results/oracle.json` (`python -m ecolc_eval.studies.oracle_replay`, about 40 min).\n"
    return head + "\n".join(setting_block(d) for d in docs)


def setting_block(doc: Mapping) -> str:
    if "series" not in doc:
        return ("`results/oracle.json` has an older layout (the saveState roll-ahead, not a valid "
                "ceiling); run `python -m ecolc_eval.studies.oracle_replay` again.\n")
    cut = doc.get("cut_ins_in_front_per_run") or {}
    setting = doc.get("setting", "shipped")
    what = ("the shipped defaults" if setting == "shipped" else
            f"setting `{setting}`: node parameters {json.dumps(doc.get('node_params'))}")
    mode = doc.get("oracle_mode", "full")
    entrant = doc.get("entrant_model", "paper")
    mode_text = ("every told lane change acts on the cells (rho_LC), a told entrant starts with the cell-position "
                 "sigma" if mode == "full" else "only the told cut-ins in front of the CAV, cells rolled out as "
                 "eco-nolc's (standard PW), a told entrant with the measured position's sigma")
    parts = [f"#### Setting: {setting}, oracle mode {mode}, entrant model {entrant}\n\n" + (
        f"`{doc['command']}` ({_wall(doc)}), seeds {doc['seeds'][0]}-"
        f"{doc['seeds'][-1]}, {doc['volume_vphpl']:g} veh/h/lane, {doc['mpr']:.0%} MPR, {what}; oracle mode `{mode}`: {mode_text}. "
        f"{doc['method']}. A pass's traffic can differ from the run it was told about (the CAV's "
        "behaviour changes other drivers' decisions, and SUMO's per-lane random draws with them), so each "
        "pass is scored on how exact its foresight was. Cut-ins in front of the CAV per run without an "
        "oracle: " + ", ".join(f"{k} {_num((v or {}).get('mean'), '.2f')}" for k, v in cut.items()) + ".\n")]
    for start, ser in doc["series"].items():
        readings = ser["readings"]
        parts += [f"**Told first by {start}'s runs.** {convergence_text(ser.get('convergence'))}"
                  "Foresight per pass:\n", foresight_table(ser["passes"]) + "\n",
                  ("Readings: *last_pass* takes every seed's last pass; *consistent* takes per seed the first "
                   "pass whose in-front foresight was exact (every cut-in in front of the CAV it lived had been "
                   "told, every told one happened), leaving out seeds without one; the choice never looks at "
                   "energy. Cut-ins in front per oracle run: "
                   + ", ".join(f"{k} {_num((r.get('cut_ins_in_front_per_run') or {}).get('mean'), '.2f')}"
                               for k, r in readings.items()) + ". Changes per identical seed pair:\n"),
                  comparison_table(readings) + "\n", verdict(readings) + "\n"]
    return "\n".join(parts)
