"""Energy vs travel time over a controller parameter (the MPC's pace weight): a Pareto table.

    python -m ecolc_eval.sweep experiments/pace_pareto.yaml --output OUT.json
    python -m ecolc_eval.studies.pareto OUT.json --out results/pace_pareto [--param mpc.pace_weight]

Reads a sweep's outcomes (``--output`` of :mod:`ecolc_eval.sweep`), groups the MPC runs by
controller and by the value of ``ControllerNode.<param>``, and pairs each run with the
Krauss (and GLOSA) run of the same seed: relative change ``100 (run / baseline - 1)`` per
seed of road-load energy, SUMO's MMPEVEM energy, the petrol car's fuel, the energy per
metre of all vehicles on the segment and the travel time, as mean with a 95 % confidence
interval (Student t, n seeds), plus the lane changes in front of the CAV per run and,
for eco-lc, the change against eco-nolc at the same parameter value.
Writes ``OUT.json`` and ``OUT.png`` (energy vs travel time, both relative to Krauss,
one line per controller over the parameter, Krauss and GLOSA as points).
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Mapping, Sequence

from ecolc_eval.stats.ci import half_width, mean_std

METRICS = ("energy_road_load_J", "energy_road_load_dissipated_J", "energy_mmpevem_J", "fuel_hbefa4_petrol_g",
           "energy_all_road_load_J_per_m", "travel_time_s")
BASELINES = ("krauss", "glosa")
DEFAULT_PARAM = "mpc.pace_weight"   # the parameter of the Pareto and tuning studies


def ci95(values: Sequence[float]) -> dict:
    """Mean, sample std, n and ``ci95``, the half-width of the 95 % CI (Student t; None
    below two values)."""
    entry = mean_std(values)
    return {**entry, "ci95": half_width(entry["std"], entry["n"]) if entry["n"] > 1 else None}


def _ok(outcome: Mapping) -> bool:
    m = outcome.get("metrics") or {}
    return outcome.get("status") == "ok" and bool(m.get("segment_completed")) \
        and m.get("travel_time_s") is not None


def shipped_default(param: str) -> float | None:
    """The controller's shipped value of ``param`` (``mpc.<field>`` of ``MpcParams``), else None.

    A run that does not set the parameter ran with this value, so it is grouped with the
    runs that set it explicitly (one cache entry serves both a defaults sweep and this one).
    """
    head, _, field = param.partition(".")
    if head != "mpc" or not field:
        return None
    from ecolc_controller.mpc_params import MpcParams

    value = getattr(MpcParams(), field, None)
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) \
        else None


def summarise(outcomes: Sequence[Mapping], param: str = "mpc.pace_weight") -> dict:
    """Points per (controller, parameter value) with paired changes vs each baseline.

    An MPC run without ``ControllerNode.<param>`` counts at the shipped default
    (:func:`shipped_default`); the point's ``default`` flag marks it.
    """
    default = shipped_default(param)
    base: dict[str, dict[int, Mapping]] = {b: {} for b in BASELINES}
    groups: dict[tuple, dict[int, Mapping]] = {}
    for o in outcomes:
        if not _ok(o):
            continue
        c = o["config"]
        ctrl, seed = c["controller"], int(c["seed"])
        if ctrl in BASELINES:
            base[ctrl].setdefault(seed, o["metrics"])
            continue
        value = ((c.get("node_params") or {}).get("ControllerNode") or {}).get(param, default)
        groups.setdefault((ctrl, value), {})[seed] = o["metrics"]
    points = []
    for label, runs in [((b, None), base[b]) for b in BASELINES if base[b]] + sorted(
            groups.items(), key=lambda kv: (kv[0][0], -1 if kv[0][1] is None else kv[0][1])):
        ctrl, value = label
        point: dict[str, Any] = {"controller": ctrl, param: value, "n_runs": len(runs),
                                 "seeds": sorted(runs),
                                 "default": ctrl not in BASELINES and value is not None
                                 and value == default}
        for metric in METRICS + ("lane_changes_in_front",):
            vals = [m[metric] for m in runs.values() if m.get(metric) is not None]
            point[metric] = ci95(vals)
        for b in BASELINES:
            if ctrl == b:
                continue
            for metric in METRICS:
                pct = [100.0 * (m[metric] / base[b][s][metric] - 1.0) for s, m in runs.items()
                       if s in base[b] and m.get(metric) not in (None, 0)
                       and base[b][s].get(metric) not in (None, 0)]
                point[f"{metric}_vs_{b}_pct"] = ci95(pct)
        if ctrl == "eco-lc" and ("eco-nolc", value) in groups:   # the LC prediction's effect
            ref = groups[("eco-nolc", value)]
            for metric in METRICS:
                pct = [100.0 * (m[metric] / ref[s][metric] - 1.0) for s, m in runs.items()
                       if s in ref and m.get(metric) not in (None, 0)
                       and ref[s].get(metric) not in (None, 0)]
                point[f"{metric}_vs_eco-nolc_pct"] = ci95(pct)
        points.append(point)
    return {"param": param, "points": points}


def _fmt(entry: Mapping | None, digits: int = 1) -> str:
    if not entry or entry.get("mean") is None:
        return "-"
    half = entry.get("ci95")
    if half is None:
        return f"{entry['mean']:+.{digits}f} (n={entry['n']})"
    return f"{entry['mean']:+.{digits}f} [{entry['mean'] - half:+.{digits}f}, " \
           f"{entry['mean'] + half:+.{digits}f}] (n={entry['n']})"


def markdown(doc: Mapping) -> str:
    """A table: one row per point, changes vs Krauss with 95 % CIs."""
    param = doc["param"]
    head = ["controller", param, "road-load energy vs Krauss [%]",
            "at equal boundary states vs Krauss [%]", "travel time vs Krauss [%]",
            "MMPEVEM vs Krauss [%]", "petrol fuel vs Krauss [%]", "all vehicles J/m vs Krauss [%]",
            "energy vs GLOSA [%]", "travel time vs GLOSA [%]", "cut-ins in front per run",
            "eco-lc vs eco-nolc energy [%]", "eco-lc vs eco-nolc at equal boundary states [%]"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for p in doc["points"]:
        cut = p.get("lane_changes_in_front") or {}
        cut_text = "-" if cut.get("mean") is None else f"{cut['mean']:.2f} ± {cut['std']:.2f}"
        lines.append("| " + " | ".join([
            p["controller"], "-" if p.get(param) is None
            else f"{p[param]:g}" + (" (default)" if p.get("default") else ""),
            _fmt(p.get("energy_road_load_J_vs_krauss_pct")),
            _fmt(p.get("energy_road_load_dissipated_J_vs_krauss_pct")), _fmt(p.get("travel_time_s_vs_krauss_pct")),
            _fmt(p.get("energy_mmpevem_J_vs_krauss_pct")), _fmt(p.get("fuel_hbefa4_petrol_g_vs_krauss_pct")),
            _fmt(p.get("energy_all_road_load_J_per_m_vs_krauss_pct")),
            _fmt(p.get("energy_road_load_J_vs_glosa_pct")), _fmt(p.get("travel_time_s_vs_glosa_pct")),
            cut_text, _fmt(p.get("energy_road_load_J_vs_eco-nolc_pct")),
            _fmt(p.get("energy_road_load_dissipated_J_vs_eco-nolc_pct"))]) + " |")
    return "\n".join(lines) + "\n"


def figure(doc: Mapping, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    from ecolc_eval.report.figures import CONTROLLER_COLORS, CONTROLLER_NAMES

    param = doc["param"]
    fig = Figure(figsize=(6.4, 4.6))
    ax = fig.add_subplot(1, 1, 1)
    by_ctrl: dict[str, list] = {}
    for p in doc["points"]:
        by_ctrl.setdefault(p["controller"], []).append(p)
    for ctrl, pts in by_ctrl.items():
        color = CONTROLLER_COLORS.get(ctrl, "k")
        if ctrl == "krauss":
            ax.plot([0.0], [0.0], marker="s", color=color, linestyle="none", markersize=8,
                    label=CONTROLLER_NAMES.get(ctrl, ctrl))
            continue
        xs, ys, xe, ye = [], [], [], []
        for p in pts:
            e, t = p.get("energy_road_load_J_vs_krauss_pct"), p.get("travel_time_s_vs_krauss_pct")
            if not e or e.get("mean") is None or not t or t.get("mean") is None:
                continue
            xs.append(t["mean"])
            ys.append(e["mean"])
            xe.append(t.get("ci95") or 0.0)
            ye.append(e.get("ci95") or 0.0)
            if p.get(param) is not None:
                ax.annotate(f"{p[param]:g}" + (" (default)" if p.get("default") else ""),
                            (t["mean"], e["mean"]), textcoords="offset points",
                            xytext=(5, 4), fontsize=7, color=color)
            if p.get("default"):   # the shipped value: a ring around its point
                ax.plot([t["mean"]], [e["mean"]], marker="o", markersize=13, mfc="none",
                        color=color, linestyle="none")
        marker = "D" if ctrl == "glosa" else "o"
        ax.errorbar(xs, ys, xerr=xe, yerr=ye, color=color, marker=marker, capsize=3,
                    linestyle="-" if ctrl not in BASELINES else "none",
                    label=CONTROLLER_NAMES.get(ctrl, ctrl))
    ax.axvline(3.0, color="0.5", linestyle=":", linewidth=1)
    ax.axhline(-10.0, color="0.5", linestyle=":", linewidth=1)
    ax.set_xlabel("travel time vs Krauss [%] (per-seed pairs, 95 % CI)")
    ax.set_ylabel("road-load energy vs Krauss [%]")
    ax.set_title(f"energy vs travel time over {param} (labels); dotted: +3 % / -10 % targets",
                 fontsize=8)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    return path


def write_outputs(doc: Mapping, stem: Path) -> Path:
    """``<stem>.json``, ``.md`` and ``.png`` of a summary; returns the figure's path."""
    from ecolc_eval.runner.metrics import write_json_atomic

    stem.parent.mkdir(parents=True, exist_ok=True)
    write_json_atomic(stem.with_suffix(".json"), doc)
    stem.with_suffix(".md").write_text(markdown(doc))
    return figure(doc, stem.with_suffix(".png"))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("outcomes", type=Path, nargs="+", help="sweep --output JSON file(s)")
    parser.add_argument("--out", type=Path, required=True, help="output stem (writes .json, .png, .md)")
    parser.add_argument("--param", default=DEFAULT_PARAM)
    args = parser.parse_args(argv)
    outcomes = []
    for f in args.outcomes:
        try:
            outcomes += json.loads(f.read_text())
        except (OSError, ValueError) as exc:
            print(f"error: {f}: {exc}", file=sys.stderr)
            return 2
    doc = summarise(outcomes, args.param)
    doc["sources"] = [str(f) for f in args.outcomes]
    write_outputs(doc, args.out)
    print(markdown(doc))
    return 0


if __name__ == "__main__":
    sys.exit(main())
