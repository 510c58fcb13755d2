"""The report's "where ours differ" section, computed from the same runs.

Measured indicators (nothing here is typed in by hand):

* whether the paper's value lies in our 95 % confidence interval of the mean change
  (Student t over the seed pairs);
* how often the LC prediction changes the CAV's energy at all (pairs with |change|
  below :data:`NEGLIGIBLE_PCT`);
* lane changes in front of the CAV per controller (the speed controllers leave larger
  gaps, which invite cut-ins) and the change split by whether the baseline run saw any;
* travel time and stops of the speed controller against Krauss (a saving bought with
  time or with fewer stops);
* repeatability: recorded (vi) against unrecorded (iii) runs of the same configuration;
* predicted vs true cut-ins in front of the CAV in the recorded runs of (vi);
* how often GLOSA drives exactly like Krauss;
* how closely the battery model follows the road-load model.

The closing list names modelling choices that differ from the paper by construction;
they are stated as causes to check, not as measured effects.
"""
from __future__ import annotations

import math
from typing import Mapping

from ecolc_eval.report import paper_values
from ecolc_eval.stats.analysis import find_change, find_point
from ecolc_eval.stats.ci import interval as ci_interval
from ecolc_eval.stats.ci import mean_std

NEGLIGIBLE_PCT = 0.5
ENERGY, BATTERY, TRAVEL = "energy_road_load_J", "energy_battery_consumed_J", "travel_time_s"
LC_FRONT = "lane_changes_in_front"


def _verdict(name: str, entry: Mapping | None, value: paper_values.PaperValue) -> str | None:
    interval = ci_interval(entry or {})
    if interval is None:
        return None
    lo, hi = interval
    inside = lo <= value.value <= hi
    return (f"- {name}: paper {value.text}; ours {entry['mean']:+.1f} % with 95 % CI "
            f"[{lo:+.2f}, {hi:+.2f}] % (n={entry['n']}): the paper's value is "
            f"**{'inside' if inside else 'outside'}** our interval.")


def _pairs(doc: Mapping | None, treatment: str, baseline: str) -> list[tuple[float, int, object]]:
    """(energy change %, seed, x) of every pair of one comparison in ``doc``."""
    out = []
    for row in (doc or {}).get("comparisons", []):
        if (row["treatment"], row["baseline"]) != (treatment, baseline):
            continue
        entry = row["metrics"].get(ENERGY) or {}
        out += [(c, s, row["x"]) for c, s in zip(entry.get("change_pct", []), entry.get("seeds", []))]
    return out


def _seed_value(doc: Mapping, controller: str, x, seed: int, metric: str):
    point = find_point(doc["points"], controller, x)   # x None: the controller's first point
    entry = (point or {}).get("metrics", {}).get(metric) or {}
    return dict(zip(entry.get("seeds", []), entry.get("values", []))).get(seed)


def lc_effect_lines(docs: Mapping[str, Mapping]) -> list[str]:
    lines = []
    for name in ("lc_threshold_sweep", "volume_sweep", "mpr_sweep"):
        doc = docs.get(name)
        pairs = _pairs(doc, "eco-lc", "eco-nolc")
        if not pairs:
            continue
        small = sum(abs(c) < NEGLIGIBLE_PCT for c, _, _ in pairs)
        seen, none, some = set(), [], []
        for change, seed, x in pairs:
            front = _seed_value(doc, "eco-nolc", None if name == "lc_threshold_sweep" else x, seed,
                                LC_FRONT)
            if front is None or (x, seed) in seen:
                continue
            seen.add((x, seed))
            (some if front > 0 else none).append(change)
        split = ""
        if some and none:
            split = (f"; pairs whose baseline run had lane changes in front of the CAV: "
                     f"{_fmt(mean_std(some))}, pairs without: {_fmt(mean_std(none))}")
        elif some:
            split = "; every baseline run had at least one lane change in front of the CAV"
        lines.append(f"- ({doc['roman']}) LC prediction vs none: {small} of {len(pairs)} seed pairs "
                     f"differ by less than {NEGLIGIBLE_PCT} % in energy{split}.")
    return lines


def _fmt(entry: Mapping) -> str:
    if entry.get("mean") is None:
        return "none"
    return f"{entry['mean']:+.1f} ± {entry['std']:.1f} % (n={entry['n']})"


def speed_control_lines(doc: Mapping | None) -> list[str]:
    if not doc:
        return []
    lines = []
    travel = find_change(doc["comparisons"], "eco-nolc", "krauss", metric=TRAVEL)
    energy = find_change(doc["comparisons"], "eco-nolc", "krauss")
    battery = find_change(doc["comparisons"], "eco-nolc", "krauss", metric=BATTERY)
    if travel and travel.get("mean") is not None:
        lines.append(f"- (i) eco-nolc vs Krauss: travel time {travel['mean']:+.1f} ± "
                     f"{travel['std']:.1f} % alongside the energy change "
                     f"{energy['mean']:+.1f} % (road load) / "
                     f"{(battery or {}).get('mean', math.nan):+.1f} % (battery model).")
    stats = {c: (find_point(doc["points"], c) or {}).get("metrics", {}) for c in ("krauss", "eco-nolc")}
    stops = {c: m.get("stops", {}).get("mean") for c, m in stats.items()}
    fronts = {c: m.get(LC_FRONT, {}).get("mean") for c, m in stats.items()}
    if None not in stops.values():
        lines.append(f"- (i) stops per run: Krauss {stops['krauss']:.2f}, eco-nolc "
                     f"{stops['eco-nolc']:.2f}; lane changes in front of the CAV: Krauss "
                     f"{fronts['krauss']:.2f}, eco-nolc {fronts['eco-nolc']:.2f} (the MPC's larger "
                     f"gaps invite cut-ins).")
    return lines


def model_agreement_lines(docs: Mapping[str, Mapping]) -> list[str]:
    """How far the battery model is an independent check of the road-load energy."""
    ratios = []
    for doc in docs.values():
        for point in doc.get("points", []):
            a, b = point["metrics"].get(ENERGY) or {}, point["metrics"].get(BATTERY) or {}
            by_seed = dict(zip(a.get("seeds", []), a.get("values", [])))
            ratios += [v / by_seed[s] for s, v in zip(b.get("seeds", []), b.get("values", []))
                       if by_seed.get(s)]
    if not ratios:
        return []
    return [f"- SUMO's battery model consumed {min(ratios):.4f}-{max(ratios):.4f} times the "
            f"road-load energy in every run ({len(ratios)} run values): it follows the road-load "
            f"model almost exactly (consumption = traction / propulsion efficiency), so it confirms "
            f"the bookkeeping but is no independent check of the differences between controllers."]


def peer_lines(doc: Mapping | None) -> list[str]:
    """How often GLOSA drove exactly like Krauss (it adapts only a CAV that is free)."""
    pairs = _pairs(doc, "glosa", "krauss")
    if not pairs:
        return []
    same = sum(abs(c) < 0.1 for c, _, _ in pairs)
    return [f"- ({doc['roman']}) GLOSA used the same energy as Krauss (within 0.1 %) in {same} of "
            f"{len(pairs)} seed pairs (likely cause, not measured: in a platoon the CAV is bound "
            f"by its leader whatever speed GLOSA advises)."]


def repeatability_lines(docs: Mapping[str, Mapping]) -> list[str]:
    """Recorded (vi) runs against the unrecorded (iii) runs of the same configuration.

    They differ only in the recorder, which must not change a lockstep run: any energy
    difference measures how repeatable a run is (or a code change during the sweep).
    """
    recorded, plain = docs.get("trajectory"), docs.get("volume_sweep")
    if not recorded or not plain:
        return []
    diffs = []
    for controller in ("eco-lc", "eco-nolc"):
        a = _metric_by_seed(find_point(recorded["points"], controller), ENERGY)
        b = _metric_by_seed(find_point(plain["points"], controller, 1300.0), ENERGY)
        diffs += [(controller, s, 100.0 * (a[s] / b[s] - 1.0)) for s in a if s in b and b[s]]
    if not diffs:
        return []
    worst = max(diffs, key=lambda d: abs(d[2]))
    same = sum(abs(d) < 0.01 for _, _, d in diffs)
    verdict = ("repeatable" if abs(worst[2]) < 0.01 else
               f"**not repeatable**: the largest difference is {worst[2]:+.2f} % ({worst[0]}, "
               f"seed {worst[1]}); a run's result then depends on more than its configuration "
               f"(machine load in lockstep, or a code change during the sweep)")
    return [f"- Repeatability: the recorded (vi) runs and the unrecorded (iii) runs of the same "
            f"configuration (1300 veh/h/lane) agree within 0.01 % in energy in {same} of "
            f"{len(diffs)} cases: {verdict}."]


def _metric_by_seed(point: Mapping | None, metric: str) -> dict:
    entry = ((point or {}).get("metrics") or {}).get(metric) or {}
    return dict(zip(entry.get("seeds", []), entry.get("values", [])))


def cut_in_lines(doc: Mapping | None) -> list[str]:
    """Predicted vs true cut-ins in front of the CAV in the recorded runs."""
    totals = ((doc or {}).get("cut_in_prediction") or {}).get("eco-lc")
    if not totals or "true_cut_ins" not in totals:
        return []
    return [f"- (vi) In the {totals['runs']} recorded eco-lc runs, {totals['true_cut_ins']} vehicles "
            f"cut in between the CAV and its leader (ground truth); the LC prediction anticipated "
            f"{totals['anticipated']} of them (a predicted lane change in front of the CAV within "
            f"2 s of the true time, issued up to 6 s before). It predicted "
            f"{totals['predicted_lane_changes']} lane changes in its {totals['prediction_cycles']} "
            f"cycles, {totals['predicted_in_front']} of them in front of the CAV, and handed the "
            f"MPC a predicted cut-in as leader in {totals['cut_in_planned_cycles']} cycles."] + \
        _without_cut_in_lines(doc)


def _without_cut_in_lines(doc: Mapping) -> list[str]:
    """The energy change of recorded eco-lc runs in which no predicted cut-in reached the MPC."""
    change = find_change(doc.get("comparisons", []), "eco-lc", "eco-nolc") or {}
    by_seed = dict(zip(change.get("seeds", []), change.get("change_pct", [])))
    quiet = [by_seed[r["seed"]] for r in doc.get("runs", []) if r["controller"] == "eco-lc"
             and (r.get("cut_in_scores") or {}).get("cut_in_planned_cycles") == 0
             and r["seed"] in by_seed]
    if not quiet:
        return []
    return [f"- (vi) In the {len(quiet)} recorded seed pair(s) where no predicted cut-in reached "
            f"the MPC, eco-lc still changed the energy by "
            f"{', '.join(f'{c:+.2f} %' for c in quiet)} against eco-nolc: there the LC model acts "
            f"only through the modified PW cell speeds that move the predicted leader."]


def verdict_lines(docs: Mapping[str, Mapping]) -> list[str]:
    checks = []
    d1, d3 = docs.get("speed_control_vs_krauss"), docs.get("volume_sweep")
    if d1:
        checks.append(_verdict("(i) speed control vs Krauss", find_change(d1["comparisons"], "eco-nolc",
                                                                          "krauss"),
                               paper_values.SPEED_CONTROL_VS_KRAUSS_PCT))
    if d3:
        checks.append(_verdict("(iii) eco-lc vs eco-nolc at 1300 veh/h/lane",
                               find_change(d3["comparisons"], "eco-lc", "eco-nolc", 1300.0),
                               paper_values.VOLUME_1300_PCT))
    d5 = docs.get("travel_time")
    if d5:
        pooled = [c for row in d5.get("comparisons", [])
                  if (row["treatment"], row["baseline"]) == ("eco-lc", "eco-nolc")
                  for c in (row["metrics"].get(TRAVEL) or {}).get("change_pct", [])]
        checks.append(_verdict("(v) travel time, all volumes' seed pairs pooled", mean_std(pooled),
                               paper_values.TRAVEL_TIME_PCT))
    return [c for c in checks if c]


#: Differences by construction (our decisions, docs/method.md, and what the paper does not give).
KNOWN_DIFFERENCES = (
    "The paper's scenarios (seeds, exact flow sets, slow-vehicle share and speed) are not "
    "published: ours are drawn from `scenarios/default.yaml` (15 % slow vehicles of 8 m/s in "
    "lane 0, departures over 50 s), so the number and place of cut-ins in front of the CAV differ.",
    "The CAV is the last connected vehicle of lane 1 for every MPR; the paper keeps the same CV as "
    "target for consecutive MPR pairs, so its MPR curve compares partly identical platoons.",
    "Parameters the paper leaves open were chosen or calibrated by us (PW c0² and τ, C_D 0.30 and "
    "A_f 2.3 m² in the energy model, UKF noise), and SUMO 1.28 with "
    "LC2013 decides when the human-driven vehicles change lanes.",
    "The paper shows one favourable scenario (22 % benefit) for its trajectory figure; ours is seed 1, "
    "not selected for its result.",
    "QUICK mode has 3 seeds per point: the intervals above are wide and a single cut-in can decide "
    "a point's mean.",
)


def differences_section(docs: Mapping[str, Mapping], info: Mapping) -> str:
    """Markdown section: measured indicators, then the differences by construction."""
    lines = ["## Where ours differ, and why (measured on these runs)", ""]
    measured = repeatability_lines(docs) + verdict_lines(docs) + lc_effect_lines(docs) + \
        cut_in_lines(docs.get("trajectory")) + \
        speed_control_lines(docs.get("speed_control_vs_krauss")) + \
        peer_lines(docs.get("volume_sweep") or docs.get("speed_control_vs_krauss")) + \
        model_agreement_lines(docs)
    lines += measured or ["- No comparison had two or more seed pairs."]
    lines += ["", "Differences by construction (causes to check, not measured effects):", ""]
    lines += [f"- {text}" for text in KNOWN_DIFFERENCES if info.get("quick") or "QUICK" not in text]
    return "\n".join(lines) + "\n"
