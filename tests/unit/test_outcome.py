"""ecolc_eval.runner.outcome: a run's outcome from its metrics document, and its lockstep count."""
from __future__ import annotations

from pathlib import Path

import pytest

from ecolc_eval.runner.outcome import RunOutcome, lockstep_timeouts_of
from ecolc_eval.runner.run_config import RunConfig
from sumo_bridge.scenario import default_scenario_path


def _document(bridge=None, status="ok") -> dict:
    summary = {"seed": 1} if bridge is None else {"seed": 1, "bridge": bridge}
    return {"status": status, "metrics": {"energy_road_load_J": 1.0}, "exit_code": 0,
            "wall_time_s": 2.5, "error": None, "summary": summary}


def _config() -> RunConfig:
    return RunConfig(scenario_path=str(default_scenario_path()), seed=1, controller="eco-lc")


@pytest.mark.parametrize("bridge, expected", [
    ({"lockstep_timeouts": 0, "steps": 300}, 0),
    ({"lockstep_timeouts": 3}, 3),
    ({"steps": 300}, None),                 # an older bridge summary without the count
    ({"lockstep_timeouts": -1}, None),      # malformed counts are not trusted
    ({"lockstep_timeouts": 1.5}, None),
    ({"lockstep_timeouts": True}, None),
    ({"lockstep_timeouts": "2"}, None),
    ("not a dict", None),
    (None, None),                           # no bridge summary at all
])
def test_lockstep_count_is_read_from_the_bridge_summary(bridge, expected):
    assert lockstep_timeouts_of(_document(bridge)) == expected


def test_a_document_without_summary_has_no_count():
    assert lockstep_timeouts_of({"status": "failed"}) is None
    assert lockstep_timeouts_of({"status": "failed", "summary": None}) is None


def test_outcome_carries_the_count_and_says_when_lockstep_broke(tmp_path: Path):
    held = RunOutcome.from_document(_config(), "h", tmp_path, _document({"lockstep_timeouts": 0}),
                                    cached=False)
    broken = RunOutcome.from_document(_config(), "h", tmp_path, _document({"lockstep_timeouts": 2}),
                                      cached=True)
    unknown = RunOutcome.from_document(_config(), "h", tmp_path, _document(), cached=False)
    assert (held.lockstep_timeouts, held.lockstep_broken) == (0, False)
    assert (broken.lockstep_timeouts, broken.lockstep_broken) == (2, True)
    assert (unknown.lockstep_timeouts, unknown.lockstep_broken) == (None, False)
    assert broken.to_dict()["lockstep_timeouts"] == 2
    assert unknown.to_dict()["lockstep_timeouts"] is None


def test_outcome_reads_status_metrics_and_wall_time(tmp_path: Path):
    out = RunOutcome.from_document(_config(), "abc", tmp_path, _document({"lockstep_timeouts": 0}),
                                   cached=True)
    assert out.ok and out.cached and out.config_hash == "abc"
    assert out.metrics == {"energy_road_load_J": 1.0} and out.wall_time_s == 2.5
    assert out.log_tail == ""      # only a failed run carries its log's tail
