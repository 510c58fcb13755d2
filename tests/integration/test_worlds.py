"""The worlds with mandatory lane changes (scenarios/lane_drop.yaml, bus_stop.yaml,
on_ramp.yaml) make physical sense in SUMO: one short seeded run each, SUMO driving the CAV.

- every world: the CAV keeps its lane from entry to exit;
- lane drop: nobody drives in the dropped lane past its end, every
  lane change out of it happens before the end, and the V2V reports say the same;
- bus stop: every bus stands at the stop for its dwell time, and vehicles behind it
  change lanes around it;
- on-ramp: the ramp's vehicles enter the main road at the merge, in the rightmost lane,
  and are in neither ground truth nor V2V before.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Dict, List

import pytest

from sumo_bridge.scenario import load_scenario
from sumo_bridge.sim import SumoSession

REPO = Path(__file__).resolve().parents[2]
SEED = 3


@dataclass
class World:
    scenario: object
    steps: List = field(default_factory=list)
    summary: Dict = field(default_factory=dict)
    lane_changes: List = field(default_factory=list)


def _run(tmp_path: Path, name: str) -> World:
    scenario = load_scenario(REPO / "scenarios" / f"{name}.yaml", {"seed": SEED})
    world = World(scenario)
    with SumoSession(scenario, tmp_path / name, cav_mode="krauss") as session:
        while not session.done:
            world.steps.append(session.step())
        world.summary = session.summary()
        world.lane_changes = list(session.lane_changes)
    return world


def _tracks(world: World) -> Dict[str, list]:
    tracks: Dict[str, list] = {}
    for r in world.steps:
        for tr in r.truth:
            tracks.setdefault(tr.vehicle_id, []).append((r.time_s, tr))
    return tracks


@pytest.fixture(scope="module")
def lane_drop(tmp_path_factory) -> World:
    return _run(tmp_path_factory.mktemp("worlds"), "lane_drop")


@pytest.fixture(scope="module")
def bus_stop(tmp_path_factory) -> World:
    return _run(tmp_path_factory.mktemp("worlds"), "bus_stop")


@pytest.fixture(scope="module")
def on_ramp(tmp_path_factory) -> World:
    return _run(tmp_path_factory.mktemp("worlds"), "on_ramp")


def test_every_world_finishes_without_collisions_and_the_cav_keeps_its_lane(lane_drop, bus_stop, on_ramp):
    for world in (lane_drop, bus_stop, on_ramp):
        s = world.summary
        assert s["segment_completed"] and s["cav_state"] == "done", world.scenario.name
        assert s["collisions"] == 0, world.scenario.name
        cav_lanes = {tr.lane for r in world.steps for tr in r.truth if tr.vehicle_id == "cav"}
        assert cav_lanes == {world.scenario.controlled_cav.lane}, world.scenario.name


def test_lane_drop_nobody_drives_past_the_end_and_everyone_merges_before_it(lane_drop):
    d, signal = lane_drop.scenario.lane_drop, lane_drop.scenario.geometry.signal_m
    in_lane = [tr.position_m for r in lane_drop.steps for tr in r.truth if tr.lane == d.lane]
    assert in_lane and max(in_lane) <= d.end_m + 1e-6
    out = [lc for lc in lane_drop.lane_changes if lc.from_lane == d.lane]
    starters = {v for v, track in _tracks(lane_drop).items() if track[0][1].lane == d.lane}
    merged = {lc.vehicle_id for lc in out}
    # every vehicle that set off in the dropped lane and reached the signal changed out of it
    reached = {v for v, track in _tracks(lane_drop).items() if track[-1][1].position_m > signal}
    assert (starters & reached) and (starters & reached) <= merged
    assert all(lc.position_m <= d.end_m + 1e-6 for lc in out)
    # the CAV's lane takes them: lane changes into it, none out of it into the closed lane
    assert not [lc for lc in lane_drop.lane_changes if lc.to_lane == d.lane and lc.position_m > d.end_m]
    v2v = [rep for r in lane_drop.steps for rep in r.v2v
           if rep.lane == d.lane and d.end_m + 1e-6 < rep.position_m]
    assert v2v == []


def test_bus_stop_buses_dwell_and_the_vehicles_behind_change_lanes(bus_stop):
    b = bus_stop.scenario.bus_stop
    step = bus_stop.scenario.simulation.step_s
    tracks = _tracks(bus_stop)
    buses = {v: t for v, t in tracks.items() if t[0][1].vtype == "slow" and t[0][1].lane == b.lane}
    assert buses
    for vid, track in buses.items():
        if track[-1][1].position_m < b.start_m + b.length_m:
            continue            # not at the stop yet when the run ended
        stood = [t for t, tr in track if tr.speed_mps < 0.1
                 and b.start_m - 1.0 <= tr.position_m <= b.start_m + b.length_m + 1.0]
        assert stood, vid
        assert max(stood) - min(stood) >= b.dwell_s - 2 * step, vid
    # vehicles behind a dwelling bus change into the other lane upstream of the stop
    around = [lc for lc in bus_stop.lane_changes
              if lc.from_lane == b.lane and lc.position_m <= b.start_m + b.length_m]
    assert len(around) >= 2


def test_on_ramp_vehicles_enter_the_main_road_at_the_merge(on_ramp):
    r = on_ramp.scenario.on_ramp
    step = on_ramp.scenario.simulation.step_s
    ramp = {v: t for v, t in _tracks(on_ramp).items() if v.startswith("r.")}
    planned = round(r.volume_vph * on_ramp.scenario.demand.window_s / 3600)
    assert planned >= 5 and len(ramp) >= 0.8 * planned
    for vid, track in ramp.items():
        first = track[0][1]
        # first seen on the corridor at the merge (its junction takes ~20 m of the main road
        # upstream of merge_m; at most one step's travel past it), in lane 0
        assert r.merge_m - 25.0 <= first.position_m <= r.merge_m + r.speed_limit_mps * step + 1.0, (vid, first)
        assert first.lane == 0, vid
    v2v_ramp = [rep.position_m for s in on_ramp.steps for rep in s.v2v if rep.vehicle_id.startswith("r.")]
    assert v2v_ramp and min(v2v_ramp) >= r.merge_m - 25.0
