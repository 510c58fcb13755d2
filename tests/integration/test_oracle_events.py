"""The eco-oracle's foresight against real SUMO: every lane change the session records
(``SumoSession.lane_changes``) and the replay of a recorded run's changes
(``future_lane_changes`` with ``oracle_events``)."""
from __future__ import annotations

import pytest

from sumo_bridge.sim import SimulationError, SumoSession

OVERRIDES = {"seed": 7, "simulation.end_s": 100.0, "demand.volumes_vphpl": [1300.0, 1300.0]}


def _session(tmp_path, name, events=None):
    from sumo_bridge.scenario import load_scenario
    return SumoSession(load_scenario(None, overrides=OVERRIDES), tmp_path / name, "krauss", oracle_events=events)


def _run(tmp_path, name, events=None, horizon_s=6.0):
    """(lane changes seen from the truth, the session's lane_changes, future per whole second)."""
    seen, lanes, future = [], {}, {}
    with _session(tmp_path, name, events) as s:
        while not s.done:
            if events is not None and abs(s.time_s - round(s.time_s)) < 1e-9:
                future[round(s.time_s)] = s.future_lane_changes(horizon_s)
            step = s.step()
            for v in step.truth:
                if v.vehicle_id in lanes and lanes[v.vehicle_id] != v.lane:
                    seen.append((step.time_s - 0.25, v.vehicle_id, lanes[v.vehicle_id], v.lane))
                lanes[v.vehicle_id] = v.lane
        return seen, list(s.lane_changes), future, s.summary()


def test_recorded_lane_changes_are_the_lane_changes_that_happen(tmp_path):
    seen, recorded, _, summary = _run(tmp_path, "a")
    assert len(recorded) >= 3 and summary["lane_changes_total"] == len(recorded)
    as_seen = [(e.time_s, e.vehicle_id, e.from_lane, e.to_lane) for e in recorded]
    # the truth's lane index also changes on a junction's internal lane; the record keeps
    # the corridor's edges only, so every recorded change was seen, at the same time
    assert set(as_seen) <= set(seen)
    assert all(0.0 <= e.speed_mps <= 15.0 * 1.2 and 0.0 <= e.position_m <= 900.0 for e in recorded)
    assert [e.time_s for e in recorded] == sorted(e.time_s for e in recorded)


def test_replayed_future_is_the_recorded_run_and_exact_when_the_traffic_is(tmp_path):
    _, recorded, _, _ = _run(tmp_path, "a")
    _, replayed_run, future, _ = _run(tmp_path, "b", events=recorded)
    # SUMO drives the CAV (krauss): the same seed gives the same traffic, so the told
    # future is exactly what happens
    assert replayed_run == recorded
    for t0, told in future.items():
        assert told == [e for e in recorded if t0 < e.time_s <= t0 + 6.0]
    assert sum(len(v) for v in future.values()) >= len(recorded)


def test_future_needs_oracle_events(tmp_path):
    with _session(tmp_path, "x") as s:
        s.step()
        with pytest.raises(SimulationError, match="oracle_events"):
            s.future_lane_changes(6.0)


BAD_TYPE = {"time_s": "soon", "vehicle_id": "a", "from_lane": 0, "to_lane": 1, "speed_mps": 1.0, "position_m": 2.0}


@pytest.mark.parametrize("events", [[{"time_s": 1.0}], [3.0], [BAD_TYPE]])
def test_malformed_oracle_events_are_a_clear_error(tmp_path, events):
    with pytest.raises(ValueError, match="oracle_events"):
        _session(tmp_path, "y", events)


@pytest.mark.sumo
@pytest.mark.dds
def test_eco_oracle_graph_predicts_exactly_the_told_lane_changes(tmp_path):
    """Over real DDS: the bridge publishes the told future, the predictor's published lane
    changes are exactly the told ones of its LC horizon (the model is bypassed)."""
    import json

    from rclpy.serialization import deserialize_message

    from ecolc_bag.bag_reader import BagReader
    from ecolc_common.timeconv import to_seconds
    from ecolc_msgs.msg import EgoState, TrafficPrediction
    from ecolc_system.run_graph import run_scenario

    short = {"simulation.end_s": 90.0}
    first = run_scenario(None, "eco-lc", tmp_path / "lc", record=False, overrides=short)
    assert first.exit_code == 0
    told = json.loads((tmp_path / "lc" / "lane_changes.json").read_text())
    assert told
    run = run_scenario(None, "eco-oracle", tmp_path / "oracle", record=True, overrides=short,
                       node_params={"SumoBridge": {"oracle_events_file": str(tmp_path / "lc" / "lane_changes.json")}})
    assert run.exit_code == 0 and run.summary["error"] is None
    told_keys = {(e["vehicle_id"], round(e["time_s"], 3)) for e in told}
    published = 0
    ego_stamps = {round(to_seconds(deserialize_message(m.data, EgoState).header.stamp), 3)
                  for m in BagReader(run.bag_path).messages(topics=["/ego/state"])}
    assert len(ego_stamps) > 50
    for m in BagReader(run.bag_path).messages(topics=["/traffic/prediction"]):
        msg = deserialize_message(m.data, TrafficPrediction)
        t0 = to_seconds(msg.header.stamp)
        if round(t0, 3) not in ego_stamps:
            continue        # the bridge tells the future only while the CAV drives
        got = {(e.vehicle_id, round(e.time_s, 3)) for e in msg.lane_changes}
        want = {(e["vehicle_id"], round(e["time_s"], 3)) for e in told if t0 < e["time_s"] <= t0 + 6.0 + 1e-9}
        assert got == want, t0
        published += len(got)
    assert published > 0 and told_keys


def test_eco_oracle_without_events_file_is_a_clear_start_up_error(tmp_path):
    from ecolc_system.run_graph import run_scenario

    run = run_scenario(None, "eco-oracle", tmp_path / "x", record=False, overrides={"simulation.end_s": 60.0})
    assert run.exit_code != 0
    assert "oracle_events_file" in (run.summary.get("error") or "")


def test_clean_oracle_told_no_cut_in_drives_exactly_as_eco_nolc(tmp_path):
    """``oracle_mode: cut_ins``: told lane changes none of which is into the CAV's lane
    leave the run bit for bit eco-nolc's; the full oracle's rho_LC moves it."""
    import json

    from ecolc_system.run_graph import run_scenario

    short = {"simulation.end_s": 120.0}
    base = run_scenario(None, "eco-nolc", tmp_path / "nolc", record=False, overrides=short, executor="loopback")
    told = [e for e in json.loads((tmp_path / "nolc" / "lane_changes.json").read_text()) if e["to_lane"] != 1]
    assert len(told) >= 3
    (tmp_path / "told.json").write_text(json.dumps(told))
    energy = {}
    for mode in ("cut_ins", "full"):
        run = run_scenario(None, "eco-oracle", tmp_path / mode, record=False, overrides=short, executor="loopback",
                           node_params={"SumoBridge": {"oracle_events_file": str(tmp_path / "told.json")},
                                        "PredictorNode": {"oracle_mode": mode}})
        assert run.exit_code == 0 and run.summary["error"] is None
        energy[mode] = run.summary["energy_road_load_J"]
    assert energy["cut_ins"] == base.summary["energy_road_load_J"]
    assert energy["full"] != base.summary["energy_road_load_J"]
