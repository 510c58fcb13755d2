"""ecolc_eval.report.report_md: the run-facts header's lockstep line."""
from __future__ import annotations

from ecolc_eval.report.report_md import header_section, lockstep_lines


def test_no_line_for_run_facts_written_before_lockstep_was_recorded():
    assert lockstep_lines({"n_configs": 3}) == []


def test_held_lockstep_is_stated():
    (line,) = lockstep_lines({"lockstep_broken": [], "lockstep_unknown": 0})
    assert line.startswith("- Lockstep held in every finished run")
    assert "not checked" not in line


def test_runs_without_a_count_are_said_to_be_unchecked():
    (line,) = lockstep_lines({"lockstep_broken": [], "lockstep_unknown": 4})
    assert "4 run(s) without a bridge summary not checked" in line


def test_broken_runs_are_a_warning_naming_them():
    labels = [f"eco-lc seed={i}" for i in range(12)]
    (line,) = lockstep_lines({"lockstep_broken": labels, "lockstep_unknown": 0})
    assert line.startswith("- **Warning**: 12 run(s) broke lockstep")
    assert "eco-lc seed=0" in line and "eco-lc seed=9" in line
    assert "eco-lc seed=10" not in line and "and 2 more" in line


def test_header_contains_the_lockstep_line():
    info = {"quick": True, "lockstep_broken": ["krauss seed=1"], "lockstep_unknown": 0,
            "n_configs": 1, "wall_time_s": 10.0}
    assert "1 run(s) broke lockstep" in header_section(info)
