"""REPORT.md's first paragraph (ecolc_eval.report.finding) on hand-made results documents."""
from __future__ import annotations

from ecolc_eval.report.finding import change_entry, finding_section, fmt_ci, interventions_text


def _entry(values):
    n = len(values)
    mean = sum(values) / n
    std = (sum((v - mean) ** 2 for v in values) / (n - 1)) ** 0.5
    return {"change_pct": values, "mean": mean, "std": std, "n": n}


def _doc():
    def row(treatment, baseline, raw, fair, travel):
        return {"x": None, "treatment": treatment, "baseline": baseline,
                "metrics": {"energy_road_load_J": _entry(raw),
                            "energy_road_load_dissipated_J": _entry(fair),
                            "travel_time_s": _entry(travel)}}
    return {"points": [{"controller": "eco-nolc", "metrics": {"safety_interventions": {"values": [0, 0, 0]}}},
                       {"controller": "eco-lc", "metrics": {"safety_interventions": {"values": [0, 2, 0]}}},
                       {"controller": "krauss", "metrics": {}}],
            "comparisons": [row("eco-nolc", "krauss", [-10.0, -20.0, -30.0], [-15.0, -25.0, -35.0],
                                [1.0, 2.0, 3.0]),
                            row("eco-lc", "eco-nolc", [4.0, 6.0, 5.0], [1.0, 2.0, 3.0], [0.0, 0.0, 0.0])]}


def test_ci_is_the_student_t_interval_of_the_mean():
    # mean -20, sd 10, n 3: half-width t(0.975, 2) 10 / sqrt 3 = 4.3027 * 5.7735 = 24.84
    assert fmt_ci(_entry([-10.0, -20.0, -30.0])) == "-20.0 % [-44.8, +4.8]"
    assert fmt_ci(None) == "not measured"


def test_interventions_count_runs_not_events():
    assert interventions_text(_doc()) == "eco-nolc 0 of 3, eco-lc 1 of 3"


def test_the_paragraph_holds_every_number_from_the_documents():
    text = finding_section({"shipped_default_100": _doc()})
    assert text.startswith("**The finding, in one set of numbers** (shipped controller, 3 seed pairs")
    assert "against Krauss by -20.0 % [-44.8, +4.8] (-25.0 % [-49.8, -0.2] at equal boundary states)" in text
    assert "at +2.0 % [-0.5, +4.5] travel time" in text
    assert "(eco-lc vs eco-nolc) costs +5.0 % [+2.5, +7.5] (+2.0 % [-0.5, +4.5] at equal" in text
    assert "-9.2 %" in text                       # the paper's value beside ours
    assert "paper setting" not in text            # no (i) / (iii) documents given


def test_the_paper_setting_sentence_uses_the_1300_point_of_the_volume_sweep():
    iii = {"comparisons": [dict(_doc()["comparisons"][1], x=800.0),
                           dict(_doc()["comparisons"][1], x=1300.0,
                                metrics={"energy_road_load_J": _entry([-1.0, -2.0, -3.0])})]}
    assert change_entry(iii, "eco-lc", "eco-nolc", "energy_road_load_J", x=1300.0)["mean"] == -2.0
    text = finding_section({"shipped_default_100": _doc(), "volume_sweep": iii})
    assert "eco-lc vs eco-nolc at 1300 veh/h/lane -2.0 % [-4.5, +0.5] (n = 3)" in text


def test_without_the_shipped_comparison_the_paragraph_says_what_it_needs():
    assert "needs the shipped controller's comparison" in finding_section({})
