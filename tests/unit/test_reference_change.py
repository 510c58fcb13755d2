"""The old-vs-new comparison of the same runs (ecolc_eval.studies.reference_change), hand-made runs."""
from __future__ import annotations

import json

from ecolc_eval.studies.reference_change import comparison_changes, controller_changes, index_runs, main, setting_of

PAPER = {"ControllerNode": {"mpc.energy_objective": "paper"}}


def _run(controller, seed, energy, node_params=None, travel=60.0):
    return {"status": "ok", "config": {"controller": controller, "seed": seed, "mpr": 0.7,
                                       "volume_vphpl": 1300.0, "overrides": {},
                                       "node_params": node_params or {}},
            "metrics": {"energy_road_load_J": energy, "energy_road_load_dissipated_J": energy + 10.0,
                        "travel_time_s": travel}}


def test_settings():
    assert setting_of(_run("eco-lc", 1, 1.0)["config"]) == "shipped"
    assert setting_of(_run("eco-lc", 1, 1.0, PAPER)["config"]) == "paper"
    assert setting_of(_run("krauss", 1, 1.0)["config"]) == "any"
    other = _run("eco-lc", 1, 1.0, {"ControllerNode": {"mpc.pace_weight": 5.0}})["config"]
    assert setting_of(other) is None
    elsewhere = dict(_run("eco-lc", 1, 1.0, PAPER)["config"], volume_vphpl=800.0)
    assert setting_of(elsewhere) is None        # another point of a sweep is not the headline


def _sets():
    krauss = [_run("krauss", k, 200.0) for k in (1, 2, 3)]
    old = index_runs(krauss + [_run("eco-nolc", k, e) for k, e in ((1, 100.0), (2, 150.0), (3, 120.0))])
    new = index_runs(krauss + [_run("eco-nolc", k, e) for k, e in ((1, 110.0), (2, 150.0), (3, 132.0))])
    return old, new


def test_per_run_change_and_bit_equal_seeds():
    old, new = _sets()
    (row,) = [r for r in controller_changes(old, new) if r["controller"] == "eco-nolc"]
    assert row["n"] == 3 and row["seeds_equal"] == 1          # seed 2 unchanged
    assert abs(row["energy_road_load_J"]["mean"] - (10.0 + 0.0 + 10.0) / 3) < 1e-12


def test_paired_difference_of_a_comparison_in_points():
    old, new = _sets()
    (row,) = comparison_changes(old, new, (("shipped", "eco-nolc", "krauss"),))
    e = row["energy_road_load_J"]
    # old changes -50, -25, -40 %; new -45, -25, -34 %; new - old = 5, 0, 6 pp
    assert abs(e["old"]["mean"] - (-50 - 25 - 40) / 3) < 1e-12
    assert abs(e["new_minus_old_pp"]["mean"] - 11.0 / 3) < 1e-12
    low, high = e["new_minus_old_pp"]["ci95"]
    assert low < e["new_minus_old_pp"]["mean"] < high


def test_command_writes_the_report_section(tmp_path):
    old, new = tmp_path / "old.json", tmp_path / "new.json"
    krauss = [_run("krauss", k, 200.0) for k in (1, 2)]
    old.write_text(json.dumps(krauss + [_run("eco-nolc", 1, 100.0), _run("eco-nolc", 2, 120.0)]))
    new.write_text(json.dumps(krauss + [_run("eco-nolc", 1, 90.0), _run("eco-nolc", 2, 120.0)]))
    report = tmp_path / "REPORT.md"
    report.write_text("# R\n\n## Kept\n\ntext\n")
    assert main(["--old", str(old), "--new", str(new), "--out", str(tmp_path / "c.json"),
                 "--report", str(report)]) == 0
    text = report.read_text()
    assert "### What the new arithmetic changed" in text and "text" in text
    assert "eco-nolc vs krauss" in text
