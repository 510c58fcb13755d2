"""REPORT.md's first paragraph: the finding, in one consistent set of numbers.

Every number comes from the results documents of one ``make reproduce``: the shipped
controller's comparisons (experiment ``shipped_default_100``: eco-nolc vs Krauss, eco-lc
vs eco-nolc on identical seeds) and the paper setting's headline comparisons ((i)
eco-nolc vs Krauss, (iii) eco-lc vs eco-nolc at 1300 veh/h/lane). Each is the mean of
the per-seed relative change with its 95 % CI (Student t, :mod:`ecolc_eval.stats.ci`) and n,
on the paper's measure (raw segment traction) and at equal boundary states (traction
less the kinetic-energy change across the segment).
"""
from __future__ import annotations

from typing import Mapping

from ecolc_eval.report import paper_values
from ecolc_eval.stats.analysis import find_change
from ecolc_eval.stats.ci import interval

SHIPPED = "shipped_default_100"
RAW = "energy_road_load_J"
FAIR = "energy_road_load_dissipated_J"
TRAVEL = "travel_time_s"
INTERVENTIONS = "safety_interventions"


def change_entry(doc: Mapping | None, treatment: str, baseline: str, metric: str,
                 x=None) -> Mapping | None:
    """The per-seed change entry of one comparison (at ``x``, or the only point), if it
    has a mean over at least two pairs."""
    entry = find_change((doc or {}).get("comparisons", []), treatment, baseline, x, metric)
    return entry if entry and entry.get("mean") is not None and entry.get("n", 0) >= 2 else None


def fmt_ci(entry: Mapping | None, signed: bool = True) -> str:
    """``-28.6 % [-32.6, -24.6]`` (mean and 95 % CI of the per-seed change)."""
    if entry is None:
        return "not measured"
    low, high = interval(entry)
    spec = "+.1f" if signed else ".1f"
    return f"{entry['mean']:{spec}} % [{low:{spec}}, {high:{spec}}]"


def interventions_text(doc: Mapping | None, controllers=("eco-nolc", "eco-lc")) -> str:
    """``runs with a safety intervention: eco-nolc 0 of 100, eco-lc 1 of 100``."""
    parts = []
    for point in (doc or {}).get("points", []):
        if point.get("controller") not in controllers:
            continue
        values = (point.get("metrics", {}).get(INTERVENTIONS) or {}).get("values")
        if values:
            parts.append(f"{point['controller']} {sum(1 for v in values if v > 0)} of {len(values)}")
    return ", ".join(parts) if parts else "not measured"


def finding_section(docs: Mapping[str, Mapping], worlds: Mapping | None = None) -> str:
    """The paragraph, or a line saying which results it needs; with the world study's
    document (``results/worlds.json``), its sentence on the ceiling per world."""
    shipped = docs.get(SHIPPED)
    nolc_krauss = change_entry(shipped, "eco-nolc", "krauss", RAW)
    if nolc_krauss is None:
        return (f"**The finding** needs the shipped controller's comparison (experiment "
                f"`{SHIPPED}`), which these results do not hold.\n")
    n = nolc_krauss["n"]
    lc_raw = change_entry(shipped, "eco-lc", "eco-nolc", RAW)
    lc_fair = change_entry(shipped, "eco-lc", "eco-nolc", FAIR)
    verb = "costs" if lc_raw is not None and lc_raw["mean"] > 0 else "changes"
    text = (
        f"**The finding, in one set of numbers** (shipped controller, {n} seed pairs, 1300 "
        f"veh/h/lane, 70 % MPR, experiment `{SHIPPED}`; mean per-seed change with its 95 % CI): "
        f"the speed control without lane-change prediction (eco-nolc) changes the CAV's segment "
        f"traction against Krauss by {fmt_ci(nolc_krauss)} "
        f"({fmt_ci(change_entry(shipped, 'eco-nolc', 'krauss', FAIR))} at equal boundary states) "
        f"at {fmt_ci(change_entry(shipped, 'eco-nolc', 'krauss', TRAVEL))} travel time; "
        f"runs with a safety intervention: {interventions_text(shipped)}. Lane-change prediction "
        f"(eco-lc vs eco-nolc) {verb} {fmt_ci(lc_raw)} ({fmt_ci(lc_fair)} at equal boundary "
        f"states), where the paper reports {paper_values.VOLUME_1300_PCT.text}.")
    i_doc, iii_doc = docs.get("speed_control_vs_krauss"), docs.get("volume_sweep")
    i_entry = change_entry(i_doc, "eco-nolc", "krauss", RAW)
    iii_entry = change_entry(iii_doc, "eco-lc", "eco-nolc", RAW, x=1300.0)
    if i_entry is not None or iii_entry is not None:
        text += (
            f" With the paper's controller and lane-change model (the paper setting), eco-nolc "
            f"vs Krauss is {fmt_ci(i_entry)} (n = {i_entry['n'] if i_entry else 0}; the paper "
            f"{paper_values.SPEED_CONTROL_VS_KRAUSS_PCT.text}) and eco-lc vs eco-nolc at 1300 "
            f"veh/h/lane {fmt_ci(iii_entry)} (n = {iii_entry['n'] if iii_entry else 0}).")
    if worlds:
        from ecolc_eval.studies.world_study import summary_sentence
        text += summary_sentence(worlds)
    return text + "\n"
