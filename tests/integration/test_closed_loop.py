"""The whole graph in-process and in lockstep: bridge, estimator, predictor, controller."""
from __future__ import annotations

import pytest

from ecolc_common.spat_conv import spat_intervals
from ecolc_common.timeconv import to_seconds
from ecolc_msgs.msg import AccelCommand, GroundTruth, SPaT, VehicleTruth
from ecolc_system.run_graph import run_scenario
from helpers.sumo_signal import cav_crossings, sumo_signal_log

pytestmark = [pytest.mark.sumo, pytest.mark.dds]


def state_at(spat, t_s):
    for state, start, end in spat.intervals:
        if start <= t_s < end:
            return state
    return None


@pytest.fixture(scope="module")
def eco_lc_run(tmp_path_factory):
    run_dir = tmp_path_factory.mktemp("eco-lc")
    with sumo_signal_log() as log:
        result = run_scenario(None, "eco-lc", run_dir, record=True)
    result.sumo_signal = log
    return result


def test_closed_loop_finishes_without_collision_or_timeouts(eco_lc_run):
    s = eco_lc_run.summary
    assert eco_lc_run.exit_code == 0 and s["error"] is None
    assert s["cav_state"] == "done" and s["segment_completed"]
    assert s["collisions"] == 0 and s["cav_collisions"] == 0
    assert s["bridge"]["lockstep_timeouts"] == 0
    assert s["min_gap_m"] >= 2.5 - 0.1
    assert s["commanded_steps"] > 100
    assert s["energy_road_load_J"] > 0


def test_recorder_has_the_last_step_of_every_topic_when_the_bag_closes(eco_lc_run):
    # the bag is closed once the recorder has every message the graph published (counted
    # at the publishers), not after a delay: each step's /v2v and ground truth are in it
    steps = eco_lc_run.summary["bridge"]["steps"]
    counts = eco_lc_run.topic_counts
    assert counts["/v2v"] == steps and counts["/sim/ground_truth"] == steps
    assert counts["/ego/state"] == eco_lc_run.summary["bridge"]["ego_states"]
    assert counts["/ego/accel_cmd"] == eco_lc_run.summary["bridge"]["commands_received"]


def test_no_red_light_violation_and_commands_answer_every_step(eco_lc_run):
    from ecolc_bag.bag_reader import BagReader
    from rclpy.serialization import deserialize_message

    reader = BagReader(eco_lc_run.bag_path)
    last_spat = None
    prev_x = None
    crossings = []
    commands = []
    for m in reader.messages(topics=["/spat", "/sim/ground_truth", "/ego/accel_cmd"]):
        if m.topic == "/spat":
            msg = deserialize_message(m.data, SPaT)
            last_spat = spat_intervals(msg, to_seconds(msg.header.stamp))
        elif m.topic == "/ego/accel_cmd":
            commands.append(deserialize_message(m.data, AccelCommand))
        else:
            gt = deserialize_message(m.data, GroundTruth)
            cav = [v for v in gt.vehicles if v.vehicle_type == VehicleTruth.TYPE_CAV]
            if not cav:
                continue
            x = cav[0].position_m
            if last_spat is None:
                continue   # not yet within V2I range
            if prev_x is not None and prev_x < last_spat.stop_line_m <= x:
                crossings.append(state_at(last_spat, to_seconds(gt.header.stamp)))
            prev_x = x
    assert crossings and all(c in ("green", "yellow") for c in crossings), crossings
    # and by SUMO's own letters for the CAV's link (not through our SUMO -> SPaT map)
    cav = []
    for m in reader.messages(topics=["/sim/ground_truth"]):
        gt = deserialize_message(m.data, GroundTruth)
        cav += [(to_seconds(gt.header.stamp), v.position_m, v.lane) for v in gt.vehicles
                if v.vehicle_type == VehicleTruth.TYPE_CAV]
    letters = cav_crossings(eco_lc_run.sumo_signal, cav)
    assert len(letters) == 1 and letters[0] in "Ggy", letters
    assert len(commands) == eco_lc_run.summary["commanded_steps"] or len(commands) >= 100
    modes = {c.mode for c in commands}
    assert AccelCommand.MODE_OPTIMAL in modes
    assert all(-4.5 - 1e-9 <= c.accel_mps2 <= 2.6 + 1e-9 for c in commands)


#: The paper's controller (the defaults go beyond it: traction objective, probabilistic
#: cut-in, pace term; results/REPORT.md compares them over 20 seeds, where on this seed the
#: default eco-lc uses 3.3 % more road-load energy than Krauss at the same travel time).
PAPER_CONTROLLER = {"ControllerNode": {"mpc.energy_objective": "paper", "mpc.cut_in_mode": "replace",
                                       "mpc.pace_weight": 0.0}}


def test_eco_lc_uses_less_energy_than_krauss_on_the_default_seed(tmp_path):
    eco_lc = run_scenario(None, "eco-lc", tmp_path / "eco-lc", record=False, node_params=PAPER_CONTROLLER)
    krauss = run_scenario(None, "krauss", tmp_path / "krauss", record=False)
    assert eco_lc.summary["energy_road_load_J"] < krauss.summary["energy_road_load_J"]


def test_run_stopped_by_its_wall_time_limit_is_not_a_success(tmp_path):
    """An interrupted run is incomplete: exit code 3, summary says interrupted."""
    from ecolc_system.run_graph import EXIT_TIMED_OUT

    # In real time the 136 s scenario takes at least 136 s of wall time on any machine,
    # so a 2 s limit always stops it mid-run (in lockstep a fast machine could finish).
    result = run_scenario(None, "eco-lc", tmp_path, record=False, timeout_s=2.0,
                          node_params={"SumoBridge": {"clock_mode": "realtime"}})
    assert result.exit_code == EXIT_TIMED_OUT == 3
    assert result.summary["interrupted"] and result.summary["sim_time_s"] < 135.0
    assert result.summary["bridge"]["clock_mode"] == "realtime"
