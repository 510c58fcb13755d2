"""ecolc_eval.studies.oracle_replay: how an oracle run's foresight is scored and compared."""
from __future__ import annotations


import pytest

from ecolc_eval.studies.oracle_replay import (capture_ratio, compare, convergence, first_exact_pass, foresight,
                                      in_front_exact, last_pass_per_seed, matched, out_path, pass_totals)


def lc(t, vid, to_lane=1, from_lane=0):
    return {"time_s": t, "vehicle_id": vid, "from_lane": from_lane, "to_lane": to_lane,
            "position_m": 100.0, "speed_mps": 10.0}


def cut(t, vid, to_lane=1):
    return {"time_s": t, "vehicle_id": vid, "from_lane": 0, "to_lane": to_lane, "position_m": 120.0, "gap_m": 20.0}


def test_matched_needs_vehicle_target_lane_and_time_within_tolerance():
    told = [lc(10.25, "a"), lc(20.25, "b"), lc(30.25, "c", to_lane=0, from_lane=1)]
    lived = [lc(10.75, "a"),            # 0.5 s later: the same change
             lc(21.25, "b"),            # 1 s later: another one
             lc(30.25, "c", to_lane=1)]  # other target lane
    assert matched(lived, told) == 1
    assert matched(told, lived) == 1
    assert matched([], told) == 0


def test_foresight_of_an_exact_run():
    told = [lc(10.25, "a"), lc(40.25, "b")]
    f = foresight(told, list(told), [cut(10.5, "a")], [cut(11.0, "a")])
    assert f["recall"] == f["precision"] == 1.0 and f["identical"]
    assert f["cut_ins_foreseen"] == f["cut_ins_lived"] == 1 and f["cut_ins_told_that_happened"] == 1
    assert in_front_exact(f)


def test_foresight_of_a_run_that_lived_other_changes():
    told = [lc(10.25, "a"), lc(40.25, "b")]
    lived = [lc(10.25, "a"), lc(45.25, "b"), lc(50.25, "c")]
    f = foresight(told, lived, told_cut_ins=[cut(41.0, "b")], lived_cut_ins=[cut(46.0, "b"), cut(50.5, "c")])
    assert f["recall"] == pytest.approx(1 / 3) and f["precision"] == pytest.approx(1 / 2)
    assert not f["identical"]
    # neither lived cut-in had been told (b came 5 s later, c not at all); the told one did not happen
    assert f["cut_ins_foreseen"] == 0 and f["cut_ins_told_that_happened"] == 0
    assert not in_front_exact(f)


def test_foresight_without_lane_changes_is_undefined_not_zero():
    f = foresight([], [], [], [])
    assert f["recall"] is None and f["precision"] is None and f["identical"] and in_front_exact(f)


def test_first_exact_pass_takes_the_earliest_and_skips_seeds_without_one():
    exact = {"cut_ins_foreseen": 1, "cut_ins_lived": 1, "cut_ins_told_that_happened": 1, "cut_ins_told": 1}
    wrong = {"cut_ins_foreseen": 0, "cut_ins_lived": 1, "cut_ins_told_that_happened": 1, "cut_ins_told": 1}
    passes = [{"pass": 1, "per_seed": {1: wrong, 2: exact, 3: wrong}},
              {"pass": 2, "per_seed": {1: exact, 2: exact, 3: wrong}}]
    assert first_exact_pass(passes) == {1: 2, 2: 1}


def test_pass_totals_pool_cut_ins_over_seeds():
    a = foresight([lc(10.25, "a")], [lc(10.25, "a")], [cut(10.5, "a")], [cut(10.5, "a")])
    b = foresight([lc(10.25, "a")], [lc(12.25, "a")], [cut(10.5, "a")], [cut(12.5, "a")])
    t = pass_totals([a, b])
    assert t["n_seeds"] == 2 and t["identical_seeds"] == 1 and t["in_front_exact_seeds"] == 1
    assert t["cut_in_recall"] == 0.5 and t["cut_in_precision"] == 0.5
    assert t["lane_change_recall_mean"] == 0.5


def test_capture_ratio_only_for_an_oracle_that_gains_significantly():
    assert capture_ratio({"mean": -2.0}, {"mean": -8.0, "ci95": [-10.0, -6.0]}) == pytest.approx(0.25)
    assert capture_ratio({"mean": 3.0}, {"mean": -6.0, "ci95": [-9.0, -3.0]}) == pytest.approx(-0.5)  # eco-lc loses
    assert capture_ratio({"mean": -2.0}, {"mean": -0.1, "ci95": [-1.0, 0.8]}) is None   # may be no gain
    assert capture_ratio({"mean": -2.0}, {"mean": 1.0, "ci95": [0.5, 1.5]}) is None
    assert capture_ratio({"mean": None}, {"mean": -1.0, "ci95": [-2.0, -0.5]}) is None


def test_compare_uses_only_seeds_all_three_completed():
    runs = {"eco-nolc": {1: {"energy_road_load_J": 100.0, "travel_time_s": 60.0, "energy_mmpevem_J": 50.0},
                         2: {"energy_road_load_J": 100.0, "travel_time_s": 60.0, "energy_mmpevem_J": 50.0}},
            "eco-lc": {1: {"energy_road_load_J": 99.0, "travel_time_s": 60.0, "energy_mmpevem_J": 50.0},
                       2: {"energy_road_load_J": 101.0, "travel_time_s": 61.0, "energy_mmpevem_J": 51.0}}}
    oracle = {1: {"energy_road_load_J": 96.0, "travel_time_s": 60.0, "energy_mmpevem_J": 48.0}}
    c = compare(oracle, runs)
    assert c["seeds"] == [1]
    e = c["energy_road_load_J"]
    assert e["eco-oracle_vs_eco-nolc"]["change_pct"] == pytest.approx([-4.0])
    assert e["eco-lc_vs_eco-nolc"]["change_pct"] == pytest.approx([-1.0])
    assert e["capture_ratio"] is None          # one pair: no CI, so no ratio


def test_the_clean_oracle_mode_reaches_the_oracle_runs_predictor_and_its_own_folders(tmp_path, monkeypatch):
    import json

    from ecolc_eval.studies import lc_runs, oracle_replay

    assert oracle_replay.series_dir("eco-nolc", 2) == "oracle_from_eco-nolc_p2"
    assert oracle_replay.series_dir("eco-nolc", 2, "cut_ins") == "oracle_from_eco-nolc_cut_ins_p2"
    told = tmp_path / "eco-nolc" / "s1"
    told.mkdir(parents=True)
    (told / oracle_replay.EVENTS_FILE).write_text(json.dumps([]))
    seen = []
    worlds = []
    monkeypatch.setattr(lc_runs, "run_all", lambda specs, root, workers, scenario_path=None:
                        (seen.extend(specs), worlds.append(scenario_path)))
    oracle_replay.run_series(tmp_path, "eco-nolc", [1], 1, 1, oracle_replay.SETTINGS["paper"], "cut_ins",
                             "scenarios/lane_drop.yaml")
    assert worlds == ["scenarios/lane_drop.yaml"]
    (spec,) = seen
    assert spec.controller == "eco-oracle" and spec.name == "oracle_from_eco-nolc_cut_ins_p1/s1"
    assert spec.node_params["PredictorNode"] == {"lane_change.variant": "paper", "lane_change.threshold": 2.5,
                                                 "oracle_mode": "cut_ins"}
    assert spec.node_params["SumoBridge"]["oracle_events_file"].endswith("eco-nolc/s1/lane_changes.json")


def test_convergence_counts_the_passes_until_told_equals_lived():
    same = foresight([lc(10.25, "a")], [lc(10.25, "a")], [], [])
    other = foresight([lc(10.25, "a")], [lc(12.25, "a")], [], [])
    # seed 1 converges in pass 1 and is not run again; seed 2 in pass 3; seed 3 never (4 passes)
    passes = [{"pass": 1, "per_seed": {1: same, 2: other, 3: other}},
              {"pass": 2, "per_seed": {2: other, 3: other}},
              {"pass": 3, "per_seed": {2: same, 3: other}},
              {"pass": 4, "per_seed": {3: other}}]
    c = convergence(passes, [1, 2, 3])
    assert c["per_seed"] == {1: 1, 2: 3, 3: None}
    assert c["converged_seeds"] == 2 and c["passes_run"] == 4 and c["passes_to_convergence"]["mean"] == 2.0
    assert last_pass_per_seed(passes) == {1: 1, 2: 3, 3: 4}


def test_each_oracle_mode_has_its_own_document():
    assert str(out_path(None, "", "cut_ins")) == "results/oracle_cut_ins.json"
    assert str(out_path(None, "_paper_ramped", "full")) == "results/oracle_paper_ramped.json"
    assert str(out_path("/tmp/o.json", "", "cut_ins")) == "/tmp/o_cut_ins.json"
    assert str(out_path("/tmp/o_cut_ins.json", "", "cut_ins")) == "/tmp/o_cut_ins.json"
    assert str(out_path("/tmp/o_cut_ins_ramped.json", "", "cut_ins")) == "/tmp/o_cut_ins_ramped.json"
    assert str(out_path("/tmp/o.json", "", "full")) == "/tmp/o.json"
