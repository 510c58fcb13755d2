"""Scenario as data: validation, overrides, seeded demand, atomic file generation."""

from __future__ import annotations

import dataclasses
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

from sumo_bridge import run_files, sumo_xml
from sumo_bridge.demand import connected_probability, draw_vehicles
from sumo_bridge.run_files import GenerationError, generate_run_files
from sumo_bridge.scenario import Scenario, ScenarioError, default_scenario_path, load_scenario, scenario_to_dict

REPO = Path(__file__).resolve().parents[2]


def _error(source, overrides=None) -> str:
    with pytest.raises(ScenarioError) as info:
        load_scenario(source, overrides)
    return str(info.value)


# ------------------------------------------------------------------ the default scenario


def test_default_file_is_shipped_and_equals_the_builtin_defaults():
    assert default_scenario_path() == REPO / "scenarios" / "default.yaml"
    s = load_scenario()
    assert s == Scenario()
    # every field is spelled out in the shipped file
    raw = yaml.safe_load((REPO / "scenarios" / "default.yaml").read_text())
    assert raw == scenario_to_dict(s)


def test_default_scenario_is_the_papers():
    s = load_scenario()
    g = s.geometry
    assert (g.approach_m, g.before_signal_m, g.after_signal_m) == (150, 350, 350)
    assert g.signal_m == 500 and (g.segment_start_m, g.segment_end_m) == (150, 850)
    assert g.lanes == 2 and g.speed_limit_mps == 15
    assert (s.signal.green_s, s.signal.yellow_s, s.signal.red_s) == (20, 2, 20)
    assert s.v2i.range_m == 350 and s.demand.window_s == 50
    assert s.simulation.step_s == 0.5
    vt = s.vehicle_types
    for t in (vt.hv, vt.cv, vt.slow, vt.cav):
        assert (t.length_m, t.min_gap_m, t.accel_mps2) == (5, 2.5, 2.6)
    assert vt.hv.decel_mps2 == vt.cv.decel_mps2 == vt.cav.decel_mps2 == 4.5
    assert vt.slow.decel_mps2 == 3
    assert vt.hv.tau_s == 1 and vt.cv.tau_s == 0.9
    assert vt.hv.sigma == 0.5 and vt.cv.sigma == 0.0  # decision: CVs less imperfect
    assert s.demand.slow_share[0] > 0 and s.demand.slow_share[1] == 0
    assert s.controlled_cav.lane == 1


# ------------------------------------------------------------------ validation messages


@pytest.mark.parametrize("overrides, expected", [
    ({"demand.mpr": 1.7}, "demand.mpr: 1.7 is out of range [0, 1]"),
    ({"demand.mpr": -0.1}, "demand.mpr: -0.1 is out of range [0, 1]"),
    ({"simulation.step_s": 0}, "simulation.step_s: 0 is out of range [0.01, 5]"),
    ({"geometry.lanes": 9}, "geometry.lanes: 9 is out of range [1, 6]"),
    ({"geometry.lanes": 2.5}, "geometry.lanes: expected an integer in [1, 6], got 2.5"),
    ({"signal.green_s": "long"}, "signal.green_s: expected a number in [1, 600], got 'long' (str)"),
    ({"signal.green_s": True}, "signal.green_s: expected a number in [1, 600], got True (bool)"),
    ({"vehicle_types.cv.tau_s": 0.0}, "vehicle_types.cv.tau_s: 0 is out of range [0.1, 5]"),
    ({"vehicle_types.cv.sigma": 2}, "vehicle_types.cv.sigma: 2 is out of range [0, 1]"),
    ({"demand.volumes_vphpl": [1300, 5000]},
     "demand.volumes_vphpl[1]: 5000 is out of range [0, 3600]"),
    ({"demand.volumes_vphpl": [1300]},
     "demand.volumes_vphpl: expected 2 values (one per lane, geometry.lanes = 2), got 1"),
    ({"demand.depart_speed": "fast"},
     "demand.depart_speed: 'fast' is not one of max, desired, speedLimit, 0"),
    ({"controlled_cav.lane": 3}, "controlled_cav.lane: 3 is out of range [0, 1]"),
    ({"simulation.collision_check_junctions": "yes"},
     "simulation.collision_check_junctions: expected true or false, got 'yes' (str)"),
    ({"v2v.comm_range_m": 0}, "v2v.comm_range_m: 0 is out of range [1, 10000]"),
    ({"simulation.end_s": 40}, "simulation.end_s: 40 is out of range (50, 86400]"),
    ({"vehicle_types.slow.emergency_decel_mps2": 2.0},
     "vehicle_types.slow.emergency_decel_mps2: 2 is out of range [3, 15]"),
])
def test_errors_name_the_field_and_the_allowed_range(overrides, expected):
    msg = _error({}, overrides)
    assert msg == expected or msg.startswith(expected + " ("), msg  # may add a reason
    assert expected in _error(None, overrides) and "default.yaml: " in _error(None, overrides)


def test_unknown_keys_are_errors_with_their_path():
    msg = _error({"geometry": {"lenght_m": 3}})
    assert msg.startswith("geometry.lenght_m: unknown key; allowed keys in geometry: approach_m")
    assert _error({"colour": 1}).startswith("colour: unknown key; allowed keys in scenario:")
    assert _error({}, {"vehicle_types.truck.length_m": 12}).startswith(
        "vehicle_types.truck: unknown key")


def test_file_errors_name_the_file_and_field(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("demand:\n  mpr: 1.7\n")
    assert _error(bad) == f"{bad}: demand.mpr: 1.7 is out of range [0, 1]"
    broken = tmp_path / "broken.yaml"
    broken.write_text("demand: [unclosed\n")
    assert _error(broken).startswith(f"{broken}: not valid YAML")
    listy = tmp_path / "list.yaml"
    listy.write_text("- 1\n- 2\n")
    assert "expected a mapping at the top level" in _error(listy)
    assert "cannot read scenario file" in _error(tmp_path / "missing.yaml")
    assert _error({"demand": 3}) == "demand: expected a mapping of keys, got 3 (int)"


def test_partial_file_and_overrides(tmp_path):
    f = tmp_path / "s.yaml"
    f.write_text("seed: 7\nvehicle_types:\n  cv:\n    tau_s: 0.8\n")
    s = load_scenario(f, {"demand.mpr": 0.5, "demand.volumes_vphpl.1": 900})
    assert s.seed == 7 and s.demand.mpr == 0.5
    assert s.demand.volumes_vphpl == (1300.0, 900.0)
    # a partial vehicle type keeps that type's defaults, not the HV's
    assert s.vehicle_types.cv.tau_s == 0.8 and s.vehicle_types.cv.sigma == 0.0
    assert s.with_overrides({"seed": 8}).seed == 8
    assert "index out of range" in _error(None, {"demand.volumes_vphpl.5": 1})
    with pytest.raises(dataclasses.FrozenInstanceError):
        s.seed = 3  # frozen


# ------------------------------------------------------------------ demand


def test_same_seed_same_demand_different_seed_different():
    s = load_scenario()
    assert draw_vehicles(s) == draw_vehicles(s)
    assert draw_vehicles(s) != draw_vehicles(s.with_overrides({"seed": 2}))


def test_departures_do_not_depend_on_mpr():
    s = load_scenario()
    a = [(v.lane, v.depart_s) for v in draw_vehicles(s)]
    b = [(v.lane, v.depart_s) for v in draw_vehicles(s.with_overrides({"demand.mpr": 0.2}))]
    assert a == b


@pytest.mark.parametrize("mpr", [0.1, 0.5, 0.7, 0.9])
def test_connected_share_matches_mpr_within_binomial_tolerance(mpr):
    s = load_scenario(None, {"demand.mpr": mpr, "demand.window_s": 3600.0,
                             "simulation.end_s": 4000.0})
    vehicles = draw_vehicles(s)
    for lane in (0, 1):
        lane_v = [v for v in vehicles if v.lane == lane]
        n = len(lane_v)
        assert n == 1300
        share = sum(v.connected for v in lane_v) / n
        # the expected share saturates at the non-slow share of the lane
        p = min(mpr, 1.0 - s.demand.slow_share[lane])
        sd = math.sqrt(p * (1 - p) / n)
        assert abs(share - p) <= 4 * sd + 1.0 / n, (lane, share, p)
    slow = [v for v in vehicles if v.vtype == "slow"]
    assert all(v.lane == 0 and not v.connected for v in slow)
    p = s.demand.slow_share[0]
    assert abs(len(slow) / 1300 - p) <= 4 * math.sqrt(p * (1 - p) / 1300)


def test_connected_probability_saturates():
    assert connected_probability(0.7, 0.15) == pytest.approx(0.7 / 0.85)
    assert connected_probability(1.0, 0.15) == 1.0
    assert connected_probability(0.5, 1.0) == 0.0


def test_controlled_cav_is_the_last_connected_vehicle_of_lane_1():
    s = load_scenario()
    vehicles = draw_vehicles(s)
    lane1 = [v for v in vehicles if v.lane == 1]
    cav_pos = [i for i, v in enumerate(lane1) if v.vtype == "cav"]
    assert len(cav_pos) == 1 and lane1[cav_pos[0]].vehicle_id == "cav"
    assert not any(v.connected for v in lane1[cav_pos[0] + 1:])
    # one from the end: exactly one connected vehicle departs after the CAV
    lane1b = [v for v in draw_vehicles(s.with_overrides({"controlled_cav.index_from_end": 1}))
              if v.lane == 1]
    k = next(i for i, v in enumerate(lane1b) if v.vtype == "cav")
    assert sum(v.connected for v in lane1b[k + 1:]) == 1
    # no connected vehicle at all: the last vehicle of the lane is taken
    lane1c = [v for v in draw_vehicles(s.with_overrides({"demand.mpr": 0.0})) if v.lane == 1]
    assert lane1c[-1].vtype == "cav"
    # no vehicle in the CAV's lane: a clear error
    with pytest.raises(ScenarioError, match="controlled_cav.lane"):
        generate_run_files(s.with_overrides({"demand.volumes_vphpl": [1300, 0]}),
                           Path("/nonexistent-never-created/run"))


# ------------------------------------------------------------------ generated files


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    base = tmp_path_factory.mktemp("gen")
    s = load_scenario()
    return s, generate_run_files(s, base / "run")


def test_generated_files(generated):
    s, rf = generated
    for p in (rf.sumocfg_file, rf.net_file, rf.routes_file, rf.tls_file, rf.scenario_file,
              rf.manifest_file):
        assert p.is_file() and p.parent == rf.run_dir
    assert load_scenario(rf.scenario_file) == s
    tls = ET.parse(rf.tls_file).getroot().find("tlLogic")
    assert [(float(p.get("duration")), p.get("state")) for p in tls.findall("phase")] == [
        (20.0, "GG"), (2.0, "yy"), (20.0, "rr")]
    net = ET.parse(rf.net_file).getroot()
    lanes = {ln.get("id"): float(ln.get("length")) for ln in net.iter("lane")}
    assert lanes["upstream_0"] == lanes["upstream_1"] == 500.0  # stop line at 500 m
    assert lanes["downstream_0"] == 400.0
    assert float(next(ln for ln in net.iter("lane") if ln.get("id") == "upstream_1")
                 .get("speed")) == 15.0
    routes = ET.parse(rf.routes_file).getroot()
    departs = [float(v.get("depart")) for v in routes.iter("vehicle")]
    assert departs == sorted(departs) and 0 <= departs[0] and departs[-1] < 50
    assert len(departs) == 2 * round(1300 * 50 / 3600)
    cav = routes.find("vType[@id='cav']")
    params = {p.get("key"): p.get("value") for p in cav.iter("param")}
    assert cav.get("emissionClass") == "Energy/unknown" and cav.get("mass") == "1550"
    assert params["has.battery.device"] == "true" and params["rotatingMass"] == "155"
    assert routes.find("vType[@id='cv']").get("tau") == "0.9"
    cfg = ET.parse(rf.sumocfg_file).getroot()
    assert cfg.find("time/step-length").get("value") == "0.5"
    assert cfg.find("random_number/seed").get("value") == "1"


def test_same_seed_identical_files_different_seed_different(tmp_path):
    s = load_scenario()
    a = generate_run_files(s, tmp_path / "a")
    b = generate_run_files(s, tmp_path / "b")
    c = generate_run_files(s.with_overrides({"seed": 2}), tmp_path / "c")
    for name in ("routes.rou.xml", "tls.add.xml", "run.sumocfg", "corridor.net.xml"):
        assert (a.run_dir / name).read_bytes() == (b.run_dir / name).read_bytes(), name
    assert a.routes_file.read_bytes() != c.routes_file.read_bytes()


def _leftovers(parent: Path):
    return sorted(p.name for p in parent.iterdir() if p.name.startswith("."))


@pytest.mark.parametrize("stage", ["netconvert", "tls"])
def test_failure_leaves_nothing_behind(tmp_path, monkeypatch, stage):
    def boom(*_a, **_k):
        raise GenerationError(f"injected failure in {stage}")

    if stage == "netconvert":
        monkeypatch.setenv(run_files.NETWORK_CACHE_ENV, "off")   # netconvert must run
        monkeypatch.setattr(run_files, "_run_netconvert", boom)
    else:  # after netconvert succeeded and several files exist
        monkeypatch.setattr(sumo_xml, "tls_xml", boom)
    with pytest.raises(GenerationError, match="injected"):
        generate_run_files(load_scenario(), tmp_path / "run")
    assert not (tmp_path / "run").exists()
    assert list(tmp_path.iterdir()) == []


def test_failed_overwrite_keeps_the_old_run(tmp_path, monkeypatch):
    s = load_scenario()
    rf = generate_run_files(s, tmp_path / "run")
    before = rf.routes_file.read_bytes()
    with pytest.raises(GenerationError, match="already exists"):
        generate_run_files(s, tmp_path / "run")
    monkeypatch.setattr(sumo_xml, "tls_xml", lambda *_a: 1 / 0)
    with pytest.raises(ZeroDivisionError):
        generate_run_files(s.with_overrides({"seed": 5}), tmp_path / "run", overwrite=True)
    assert rf.routes_file.read_bytes() == before
    assert _leftovers(tmp_path) == []
    monkeypatch.undo()
    generate_run_files(s.with_overrides({"seed": 5}), tmp_path / "run", overwrite=True)
    assert rf.routes_file.read_bytes() != before and _leftovers(tmp_path) == []


def test_network_cache_gives_netconverts_file_and_runs_it_once_per_geometry(tmp_path, monkeypatch):
    calls = []
    original = run_files._run_netconvert

    def counting(*args, **kwargs):
        calls.append(args)
        return original(*args, **kwargs)

    monkeypatch.setattr(run_files, "_run_netconvert", counting)
    monkeypatch.setenv(run_files.NETWORK_CACHE_ENV, "off")
    s = load_scenario()
    longer = s.with_overrides({"geometry.after_signal_m": 400.0})
    plain = generate_run_files(s, tmp_path / "plain")
    plain_longer = generate_run_files(longer, tmp_path / "plain-longer")
    assert len(calls) == 2
    monkeypatch.setenv(run_files.NETWORK_CACHE_ENV, str(tmp_path / "net-cache"))
    runs = [generate_run_files(s.with_overrides({"seed": k, "demand.mpr": 0.5}), tmp_path / f"c{k}")
            for k in (1, 2)] + [generate_run_files(longer, tmp_path / f"l{k}") for k in (1, 2)]
    assert len(calls) == 4                    # once per geometry, not per run
    assert len(list((tmp_path / "net-cache").glob("*.net.xml"))) == 2
    for run, reference in zip(runs, [plain, plain, plain_longer, plain_longer]):
        assert run.net_file.read_bytes() == reference.net_file.read_bytes()
    assert plain.net_file.read_bytes() != plain_longer.net_file.read_bytes()


def test_netconvert_failure_is_reported(tmp_path, monkeypatch):
    monkeypatch.setattr(run_files, "find_sumo_binary", lambda name: "/bin/false")
    with pytest.raises(GenerationError, match="netconvert failed"):
        generate_run_files(load_scenario(), tmp_path / "run")
    assert list(tmp_path.iterdir()) == []
