"""The world study's tables from hand-made sweep runs and oracle documents (ecolc_eval.studies.world_study)."""
import json
from pathlib import Path

import pytest

from ecolc_eval.studies import world_study as ws


def _run(controller, seed, raw, fair, travel=60.0, cut_ins=(), out_dir="/nonexistent"):
    return {"status": "ok", "config": {"controller": controller, "seed": seed}, "out_dir": out_dir,
            "metrics": {ws.RAW: raw, ws.FAIR: fair, ws.TRAVEL: travel,
                        "cut_ins": [{"time_s": t} for t in cut_ins]}}


def _runs():
    runs = []
    for s in (401, 402, 403, 404):
        runs += [_run("krauss", s, 200.0, 180.0), _run("eco-nolc", s, 150.0, 120.0, cut_ins=(10.0,) if s == 401 else ()),
                 _run("eco-lc", s, 150.0 * (1 + 0.01 * s % 3), 120.0)]
    runs.append({"status": "failed", "config": {"controller": "eco-lc", "seed": 405}, "metrics": {}})
    return runs


def _oracle(ceiling_pct):
    change = {"mean": sum(ceiling_pct) / len(ceiling_pct), "std": 0.5, "n": len(ceiling_pct),
              "ci95": [min(ceiling_pct) - 1, max(ceiling_pct) + 1 if max(ceiling_pct) + 1 < 0 else max(ceiling_pct) + 1],
              "change_pct": ceiling_pct, "seeds": [401, 402]}
    reading = {"seeds": [401, 402], "cut_ins_in_front_per_run": {"mean": 0.5, "std": 0.7, "n": 2}}
    for k in ws.MEASURES:
        reading[k] = {"eco-oracle_vs_eco-nolc": change, "eco-lc_vs_eco-nolc": change, "capture_ratio": None}
    return {"command": "python -m ecolc_eval.studies.oracle_replay ...",
            "series": {"eco-nolc": {"convergence": {"converged": 2}, "readings": {"last_pass": reading}}}}


def test_comparisons_are_paired_per_seed_on_completed_runs():
    e = ws.world_entry("lane_drop", "shipped", _runs(), None, read_track=lambda p: None)
    nolc_krauss = e["comparisons"]["eco-nolc_vs_krauss"]
    assert nolc_krauss[ws.RAW]["mean"] == pytest.approx(-25.0)      # 150 vs 200 on every seed
    assert nolc_krauss[ws.FAIR]["mean"] == pytest.approx(-100.0 / 3)
    assert nolc_krauss[ws.RAW]["n"] == 4
    assert e["comparisons"]["eco-lc_vs_eco-nolc"][ws.RAW]["n"] == 4   # the failed seed 405 is out
    assert e["seeds"] == [401, 402, 403, 404]


def test_cut_in_counts_and_a_run_without_bag_gives_no_braking_value():
    e = ws.world_entry("lane_drop", "shipped", _runs(), None)
    f = e["cut_ins"]["eco-nolc"]
    assert f["cut_ins_per_run"]["mean"] == pytest.approx(0.25)
    assert f["runs_with_cut_ins"] == 1 and f["runs"] == 4
    assert f["runs_without_bag"] == 4                   # no run has a bag: no braking value at all
    assert f["braking_per_cut_in_J"] is None


def test_braking_comes_from_the_track_after_the_cut_in(tmp_path):
    (tmp_path / "bag").mkdir()
    track = {"time_s": [9.5, 10.0, 10.5], "speed_mps": [10.0, 10.0, 10.0], "accel_mps2": [-3.0, -2.0, 0.0]}
    runs = [_run("eco-nolc", 401, 100.0, 90.0, cut_ins=(10.0,), out_dir=str(tmp_path))]
    f = ws.cut_in_facts(ws.by_controller(runs)["eco-nolc"], read_track=lambda p: track)
    # only the sample at 10.0 s brakes inside [10, 20): P = -(k_m m a v) + road load
    assert f["braking_per_cut_in_J"]["n"] == 1
    assert 0.0 < f["braking_per_cut_in_J"]["mean"] < 1.1 * 1550 * 2.0 * 10.0 * 0.5


def test_a_ceiling_is_significant_only_when_its_ci_lies_below_zero():
    sig = ws.world_entry("bus_stop", "shipped", None, _oracle([-3.0, -2.5]))
    none = ws.world_entry("bus_stop", "shipped", None, _oracle([-1.0, 0.5]))
    assert ws.significant_ceiling(sig) == list(ws.MEASURES)
    assert ws.significant_ceiling(none) == []
    assert "In none of the worlds" in ws.summary_sentence({"worlds": [none]})
    assert "is a significant saving in bus stop (shipped)" in ws.summary_sentence({"worlds": [sig, none]})


def test_build_reads_the_worlds_folder_and_the_section_renders(tmp_path):
    (tmp_path / "worlds").mkdir()
    ws.runs_path(tmp_path, "on_ramp", "paper").write_text(json.dumps(_runs()))
    ws.oracle_path(tmp_path, "on_ramp", "paper").write_text(json.dumps(_oracle([-1.0, 0.5])))
    doc = ws.build(tmp_path, read_track=lambda p: None)
    assert [(e["world"], e["setting"]) for e in doc["worlds"]] == [("on_ramp", "paper")]
    text = ws.section(doc)
    assert text.startswith(ws.SECTION_HEAD)
    assert "on_ramp (paper)" in text and "-25.0 %" in text
    report = tmp_path / "REPORT.md"
    report.write_text("# r\n\n## Other\n\nkept\n")
    ws.write_section(doc, report)
    ws.write_section(doc, report)                        # replaced, not appended twice
    assert report.read_text().count(ws.SECTION_HEAD) == 1 and "kept" in report.read_text()


def test_a_missing_study_says_how_to_make_it():
    assert "Missing" in ws.section(None)
    assert ws.summary_sentence({"worlds": []}) == ""


def test_the_run_to_look_at_is_the_seed_where_eco_lc_costs_most():
    c = ws.by_controller(_runs())
    # eco-lc's energy 150 (1 + 0.01 * seed % 3): seed 404 has 404 % 3 = 2, the largest cost
    assert ws.worst_seed(c["eco-nolc"], c["eco-lc"]) == 404
    assert ws.worst_seed({}, {}) is None
    assert ws.draw_look(Path("/nonexistent"), {"world": "w", "setting": "s"}, c["eco-nolc"], c["eco-lc"]) == []
