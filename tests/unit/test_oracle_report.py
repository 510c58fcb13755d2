"""ecolc_eval.report.oracle_report: REPORT.md's oracle section from results/oracle.json."""
from __future__ import annotations

from ecolc_eval.report.oracle_report import ORACLE_SECTION_HEAD, oracle_section, verdict


def _change(mean, lo, hi, n=20):
    return {"mean": mean, "std": 5.0, "ci95": [lo, hi], "n": n, "seeds": list(range(1, n + 1))}


def _reading(oracle, lc):
    e = {"eco-oracle_vs_eco-nolc": oracle, "eco-lc_vs_eco-nolc": lc, "eco-oracle_vs_eco-lc": _change(0, -1, 1),
         "capture_ratio": None}
    return {"seeds": list(range(1, 21)), "energy_road_load_J": e, "travel_time_s": e, "energy_mmpevem_J": e}


def test_verdict_says_plainly_whether_foresight_can_reach_the_paper():
    assert "can reach" in verdict({"r": _reading(_change(-12, -15, -9.5), _change(0, -1, 1))})
    assert "less than the paper" in verdict({"r": _reading(_change(-4, -6, -2), _change(0, -1, 1))})
    assert "does not gain significantly" in verdict({"r": _reading(_change(-1, -3, 1), _change(0, -1, 1))})
    assert "costs energy" in verdict({"r": _reading(_change(5, 1.4, 9), _change(0, -1, 1))})


def test_section_renders_passes_and_readings():
    p = {"pass": 1, "told_by": "eco-lc", "identical_seeds": 3, "in_front_exact_seeds": 12, "n_seeds": 20,
         "lane_change_recall_mean": 0.8, "lane_change_precision_mean": 0.85, "cut_ins_foreseen": 30,
         "cut_ins_lived": 40, "cut_ins_told_that_happened": 31, "cut_ins_told": 42}
    doc = {"command": "python -m ecolc_eval.studies.oracle_replay", "wall_time_s": 900.0, "seeds": list(range(1, 21)),
           "volume_vphpl": 1300.0, "mpr": 0.7, "method": "record and replay",
           "series": {"eco-lc": {"passes": [p],
                                 "readings": {"last_pass": _reading(_change(-4, -6, -2), _change(1, -1, 3))}}},
           "cut_ins_in_front_per_run": {"eco-lc": {"mean": 2.0}}}
    text = oracle_section([doc])
    assert text.startswith(ORACLE_SECTION_HEAD)
    assert "| 1 | eco-lc | 3/20 | 12/20 | 0.80 | 0.85 | 30/40 | 31/42 |" in text
    assert "eco-oracle vs eco-nolc | -4.00 %" in text and "[-6.00, -2.00] %" in text


def test_missing_or_old_oracle_json_is_named():
    assert "Missing" in oracle_section([])
    assert "older layout" in oracle_section([{"comparisons": {}}])


def test_each_series_is_its_own_block():
    p = {"pass": 1, "told_by": "eco-nolc", "identical_seeds": 0, "in_front_exact_seeds": 0, "n_seeds": 2,
         "lane_change_recall_mean": None, "lane_change_precision_mean": None, "cut_ins_foreseen": 0,
         "cut_ins_lived": 0, "cut_ins_told_that_happened": 0, "cut_ins_told": 0}
    r = {"last_pass": _reading(_change(-1, -3, 1), _change(1, -1, 3))}
    doc = {"command": "c", "wall_time_s": None, "seeds": [1, 2], "volume_vphpl": 1300.0, "mpr": 0.7,
           "method": "m", "series": {"eco-nolc": {"passes": [p], "readings": r},
                                     "eco-lc": {"passes": [p], "readings": r}}}
    text = oracle_section([doc])
    assert "Told first by eco-nolc" in text and "Told first by eco-lc" in text
    assert "| 1 | eco-nolc | 0/2 | 0/2 | - | - | 0/0 | 0/0 |" in text
