"""The scenario fields of the worlds with mandatory lane changes: validation, the corridor
layout they make, and the SUMO files generated from them."""
from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from sumo_bridge import sumo_xml
from sumo_bridge.corridor_layout import corridor_layout
from sumo_bridge.demand import draw_vehicles
from sumo_bridge.run_files import generate_run_files
from sumo_bridge.scenario import Scenario, ScenarioError, load_scenario

REPO = Path(__file__).resolve().parents[2]
WORLDS = ("lane_drop", "bus_stop", "on_ramp")


def _problems(overrides) -> list:
    with pytest.raises(ScenarioError) as info:
        load_scenario({}, overrides)
    return list(info.value.problems)


def test_the_papers_world_has_none_and_each_shipped_world_only_its_own():
    s = load_scenario()
    assert (s.lane_drop, s.bus_stop, s.on_ramp) == (None, None, None)
    for name in WORLDS:
        w = load_scenario(REPO / "scenarios" / f"{name}.yaml")
        assert w.name == name and getattr(w, name) is not None
        assert [f for f in WORLDS if getattr(w, f) is not None] == [name]
        assert (w.geometry, w.demand, w.vehicle_types) == (s.geometry, s.demand, s.vehicle_types)


@pytest.mark.parametrize("overrides, message", [
    ({"lane_drop.lane": 1}, "lane_drop.lane: 1 is the CAV's lane (controlled_cav.lane); the CAV keeps its lane"),
    ({"lane_drop.end_m": 495.0}, "lane_drop.end_m: 495 is out of range [1, 490) (at least 10 m before "
                                 "the stop line, geometry.signal_m = 500)"),
    ({"lane_drop.lane": 4}, "lane_drop.lane: 4 is out of range [0, 1] (geometry.lanes = 2)"),
    ({"bus_stop.vehicle_type": "bus"}, "bus_stop.vehicle_type: 'bus' is not one of slow, hv, cv"),
    ({"bus_stop.start_m": 480.0}, "bus_stop.start_m: 480 is out of range [1, 470] (the stop, 20 m, "
                                  "ends at least 10 m before the stop line at 500)"),
    ({"on_ramp.merge_m": 600.0}, "on_ramp.merge_m: 600 is out of range [1, 490) (at least 10 m "
                                 "before the stop line at 500)"),
    ({"on_ramp.lenght_m": 3}, "on_ramp.lenght_m: unknown key; allowed keys in on_ramp: merge_m, "
                              "length_m, volume_vph, slow_share, speed_limit_mps"),
    ({"vehicle_types.hv.lc_assertive": 0}, "vehicle_types.hv.lc_assertive: 0 is out of range (0, 100]"),
    ({"vehicle_types.cv.lc_strategic": -2}, "vehicle_types.cv.lc_strategic: -2 is out of range [-1, 100]"),
    ({"bus_stop": 5}, "bus_stop: expected a mapping of keys, got 5 (int)"),
])
def test_one_line_per_invalid_field(overrides, message):
    assert _problems(overrides) == [message]


def test_every_problem_at_once_and_junction_clashes():
    problems = _problems({"lane_drop.end_m": 300.0, "on_ramp.merge_m": 300.5,
                          "bus_stop.start_m": 290.0, "bus_stop.length_m": 20.0})
    assert problems == [
        "bus_stop.start_m: 290 is out of range [1, 280] (lane 0 ends at lane_drop.end_m = 300)",
        "on_ramp.merge_m: 300.5 must differ from lane_drop.end_m by at least 1 m (two junctions)",
        "on_ramp.merge_m: 300.5 lies inside the bus stop [290, 310]"]


def test_layout_of_the_lane_drop_keeps_lane_indices_and_closes_the_lane():
    s = load_scenario({}, {"lane_drop.end_m": 350.0})
    lay = corridor_layout(s)
    assert [(e.edge_id, e.x_from_m, e.x_to_m, e.closed_lanes, e.lanes) for e in lay.main_edges] == [
        ("approach0", 0.0, 350.0, (), 2), ("upstream", 350.0, 500.0, (0,), 2),
        ("downstream", 500.0, 900.0, (0,), 2)]
    assert lay.ramp is None and lay.route_edges == ("approach0", "upstream", "downstream")
    edges = ET.fromstring(sumo_xml.edges_xml(s))
    assert [(ln.get("index"), ln.get("disallow")) for ln in edges.iter("lane")] == [("0", "all"), ("0", "all")]


def test_layout_of_the_paper_world_is_two_edges_and_on_ramp_splits_at_the_merge():
    lay = corridor_layout(Scenario())
    assert lay.route_edges == ("upstream", "downstream") and len(lay.nodes) == 3
    ramp = corridor_layout(load_scenario({}, {"on_ramp.merge_m": 280.0, "lane_drop.end_m": 400.0}))
    assert ramp.route_edges == ("approach0", "approach1", "upstream", "downstream")
    assert [e.x_from_m for e in ramp.main_edges] == [0.0, 280.0, 400.0, 500.0]
    assert ramp.ramp_route_edges == ("ramp", "approach1", "upstream", "downstream")
    assert ramp.edge_at(300.0)[0].edge_id == "approach1" and ramp.edge_at(300.0)[1] == pytest.approx(20.0)


def test_ramp_vehicles_come_from_their_own_streams():
    base = draw_vehicles(Scenario())
    s = load_scenario({}, {"on_ramp.volume_vph": 720.0})
    both = draw_vehicles(s)
    ramp = [v for v in both if v.route == "from_ramp"]
    assert len(ramp) == 10 and all(v.vehicle_id.startswith("r.") and v.lane == 0 for v in ramp)
    assert [v for v in both if v.route == "corridor"] == base      # the corridor's demand unchanged


def test_generated_files_of_each_world(tmp_path):
    for name in WORLDS:
        s = load_scenario(REPO / "scenarios" / f"{name}.yaml")
        rf = generate_run_files(s, tmp_path / name)
        tls = ET.parse(rf.tls_file).getroot().find("tlLogic")
        net = ET.parse(rf.net_file).getroot()
        n_links = len(next(lg for lg in net.iter("tlLogic")).find("phase").get("state"))
        assert {len(p.get("state")) for p in tls.findall("phase")} == {n_links}
        routes = ET.parse(rf.routes_file).getroot()
        hv = routes.find("vType[@id='hv']")
        assert (hv.get("lcStrategic"), hv.get("lcAssertive"), hv.get("lcSpeedGain"),
                hv.get("lcCooperative")) == ("1", "1", "1", "1")
        cfg = ET.parse(rf.sumocfg_file).getroot()
        if name == "bus_stop":
            stop = ET.parse(rf.run_dir / "stops.add.xml").getroot().find("busStop")
            assert (stop.get("lane"), stop.get("startPos"), stop.get("endPos")) == ("upstream_0", "330", "350")
            stopping = [v for v in routes.iter("vehicle") if v.find("stop") is not None]
            assert stopping and all(v.get("type") == "slow" and v.get("departLane") == "0" for v in stopping)
            assert cfg.find("input/additional-files").get("value") == "tls.add.xml,stops.add.xml"
        if name == "lane_drop":
            assert n_links == 1      # only the CAV's lane reaches the signal
        if name == "on_ramp":
            assert routes.find("route[@id='from_ramp']").get("edges") == "ramp upstream downstream"
            lanes = {ln.get("id") for ln in net.iter("lane")}
            assert "ramp_0" in lanes
