"""How far the outputs of one run moved from another: estimates, predictions, commands.

Typical use, after an open-loop replay (:mod:`ecolc_system.open_loop`)::

    python -m ecolc_system.compare runs/x/bag runs/x/open_loop_bag [--json diff.json] [--check]

Messages of ``/traffic/estimate``, ``/traffic/prediction`` and ``/ego/accel_cmd`` are
matched by header stamp. Per topic the report gives the counts (matched, missing in the
new bag, extra in it) and, over all matched messages, the largest and the RMS
difference of each field (estimate density/speed and their variances; predicted
density/speed and preceding-vehicle position, speed and sigma; commanded acceleration
and planned sequence), with the number of messages that differ by more than the
tolerance and the first stamp that does. Predicted lane changes are paired per
(vehicle, from lane, to lane) in time order: the unpaired ones are *added* or
*removed*, the paired ones report their time and position shift. Command mode and
reason changes are listed. Solve times are wall time and never compared. Parameters
that differ between the runs (``/parameter_events``, or ``open_loop.json`` of a
replay) are listed too.

``identical`` is true when nothing is missing or extra and no difference exceeds the
tolerance (default 1e-9). New messages stamped at the recording's last step (its last
``/clock``) for which the recording has none are not *extra* but
``after_recording_end``: the run ended with that step (the bridge finished and the
graph stopped) before their answers came, which a replay, waiting for every step's
answers, does not; they are listed, never compared, and only that one step qualifies. ``--check`` makes the exit code 1 when not identical;
``--until`` leaves out later stamps (to compare a replay cut short with ``--until``).
"""
from __future__ import annotations

import argparse
import json
import math
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

from ecolc_common.command_modes import MODE_NAMES

from ecolc_common.cli import debug_requested, entry_point, print_user_error
from ecolc_system.open_loop_bag import COMMAND, ESTIMATE, PREDICTION, recorded_parameters, stamp_ns
from ecolc_system.open_loop_params import VEHICLE_NODES

#: topic -> {field name: function(msg) -> array}
FIELDS = {
    ESTIMATE: {"density": lambda m: m.density_veh_per_m, "speed": lambda m: m.speed_mps,
               "density_var": lambda m: m.density_var, "speed_var": lambda m: m.speed_var,
               "n_measurements": lambda m: [m.n_measurements]},
    PREDICTION: {"density": lambda m: m.density_veh_per_m, "speed": lambda m: m.speed_mps,
                 "preceding_position": lambda m: m.preceding.position_m,
                 "preceding_speed": lambda m: m.preceding.speed_mps,
                 "preceding_sigma": lambda m: m.preceding.sigma_m,
                 "preceding_source": lambda m: list(bytes(m.preceding.source))},
    COMMAND: {"accel": lambda m: [m.accel_mps2], "planned_accel": lambda m: m.planned_accel_mps2},
}


class FieldDiff:
    """Accumulates element-wise differences of one field over matched messages."""

    def __init__(self, tol: float):
        self.tol = tol
        self.n = 0
        self.max_abs = 0.0
        self.sum_sq = 0.0
        self.shape_mismatch = 0
        self.messages_differing = 0
        self.first_difference_s: float | None = None

    def add(self, t_s: float, a, b) -> None:
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        if a.shape != b.shape:
            self.shape_mismatch += 1
            self._differs(t_s)
            return
        if a.size == 0:
            return
        both_nan = np.isnan(a) & np.isnan(b)
        d = np.where(both_nan, 0.0, np.abs(a - b))
        d = np.where(np.isnan(d), np.inf, d)
        self.n += d.size
        self.max_abs = max(self.max_abs, float(d.max()))
        self.sum_sq += float(np.sum(d * d))
        if float(d.max()) > self.tol:
            self._differs(t_s)

    def _differs(self, t_s: float) -> None:
        self.messages_differing += 1
        if self.first_difference_s is None or t_s < self.first_difference_s:
            self.first_difference_s = t_s

    def to_dict(self) -> dict:
        rms = math.sqrt(self.sum_sq / self.n) if self.n else 0.0
        return {"n": self.n, "max_abs": self.max_abs, "rms": rms, "messages_differing": self.messages_differing,
                "shape_mismatch": self.shape_mismatch, "first_difference_s": self.first_difference_s}


def load_outputs(bag: str | Path, topics=tuple(FIELDS)) -> dict[str, dict[int, object]]:
    """``{topic: {stamp ns: message}}`` of a bag (the last message when a stamp repeats)."""
    from rclpy.serialization import deserialize_message

    from ecolc_bag.bag_reader import BagReader
    from ecolc_bag.ros_types import import_message_type

    out: dict[str, dict[int, object]] = {t: {} for t in topics}
    classes = {}
    for m in BagReader(bag).messages(topics=topics):
        cls = classes.get(m.type) or classes.setdefault(m.type, import_message_type(m.type))
        msg = deserialize_message(m.data, cls)
        out[m.topic][stamp_ns(msg.header.stamp)] = msg
    return out


def _lane_change_diff(pairs, tol: float) -> dict:
    """Pair predicted lane changes per (vehicle, from, to) in time order over matched predictions."""
    counts = {"recorded": 0, "new": 0, "added": 0, "removed": 0, "in_front_changed": 0}
    time_shift, position_shift = FieldDiff(tol), FieldDiff(tol)
    first = None
    for t_s, rec, new in pairs:
        groups = defaultdict(lambda: ([], []))
        for side, msg in ((0, rec), (1, new)):
            for e in msg.lane_changes:
                groups[(e.vehicle_id, e.from_lane, e.to_lane)][side].append(e)
        counts["recorded"] += len(rec.lane_changes)
        counts["new"] += len(new.lane_changes)
        changed = False
        for a_list, b_list in groups.values():
            a_list.sort(key=lambda e: e.time_s)
            b_list.sort(key=lambda e: e.time_s)
            k = min(len(a_list), len(b_list))
            counts["removed"] += len(a_list) - k
            counts["added"] += len(b_list) - k
            changed |= len(a_list) != len(b_list)
            for a, b in zip(a_list[:k], b_list[:k]):
                time_shift.add(t_s, [a.time_s], [b.time_s])
                position_shift.add(t_s, [a.position_m], [b.position_m])
                if a.in_front_of_ego != b.in_front_of_ego:
                    counts["in_front_changed"] += 1
                    changed = True
        if changed and (first is None or t_s < first):
            first = t_s
    for diff in (time_shift, position_shift):
        if diff.first_difference_s is not None and (first is None or diff.first_difference_s < first):
            first = diff.first_difference_s
    return {**counts, "time_shift_s": time_shift.to_dict(), "position_shift_m": position_shift.to_dict(),
            "first_difference_s": first}


def _mode_counts(commands) -> dict:
    modes = [c.mode for c in commands]
    return {MODE_NAMES.get(k, k): modes.count(k) for k in sorted(set(modes))}


def _median_solve_time_s(commands) -> float:
    times = [c.solve_time_s for c in commands if c.solve_time_s > 0]
    return float(np.median(times)) if times else 0.0


def _mode_diff(pairs) -> dict:
    changes, reasons = [], 0
    for t_s, rec, new in pairs:
        if rec.mode != new.mode:
            changes.append({"t_s": t_s, "recorded": MODE_NAMES.get(rec.mode, rec.mode),
                            "new": MODE_NAMES.get(new.mode, new.mode)})
        elif rec.reason != new.reason:
            reasons += 1
    recs, news = [p[1] for p in pairs], [p[2] for p in pairs]
    return {"mode_changes": len(changes), "mode_change_list": changes[:20], "reason_changes": reasons,
            "modes_recorded": _mode_counts(recs), "modes_new": _mode_counts(news),
            # wall time: information only, never compared
            "median_solve_time_s": {"recorded": _median_solve_time_s(recs), "new": _median_solve_time_s(news)},
            "first_difference_s": changes[0]["t_s"] if changes else None}


def recording_end_ns(bag: str | Path) -> int | None:
    """The simulation time [ns] of a bag's last ``/clock`` (None without one)."""
    from ecolc_bag.bag_reader import BagReader
    from ecolc_bag.sim_time import CLOCK_TOPIC, clock_ns_from_cdr

    last = None
    for m in BagReader(bag).messages(topics={CLOCK_TOPIC}):
        last = clock_ns_from_cdr(m.data)
    return last


def compare_topic(topic: str, rec: dict[int, object], new: dict[int, object], tol: float,
                  end_ns: int | None = None) -> dict:
    """Counts and field differences of one topic (see module doc); ``end_ns``: the
    recording's last step, whose unrecorded answers are ``after_recording_end``."""
    matched = sorted(set(rec) & set(new))
    missing, extra = sorted(set(rec) - set(new)), sorted(set(new) - set(rec))
    after_end = [t for t in extra if end_ns is not None and t >= end_ns]
    extra = [t for t in extra if t not in after_end]
    pairs = [(t * 1e-9, rec[t], new[t]) for t in matched]
    fields = {}
    for name, get in FIELDS[topic].items():
        diff = FieldDiff(tol)
        for t_s, a, b in pairs:
            diff.add(t_s, get(a), get(b))
        fields[name] = diff.to_dict()
    report = {"recorded": len(rec), "new": len(new), "matched": len(matched), "missing_in_new": len(missing),
              "extra_in_new": len(extra), "missing_stamps_s": [t * 1e-9 for t in missing[:20]],
              "extra_stamps_s": [t * 1e-9 for t in extra[:20]],
              "after_recording_end_stamps_s": [t * 1e-9 for t in after_end], "fields": fields}
    if topic == PREDICTION:
        report["lane_changes"] = _lane_change_diff(pairs, tol)
    if topic == COMMAND:
        report["modes"] = _mode_diff(pairs)
    firsts = [f["first_difference_s"] for f in fields.values()]
    firsts += [report.get(k, {}).get("first_difference_s") for k in ("lane_changes", "modes")]
    firsts += [t * 1e-9 for t in missing[:1] + extra[:1]]
    firsts = [t for t in firsts if t is not None]
    report["first_difference_s"] = min(firsts) if firsts else None
    report["identical"] = (not missing and not extra and report["first_difference_s"] is None
                           and not report.get("modes", {}).get("reason_changes"))
    return report


def run_parameters(bag: str | Path) -> dict[str, dict]:
    """Parameters a run's vehicle nodes used: ``open_loop.json`` of a replay, else ``/parameter_events``."""
    summary = Path(bag) / "open_loop.json"
    if summary.is_file():
        return json.loads(summary.read_text(encoding="utf-8")).get("parameters", {})
    return recorded_parameters(bag)


def _same_value(a, b) -> bool:
    """Parameter equality where NaN equals NaN (a NaN default means "unset")."""
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same_value(x, y) for x, y in zip(a, b))
    return a == b


#: Parameters that bind a launch (its key file, its V2V source), not its behaviour: an
#: open-loop replay always differs in them (README "Trust at the vehicle interface").
LAUNCH_BINDING_PARAMS = frozenset({"auth_key_file", "v2v_source_node"})


def parameter_changes(rec: dict[str, dict], new: dict[str, dict]) -> list[dict]:
    """Parameters of the vehicle nodes known in both runs whose values differ
    (except :data:`LAUNCH_BINDING_PARAMS`)."""
    changes = []
    for node in sorted(set(rec) & set(new) & set(VEHICLE_NODES)):
        for name in sorted((set(rec[node]) & set(new[node])) - LAUNCH_BINDING_PARAMS):
            a, b = rec[node][name], new[node][name]
            if not _same_value(a, b):
                changes.append({"node": node, "name": name, "recorded": a, "new": b})
    return changes


def compare_bags(recorded: str | Path, new: str | Path, tol: float = 1e-9, until_s: float | None = None) -> dict:
    """The full comparison report of two bags (a JSON-ready dict); ``until_s`` ignores later stamps."""
    rec_out, new_out = load_outputs(recorded), load_outputs(new)
    if until_s is not None:
        limit = round(until_s * 1e9)
        for outputs in (rec_out, new_out):
            for topic in outputs:
                outputs[topic] = {t: m for t, m in outputs[topic].items() if t <= limit}
    end_ns = recording_end_ns(recorded)
    topics = {t: compare_topic(t, rec_out[t], new_out[t], tol, end_ns) for t in FIELDS}
    firsts = [r["first_difference_s"] for r in topics.values() if r["first_difference_s"] is not None]
    return {"recorded": str(recorded), "new": str(new), "tolerance": tol, "topics": topics,
            "parameter_changes": parameter_changes(run_parameters(recorded), run_parameters(new)),
            "first_difference_s": min(firsts) if firsts else None,
            "identical": all(r["identical"] for r in topics.values())}


def _g(x: float) -> str:
    return f"{x:.3g}" if x else "0"


def format_report(report: dict) -> str:
    """A readable table of :func:`compare_bags`' report."""
    lines = [f"recorded: {report['recorded']}", f"new:      {report['new']}", ""]
    lines.append(f"{'topic':<22}{'recorded':>9}{'new':>7}{'matched':>9}{'missing':>9}{'extra':>7}  first diff [s]")
    for topic, r in report["topics"].items():
        first = "-" if r["first_difference_s"] is None else f"{r['first_difference_s']:.1f}"
        lines.append(f"{topic:<22}{r['recorded']:>9}{r['new']:>7}{r['matched']:>9}{r['missing_in_new']:>9}"
                     f"{r['extra_in_new']:>7}  {first}")
    for topic, r in report["topics"].items():
        if r.get("after_recording_end_stamps_s"):
            stamps = ", ".join(f"{t:.1f}" for t in r["after_recording_end_stamps_s"])
            lines.append(f"{topic}: {len(r['after_recording_end_stamps_s'])} new at t={stamps} s, the recording's "
                         "last step (the run ended before its answers; not compared)")
    lines += ["", f"{'field':<36}{'values':>9}{'max |diff|':>12}{'RMS diff':>11}{'msgs > tol':>11}{'shape':>7}"]
    for topic, r in report["topics"].items():
        short = topic.rsplit("/", 1)[-1]
        rows = dict(r["fields"])
        if "lane_changes" in r:
            rows["lane_change_time"] = r["lane_changes"]["time_shift_s"]
            rows["lane_change_position"] = r["lane_changes"]["position_shift_m"]
        for name, f in rows.items():
            lines.append(f"{short + ' ' + name:<36}{f['n']:>9}{_g(f['max_abs']):>12}{_g(f['rms']):>11}"
                         f"{f['messages_differing']:>11}{f['shape_mismatch']:>7}")
    lc = report["topics"][PREDICTION]["lane_changes"]
    modes = report["topics"][COMMAND]["modes"]
    lines += ["", f"lane changes predicted: recorded {lc['recorded']}, new {lc['new']}; added {lc['added']}, "
                  f"removed {lc['removed']}, in-front flag changed {lc['in_front_changed']}",
              f"command modes: recorded {modes['modes_recorded']}, new {modes['modes_new']}; "
              f"{modes['mode_changes']} mode changes, {modes['reason_changes']} reason changes"]
    lines += [f"  t={c['t_s']:.1f} s: {c['recorded']} -> {c['new']}" for c in modes["mode_change_list"][:10]]
    for c in report["parameter_changes"]:
        lines.append(f"parameter {c['node']} {c['name']}: {c['recorded']} -> {c['new']}")
    verdict = "IDENTICAL" if report["identical"] else f"DIFFERENT (first at t={report['first_difference_s']:.1f} s)"
    lines += ["", f"{verdict} (tolerance {report['tolerance']:g})"]
    return "\n".join(lines)


def _json_safe(value):
    """The report with non-finite floats (NaN parameters, inf differences) as strings: strict JSON."""
    if isinstance(value, float) and not math.isfinite(value):
        return str(value)
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    return value


@entry_point
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m ecolc_system.compare",
                                 description="Compare estimates, predictions and commands of two bags by stamp.")
    ap.add_argument("recorded", help="reference bag (e.g. the recorded closed-loop run)")
    ap.add_argument("new", help="bag to compare (e.g. the open-loop replay)")
    ap.add_argument("--json", help="also write the report as JSON to this file")
    ap.add_argument("--tol", type=float, default=1e-9, help="difference that counts (default 1e-9)")
    ap.add_argument("--check", action="store_true", help="exit code 1 when the outputs are not identical")
    ap.add_argument("--until", type=float, help="ignore stamps after this ROS time [s] (for open_loop --until)")
    args = ap.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        report = compare_bags(args.recorded, args.new, tol=args.tol, until_s=args.until)
    except (OSError, ValueError) as exc:
        if debug_requested():
            raise
        return print_user_error(exc)
    print(format_report(report))
    if args.json:
        Path(args.json).write_text(json.dumps(_json_safe(report), indent=2) + "\n", encoding="utf-8")
    return 1 if args.check and not report["identical"] else 0


if __name__ == "__main__":
    sys.exit(main())
