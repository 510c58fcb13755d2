"""SumoSession against real SUMO (libsumo) on the default scenario.

One Krauss run (~125 s simulated) is shared by most tests; the whole file runs in a few
seconds.  libsumo is a process-wide singleton, so sessions here run one after another.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Dict, List

import pytest

from ecolc_model.signal import PhaseInterval
from sumo_bridge.metrics import CavMetrics
from sumo_bridge.records import StepResult
from sumo_bridge.scenario import load_scenario
from sumo_bridge.sim import SimulationError, SumoSession
from sumo_bridge.spat import classify_signal, phase_intervals

STOP_LINE_M = 500.0
LIMIT_MPS = 15.0
EPS = 1e-6


# ------------------------------------------------------------------ pure helpers


def test_phase_intervals_of_the_fixed_time_plan():
    phases = [(20.0, "GG"), (2.0, "yy"), (20.0, "rr")]
    # in the yellow phase that ends at t = 64
    iv = phase_intervals(phases, 1, current_phase=1, next_switch_s=64.0, horizon_s=60.0)
    assert iv[0] == PhaseInterval("yellow", 62.0, 64.0)
    assert iv[1] == PhaseInterval("red", 64.0, 84.0)
    assert iv[2] == PhaseInterval("green", 84.0, 104.0)
    assert iv[-1].end_s >= 64.0 + 60.0
    assert all(a.end_s == b.start_s for a, b in zip(iv, iv[1:]))
    # consecutive phases of one class merge (two green phases back to back)
    iv2 = phase_intervals([(10.0, "G"), (10.0, "g"), (3.0, "y"), (20.0, "r")], 0, 1, 25.0)
    assert iv2[0] == PhaseInterval("green", 5.0, 25.0)
    assert classify_signal("u") == "red" and classify_signal("O") == "green"


def test_metrics_segment_weighting_and_stops():
    m = CavMetrics(100.0, 200.0, 1.0, power_fn=lambda v, a: 1000.0)
    # 90 -> 110 m: half of the step is inside the segment
    m.observe(0.0, 90.0, 20.0, 0.0, 1.0, False, math.inf, math.nan)
    m.observe(1.0, 110.0, 20.0, 0.0, 1.0, False, math.inf, math.nan)
    assert m.energy_road_load_J == pytest.approx(500.0)
    assert m.energy_battery_J == pytest.approx(0.5 * 3600.0)
    assert m.entry_s == pytest.approx(0.5)
    m.observe(2.0, 120.0, 0.0, -10.0, 0.0, True, 5.0, 0.0)  # stop
    m.observe(3.0, 120.0, 0.0, 0.0, 0.0, True, 5.0, 0.0)
    m.observe(4.0, 130.0, 10.0, 10.0, 0.0, True, 4.0, 5.0)  # closing in: ttc 4/5
    assert m.stops == 1 and m.min_gap_m == 4.0 and m.min_ttc_s == pytest.approx(0.8)
    m.observe(5.0, 230.0, 10.0, 0.0, 0.0, False, math.inf, math.nan)
    assert m.exit_s == pytest.approx(4.7) and m.completed


# ------------------------------------------------------------------ shared Krauss run


@dataclass
class Run:
    summary: dict
    steps: List[StepResult] = field(default_factory=list)
    signal: List[Dict[int, str]] = field(default_factory=list)  # state after each step
    #: SUMO's own link state letters after each step (libsumo, not through our code)
    letters: List[str] = field(default_factory=list)
    link_of_lane: Dict[int, int] = field(default_factory=dict)   # from libsumo directly
    files: object = None


def _run(tmp_path, mode, on_step=None, max_steps=100000) -> Run:
    import libsumo

    session = SumoSession(load_scenario(), tmp_path / mode, cav_mode=mode)
    run = Run(summary={})
    with session:
        run.files = session.files
        tls = session.scenario.signal.intersection_id
        for link, links in enumerate(libsumo.trafficlight.getControlledLinks(tls)):
            for incoming, _, _ in links:   # lane ids "<edge>_<index>"
                run.link_of_lane.setdefault(int(incoming.rsplit("_", 1)[1]), link)
        while not session.done and len(run.steps) < max_steps:
            r = session.step()
            run.steps.append(r)
            run.signal.append({0: session.signal_state(0), 1: session.signal_state(1)})
            run.letters.append(libsumo.trafficlight.getRedYellowGreenState(tls))
            if on_step:
                on_step(session, r)
        run.summary = session.summary()
    return run


@pytest.fixture(scope="module")
def krauss(tmp_path_factory) -> Run:
    return _run(tmp_path_factory.mktemp("krauss"), "krauss")


def _tracks(run: Run):
    tracks: Dict[str, list] = {}
    for k, r in enumerate(run.steps):
        for tr in r.truth:
            tracks.setdefault(tr.vehicle_id, []).append((k, tr))
    return tracks


def test_run_finishes_with_the_cav_done(krauss):
    states = [r.cav_state for r in krauss.steps]
    assert states[0] == "waiting" and states[-1] == "done"
    order = {"waiting": 0, "driving": 1, "done": 2}
    assert all(order[a] <= order[b] for a, b in zip(states, states[1:]))
    assert all((r.ego is None) == (r.cav_state != "driving") for r in krauss.steps)
    assert 100.0 <= krauss.steps[-1].time_s <= 200.0
    times = [r.time_s for r in krauss.steps]
    assert all(b - a == pytest.approx(0.5) for a, b in zip(times, times[1:]))


def test_speeds_and_accelerations_are_physical(krauss):
    for r in krauss.steps:
        for tr in r.truth:
            assert -EPS <= tr.speed_mps <= LIMIT_MPS + EPS, tr
            assert -9.0 - EPS <= tr.accel_mps2 <= 2.6 + EPS, tr
            assert tr.lane in (0, 1)


def test_positions_are_monotone_per_vehicle(krauss):
    tracks = _tracks(krauss)
    assert len(tracks) == len(krauss.files.vehicles)  # every planned vehicle was inserted
    for vid, track in tracks.items():
        xs = [tr.position_m for _, tr in track]
        assert all(b >= a - EPS for a, b in zip(xs, xs[1:])), vid
        assert 0.0 <= xs[0] <= 900.0 and xs[-1] <= 900.0
        steps = [k for k, _ in track]
        assert steps == list(range(steps[0], steps[0] + len(steps))), f"{vid} teleported"


def test_no_collisions(krauss):
    assert krauss.summary["collisions"] == 0 and krauss.summary["cav_collisions"] == 0
    for r in krauss.steps:  # same-lane spacing stays positive
        by_lane: Dict[int, list] = {}
        for tr in r.truth:
            by_lane.setdefault(tr.lane, []).append(tr.position_m)
        for xs in by_lane.values():
            xs.sort()
            assert all(b - a >= 5.0 - 0.2 for a, b in zip(xs, xs[1:]))


def sumo_letter(run: Run, k: int, lane: int) -> str:
    """SUMO's state letter for ``lane``'s link as applied during step ``k`` (read after it)."""
    return run.letters[k][run.link_of_lane[lane]]


def test_vehicles_stop_at_red_and_cross_only_on_green_or_yellow(krauss):
    # judged by SUMO's own letters (G/g green, y yellow, r red), not by our classification
    crossings = []
    tracks = _tracks(krauss)
    for vid, track in tracks.items():
        for (_, a), (k, b) in zip(track, track[1:]):
            if a.position_m < STOP_LINE_M <= b.position_m:
                crossings.append((vid, k, sumo_letter(krauss, k, b.lane)))
    assert crossings and all(letter in "Ggy" for _, _, letter in crossings), crossings
    assert any(vid == "cav" for vid, _, _ in crossings)
    waiting_at_red = [
        tr for k, r in enumerate(krauss.steps) for tr in r.truth
        if sumo_letter(krauss, k, tr.lane) == "r" and tr.speed_mps < 0.1
        and STOP_LINE_M - 10.0 <= tr.position_m < STOP_LINE_M]
    assert waiting_at_red, "nobody stopped at the red light"


#: SAE J2735 MovementPhaseState for SUMO's link state letters (SUMO's "signal state
#: definitions"; written out here, independently of sumo_bridge.convert): the
#: letters the default scenario's plan uses. A letter outside this table fails the
#: test below, so that its meaning is decided, not defaulted.
J2735_OF_SUMO_LETTER = {"G": 6,   # green, priority: protected-Movement-Allowed
                        "y": 8,   # amber: protected-clearance
                        "r": 3}   # red: stop-And-Remain


def test_spat_event_states_are_sumos_own_letters(krauss):
    """Every state of every /spat message (current and upcoming) against the letter SUMO
    applied for the CAV's link during the steps it covers: a red/green swap in the
    SUMO -> J2735 map, or a shifted interval, fails here."""
    from sumo_bridge import convert

    assert set("".join(krauss.letters)) <= set(J2735_OF_SUMO_LETTER), set("".join(krauss.letters))
    times = [r.time_s for r in krauss.steps]
    checked, states = 0, set()
    for k, r in enumerate(krauss.steps):
        if r.spat is None:
            continue
        (movement,) = convert.spat_msg(r, "tls").movements
        link = movement.signal_group - 1
        assert link == krauss.link_of_lane[r.ego.lane]
        # the state from now on is what SUMO applies during the next step
        if k + 1 < len(krauss.steps):
            assert movement.event_state == J2735_OF_SUMO_LETTER[krauss.letters[k + 1][link]], r.time_s
        for iv in movement.upcoming:
            # steps j whose interval (t[j-1], t[j]] starts inside [start, end)
            for j in range(k + 1, len(krauss.steps)):
                if iv.start_time_s - 1e-9 <= times[j - 1] < iv.end_time_s - 1e-9:
                    assert iv.event_state == J2735_OF_SUMO_LETTER[krauss.letters[j][link]], \
                        (r.time_s, times[j], iv)
                    checked += 1
                    states.add(iv.event_state)
    assert states == {3, 6, 8} and checked > 1000, (states, checked)


def test_v2v_reports_come_only_from_connected_vehicles(krauss):
    seen = 0
    for r in krauss.steps:
        types = {tr.vehicle_id: tr.vtype for tr in r.truth}
        ids = [rep.vehicle_id for rep in r.v2v]
        assert all(types[i] == "cv" for i in ids)
        assert "cav" not in ids
        assert sorted(ids) == sorted(i for i, t in types.items() if t == "cv")
        assert all(rep.stamp_s == r.time_s for rep in r.v2v)
        seen += len(ids)
    assert seen > 0
    total = [v for v in krauss.files.vehicles]
    share = sum(v.vtype in ("cv", "cav") for v in total) / len(total)
    assert abs(share - 0.7) < 0.25  # 36 vehicles at MPR 0.7 (binomial spread)


def test_v2v_leader_gap_and_speed_match_ground_truth(krauss):
    checked = 0
    for r in krauss.steps:
        truth = {tr.vehicle_id: tr for tr in r.truth}
        for rep in r.v2v:
            me = truth[rep.vehicle_id]
            assert (rep.lane, rep.position_m, rep.speed_mps, rep.accel_mps2) == (
                me.lane, me.position_m, me.speed_mps, me.accel_mps2)
            ahead = [tr for tr in r.truth if tr.lane == me.lane and tr.position_m > me.position_m]
            if ahead:
                leader = min(ahead, key=lambda tr: tr.position_m)
                gap = leader.position_m - 5.0 - me.position_m  # bumper to bumper
            if ahead and gap <= 150.0 - 0.2:
                assert rep.has_leader, (r.time_s, rep)
                assert rep.gap_m == pytest.approx(gap, abs=0.15)  # internal junction lane 0.1 m
                assert rep.leader_speed_mps == leader.speed_mps
                checked += 1
            elif not ahead or gap > 150.0 + 0.2:
                assert not rep.has_leader and rep.gap_m == math.inf
    assert checked > 100


def test_ego_and_spat(krauss):
    from sumo_bridge import convert

    spat_steps = 0
    for k, r in enumerate(krauss.steps):
        if r.ego is None:
            assert r.spat is None
            continue
        cav = next(tr for tr in r.truth if tr.vehicle_id == "cav")
        assert (r.ego.position_m, r.ego.speed_mps, r.ego.lane) == (
            cav.position_m, cav.speed_mps, cav.lane)
        assert r.ego.lane == 1  # the CAV keeps its lane
        dist = STOP_LINE_M - r.ego.position_m
        if 0.0 <= dist <= 350.0:
            s = r.spat
            assert s is not None and r.spat_signal_group == 2 and s.stamp_s == r.time_s
            assert s.stop_line_m == STOP_LINE_M
            msg = convert.spat_msg(r, "tls")
            (movement,) = msg.movements
            assert msg.intersection_id == "tls" and movement.signal_group == 2
            assert msg.distance_to_stop_line_m == pytest.approx(dist)
            # SPaT gives the state from now on; SUMO's switch at "now" happens in the next step
            nxt = krauss.signal[k + 1][1] if k + 1 < len(krauss.signal) else s.phases[0].state
            assert s.phases[0].state == (krauss.signal[k][1] if s.phases[0].start_s < r.time_s else nxt)
            assert (movement.min_end_time_s == movement.max_end_time_s == movement.likely_end_time_s
                    == s.phases[0].end_s)
            assert s.phases[0].start_s <= r.time_s < s.phases[0].end_s
            assert s.phases[-1].end_s >= r.time_s + 60.0
            assert all(a.end_s == b.start_s and a.state != b.state
                       for a, b in zip(s.phases, s.phases[1:]))
            spat_steps += 1
        else:
            assert r.spat is None
    assert spat_steps > 40


def test_summary_fields_are_present_and_plausible(krauss):
    s = krauss.summary
    json.dumps(s)  # serialisable
    for key in ("energy_road_load_J", "energy_battery_J", "energy_battery_consumed_J",
                "travel_time_s", "stops", "min_gap_m", "min_ttc_s", "collisions",
                "overrides", "lane_changes_in_front", "steps", "energy_model"):
        assert key in s, key
    assert s["segment_completed"] and s["cav_state"] == "done"
    assert s["energy_road_load_J"] > 0 and s["energy_battery_consumed_J"] > 0
    ratio = s["energy_battery_consumed_J"] / s["energy_road_load_J"]
    print(f"battery/road-load energy ratio (krauss): {ratio:.3f}")
    assert 0.5 <= ratio <= 2.0
    assert 700.0 / 15.0 <= s["travel_time_s"] <= 200.0
    assert s["stops"] >= 0 and s["min_gap_m"] > 0 and s["overrides"] == 0
    assert s["steps"] == len(krauss.steps)
    # a kinetic-energy floor: reaching ~15 m/s at least once from the stop line
    assert s["energy_road_load_J"] > 0.5 * 1.1 * 1550 * 10.0 ** 2


def test_energy_at_equal_boundary_states_of_a_sumo_run(krauss):
    """Boundary speeds from the CAV's own track, and the dissipated energy no less than
    the rolling resistance over the 700 m (road load + brakes, never negative)."""
    s = krauss.summary
    cav = [(tr.position_m, tr.speed_mps) for r in krauss.steps for tr in r.truth
           if tr.vehicle_id == "cav"]
    def speed_at(x_m):
        (x0, v0), (x1, v1) = next((a, b) for a, b in zip(cav, cav[1:]) if a[0] < x_m <= b[0])
        return min(v0, v1) - 1e-9, max(v0, v1) + 1e-9
    lo, hi = speed_at(150.0)
    assert lo <= s["v_entry_mps"] <= hi
    lo, hi = speed_at(850.0)
    assert lo <= s["v_exit_mps"] <= hi
    k = 0.5 * 1.1 * 1550.0
    assert s["segment_kinetic_energy_change_J"] == pytest.approx(
        k * (s["v_exit_mps"] ** 2 - s["v_entry_mps"] ** 2))
    assert s["energy_road_load_dissipated_J"] == pytest.approx(
        s["energy_road_load_J"] - s["segment_kinetic_energy_change_J"])
    assert s["energy_road_load_dissipated_J"] > 0.99 * 0.008 * 1550.0 * 9.81 * 700.0


def test_same_seed_same_run(tmp_path, krauss):
    again = _run(tmp_path, "krauss")
    assert again.summary["energy_battery_J"] == krauss.summary["energy_battery_J"]
    assert [r.truth for r in again.steps[:150]] == [r.truth for r in krauss.steps[:150]]


# ------------------------------------------------------------------ external control


def test_external_accel_command_changes_the_trajectory(tmp_path, krauss):
    log = {"phase": [], "speeds": [], "overrides": []}

    def responder(session: SumoSession, r: StepResult):
        if r.ego is None:
            return
        n = len(log["speeds"])
        # 0..5: hold 0; 6..13: brake at -1; 14..21: ask for +5 (above accel 2.6)
        a = 0.0 if n < 6 else (-1.0 if n < 14 else (5.0 if n < 22 else 0.0))
        log["speeds"].append(r.ego.speed_mps)
        log["overrides"].append(session.overrides)
        log["phase"].append(a)
        session.apply_accel(a)

    run = _run(tmp_path, "external", on_step=responder, max_steps=400)
    v, ov = log["speeds"], log["overrides"]
    # commands issued after sample n apply to the step that yields sample n + 1
    for n in range(6, 13):
        assert v[n + 1] - v[n] == pytest.approx(-0.5, abs=1e-6), n
    assert ov[13] == ov[6]  # braking as commanded: SUMO did not intervene
    for n in range(14, 21):
        assert v[n + 1] - v[n] <= 2.6 * 0.5 + 1e-6  # capped by SUMO's accel limit
    assert ov[21] > ov[13]  # ... and counted as overrides
    # the trajectory differs from the Krauss run
    cav_k = [tr.position_m for r in krauss.steps for tr in r.truth if tr.vehicle_id == "cav"]
    cav_e = [tr.position_m for r in run.steps for tr in r.truth if tr.vehicle_id == "cav"]
    assert abs(cav_k[20] - cav_e[20]) > 1.0
    assert run.summary["collisions"] == 0 and run.summary["commanded_steps"] > 0
    with pytest.raises(SimulationError, match="external"):
        SumoSession(load_scenario(), tmp_path / "k", cav_mode="krauss").apply_accel(1.0)


def test_glosa_mode_runs(tmp_path):
    import libsumo

    devices = []

    def probe(session, r):
        if r.ego is not None and not devices:
            devices.append(libsumo.vehicle.getParameter("cav", "has.glosa.device"))

    run = _run(tmp_path, "glosa", on_step=probe)
    assert devices == ["true"]
    assert run.summary["segment_completed"] and run.summary["energy_battery_consumed_J"] > 0
    assert run.summary["collisions"] == 0


# ------------------------------------------------------------------ lifecycle and errors


def test_one_session_per_process_and_errors_are_simulation_errors(tmp_path):
    first = SumoSession(load_scenario(), tmp_path / "a", cav_mode="krauss").start()
    try:
        with pytest.raises(SimulationError, match="singleton"):
            SumoSession(load_scenario(), tmp_path / "b", cav_mode="krauss").start()
        first.step()
    finally:
        first.close()
    with pytest.raises(SimulationError, match="started"):
        first.step()
    with pytest.raises(SimulationError, match="SUMO failed to start"):
        SumoSession(load_scenario(), tmp_path / "c", cav_mode="krauss",
                    extra_sumo_args=["--no-such-option"]).start()
    # the slot is free again after a failed start; a SUMO error inside step() is wrapped
    import libsumo

    with SumoSession(load_scenario(), tmp_path / "d", cav_mode="external") as s:
        while s.step().ego is None:
            pass
        libsumo.vehicle.remove("cav")  # the CAV vanishes behind the session's back
        s.apply_accel(0.0)
        with pytest.raises(SimulationError, match=r"SUMO error at t = .*cav"):
            s.step()
        with pytest.raises(SimulationError):
            s.step()  # the session closed itself


def test_end_time_stops_the_run(tmp_path):
    sc = load_scenario(None, {"simulation.end_s": 60.0})
    with SumoSession(sc, tmp_path / "e", cav_mode="krauss") as s:
        while not s.done:
            s.step()
        assert s.time_s == pytest.approx(60.0) and s.cav_state != "done"
        with pytest.raises(SimulationError, match="end time"):
            s.step()
        assert s.summary()["travel_time_s"] is None


def test_traci_backend(tmp_path):
    with SumoSession(load_scenario(), tmp_path / "t", cav_mode="krauss", backend="traci") as s:
        for _ in range(20):
            r = s.step()
        assert s.backend == "traci" and r.truth
