"""Open-loop replay: a recorded run's inputs into fresh nodes reproduce its outputs.

One short eco-lc closed-loop run is recorded (the CAV enters at ~48 s, so up to 80 s
there are ~60 commands, re-plans and cut-in predictions). Its inputs are replayed in
lockstep into unchanged nodes (the outputs must match exactly) and into a predictor
with the lane-change model off (they must move).
"""
from __future__ import annotations

import json

import pytest

from ecolc_system.open_loop_bag import COMMAND, ESTIMATE, PREDICTION, V2V, OutputSchedule, RawMessage, Step
from ecolc_system.open_loop_params import load_params_file, merge, parse_set

#: A recording reproduces exactly only if no wall-clock limit fired while it ran
#: (a 2-core machine under load can take >0.5 s for a solve): raise them for the test.
GENEROUS_WALL_LIMITS = {"ControllerNode": {"mpc.timeout_s": 30.0, "prediction_wait_s": 5.0},
                        "SumoBridge": {"lockstep_timeout_s": 60.0}}


# -- pure parts (no ROS graph) ------------------------------------------------------------
def test_parameter_layers_and_aliases(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("ecolc_predictor:\n  ros__parameters:\n    lane_change: {threshold: 3}\n"
                 "/**:\n  ros__parameters:\n    use_sim_time: true\n", encoding="utf-8")
    recorded = {"ecolc_predictor": {"lane_change.threshold": 2.5}, "sumo_bridge": {"scenario": ""}}
    merged = merge(recorded, load_params_file(f), parse_set(["controller.mpc.w_accel=10.0"]))
    assert merged["ecolc_predictor"] == {"lane_change.threshold": 3.0, "use_sim_time": True}
    assert isinstance(merged["ecolc_predictor"]["lane_change.threshold"], float)
    assert merged["ecolc_controller"]["mpc.w_accel"] == 10.0 and "sumo_bridge" not in merged
    with pytest.raises(ValueError):
        parse_set(["bridge.x=1"])


def test_output_schedule_follows_the_node_cycles():
    schedule = OutputSchedule(0.5, 1.0)

    def step(t_s, ego=False):
        topics = [V2V] + (["/ego/state"] if ego else [])
        return Step(int(t_s * 1e9), [RawMessage(t, "", b"") for t in topics])

    assert schedule.expect(step(0.5)) == {"estimate", "prediction"}     # the first estimate is predicted
    assert schedule.expect(step(1.0)) == {"estimate", "prediction"}
    assert schedule.expect(step(1.5, ego=True)) == {"estimate", "command"}
    assert schedule.expect(step(2.0, ego=True)) == {"estimate", "prediction", "command"}


# -- record once, replay twice -------------------------------------------------------------


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    from ecolc_system.run_graph import run_scenario

    run = run_scenario(None, "eco-lc", tmp_path_factory.mktemp("eco-lc-short"), record=True,
                       overrides={"simulation.end_s": 80.0}, node_params=GENEROUS_WALL_LIMITS)
    assert run.exit_code == 0 and run.summary["bridge"]["lockstep_timeouts"] == 0
    assert run.topic_counts.get(COMMAND, 0) > 40
    return run


@pytest.mark.sumo
@pytest.mark.dds
def test_replay_into_unchanged_code_reproduces_the_recording(recorded, tmp_path):
    from ecolc_system.compare import compare_bags
    from ecolc_system.open_loop import replay_open_loop

    # lockstep: every output is waited for; the wall-time limit per step is only a net
    # (the default 10 s fired once for an estimate in the full suite on a loaded box)
    result = replay_open_loop(recorded.bag_path, tmp_path / "replay", step_timeout_s=120.0)
    assert result.timeouts == []
    assert result.parameters["ecolc_controller"]["mpc.timeout_s"] == 30.0   # taken from the recording
    report = compare_bags(recorded.bag_path, tmp_path / "replay")
    for topic in (ESTIMATE, PREDICTION, COMMAND):
        r = report["topics"][topic]
        assert r["matched"] == r["recorded"] == recorded.topic_counts[topic] > 0, topic
        assert r["missing_in_new"] == 0 and r["extra_in_new"] == 0, topic
        for name, f in r["fields"].items():
            assert f["max_abs"] <= 1e-9 and f["shape_mismatch"] == 0, (topic, name, f)
    lc = report["topics"][PREDICTION]["lane_changes"]
    assert lc["recorded"] > 0 and lc["added"] == lc["removed"] == 0
    modes = report["topics"][COMMAND]["modes"]
    assert modes["mode_changes"] == 0 and modes["modes_recorded"].get("optimal", 0) > 10
    assert report["identical"] and report["parameter_changes"] == []


@pytest.mark.sumo
@pytest.mark.dds
def test_replay_with_the_lane_change_model_off_moves_predictions_and_commands(recorded, tmp_path, capsys):
    from ecolc_system import compare, open_loop

    out, diff = tmp_path / "nolc", tmp_path / "diff.json"
    assert open_loop.main([str(recorded.bag_path), str(out), "--lane-change-model", "off",
                           "--step-timeout", "120"]) == 0
    assert compare.main([str(recorded.bag_path), str(out), "--json", str(diff), "--check"]) == 1
    table = capsys.readouterr().out
    assert "DIFFERENT" in table and "lane_change_model: True -> False" in table
    report = json.loads(diff.read_text(encoding="utf-8"))
    assert report["topics"][ESTIMATE]["identical"]                 # the estimator did not change
    pred = report["topics"][PREDICTION]
    assert pred["missing_in_new"] == 0 and pred["fields"]["density"]["max_abs"] > 1e-6
    assert pred["lane_changes"]["new"] == 0 < pred["lane_changes"]["removed"]
    cmd = report["topics"][COMMAND]
    assert cmd["missing_in_new"] == 0 and cmd["fields"]["accel"]["max_abs"] > 1e-6


@pytest.mark.sumo
@pytest.mark.dds
def test_compare_check_passes_on_an_unchanged_replay_of_a_finished_run(tmp_path):
    """The CAV leaves the segment: the run ends with that step, before its estimate and
    prediction, which the replay waits for. They are the recording's last step, listed
    and not compared, so ``compare --check`` passes."""
    from ecolc_system import compare
    from ecolc_system.open_loop import replay_open_loop
    from ecolc_system.run_graph import run_scenario

    run = run_scenario(None, "eco-nolc", tmp_path / "run", record=True, node_params=GENEROUS_WALL_LIMITS,
                       overrides={"simulation.end_s": 120, "demand.window_s": 10, "demand.volumes_vphpl": [400, 400]})
    assert run.summary["error"] is None and run.summary["bridge"]["sim_time_s"] < 120   # the CAV left
    assert replay_open_loop(run.bag_path, tmp_path / "replay", step_timeout_s=120.0).timeouts == []
    assert compare.main([str(run.bag_path), str(tmp_path / "replay"), "--check",
                         "--json", str(tmp_path / "diff.json")]) == 0
    report = json.loads((tmp_path / "diff.json").read_text())
    end_s = run.summary["bridge"]["sim_time_s"]
    for topic in (ESTIMATE, PREDICTION, COMMAND):
        assert set(report["topics"][topic]["after_recording_end_stamps_s"]) <= {end_s}, topic
