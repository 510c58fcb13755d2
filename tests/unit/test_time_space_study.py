"""A runs study with ``time_space: true`` draws one time-space diagram per recorded run
(experiments/time_space_example.yaml: the figures REPORT.md shows), named by controller and
seed; runs without a bag and failed runs get none."""
from __future__ import annotations

from pathlib import Path

import pytest

from ecolc_eval import reproduce as reproduce_module
from ecolc_eval.report import plot_run
from ecolc_eval.runner.outcome import RunOutcome
from ecolc_eval.runner.run_config import RunConfig
from ecolc_eval.studies.experiments import by_name, study_from_spec


def outcome(tmp_path: Path, controller: str, seed: int, bag: bool, status: str = "ok") -> RunOutcome:
    out_dir = tmp_path / f"{controller}-{seed}"
    (out_dir / "bag" if bag else out_dir).mkdir(parents=True)
    config = RunConfig(scenario_path="default", seed=seed, mpr=0.7, volume_vphpl=1300.0, controller=controller)
    return RunOutcome(config, "h", status, False, out_dir, {"energy_road_load_J": 1.0} if status == "ok" else {},
                      0, 1.0)


def test_the_time_space_example_draws_a_diagram_per_recorded_run(tmp_path, monkeypatch):
    drawn = []
    monkeypatch.setattr(plot_run, "draw_run", lambda run_dir, out: drawn.append((run_dir.name, out.name)) or out)
    study = by_name()["time_space_example"]
    assert study.kind == "runs" and study.time_space
    outcomes = [outcome(tmp_path, "eco-lc", 1, True), outcome(tmp_path, "eco-nolc", 1, True),
                outcome(tmp_path, "krauss", 1, False), outcome(tmp_path, "glosa", 1, True, status="failed")]
    results = tmp_path / "results"
    results.mkdir()
    assert reproduce_module.write_table_study(study, outcomes, results, quick=False) == []   # not under "Figures"
    assert drawn == [("eco-lc-1", "time_space_eco_lc_seed1.png"), ("eco-nolc-1", "time_space_eco_nolc_seed1.png")]
    assert (results / "time_space_example_runs.json").is_file()


def test_a_runs_study_without_time_space_draws_nothing(tmp_path, monkeypatch):
    study = study_from_spec("plain", {"kind": "runs"})
    (tmp_path / "results").mkdir()
    monkeypatch.setattr(plot_run, "draw_run", lambda run_dir, out: pytest.fail("drew a figure"))
    assert reproduce_module.write_table_study(study, [outcome(tmp_path, "eco-lc", 1, True)],
                                              tmp_path / "results", quick=False) == []
