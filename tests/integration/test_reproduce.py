"""``python -m ecolc_eval.reproduce`` end to end on tiny grids (real runs, seconds each).

The grid files here replace ``experiments/`` (``--experiments``): Krauss and GLOSA only
(SUMO drives the CAV, ~1.5 s per run) on a short, thin version of the default
scenario, for experiments (i), (iii) and (vi) (the accuracy evaluation (vii) is not run:
``--no-accuracy``); the pipeline must still write every
results JSON, a PNG per figure and a REPORT.md with the paper's rows, and a second call
must take every run from the cache.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from ecolc_eval import reproduce as reproduce_module

pytestmark = [pytest.mark.sumo, pytest.mark.dds]

TINY = "overrides: {simulation.end_s: 120, demand.window_s: 10}\nmprs: [0.7]\n"
GRIDS = {
    "speed_control_vs_krauss": "controllers: [krauss, glosa]\nseeds: 2\nvolumes_vphpl: [400]\n",
    "volume_sweep": "controllers: [krauss, glosa]\nseeds: 2\nvolumes_vphpl: [400, 700]\n"
                    "quick: {seeds: 2}\n",
    "trajectory": "controllers: [krauss, glosa]\nseeds: [1]\nvolumes_vphpl: [400]\nrecord: true\n",
}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
SHIPPED_GRIDS = Path(__file__).resolve().parents[2] / "experiments"


def study_block(name: str) -> str:
    """The registry entry (``study:``) of the shipped file of the same name."""
    study = yaml.safe_load((SHIPPED_GRIDS / f"{name}.yaml").read_text())["study"]
    return yaml.safe_dump({"study": study})


@pytest.fixture(scope="module")
def first_call(tmp_path_factory):
    root = tmp_path_factory.mktemp("reproduce")
    grids = root / "experiments"
    grids.mkdir()
    for name, text in GRIDS.items():
        (grids / f"{name}.yaml").write_text(text + TINY + study_block(name))
    args = ["--quick", "--workers", "2", "--no-progress", "--no-accuracy", "--experiments", str(grids),
            "--cache", str(root / "cache"), "--results", str(root / "results")]
    code = reproduce_module.main(args)
    return root, args, code


def test_writes_json_png_and_report(first_call):
    root, _, code = first_call
    assert code == 0
    results = root / "results"
    for name in GRIDS:
        doc = json.loads((results / f"{name}.json").read_text())
        assert doc["experiment"] == name and doc["quick"] is True
        assert doc["n_runs"] == doc["n_ok"] == doc["n_valid"] > 0
    pngs = sorted(p.name for p in results.glob("*.png"))
    # (vi) also gets the time-space diagram of each recorded run of its plot seed
    assert pngs == ["speed_control_vs_krauss.png", "trajectory.png", "trajectory_time_space_glosa.png",
                    "trajectory_time_space_krauss.png", "volume_sweep_benefit.png", "volume_sweep_energy.png"]
    assert all((results / p).read_bytes().startswith(PNG_MAGIC) for p in pngs)
    info = json.loads((results / "reproduce_run.json").read_text())
    assert info["n_configs"] == 10 and info["n_executed"] == 10 and info["n_failed"] == 0
    assert info["full_estimate_s"] > 0


def test_results_hold_per_seed_values_and_paired_changes(first_call):
    root, _, _ = first_call
    doc = json.loads((root / "results" / "volume_sweep.json").read_text())
    point = next(p for p in doc["points"] if p["controller"] == "glosa" and p["x"] == 700.0)
    energy = point["metrics"]["energy_road_load_J"]
    assert energy["seeds"] == [1, 2] and len(energy["values"]) == 2 and energy["n"] == 2
    assert energy["std"] >= 0
    change = next(r for r in doc["comparisons"] if (r["treatment"], r["baseline"], r["x"]) ==
                  ("glosa", "krauss", 700.0))["metrics"]["energy_road_load_J"]
    assert change["seeds"] == [1, 2]
    expected = [100 * (t / b - 1) for t, b in zip(change["treatment"], change["baseline"])]
    assert change["change_pct"] == pytest.approx(expected)
    trajectory = json.loads((root / "results" / "trajectory.json").read_text())
    runs = {r["controller"]: r for r in trajectory["runs"]}
    assert set(runs) == {"krauss", "glosa"}
    track = runs["krauss"]["track"]
    assert len(track["time_s"]) > 50 and track["stop_line_m"] == pytest.approx(500.0)
    assert max(track["position_m"]) > 800 and track["red_intervals_s"]


def test_report_has_the_papers_rows_beside_ours(first_call):
    root, _, _ = first_call
    report = (root / "results" / "REPORT.md").read_text()
    assert "| i | energy, speed control w/o LC prediction (eco-nolc) vs Krauss" in report
    glosa_row = next(line for line in report.splitlines() if line.startswith("| i+ |"))
    assert "(n=2)" in glosa_row and "%" in glosa_row
    for paper_value in ("-10.6 %", "-9.2 %", "-13 %", "+1.2 %", "0.49 -> 0.465", "0.14 s"):
        assert paper_value in report
    assert "python -m ecolc_eval.reproduce --quick" in report
    assert "Estimated wall time of the full run" in report
    assert "![trajectory.png](trajectory.png)" in report
    assert "![trajectory_time_space_krauss.png](trajectory_time_space_krauss.png)" in report


def test_second_call_takes_every_run_from_the_cache(first_call):
    root, args, _ = first_call
    assert reproduce_module.main(args) == 0
    info = json.loads((root / "results" / "reproduce_run.json").read_text())
    assert info["n_executed"] == 0 and info["n_cached"] == 10


def test_render_only_redraws_without_running(first_call):
    root, args, _ = first_call
    (root / "results" / "REPORT.md").unlink()
    assert reproduce_module.main(args + ["--render-only"]) == 0
    assert "## Paper vs ours" in (root / "results" / "REPORT.md").read_text()


def test_unknown_experiment_is_rejected(capsys):
    assert reproduce_module.main(["--only", "nonsense"]) == 2
    assert "unknown experiment" in capsys.readouterr().err


def test_a_table_study_named_by_only_writes_its_runs_and_table_and_keeps_the_report(first_call):
    root, args, _ = first_call
    grids = root / "experiments"
    (grids / "tiny_pareto.yaml").write_text(
        "controllers: [krauss, glosa]\nseeds: 2\nvolumes_vphpl: [400]\n" + TINY
        + "study: {kind: pareto, command: 'by hand: python -m ecolc_eval.studies.pareto'}\n")
    try:
        assert reproduce_module.main(args + ["--only", "tiny_pareto"]) == 0
        results = root / "results"
        runs = json.loads((results / "tiny_pareto_runs.json").read_text())
        assert sorted(r["config"]["controller"] for r in runs) == ["glosa", "glosa", "krauss", "krauss"]
        table = json.loads((results / "tiny_pareto.json").read_text())
        assert {p["controller"] for p in table["points"]} == {"krauss", "glosa"}
        assert (results / "tiny_pareto.md").is_file()
        assert (results / "tiny_pareto.png").read_bytes().startswith(PNG_MAGIC)
        # the reported studies not run now keep their sections (from their documents)
        assert "### (iii)" in (results / "REPORT.md").read_text()
    finally:
        (grids / "tiny_pareto.yaml").unlink()
