"""Time-space diagram of one recorded run, from its bag.

    python -m ecolc_eval.report.plot_run RUN_DIR [--bag BAG] [--out FILE.png] [--t-from S] [--t-to S]
    python -m ecolc_eval.report.plot_run --bag BAG [--out FILE.png]

``RUN_DIR`` is a run folder with a recorded bag (``RUN_DIR/bag``; a sweep with
``record: true`` or ``make demo`` writes one) and its ``summary.json``; ``--bag`` names
a bag stored elsewhere. One panel per lane: every vehicle's front bumper over time
while it is in that lane (grey; connected vehicles blue, slow ones dark), the CAV
highlighted (red, thick), red and yellow at the stop line as thin bars under the
vehicles (a queue at the line stays visible), the evaluated segment's ends (dashed)
and where V2I range begins (dotted), the true lane changes in front of the CAV (ground
truth, from the summary: black crosses where the entrant lands) and the predicted ones
(the predictor's lane changes flagged in front of the CAV: hollow triangles on the
predicted entrant's own path at the predicted time, with the largest probability the
predictor gave it, in the target lane's panel; at the predicted position when the
entrant is not a tracked vehicle). The position axis stays on the road. Below: the
CAV's speed. The title names the controller, the seed, the road-load energy and the
travel time over the segment. Default output ``RUN_DIR/time_space.png`` (with only
``--bag``: beside the bag).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from ecolc_eval.report.trajectory import GROUND_TRUTH_TOPIC, PREDICTION_TOPIC, SPAT_TOPIC, _stamp_s

TYPE_STYLE = {0: ("0.6", 0.6), 1: ("tab:blue", 0.7), 2: ("0.25", 0.9)}   # HV, CV, slow
STATE_COLOR = {"red": "red", "yellow": "gold"}


def read_run(bag_path: Path) -> dict:
    """Per-vehicle samples, signal intervals and predicted cut-ins of one bag (plain data)."""
    from rclpy.serialization import deserialize_message

    from ecolc_bag.bag_reader import BagReader
    from ecolc_common.spat_conv import spat_intervals
    from ecolc_msgs.msg import GroundTruth, SPaT, TrafficPrediction, VehicleTruth

    types = {GROUND_TRUTH_TOPIC: GroundTruth, SPAT_TOPIC: SPaT, PREDICTION_TOPIC: TrafficPrediction}
    vehicles: dict[str, dict] = {}
    signal: dict[tuple, str] = {}
    stop_line_m = None
    predicted: dict[tuple, float] = {}   # (time, position, to lane, vehicle) -> largest probability
    for message in BagReader(bag_path).messages(topics=list(types)):
        msg = deserialize_message(message.data, types[message.topic])
        t = _stamp_s(msg.header)
        if message.topic == GROUND_TRUTH_TOPIC:
            for v in msg.vehicles:
                rec = vehicles.setdefault(v.vehicle_id, {"type": int(v.vehicle_type), "t": [], "x": [],
                                                         "lane": [], "v": []})
                rec["t"].append(t)
                rec["x"].append(float(v.position_m))
                rec["lane"].append(int(v.lane))
                rec["v"].append(float(v.speed_mps))
        elif message.topic == SPAT_TOPIC:
            spat = spat_intervals(msg, t)
            if spat is not None:
                stop_line_m = spat.stop_line_m
                for state, a, b in spat.intervals:
                    if state in STATE_COLOR:
                        signal[(round(a, 3), round(b, 3))] = state
        else:
            for e in msg.lane_changes:
                if e.in_front_of_ego:
                    key = (round(float(e.time_s), 1), round(float(e.position_m), 0), int(e.to_lane), str(e.vehicle_id))
                    predicted[key] = max(predicted.get(key, 0.0), float(e.probability))
    cav_id = next((vid for vid, r in vehicles.items() if r["type"] == VehicleTruth.TYPE_CAV), None)
    return {"vehicles": vehicles, "cav_id": cav_id, "stop_line_m": stop_line_m,
            "signal": sorted((a, b, s) for (a, b), s in signal.items()),
            "predicted": sorted(k + (p,) for k, p in predicted.items())}


def road_marks(run_dir: Path | None, summary: dict) -> dict:
    """Where the road, the evaluated segment and V2I range are [m]: the segment from the
    summary, the road's length and V2I range from the run's resolved scenario
    (``RUN_DIR/sumo/scenario.yaml``) when it is there."""
    marks: dict = {}
    if summary.get("segment_m"):
        marks["segment_m"] = tuple(float(x) for x in summary["segment_m"])
    path = run_dir / "sumo" / "scenario.yaml" if run_dir is not None else None
    if path is not None and path.is_file():
        from sumo_bridge.scenario import load_scenario

        sc = load_scenario(path)
        g = sc.geometry
        stop_line_m = g.approach_m + g.before_signal_m
        marks["road_m"] = (0.0, stop_line_m + g.after_signal_m + g.runout_m)
        marks["v2i_start_m"] = stop_line_m - sc.v2i.range_m
    return marks


def title_text(controller: str, seed, summary: dict) -> str:
    """``eco-lc, seed 1: 211.8 kJ road load, travel time 53.4 s`` (what is known)."""
    text = f"{controller}, seed {seed}"
    energy, travel = summary.get("energy_road_load_J"), summary.get("travel_time_s")
    extra = []
    if isinstance(energy, (int, float)) and math.isfinite(energy):
        extra.append(f"{energy / 1e3:.1f} kJ road load")
    if isinstance(travel, (int, float)) and math.isfinite(travel):
        extra.append(f"travel time {travel:.1f} s")
    return text + (": " + ", ".join(extra) if extra else "")


def controller_of(run_dir: Path | None, summary: dict, bag: Path) -> str:
    """The run's controller: its sweep ``config.json``; else SUMO's driver when SUMO drove
    (``cav_mode``); else eco-lc / eco-nolc from the predictor's recorded
    ``lane_change_model``."""
    config = run_dir / "config.json" if run_dir is not None else None
    if config is not None and config.is_file():
        return str(json.loads(config.read_text()).get("controller", "?"))
    mode = summary.get("cav_mode") or (summary.get("bridge") or {}).get("cav_mode")
    if mode and mode != "external":
        return str(mode)
    try:
        from ecolc_system.open_loop_bag import recorded_parameters

        lc = recorded_parameters(bag).get("ecolc_predictor", {}).get("lane_change_model")
    except Exception:  # noqa: BLE001 - a title is not worth failing the figure
        lc = None
    return {True: "eco-lc", False: "eco-nolc"}.get(lc, mode or "?")


def _position_at(rec: dict, t: float) -> tuple[float, int] | None:
    """A vehicle's position at ``t`` (linear between samples) and its lane then (of the
    sample before); None outside its samples."""
    ts, xs = rec["t"], rec["x"]
    if not ts or t < ts[0] or t > ts[-1]:
        return None
    import bisect

    i = bisect.bisect_left(ts, t)
    if ts[i] == t or i == 0:
        return xs[i], rec["lane"][i]
    f = (t - ts[i - 1]) / (ts[i] - ts[i - 1])
    return xs[i - 1] + f * (xs[i] - xs[i - 1]), rec["lane"][i - 1]


def _lane_segments(rec: dict, lane: int):
    """(t, x) runs of a vehicle while it is in ``lane`` (a break at each lane change)."""
    runs, cur_t, cur_x = [], [], []
    for t, x, ln in zip(rec["t"], rec["x"], rec["lane"]):
        if ln == lane:
            cur_t.append(t)
            cur_x.append(x)
        elif cur_t:
            runs.append((cur_t, cur_x))
            cur_t, cur_x = [], []
    if cur_t:
        runs.append((cur_t, cur_x))
    return runs


def plot(run: dict, summary: dict, path: Path, t_from: float | None = None,
         t_to: float | None = None, title: str = "", road: dict | None = None) -> Path:
    """Draw the figure of the module doc; ``road``: :func:`road_marks`."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure

    veh, cav_id = run["vehicles"], run["cav_id"]
    cav = veh.get(cav_id) if cav_id else None
    lanes = sorted({ln for r in veh.values() for ln in r["lane"]}) or [0]
    if cav is not None and cav["t"]:
        t_from = cav["t"][0] - 5.0 if t_from is None else t_from
        t_to = cav["t"][-1] + 2.0 if t_to is None else t_to
    fig = Figure(figsize=(10.0, 3.0 * len(lanes) + 2.2))
    grid = fig.add_gridspec(len(lanes) + 1, 1, height_ratios=[3] * len(lanes) + [1.6], hspace=0.35)
    axes = {}
    for i, lane in enumerate(reversed(lanes)):   # leftmost lane on top
        ax = fig.add_subplot(grid[i, 0], sharex=axes[lanes[-1]] if axes else None)
        axes[lane] = ax
        for vid, rec in veh.items():
            if vid == cav_id:
                continue
            color, lw = TYPE_STYLE.get(rec["type"], ("0.6", 0.6))
            for ts, xs in _lane_segments(rec, lane):
                ax.plot(ts, xs, color=color, linewidth=lw)
        if cav is not None:
            for j, (ts, xs) in enumerate(_lane_segments(cav, lane)):
                ax.plot(ts, xs, color="red", linewidth=2.4, label="CAV" if j == 0 else None, zorder=5)
        if run["stop_line_m"] is not None:   # thin and under the vehicles: the queue stays visible
            for a, b, state in run["signal"]:
                ax.plot([a, b], [run["stop_line_m"]] * 2, color=STATE_COLOR[state], linewidth=2.0,
                        solid_capstyle="butt", zorder=1, alpha=0.9)
        for k, x in enumerate((road or {}).get("segment_m", ())):
            ax.axhline(x, color="0.3", linestyle="--", linewidth=0.8, zorder=0,
                       label="evaluated segment" if k == 0 else None)
        if (road or {}).get("v2i_start_m") is not None:
            ax.axhline(road["v2i_start_m"], color="tab:purple", linestyle=":", linewidth=1.0, zorder=0,
                       label="V2I range begins")
        true_cut = [c for c in summary.get("cut_ins", []) if c.get("to_lane") == lane]
        if true_cut:
            ax.plot([c["time_s"] for c in true_cut], [c["position_m"] for c in true_cut], "kx",
                    markersize=9, markeredgewidth=2, label="true cut-in in front of the CAV", zorder=7)
        pred = _predicted_points(run, lane)
        if pred:
            ax.plot([p[0] for p in pred], [p[1] for p in pred], linestyle="none", marker="^",
                    markerfacecolor="none", markeredgecolor="tab:green", markersize=7,
                    label="predicted cut-in (on the entrant's path; probability)", zorder=7)
            best: dict = {}    # one probability label per entrant: its largest
            for t, x, prob, vid in pred:
                if prob is not None and (vid not in best or prob > best[vid][2]):
                    best[vid] = (t, x, prob)
            for t, x, prob in best.values():
                ax.annotate(f"p={prob:.2f}", (t, x), textcoords="offset points", xytext=(3, 5),
                            fontsize=7, color="tab:green", zorder=7)
        ax.set_ylabel(f"lane {lane}: position [m]")
        ax.grid(alpha=0.3)
        if cav is not None:
            ax.set_ylim(*position_limits(cav, road))
        handles, _ = ax.get_legend_handles_labels()
        if handles:
            ax.legend(fontsize=7, loc="upper left")
    ax_v = fig.add_subplot(grid[len(lanes), 0], sharex=axes[lanes[-1]])
    if cav is not None:
        ax_v.plot(cav["t"], cav["v"], color="red")
    ax_v.set_ylabel("CAV speed [m/s]")
    ax_v.set_xlabel("time [s]")
    ax_v.grid(alpha=0.3)
    if t_from is not None and t_to is not None and math.isfinite(t_from) and math.isfinite(t_to):
        ax_v.set_xlim(t_from, t_to)
    fig.suptitle(title + "\n(bars at the stop line: red / yellow; grey HV, blue CV, dark slow)", fontsize=9)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    return path


def position_limits(cav: dict, road: dict | None) -> tuple[float, float]:
    """The position axis [m]: 50 m behind to 150 m ahead of the CAV's path, never past
    the road's ends (``road["road_m"]``) when they are known."""
    lo, hi = min(cav["x"]) - 50.0, max(cav["x"]) + 150.0
    if (road or {}).get("road_m"):
        lo, hi = max(lo, road["road_m"][0]), min(hi, road["road_m"][1])
    return lo, hi


def _predicted_points(run: dict, lane: int) -> list[tuple]:
    """(time, position, probability, vehicle id) of the predicted cut-ins drawn in
    ``lane``'s panel: on the entrant's own path (where it is at the predicted time, in
    the lane it is in then) when it is a tracked vehicle, else at the predicted position
    in the target lane."""
    points = []
    for p in run["predicted"]:
        t, x, to_lane = p[0], p[1], p[2]
        vid, prob = (p[3], p[4]) if len(p) >= 5 else (None, None)
        rec = run["vehicles"].get(vid) if vid else None
        on_path = _position_at(rec, t) if rec is not None else None
        x, in_lane = on_path if on_path is not None else (x, to_lane)
        if in_lane == lane:
            points.append((t, x, prob, vid))
    return points


def draw_run(run_dir: Path | None, bag: Path | None = None, out: Path | None = None,
             t_from: float | None = None, t_to: float | None = None) -> Path:
    """The time-space diagram of one recorded run (its folder, its bag, or both) into ``out``
    (default ``RUN_DIR/time_space.png``, or beside the bag), titled from its summary and
    configuration; FileNotFoundError when there is no bag."""
    bag = Path(bag) if bag is not None else Path(run_dir) / "bag"
    if not bag.exists():
        raise FileNotFoundError(f"{bag}: no recorded bag (run with record: true, or name it with --bag)")
    summary_path = Path(run_dir) / "summary.json" if run_dir is not None else None
    summary = json.loads(summary_path.read_text()) if summary_path and summary_path.is_file() else {}
    config_path = Path(run_dir) / "config.json" if run_dir is not None else None
    seed = (summary.get("scenario") or {}).get("seed", summary.get("seed", "?"))
    if config_path is not None and config_path.is_file():
        seed = json.loads(config_path.read_text()).get("seed", seed)
    title = title_text(controller_of(run_dir, summary, bag), seed, summary)
    default_out = (Path(run_dir) if run_dir is not None else bag.parent) / "time_space.png"
    return plot(read_run(bag), summary, out or default_out, t_from, t_to, title,
                road=road_marks(run_dir, summary))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path, nargs="?", default=None)
    parser.add_argument("--bag", type=Path, default=None, help="the bag (default RUN_DIR/bag)")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--t-from", type=float, default=None)
    parser.add_argument("--t-to", type=float, default=None)
    args = parser.parse_args(argv)
    if args.run_dir is None and args.bag is None:
        parser.error("give RUN_DIR, --bag BAG or both")
    try:
        out = draw_run(args.run_dir, args.bag, args.out, args.t_from, args.t_to)
    except FileNotFoundError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
