"""The CAV's trajectory and what the predictor told it, out of a recorded run (MCAP bag).

For experiment (vi). Reads ``/sim/ground_truth`` (every vehicle per step; the CAV is the
vehicle of type ``TYPE_CAV``, or the one named ``cav_id``), ``/spat`` (red and yellow
intervals of the corridor signal), ``/ego/accel_cmd`` (the MPC's solve time per
re-plan) and ``/traffic/prediction`` (predicted lane changes, those landing between
the CAV and its leader, and whether the planned leader was a predicted cut-in). Times
are the messages' header stamps (simulation time [s]), positions metres along the
corridor.

:func:`cut_in_scores` compares the predicted cut-ins with the true ones of the
bridge summary: a true cut-in counts as *anticipated* when a prediction issued in the
:data:`LEAD_S` seconds before it had a lane change in front of the CAV predicted
within :data:`TOLERANCE_S` of its time; a predicted one counts as *confirmed* when a
true cut-in happened within :data:`TOLERANCE_S` of its predicted time.
"""
from __future__ import annotations

from pathlib import Path

from ecolc_model.params import LaneChangeParams

#: Topics read.
GROUND_TRUTH_TOPIC = "/sim/ground_truth"
SPAT_TOPIC = "/spat"
COMMAND_TOPIC = "/ego/accel_cmd"
PREDICTION_TOPIC = "/traffic/prediction"

#: Lane changes are predicted 4-6 s ahead (docs/method.md): up to the lane-change horizon.
LEAD_S = LaneChangeParams().horizon_s
TOLERANCE_S = 2.0


def _stamp_s(header) -> float:
    return header.stamp.sec + header.stamp.nanosec * 1e-9


def _merge(intervals: list[tuple[float, float]]) -> list[list[float]]:
    """Union of [start, end) intervals, sorted."""
    merged: list[list[float]] = []
    for start, end in sorted(intervals):
        if merged and start <= merged[-1][1] + 1e-6:
            merged[-1][1] = max(merged[-1][1], end)
        else:
            merged.append([start, end])
    return merged


def read_track(bag_path: str | Path, cav_id: str = "cav") -> dict:
    """The CAV's track and the signal's red intervals from one bag.

    Returns plain data: ``time_s``, ``position_m``, ``speed_mps``, ``accel_mps2``, ``lane``
    (lists, one entry per ground-truth step with the CAV present), ``red_intervals_s``
    (merged [start, end] of red and yellow), ``stop_line_m`` (None if no SPaT was
    received) and ``solve_time_s`` (MPC solve times; empty for Krauss/GLOSA).
    """
    from rclpy.serialization import deserialize_message

    from ecolc_bag.bag_reader import BagReader
    from ecolc_common.spat_conv import spat_intervals
    from ecolc_msgs.msg import (AccelCommand, GroundTruth, PrecedingTrajectory, SPaT,
                                TrafficPrediction, VehicleTruth)

    track = {k: [] for k in ("time_s", "position_m", "speed_mps", "accel_mps2", "lane")}
    red: list[tuple[float, float]] = []
    solve_times: list[float] = []
    prediction = {"cycles": 0, "lane_changes": 0, "in_front": [], "cut_in_cycles_s": []}
    stop_line_m = None
    types = {GROUND_TRUTH_TOPIC: GroundTruth, SPAT_TOPIC: SPaT, COMMAND_TOPIC: AccelCommand,
             PREDICTION_TOPIC: TrafficPrediction}
    for message in BagReader(bag_path).messages(topics=list(types)):
        msg = deserialize_message(message.data, types[message.topic])
        if message.topic == GROUND_TRUTH_TOPIC:
            cav = next((v for v in msg.vehicles if v.vehicle_type == VehicleTruth.TYPE_CAV
                        or v.vehicle_id == cav_id), None)
            if cav is not None:
                track["time_s"].append(_stamp_s(msg.header))
                track["position_m"].append(float(cav.position_m))
                track["speed_mps"].append(float(cav.speed_mps))
                track["accel_mps2"].append(float(cav.accel_mps2))
                track["lane"].append(int(cav.lane))
        elif message.topic == SPAT_TOPIC:
            spat = spat_intervals(msg, _stamp_s(msg.header))
            if spat is not None:
                stop_line_m = spat.stop_line_m
                red.extend(spat.red_intervals())
        elif message.topic == PREDICTION_TOPIC:
            stamp = _stamp_s(msg.header)
            prediction["cycles"] += 1
            prediction["lane_changes"] += len(msg.lane_changes)
            prediction["in_front"] += [[stamp, float(e.time_s), float(e.position_m)]
                                       for e in msg.lane_changes if e.in_front_of_ego]
            cut_in = getattr(msg, "cut_in", None)   # bags recorded before the split: in preceding
            sources = bytes(msg.preceding.source) + (bytes(cut_in.source) if cut_in is not None else b"")
            if PrecedingTrajectory.SOURCE_PREDICTED_CUT_IN in sources:
                prediction["cut_in_cycles_s"].append(stamp)
        elif msg.mode == AccelCommand.MODE_OPTIMAL:
            solve_times.append(float(msg.solve_time_s))   # hold/fallback steps solve nothing
    track["red_intervals_s"] = _merge(red)
    track["stop_line_m"] = stop_line_m
    track["solve_time_s"] = solve_times
    track["prediction"] = prediction
    return track


def cut_in_scores(prediction: dict, cut_ins: list[dict], lead_s: float = LEAD_S,
                  tolerance_s: float = TOLERANCE_S) -> dict:
    """Predicted vs true lane changes in front of the CAV in one run (see module doc)."""
    in_front = prediction.get("in_front", [])
    true_times = [float(c["time_s"]) for c in cut_ins]
    anticipated = sum(any(t - lead_s <= stamp <= t and abs(predicted - t) <= tolerance_s
                          for stamp, predicted, _ in in_front) for t in true_times)
    confirmed = sum(any(abs(predicted - t) <= tolerance_s for t in true_times)
                    for _, predicted, _ in in_front)
    return {"true_cut_ins": len(true_times), "anticipated": anticipated,
            "predicted_in_front": len(in_front), "confirmed": confirmed,
            "prediction_cycles": prediction.get("cycles", 0),
            "predicted_lane_changes": prediction.get("lane_changes", 0),
            "cut_in_planned_cycles": len(prediction.get("cut_in_cycles_s", []))}


def arrival_time_s(track: dict, position_m: float) -> float | None:
    """First time the track reaches ``position_m`` (linear between samples), or None."""
    times, positions = track["time_s"], track["position_m"]
    for i in range(1, len(times)):
        if positions[i] >= position_m > positions[i - 1]:
            f = (position_m - positions[i - 1]) / (positions[i] - positions[i - 1])
            return times[i - 1] + f * (times[i] - times[i - 1])
    return None
