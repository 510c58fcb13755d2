"""``results/REPORT.md``: every number of the paper beside ours, and how they were made.

:func:`build_report` takes the experiments' results documents (:mod:`ecolc_eval.report.results`),
facts about the run that made them (command, wall time, run counts, the estimated wall
time of the full grid) and the accuracy evaluation's JSON if there is one. It writes:

1. how the numbers were made (command, wall time, runs executed / cached / failed);
2. the main table: each number of the paper, ours (mean ± std over seeds, n), the
   experiment and its results file;
3. one section per experiment with the per-point statistics and comparisons;
4. what is beyond the paper (GLOSA, LC prediction precision/recall);
5. where ours differ, with the measured indicators computed from the same runs.

Signs follow the paper: an energy change of -10 % is a 10 % saving.
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from ecolc_eval.report import paper_values
from ecolc_eval.report.markdown import fmt_num as _num, md_table
from ecolc_eval.stats.analysis import find_change, find_point, x_sort_key, x_text

ENERGY = "energy_road_load_J"
#: the same energy at equal boundary states (less the kinetic-energy change entry -> exit)
DISSIPATED = "energy_road_load_dissipated_J"
BATTERY = "energy_battery_consumed_J"
MMPEVEM, PETROL, ALL = "energy_mmpevem_J", "fuel_hbefa4_petrol_g", "energy_all_road_load_J_per_m"
TRAVEL = "travel_time_s"
MISSING = "not measured"


# -- formatting --------------------------------------------------------------------------
def fmt_change(entry: Mapping | None, digits: int = 1) -> str:
    """``-3.2 ± 4.1 % (n=3)`` of a change entry, or :data:`MISSING`."""
    if not entry or entry.get("mean") is None:
        return MISSING
    return f"{entry['mean']:+.{digits}f} ± {entry['std']:.{digits}f} % (n={entry['n']})"


def fmt_stat(entry: Mapping | None, scale: float = 1.0, digits: int = 1, unit: str = "") -> str:
    """``12.3 ± 0.4 unit (n=3)`` of a statistics entry, or :data:`MISSING`."""
    if not entry or entry.get("mean") is None:
        return MISSING
    unit = f" {unit}" if unit else ""
    return f"{entry['mean'] * scale:.{digits}f} ± {entry['std'] * scale:.{digits}f}{unit} " \
           f"(n={entry['n']})"


def fmt_duration(seconds: float | None) -> str:
    if seconds is None or not math.isfinite(seconds):
        return MISSING
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 2 * 3600:
        return f"{seconds / 60:.1f} min"
    return f"{seconds / 3600:.1f} h"


def _x_text(doc: Mapping, x: Any) -> str:
    return x_text(x, float(doc.get("x_scale", 1.0)))


def _changes(doc: Mapping | None, treatment: str = "eco-lc", baseline: str = "eco-nolc",
             metric: str = ENERGY) -> list[tuple[Any, Mapping]]:
    """(x, change entry) of one comparison, sorted by x, entries with values only."""
    if not doc:
        return []
    out = [(row["x"], row["metrics"].get(metric)) for row in doc.get("comparisons", [])
           if (row["treatment"], row["baseline"]) == (treatment, baseline)]
    out = [(x, e) for x, e in out if e and e.get("mean") is not None]
    if doc.get("x_key") is not None:
        out = [(x, e) for x, e in out if isinstance(x, (int, float))]   # points on the axis
    return sorted(out, key=lambda item: x_sort_key(item[0]))


# -- main table ---------------------------------------------------------------------------
def _row(number: str, quantity: str, paper_value: paper_values.PaperValue | str, ours: str,
         doc: Mapping | None) -> list[str]:
    text = paper_value if isinstance(paper_value, str) else paper_value.text
    source = f"`results/{doc['experiment']}.json`" if doc else "-"
    return [number, quantity, text, ours, source]


def _extreme(changes: list[tuple[Any, Mapping]], doc: Mapping) -> str:
    """Largest saving (most negative mean change) and where."""
    if not changes:
        return MISSING
    x, entry = min(changes, key=lambda item: item[1]["mean"])
    return f"{fmt_change(entry)} at {_x_text(doc, x)}"


def main_rows(docs: Mapping[str, Mapping], accuracy: Mapping | None,
              energy: str = ENERGY) -> list[list[str]]:
    """The rows of the main table (paper vs ours), energy rows read from ``energy``."""
    rows = []
    d1 = docs.get("speed_control_vs_krauss")
    rows.append(_row("i", "energy, speed control w/o LC prediction (eco-nolc) vs Krauss, 70 % MPR",
                     paper_values.SPEED_CONTROL_VS_KRAUSS_PCT,
                     fmt_change(find_change(d1["comparisons"], "eco-nolc", "krauss", metric=energy))
                     if d1 else MISSING, d1))
    rows.append(_row("i+", "energy, GLOSA (SUMO device) vs Krauss, 70 % MPR", "(not in the paper)",
                     fmt_change(find_change(d1["comparisons"], "glosa", "krauss", metric=energy))
                     if d1 else MISSING, d1))
    d2 = docs.get("lc_threshold_sweep")
    c2 = _changes(d2, metric=energy)
    rows.append(_row("ii", "LC threshold with the largest energy benefit (eco-lc vs eco-nolc)",
                     paper_values.BEST_THRESHOLD,
                     (lambda best: f"{_x_text(d2, best[0])} ({fmt_change(best[1])})")(
                         min(c2, key=lambda item: item[1]["mean"])) if c2 else MISSING, d2))
    low = [f"{_x_text(d2, x)}: {fmt_change(e)}" for x, e in c2 if float(x) <= 1.0]
    rows.append(_row("ii", "energy change at thresholds 0.5 and 1", paper_values.LOW_THRESHOLD,
                     "; ".join(low) if low else "not in this grid", d2))
    d3 = docs.get("volume_sweep")
    c3 = _changes(d3, metric=energy)
    at_1300 = [e for x, e in c3 if float(x) == 1300.0]
    rows.append(_row("iii", "energy, eco-lc vs eco-nolc at 1300 veh/h/lane (threshold 2.5, 70 % MPR)",
                     paper_values.VOLUME_1300_PCT, fmt_change(at_1300[0]) if at_1300 else MISSING, d3))
    rows.append(_row("iii", "volume with the largest energy benefit", paper_values.BEST_VOLUME_VPHPL,
                     _extreme(c3, d3), d3))
    d4 = docs.get("mpr_sweep")
    c4 = _changes(d4, metric=energy)
    rows.append(_row("iv", "largest energy benefit over MPRs (eco-lc vs eco-nolc)",
                     paper_values.BEST_MPR_PCT, _extreme(c4, d4), d4))
    high = [(x, e) for x, e in c4 if float(x) >= 0.6 - 1e-9]
    rows.append(_row("iv", "energy change for MPR >= 60 %", paper_values.MPR_AT_LEAST_60_PCT,
                     (f"{min(e['mean'] for _, e in high):+.1f} to {max(e['mean'] for _, e in high):+.1f} %"
                      f" (means over {len(high)} MPRs)") if high else MISSING, d4))
    low_mpr = [e for x, e in c4 if abs(float(x) - 0.1) < 1e-9]
    rows.append(_row("iv", "energy change at 10 % MPR", paper_values.MPR_10_PCT,
                     fmt_change(low_mpr[0]) if low_mpr else "not in this grid", d4))
    d5 = docs.get("travel_time")
    c5 = _changes(d5, metric=TRAVEL)
    rows.append(_row("v", "travel time, eco-lc vs eco-nolc, mean over volumes", paper_values.TRAVEL_TIME_PCT,
                     _mean_over_x(c5, d5), d5))
    rows += _trajectory_rows(docs.get("trajectory"), energy)
    rows += _compute_rows(docs)
    rows.append(_energy_scale_row(d3 or d1, energy))
    rows += _rmse_rows(accuracy)
    return rows


def _mean_over_x(changes: list[tuple[Any, Mapping]], doc: Mapping | None) -> str:
    """Mean of the per-x mean changes, with each x's mean."""
    if not changes:
        return MISSING
    overall = sum(e["mean"] for _, e in changes) / len(changes)
    each = ", ".join(f"{_x_text(doc, x)}: {e['mean']:+.1f}" for x, e in changes)
    return f"{overall:+.1f} % (per volume: {each}; n={min(e['n'] for _, e in changes)} each)"


def _trajectory_rows(doc: Mapping | None, metric: str = ENERGY) -> list[list[str]]:
    if not doc:
        return [_row("vi", "trajectory example: energy change eco-lc vs eco-nolc",
                     paper_values.TRAJECTORY_EXAMPLE_PCT, MISSING, None)]
    seed = doc.get("plot_seed", 1)
    energy = _seed_entry(find_change(doc["comparisons"], "eco-lc", "eco-nolc", metric=metric), seed)
    travel = _seed_entry(find_change(doc["comparisons"], "eco-lc", "eco-nolc", metric=TRAVEL), seed)
    delta = MISSING
    if travel:
        diff = travel["treatment"] - travel["baseline"]
        delta = "at the same time (travel time within 0.05 s)" if abs(diff) < 0.05 else \
            f"{abs(diff):.1f} s {'earlier' if diff < 0 else 'later'} (travel time)"
    rows = [_row("vi", f"trajectory example (seed {seed}): energy change eco-lc vs eco-nolc",
                 paper_values.TRAJECTORY_EXAMPLE_PCT,
                 f"{energy['change_pct']:+.1f} %" if energy else MISSING, doc),
            _row("vi", "trajectory example: eco-lc arrives at the segment end",
                 paper_values.TRAJECTORY_ARRIVAL_S, delta, doc)]
    totals = (doc.get("cut_in_prediction") or {}).get("eco-lc")
    if totals and "true_cut_ins" in totals:
        rows.append(_row("vi+", "true cut-ins in front of the CAV anticipated by the LC prediction "
                         "(recorded eco-lc runs, ≤ 6 s ahead, ± 2 s)", "(not in the paper)",
                         f"{totals['anticipated']} of {totals['true_cut_ins']} in {totals['runs']} runs; "
                         f"{totals['predicted_in_front']} predicted in front, {totals['confirmed']} "
                         f"confirmed; {totals['cut_in_planned_cycles']} of {totals['prediction_cycles']} "
                         f"prediction cycles handed the MPC a cut-in as leader "
                         f"({totals['predicted_lane_changes']} lane changes predicted anywhere)", doc))
    return rows


def _seed_entry(entry: Mapping | None, seed: int) -> dict | None:
    """One seed's pair (change_pct, treatment, baseline) of a change entry, if present."""
    if not entry or seed not in entry.get("seeds", []):
        return None
    i = entry["seeds"].index(seed)
    return {k: entry[k][i] for k in ("change_pct", "treatment", "baseline")}


def _all_points(docs: Mapping[str, Mapping], controller: str) -> list[Mapping]:
    return [p for d in docs.values() for p in d.get("points", []) if p["controller"] == controller]


def _pooled(points: Sequence[Mapping], metric: str) -> dict:
    from ecolc_eval.stats.ci import mean_std

    values, seen = [], set()
    for point in points:
        if point["label"] in seen:
            continue   # the same grid point in several experiments
        seen.add(point["label"])
        values += point["metrics"].get(metric, {}).get("values", [])
    return mean_std(values)


def _compute_rows(docs: Mapping[str, Mapping]) -> list[list[str]]:
    step = _pooled(_all_points(docs, "eco-lc"), "step_wall_s")
    ours = MISSING if step.get("mean") is None else (
        fmt_stat(step, digits=3, unit="s") + " for the whole loop per step (SUMO + estimator + "
        "predictor + MPC in lockstep, eco-lc runs, several runs in parallel)")
    traj = docs.get("trajectory")
    solve = [t for run in (traj or {}).get("runs", []) if run["controller"] == "eco-lc"
             for t in run.get("solve_time_s", [])]
    if solve:
        ours += f"; MPC solve {sum(solve) / len(solve):.3f} s per 1 s re-plan (max " \
                f"{max(solve):.3f} s, n={len(solve)} solves in the recorded eco-lc runs)"
    return [_row("-", "computing time per 0.5 s step", paper_values.COMPUTE_PER_STEP_S, ours, None)]


def _energy_scale_row(doc: Mapping | None, metric: str = ENERGY) -> list[str]:
    point = None
    if doc:
        point = find_point(doc["points"], "eco-lc", 1300.0) if doc.get("x_key") == "volume_vphpl" \
            else find_point(doc["points"], "eco-nolc")
    name = point["controller"] if point else "eco-lc"
    return _row("-", f"CAV traction energy over the 700 m segment ({name}, 70 % MPR, 1300)",
                paper_values.EV_SEGMENT_ENERGY_J,
                fmt_stat(point["metrics"].get(metric), 1e-3, unit="kJ") if point else MISSING, doc)


def _rmse_rows(accuracy: Mapping | None) -> list[list[str]]:
    rows = []
    for quantity, cells, unit, base, lc in paper_values.RMSE_TABLE:
        ours = accuracy_value(accuracy, quantity, cells) if accuracy else None
        rows.append(["vii", f"RMSE {quantity}, {cells} [{unit}]: standard PW -> modified PW",
                     f"{base:g} -> {lc:g}",
                     ours or ("missing: no results/accuracy.json" if accuracy is None
                              else "not found in results/accuracy.json"),
                     "`results/accuracy.json`" if accuracy else "-"])
    return rows


#: The paper's table rows as keys of ``python -m ecolc_eval.studies.accuracy``'s JSON.
ACCURACY_QUANTITIES = {"density": "density_veh_per_cell", "speed": "speed_mps"}
ACCURACY_CELLS = {"all cells": "all_cells", "LC cells": "lc_cells"}
ACCURACY_VARIANTS = ("standard_pw", "modified_pw_true_lc")


def accuracy_row(accuracy: Mapping, quantity: str, cells: str) -> Mapping | None:
    """The entry of ``accuracy.json`` (``prediction_rmse.table.<quantity>.<cells>``)."""
    table = (accuracy.get("prediction_rmse") or {}).get("table") or {}
    row = (table.get(ACCURACY_QUANTITIES.get(quantity, quantity)) or {}).get(
        ACCURACY_CELLS.get(cells, cells))
    if not isinstance(row, Mapping) or not all(isinstance(row.get(v), Mapping)
                                               for v in ACCURACY_VARIANTS):
        return None
    return row


def accuracy_value(accuracy: Mapping, quantity: str, cells: str) -> str | None:
    """Our RMSE pair (standard PW -> modified PW with the lane changes given) for one row of
    the paper's table, from the accuracy evaluation's JSON, or None if it has no such row."""
    row = accuracy_row(accuracy, quantity, cells)
    if row is None:
        return None
    base, lc = (row[v] for v in ACCURACY_VARIANTS)
    if not all(isinstance(e.get("mean"), (int, float)) for e in (base, lc)):
        return None
    return f"{base['mean']:.3g} ± {base.get('std') or 0:.2g} -> {lc['mean']:.3g} ± " \
           f"{lc.get('std') or 0:.2g} (n={base.get('n', '?')})"


# -- sections ------------------------------------------------------------------------------
def lockstep_lines(info: Mapping) -> list[str]:
    """Whether every run kept lockstep (results independent of the machine's load).

    Nothing for run facts written before this was recorded (no ``lockstep_broken`` key).
    """
    if "lockstep_broken" not in info:
        return []
    broken = list(info.get("lockstep_broken") or [])
    unknown = int(info.get("lockstep_unknown") or 0)
    tail = f" ({unknown} run(s) without a bridge summary not checked)" if unknown else ""
    if not broken:
        return [f"- Lockstep held in every finished run: no step went on without its answers "
                f"(the bridge's `lockstep_timeout_s`), so no result depends on the machine's load{tail}"]
    shown = ", ".join(broken[:10]) + (f" and {len(broken) - 10} more" if len(broken) > 10 else "")
    return [f"- **Warning**: {len(broken)} run(s) broke lockstep (a step went on without its "
            f"answers, later than the bridge's `lockstep_timeout_s`), so their results depend on "
            f"the machine's load; rerun them on a quieter machine: {shown}{tail}"]


def header_section(info: Mapping, finding: str = "") -> str:
    mode = ("QUICK (3 seeds, coarse sweeps)" if info.get("quick") else
            "full (20 seeds; 100 seed pairs for the headline comparisons (i) and (iii) at "
            "1300 veh/h/lane)")
    lines = [
        "# ecolc: the paper's numerical results, reproduced",
        "",
        *([finding.rstrip("\n"), ""] if finding else []),
        f"Mode: **{mode}**. Generated {info.get('finished_at', '?')} on {info.get('host', '?')} "
        f"from commit `{info.get('git_commit', '?')}`"
        + (" (working tree with uncommitted changes)" if info.get("git_dirty") else "") + ".",
        "",
        f"- Command: `{info.get('command', '?')}`",
        f"- Wall time of this command: **{fmt_duration(info.get('wall_time_s'))}** "
        f"({info.get('workers') or '?'} parallel runs; {info.get('n_configs', '?')} distinct runs: "
        f"{info.get('n_executed', '?')} executed, {info.get('n_cached', '?')} from the cache, "
        f"{info.get('n_failed', '?')} failed)",
    ]
    for controller, stats in sorted((info.get("run_wall_s") or {}).items()):
        lines.append(f"  - one {controller} run: {stats['mean']:.1f} ± {stats['std']:.1f} s wall "
                     f"(n={stats['n']}, while {info.get('workers') or '?'} ran in parallel)")
    if info.get("full_estimate_s") is not None:
        lines.append(f"- Estimated wall time of the full run (`python -m ecolc_eval.reproduce`, "
                     f"{info.get('full_n_configs')} distinct runs, {info.get('workers')} in parallel, "
                     f"from the per-run times above): **{fmt_duration(info['full_estimate_s'])}**")
    lines += lockstep_lines(info)
    if info.get("code_changed_during_run"):
        lines.append(f"- **Warning**: the source code of the {', '.join(info['code_changed_during_run'])} "
                     f"runs changed while the sweep ran (another edit or commit); runs after "
                     f"the change may have run old or new code (persistent workers keep the "
                     f"modules they imported) under the old cache key")
    acc = info.get("accuracy_run")
    if acc:
        lines.append(f"- (vii) accuracy evaluation, run by this command after the sweep: "
                     f"`{acc.get('command')}`, {fmt_duration(acc.get('wall_time_s'))} "
                     + (f"(failed: {acc['error']})" if acc.get("error") else "(ok)"))
    for name, ran in sorted((info.get("study_runs") or {}).items()):
        lines.append(f"- Study {name}, run by its own command: `{ran.get('command')}`, "
                     f"{fmt_duration(ran.get('wall_time_s'))} "
                     + (f"(failed: {ran['error']})" if ran.get("error") else "(ok)"))
    if info.get("rendered_at"):
        lines.append(f"- Figures and this report redrawn from the results JSON at "
                     f"{info['rendered_at']} (`python -m ecolc_eval.reproduce --render-only`); "
                     f"the numbers are those of the command above")
    lines += ["- Energy: the CAV's traction energy from the road-load model over the 700 m "
              "segment (positive power only), the measure of the paper's figures and tables; "
              "beside it the same energy at equal boundary states, `E - (K(v_exit) - K(v_entry))` "
              "with `K = 1/2 k_m m v^2` (what road load and brakes took on the segment, so a run "
              "is not charged for the speed it carries out of the segment; docs/method.md, "
              "\"Energy at equal boundary states\"), from runs that record the entry and exit "
              "speeds (*not measured* for results made before them); the SUMO battery model's "
              "consumption is given "
              "beside it in the tables below (how independent it is: see the measured notes). "
              "Relative changes are per identical-seed pair, "
              "`100 (treatment / baseline - 1)`, then mean ± sample std over the seeds "
              "(negative = saving).", ""]
    return "\n".join(lines)


def main_section(docs: Mapping[str, Mapping], accuracy: Mapping | None) -> str:
    """The main table: the paper's measure (raw segment traction) and ours at equal
    boundary states side by side ("-" on rows that are not energy)."""
    raw, fair = main_rows(docs, accuracy), main_rows(docs, accuracy, DISSIPATED)
    def fair_cell(r_text: str, f_text: str) -> str:
        if f_text == r_text and r_text != MISSING:
            return "-"                      # not an energy row
        return MISSING if f_text == "not in this grid" and r_text != f_text else f_text
    rows = [r[:4] + [fair_cell(r[3], f[3])] + r[4:] for r, f in zip(raw, fair)]
    return "## Paper vs ours\n\n" + md_table(
        ["exp.", "quantity", "paper", "ours (mean ± std, n seeds), raw segment traction as the paper",
         "ours at equal boundary states (E - ΔK)", "data"], rows) + "\n"


def experiment_section(doc: Mapping) -> str:
    """Per-point statistics and comparisons of one experiment."""
    rows = []
    for point in sorted(doc["points"], key=lambda p: (x_sort_key(p["x"]), p["controller"])):
        m = point["metrics"]
        rows.append([point["controller"], _x_text(doc, point["x"]),
                     f"{point['n_valid']}/{point['n_runs']}",
                     fmt_stat(m.get(ENERGY), 1e-3), fmt_stat(m.get(DISSIPATED), 1e-3),
                     fmt_stat(m.get("v_entry_mps"), digits=2), fmt_stat(m.get("v_exit_mps"), digits=2),
                     fmt_stat(m.get(BATTERY), 1e-3),
                     fmt_stat(m.get(MMPEVEM), 1e-3), fmt_stat(m.get(PETROL), digits=1),
                     fmt_stat(m.get(ALL), digits=0),
                     fmt_stat(m.get(TRAVEL)), fmt_stat(m.get("stops"), digits=2),
                     fmt_stat(m.get("min_speed_mps"), digits=1),
                     fmt_stat(m.get("safety_interventions"), digits=2),
                     fmt_stat(m.get("lane_changes_in_front"), digits=2),
                     fmt_stat(m.get("min_gap_m"), digits=1)])
    parts = [f"### ({doc['roman']}) {doc['title']}", "",
             f"Grid `{doc['grid_file']}`{' (quick variant)' if doc.get('quick') else ''}; "
             f"{doc['n_runs']} runs, {doc['n_ok']} ok, {doc['n_valid']} with the segment completed. "
             f"This experiment alone: `{doc.get('command', '?')}`.",
             "", md_table([ "controller", doc.get("x_label") or "point", "valid runs",
                            "road-load energy [kJ]", "at equal boundary states [kJ]",
                            "entry speed [m/s]", "exit speed [m/s]", "battery energy [kJ]",
                            "MMPEVEM energy [kJ]", "petrol fuel [g]", "all vehicles [J/m]",
                            "travel time [s]",
                            "stops", "min speed [m/s]", "safety interventions",
                            "lane changes in front", "min gap [m]"], rows), ""]
    comparison_rows = []
    for row in doc.get("comparisons", []):
        m = row["metrics"]
        comparison_rows.append([f"{row['treatment']} vs {row['baseline']}"
                                + ("" if row.get("paper", True) else " (peer)"),
                                _x_text(doc, row["x"]), fmt_change(m.get(ENERGY)),
                                fmt_change(m.get(DISSIPATED)),
                                fmt_change(m.get(BATTERY)), fmt_change(m.get(MMPEVEM)),
                                fmt_change(m.get(PETROL)), fmt_change(m.get(ALL)),
                                fmt_change(m.get(TRAVEL))])
    if comparison_rows:
        parts += ["Changes per identical-seed pair:", "",
                  md_table(["comparison", doc.get("x_label") or "point", "road-load energy",
                            "at equal boundary states",
                            "battery energy", "MMPEVEM energy", "petrol fuel",
                            "all vehicles [J/m]", "travel time"], comparison_rows), ""]
    if doc.get("failed"):
        parts += ["Failed runs (left out):", ""] + [f"- {f['label']}: {f['error']} (`{f['out_dir']}`)"
                                                    for f in doc["failed"]] + [""]
    return "\n".join(parts)


def lc_precision_section(doc: Mapping | None) -> str:
    """LC prediction precision/recall per MPR, if the runs report ``lc_prediction_*``."""
    head = "### LC prediction precision / recall per MPR (beyond the paper)\n\n"
    if not doc:
        return head + "No MPR sweep in this run.\n"
    names = sorted({k for p in doc["points"] for k in p["metrics"] if k.startswith("lc_prediction_")})
    if not names:
        return head + ("Not available: the runs' metrics.json contain no `lc_prediction_*` "
                       "metrics (the bridge summary does not compute them yet), so this table "
                       "is left out rather than estimated.\n")
    rows = [[_x_text(doc, p["x"])] + [fmt_stat(p["metrics"].get(n), digits=2) for n in names]
            for p in sorted(doc["points"], key=lambda p: float(p["x"] or 0))
            if p["controller"] == "eco-lc"]
    return head + md_table([doc.get("x_label", "MPR")] + names, rows) + "\n"


def accuracy_section(accuracy: Mapping | None, path_text: str) -> str:
    """(vii): the prediction RMSE table and the LC prediction scores of the accuracy JSON."""
    head = "### (vii) Prediction RMSE and lane-change prediction scores\n\n"
    if accuracy is None:
        return head + (f"Missing: `{path_text}` does not exist (`python -m ecolc_eval.reproduce --only accuracy "
                       "[--quick]` writes it); no numbers are given rather than invented. The "
                       "paper's values are in the main table.\n")
    parts = [head + f"From `{path_text}` (mode {accuracy.get('mode', '?')}, command "
             f"`{accuracy.get('command', '?')}`, {fmt_duration(accuracy.get('wall_time_s'))}); "
             "mean ± std over its seeds as that file gives them. Modified PW with the lane "
             "changes given (SUMO's true ones), as in the paper's table.\n"]
    table = (accuracy.get("prediction_rmse") or {}).get("table") or {}
    rows = []
    for quantity, by_cells in table.items():
        for cells, row in (by_cells or {}).items():
            if not isinstance(row, Mapping):
                continue
            base, lc = (row.get(v) or {} for v in ACCURACY_VARIANTS)
            pap = row.get("paper") or {}
            rows.append([quantity, cells, fmt_stat(base, digits=3), fmt_stat(lc, digits=3),
                         _num(row.get("improvement_pct"), "+.1f", " %"),
                         f"{pap['standard_pw']:g} -> {pap['modified_pw']:g}" if pap else "-"])
    if rows:
        parts.append(md_table(["quantity", "cells", "standard PW", "modified PW (true LC)",
                               "improvement", "paper"], rows) + "\n")
    lc_rows = [[_num(r.get("threshold"), "g"), _num(r.get("precision"), ".2f"),
                _num(r.get("recall"), ".2f"), _num(r.get("timing_error_s_mean"), "+.2f", " s"),
                r.get("n_predicted", "-"), r.get("n_true", "-")]
               for r in (accuracy.get("lane_change_prediction") or {}).get("by_threshold", [])
               if isinstance(r, Mapping)]
    if lc_rows:
        parts.append("Lane-change prediction against SUMO's lane changes, per LC threshold:\n\n" +
                     md_table(["threshold", "precision", "recall", "timing error",
                               "predicted", "true"], lc_rows) + "\n")
    if not rows and not lc_rows:
        import json

        parts.append(f"Unrecognised layout; the file as it is:\n\n```json\n"
                     f"{json.dumps(accuracy, indent=2)[:6000]}\n```\n")
    return "\n".join(parts)


LC_SECTION_HEAD = "### Lane-change prediction that foresees SUMO's drivers"


def lc_prediction_section(calibration: Mapping | None) -> str:
    """Calibration (seeds 101-140), closed-loop per-event metrics and energy (seeds 1-20);
    the oracle has its own section (:mod:`ecolc_eval.report.oracle_report`)."""
    head = LC_SECTION_HEAD + "\n\n"
    if not calibration:
        return head + ("Missing: `results/lc_calibration.json` (`python -m ecolc_eval.studies.calibrate_lc`, "
                       "then `python -m ecolc_eval.studies.lc_closed_loop`).\n")
    cal = calibration
    seeds = lambda xs: f"{xs[0]}-{xs[-1]}" if xs else "-"   # noqa: E731
    parts = [head + (f"Calibration: `{cal.get('command')}` on seeds {seeds(cal['calibration_seeds'])} "
                     f"(fit on {seeds(cal['fit_seeds'])}, held out {seeds(cal['heldout_seeds'])}; volumes "
                     f"1000/1300/1600, MPR 0.5/0.7/0.9), {cal.get('recorded_with')}; objective "
                     f"{cal.get('objective')}; chosen: {cal.get('chosen_by', 'held-out F1')}; wall "
                     f"{fmt_duration((cal.get('wall_time_s') or {}).get('total'))}. The evaluation seeds "
                     f"{seeds(cal['evaluation_seeds'])} are never loaded by it. Fitted: {cal['fitted']}. "
                     f"Default variant (held-out F1): **{cal.get('default_variant')}**.\n")]
    keys = ("in_front_recall", "in_front_precision", "in_front_f1", "median_lead_s", "false_in_front_per_run",
            "cycles_with_cut_in_leader", "true_cut_ins", "predicted_in_front")

    def cells(sc):
        return [_num(sc.get(k), ".2f") if isinstance(sc.get(k), float) else str(sc.get(k, "-")) for k in keys]

    rows = [[variant, split] + cells(sc) for variant, splits in (cal.get("scores") or {}).items()
            for split, sc in splits.items()]
    parts.append("In-front cut-in prediction, open loop (the predictor node's cycle replayed over the "
                 "recorded calibration runs; lead 2-6 s, ±2 s, ±1 cell):\n\n"
                 + md_table(["variant", "split"] + list(keys), rows) + "\n")
    curves = cal.get("threshold_curves") or {}
    crow = []
    for split, cv in curves.items():
        for c in cv.get("paper_threshold", []):
            crow.append([split, "paper", f"threshold {c['threshold']:g}"] + cells(c)[:3])
        for c in cv.get("lc2013_speed_gain", []):
            crow.append([split, "lc2013", f"speed_gain {c['speed_gain']:g} ({c['threshold_s']:.2f} s)"] + cells(c)[:3])
        for c in cv.get("lc2013_min_probability", []):
            crow.append([split, "lc2013", f"min_probability {c['min_probability']:g}"] + cells(c)[:3])
    if crow:
        parts.append("Curves over the decision thresholds (open loop, both splits):\n\n"
                     + md_table(["split", "variant", "threshold", "recall", "precision", "F1"], crow) + "\n")
    closed = cal.get("closed_loop") or {}
    erow, prow = [], []
    for label, run in (closed.get("runs") or {}).items():
        for name, v in (run.get("variants") or {}).items():
            ev = v.get("events")
            if ev:
                prow.append([label, name, f"{seeds(run['seeds'])} ({ev.get('runs')} runs)"] + cells(ev))
            e = (v.get("vs_eco-nolc") or {}).get("energy_road_load_J")
            if e and e.get("n", 0) > 1:
                erow.append([label, name, _num(e["mean"], "+.2f", " %"), _num(e["std"], ".2f"),
                             f"[{e['ci95'][0]:+.2f}, {e['ci95'][1]:+.2f}] %", str(e["n"]),
                             _num(v.get("true_cut_ins_in_front_per_run"), ".2f"), f"`{run.get('command')}`"])
            elif name == "eco-nolc":
                erow.append([label, name, "baseline", "", "", str(v.get("runs_completed")),
                             _num(v.get("true_cut_ins_in_front_per_run"), ".2f"), f"`{run.get('command')}`"])
    for name in ("before_paper", "after_lc2013"):
        sc = closed.get(name)
        if sc:
            prow.append(["before the controller merge", name,
                         f"1-20 ({sc.get('runs')} runs)"] + cells(sc))
    if prow:
        parts.append("Closed loop (eco-lc, 1300 veh/h/lane, 70 % MPR; what the predictor published in the "
                     "runs, scored as above):\n\n"
                     + md_table(["measurement", "variant", "seeds"] + list(keys), prow) + "\n")
    if cal.get("findings"):
        parts.append("Findings:\n\n" + "\n".join(f"- {f}" for f in cal["findings"]) + "\n")
    if erow:
        parts.append("Road-load energy of the CAV against eco-nolc on identical seeds (paired change, "
                     "95 % t interval) and the true cut-ins in front of the CAV per run:\n\n"
                     + md_table(["measurement", "variant", "mean", "std", "95 % CI", "n", "cut-ins/run",
                                 "command"], erow) + "\n")
    return "\n".join(parts)



def _lc_sections() -> list:
    """The lane-change prediction's section and the oracle's (ecolc_eval.report.oracle_report)."""
    from ecolc_eval.report.oracle_report import load_docs, oracle_section

    import json
    from pathlib import Path

    path = Path("results") / "lc_calibration.json"
    calibration = json.loads(path.read_text()) if path.is_file() else None
    return [lc_prediction_section(calibration), oracle_section(load_docs())]


def _worlds_doc() -> Mapping | None:
    """The world study's document (ecolc_eval.studies.world_study), if it was made."""
    import json
    from pathlib import Path

    from ecolc_eval.studies.world_study import DOC_FILE

    path = Path("results") / DOC_FILE
    return json.loads(path.read_text()) if path.is_file() else None


def build_report(docs: Mapping[str, Mapping], info: Mapping, accuracy: Mapping | None = None,
                 accuracy_path: str = "results/accuracy.json",
                 discussion: str = "") -> str:
    """The whole REPORT.md text."""
    from ecolc_eval.report.discussion import differences_section
    from ecolc_eval.report.finding import finding_section

    from ecolc_eval.studies.world_study import section as world_section

    worlds = _worlds_doc()
    parts = [header_section(info, finding_section(docs, worlds)), main_section(docs, accuracy),
             differences_section(docs, info) if not discussion else discussion,
             "## Experiments\n"]
    parts += [experiment_section(doc) for doc in docs.values()]
    parts += ["## Beyond the paper\n",
              "GLOSA (SUMO's device on the CAV) and Krauss appear as peers in (i), (iii) and (iv) "
              "above (comparisons marked *peer*).\n",
              lc_precision_section(docs.get("mpr_sweep")), accuracy_section(accuracy, accuracy_path),
              *_lc_sections(), world_section(worlds)]
    figures = info.get("figures") or []
    if figures:
        parts += ["## Figures\n"] + [f"![{f}]({f})" for f in figures] + [""]
    return "\n".join(parts)
