"""PNG figures of the experiments in the style of the paper's (matplotlib, Agg, no pyplot).

Every function takes an experiment's results document (the content of
``results/<experiment>.json``, see :mod:`ecolc_eval.reproduce`) and writes one PNG:
bars or lines of means with the seeds' standard deviation as error bars, the energy
benefit in % (positive = the treatment uses less energy, the paper's convention in its
figures), travel time per volume, the CAV's trajectory and speed with the lane
changes in front of it marked, and the time-space diagram of experiment (vi)'s runs.
:func:`render` draws all figures of one experiment.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import matplotlib

matplotlib.use("Agg")   # files only; harmless if a backend was chosen already
from matplotlib.figure import Figure  # noqa: E402  (after the backend choice)

from ecolc_eval.stats.analysis import x_sort_key, x_text  # noqa: E402

#: One colour per controller, the same in every figure.
CONTROLLER_COLORS = {"krauss": "tab:blue", "eco-nolc": "tab:orange", "eco-lc": "tab:green",
                     "glosa": "tab:purple"}
CONTROLLER_NAMES = {"krauss": "Krauss (SUMO)", "eco-nolc": "speed control, no LC prediction",
                    "eco-lc": "speed control + LC prediction", "glosa": "GLOSA (SUMO)"}
DPI = 120
#: Controllers drawn dashed in the trajectory figure (the reference runs).
BASELINES = ("eco-nolc", "krauss")
ENERGY_METRIC = "energy_road_load_J"


def _color(controller: str) -> str:
    return CONTROLLER_COLORS.get(controller, "tab:gray")


def _name(controller: str) -> str:
    return CONTROLLER_NAMES.get(controller, controller)


def _save(fig: Figure, path: Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=DPI)
    return path


def _x_text(doc: Mapping, x: Any) -> str:
    return x_text(x, float(doc.get("x_scale", 1.0)))


def _sorted_x(values: Sequence[Any]) -> list:
    return sorted({v for v in values if v is not None}, key=x_sort_key)


def _stat(entry: Mapping | None, scale: float = 1.0) -> tuple[float, float]:
    """(mean, std) × scale of a statistics entry; NaN when it has no values."""
    if not entry or entry.get("mean") is None:
        return math.nan, math.nan
    return entry["mean"] * scale, (entry.get("std") or 0.0) * abs(scale)


def _change(doc: Mapping, treatment: str, baseline: str, x: Any, metric: str) -> Mapping | None:
    for row in doc.get("comparisons", []):
        if (row["treatment"], row["baseline"]) == (treatment, baseline) and row["x"] == x:
            return row["metrics"].get(metric)
    return None


def _point(doc: Mapping, controller: str, x: Any) -> Mapping | None:
    for point in doc.get("points", []):
        if point["controller"] == controller and point["x"] == x:
            return point
    return None


def _metric(point: Mapping | None, metric: str) -> Mapping | None:
    return None if point is None else point["metrics"].get(metric)


def energy_per_seed(doc: Mapping, path: Path, metric: str = ENERGY_METRIC) -> Path:
    """Experiment (i): the CAV's energy per seed for each controller, and the mean ± std."""
    points = doc["points"]
    controllers = [p["controller"] for p in points]
    seeds = sorted({s for p in points for s in p["metrics"].get(metric, {}).get("seeds", [])})
    fig = Figure(figsize=(max(6.0, 0.45 * len(seeds) * len(controllers) / 2 + 3), 4.0))
    ax = fig.add_subplot()
    width = 0.8 / max(len(controllers), 1)
    for i, point in enumerate(points):
        entry = point["metrics"].get(metric, {"seeds": [], "values": []})
        by_seed = dict(zip(entry["seeds"], entry["values"]))
        xs = [j + (i - (len(points) - 1) / 2) * width for j in range(len(seeds))]
        ax.bar(xs, [by_seed.get(s, math.nan) / 1e3 for s in seeds], width,
               color=_color(point["controller"]), label=_name(point["controller"]))
        mean, std = _stat(entry, 1e-3)
        ax.bar(len(seeds) + 0.5 + (i - (len(points) - 1) / 2) * width, mean, width, yerr=std,
               capsize=3, color=_color(point["controller"]), edgecolor="black")
    ax.set_xticks(list(range(len(seeds))) + [len(seeds) + 0.5])
    ax.set_xticklabels([str(s) for s in seeds] + ["mean"])
    ax.set_xlabel("scenario (seed)")
    ax.set_ylabel("CAV energy over 700 m [kJ]")
    change = _change(doc, controllers[0], "krauss", None, metric) if "krauss" in controllers else None
    title = doc.get("title", "")
    if change and change.get("mean") is not None:
        title += f"\n{controllers[0]} vs krauss: {change['mean']:+.1f} ± {change['std']:.1f} % " \
                 f"(n={change['n']})"
    ax.set_title(title, fontsize=9)
    ax.set_ylim(0.0, ax.get_ylim()[1] * 1.2)   # room for the legend above the bars
    ax.legend(fontsize=8, loc="upper left", ncol=len(points))
    ax.grid(axis="y", alpha=0.3)
    return _save(fig, path)


def benefit_vs_x(doc: Mapping, path: Path, treatment: str = "eco-lc",
                 baseline: str = "eco-nolc", metric: str = ENERGY_METRIC,
                 annotate_energy: bool = False) -> Path:
    """Experiments (ii)-(iv): energy benefit [%] of ``treatment`` over ``baseline`` per x
    (bars: mean over seed pairs, error bars: their std). ``annotate_energy`` writes the
    treatment's mean energy [J] on each bar (the paper's MPR figure)."""
    xs = _sorted_x([r["x"] for r in doc.get("comparisons", [])
                    if (r["treatment"], r["baseline"]) == (treatment, baseline)])
    benefits = [_stat(_change(doc, treatment, baseline, x, metric), -1.0) for x in xs]
    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot()
    positions = list(range(len(xs)))
    ax.bar(positions, [b[0] for b in benefits], 0.6, yerr=[b[1] for b in benefits], capsize=4,
           color=_color(treatment), edgecolor="black")
    ax.axhline(0.0, color="black", linewidth=0.8)
    if annotate_energy:
        for pos, x, (mean, std) in zip(positions, xs, benefits):
            energy, _ = _stat(_metric(_point(doc, treatment, x), metric))
            if not math.isnan(energy) and not math.isnan(mean):
                # above the error bar of a positive bar, above the zero line of a negative one
                ax.annotate(f"{energy:,.0f} J", (pos, mean + std if mean >= 0 else 0.0),
                            textcoords="offset points", xytext=(0, 4), ha="center", fontsize=7)
    ax.set_xticks(positions)
    ax.set_xticklabels([_x_text(doc, x) for x in xs])
    ax.set_xlabel(doc.get("x_label", "x"))
    ax.set_ylabel(f"energy benefit of {treatment} over {baseline} [%]")
    n = sorted({(_change(doc, treatment, baseline, x, metric) or {}).get("n", 0) for x in xs})
    n_text = f"{n[0]}" if len(n) == 1 else f"{n[0]}-{n[-1]}" if n else "0"
    ax.set_title(f"{doc.get('title', '')}\n(mean ± std over n = {n_text} seed pairs)", fontsize=9)
    ax.grid(axis="y", alpha=0.3)
    return _save(fig, path)


def metric_by_controller(doc: Mapping, path: Path, metric: str = ENERGY_METRIC,
                         scale: float = 1e-3, ylabel: str = "CAV energy over 700 m [kJ]") -> Path:
    """Every controller's mean ``metric`` (± std) against x; a controller run without the
    x parameter (eco-nolc in the threshold sweep) is a horizontal line with its band."""
    points = doc.get("points", [])
    xs = _sorted_x([p["x"] for p in points])
    positions = {x: i for i, x in enumerate(xs)}
    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot()
    controllers = list(dict.fromkeys(p["controller"] for p in points))
    for k, controller in enumerate(controllers):
        own = [p for p in points if p["controller"] == controller]
        if len(own) == 1 and own[0]["x"] is None:
            mean, std = _stat(_metric(own[0], metric), scale)
            ax.axhline(mean, color=_color(controller), label=_name(controller))
            ax.axhspan(mean - std, mean + std, color=_color(controller), alpha=0.15)
            continue
        own = sorted((p for p in own if p["x"] is not None), key=lambda p: x_sort_key(p["x"]))
        stats = [_stat(_metric(p, metric), scale) for p in own]
        offset = (k - (len(controllers) - 1) / 2) * 0.06
        ax.errorbar([positions[p["x"]] + offset for p in own], [s[0] for s in stats],
                    yerr=[s[1] for s in stats], marker="o", capsize=3, color=_color(controller),
                    label=_name(controller))
    ax.set_xticks(list(positions.values()))
    ax.set_xticklabels([_x_text(doc, x) for x in xs])
    ax.set_xlabel(doc.get("x_label", "x"))
    ax.set_ylabel(ylabel)
    ax.set_title(doc.get("title", ""), fontsize=9)
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    return _save(fig, path)


def travel_time_per_x(doc: Mapping, path: Path, treatment: str = "eco-lc",
                      baseline: str = "eco-nolc") -> Path:
    """Experiment (v): travel time of baseline and treatment per x (mean ± std), with the
    mean per-seed change [%] written above each pair."""
    xs = _sorted_x([p["x"] for p in doc.get("points", [])])
    fig = Figure(figsize=(6.4, 4.0))
    ax = fig.add_subplot()
    width = 0.38
    tops = []
    for k, controller in enumerate((baseline, treatment)):
        stats = [_stat(_metric(_point(doc, controller, x), "travel_time_s")) for x in xs]
        ax.bar([i + (k - 0.5) * width for i in range(len(xs))], [s[0] for s in stats], width,
               yerr=[s[1] for s in stats], capsize=3, color=_color(controller),
               label=_name(controller))
        tops.append([s[0] + s[1] for s in stats])
    for i, x in enumerate(xs):
        change = _change(doc, treatment, baseline, x, "travel_time_s")
        top = max((t[i] for t in tops if not math.isnan(t[i])), default=math.nan)
        if change and change.get("mean") is not None and not math.isnan(top):
            ax.annotate(f"{change['mean']:+.1f} %", (i, top), textcoords="offset points",
                        xytext=(0, 4), ha="center", fontsize=8)
    ax.set_xticks(list(range(len(xs))))
    ax.set_xticklabels([_x_text(doc, x) for x in xs])
    ax.set_xlabel(doc.get("x_label", "x"))
    ax.set_ylabel("CAV travel time over 700 m [s]")
    ax.set_title(doc.get("title", ""), fontsize=9)
    highest = max((v for t in tops for v in t if not math.isnan(v)), default=math.nan)
    if not math.isnan(highest):
        ax.set_ylim(0.0, 1.25 * highest)   # room for the labels and the legend
    ax.legend(fontsize=8, loc="upper center", ncol=2)
    ax.grid(axis="y", alpha=0.3)
    return _save(fig, path)


def trajectory_and_speed(doc: Mapping, path: Path) -> Path:
    """Experiment (vi): (a) position and (b) speed of the CAV against time per run with a
    track (baselines dashed), the true lane changes in front of the CAV as vertical lines (the run's
    colour, dotted), the predicted ones as triangles at their predicted time and, in (a), the
    red/yellow periods at the stop line."""
    fig = Figure(figsize=(11.0, 4.2))
    ax_x, ax_v = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    stop_line = None
    runs = [r for r in doc.get("runs", []) if (r.get("track") or {}).get("time_s")]
    for run in runs:
        track, color = run["track"], _color(run["controller"])
        label = _name(run["controller"])
        if run.get(ENERGY_METRIC) is not None:
            label += f" ({run[ENERGY_METRIC] / 1e3:.1f} kJ)"
        style = "--" if run["controller"] in BASELINES else "-"   # visible where they overlap
        ax_x.plot(track["time_s"], track["position_m"], color=color, linestyle=style, label=label)
        ax_v.plot(track["time_s"], track["speed_mps"], color=color, linestyle=style, label=label)
        for i, cut_in in enumerate(run.get("cut_ins", [])):
            for ax in (ax_x, ax_v):
                ax.axvline(cut_in["time_s"], color=color, linestyle=":", linewidth=1.0, alpha=0.8,
                           label=f"lane change in front ({run['controller']})"
                           if i == 0 and ax is ax_v else None)
        predicted = sorted({round(p[1], 1) for p in (track.get("prediction") or {}).get("in_front", [])})
        if predicted:
            ax_v.plot(predicted, [0.3] * len(predicted), linestyle="none", marker="^", color=color,
                      label=f"predicted lane change in front ({run['controller']})")
        stop_line = stop_line if stop_line is not None else track.get("stop_line_m")
        if stop_line is not None and track.get("time_s"):
            t0, t1 = track["time_s"][0], track["time_s"][-1]
            for start, end in track.get("red_intervals_s", []):
                if end > t0 and start < t1:
                    ax_x.plot([max(start, t0), min(end, t1)], [stop_line, stop_line], color="red",
                              linewidth=3, solid_capstyle="butt")
    ax_x.set_xlabel("time [s]")
    ax_x.set_ylabel("position along the corridor [m]")
    ax_x.set_title("(a) trajectory" + (" (red bar: red/yellow at the stop line)"
                                       if stop_line is not None else ""), fontsize=9)
    ax_v.set_xlabel("time [s]")
    ax_v.set_ylabel("speed [m/s]")
    ax_v.set_title("(b) speed", fontsize=9)
    for ax in (ax_x, ax_v):
        ax.grid(alpha=0.3)
    ax_x.legend(fontsize=7, loc="upper left")
    ax_v.legend(fontsize=7, loc="lower left")
    seeds = sorted({r.get("seed") for r in runs if r.get("seed") is not None})
    fig.suptitle(doc.get("title", "") + (f", seed {', '.join(map(str, seeds))}" if seeds else ""),
                 fontsize=9)
    return _save(fig, path)


def time_space_of_plot_seed(doc: Mapping, out_dir: Path, read_run=None) -> list[Path]:
    """Experiment (vi): the time-space diagram (:func:`ecolc_eval.report.plot_run.plot`: every
    vehicle by lane, the CAV highlighted, red/yellow at the stop line, true and predicted
    cut-ins, the CAV's speed) of each run of the plot seed, drawn from its bag, one PNG per
    controller. Runs without a bag on disk (a cache from elsewhere) are left out."""
    from ecolc_eval.report import plot_run

    read_run = read_run or plot_run.read_run
    paths = []
    for run in doc.get("runs", []):
        bag = Path(run["out_dir"]) / "bag" if run.get("out_dir") else None
        if bag is None or not (run.get("track") or {}).get("time_s") or not bag.exists():
            continue
        title = f"{_name(run['controller'])}, seed {run['seed']}"
        if run.get(ENERGY_METRIC) is not None:
            title += f" ({run[ENERGY_METRIC] / 1e3:.1f} kJ)"
        paths.append(plot_run.plot(read_run(bag), {"cut_ins": run.get("cut_ins") or []},
                                   out_dir / f"{doc['experiment']}_time_space_{run['controller']}.png",
                                   title=title))
    return paths


def render(doc: Mapping, out_dir: Path) -> list[Path]:
    """All figures of one experiment's results document into ``out_dir``; their paths."""
    name, kind, out_dir = doc["experiment"], doc["kind"], Path(out_dir)
    if kind == "pair":
        return [energy_per_seed(doc, out_dir / f"{name}.png")]
    if kind == "sweep":
        return [benefit_vs_x(doc, out_dir / f"{name}_benefit.png",
                             annotate_energy=doc.get("x_key") == "mpr"),
                metric_by_controller(doc, out_dir / f"{name}_energy.png")]
    if kind == "travel_time":
        return [travel_time_per_x(doc, out_dir / f"{name}.png")]
    if kind == "trajectory":
        return [trajectory_and_speed(doc, out_dir / f"{name}.png")] + time_space_of_plot_seed(doc, out_dir)
    raise ValueError(f"{name}: no figure for kind {kind!r}")
