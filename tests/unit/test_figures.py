"""Figures, statistics and report of the reproduce pipeline on synthetic metrics (no SUMO).

Fake run outcomes with known energies go through the same code as real runs: the
results document (per-point statistics, identical-seed comparisons), every figure kind
and the report's main table.
"""
from __future__ import annotations

import json
import math
import struct
from pathlib import Path

import pytest

from ecolc_eval.report import figures
from ecolc_eval.stats.analysis import find_change, find_point, paired_changes
from ecolc_eval.stats.ci import mean_std
from ecolc_eval.studies.experiments import THRESHOLD_KEY, by_name, normalise
from ecolc_eval.runner.outcome import RunOutcome
from ecolc_eval.report.report_md import build_report, main_rows
from ecolc_eval.report.results import build_document
from ecolc_eval.runner.run_config import RunConfig
from sumo_bridge.scenario import default_scenario_path

SEEDS = (1, 2, 3)
BASE_ENERGY_J = {1: 200e3, 2: 220e3, 3: 240e3}
#: Energy factor of each controller against eco-nolc.
FACTOR = {"eco-nolc": 1.0, "eco-lc": 0.95, "krauss": 1.10, "glosa": 1.05}
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def outcome(tmp_path: Path, controller: str, seed: int, energy_j: float, *, mpr=0.7,
            volume=1300, node_params=None, ok=True, travel_s=60.0, cut_ins=1) -> RunOutcome:
    config = normalise(RunConfig(scenario_path=str(default_scenario_path()), seed=seed,
                                 controller=controller, mpr=mpr, volume_vphpl=volume,
                                 node_params=node_params or {}))
    metrics = {"energy_road_load_J": energy_j, "energy_battery_consumed_J": 1.1 * energy_j,
               "travel_time_s": travel_s, "stops": 0, "segment_completed": True,
               "lane_changes_in_front": cut_ins, "min_gap_m": 5.0} if ok else {}
    return RunOutcome(config=config, config_hash=f"{controller}-{seed}", status="ok" if ok else "failed",
                      cached=False, out_dir=tmp_path / "absent", metrics=metrics, exit_code=0 if ok else 1,
                      wall_time_s=20.0 if controller.startswith("eco") else 2.0,
                      error=None if ok else "boom")


def volume_outcomes(tmp_path, volumes=(800, 1300, 2000)):
    out = []
    for volume in volumes:
        for controller, factor in FACTOR.items():
            params = {"PredictorNode": {"lane_change.threshold": 2.5}}
            for seed in SEEDS:
                # the benefit of eco-lc grows with volume: 800 -> -2.5 %, 1300 -> -5 %, ...
                f = factor if controller != "eco-lc" else 1.0 - 0.05 * volume / 1300
                out.append(outcome(tmp_path, controller, seed, BASE_ENERGY_J[seed] * f,
                                   volume=volume, node_params=params,
                                   travel_s=60.0 * (1.01 if controller == "eco-lc" else 1.0)))
    return out


def threshold_outcomes(tmp_path, thresholds=(1.0, 2.5, 3.5)):
    out = [outcome(tmp_path, "eco-nolc", s, BASE_ENERGY_J[s],
                   node_params={"PredictorNode": {"lane_change.threshold": 2.5}}) for s in SEEDS]
    for t in thresholds:
        for s in SEEDS:
            out.append(outcome(tmp_path, "eco-lc", s, BASE_ENERGY_J[s] * (1 - 0.02 * t),
                               node_params={"PredictorNode": {"lane_change.threshold": t}}))
    return out


def is_png(path: Path) -> bool:
    data = path.read_bytes()
    if not data.startswith(PNG_MAGIC):
        return False
    width, height = struct.unpack(">II", data[16:24])
    return width > 200 and height > 200


# -- statistics -------------------------------------------------------------------------------
def test_mean_std_is_the_sample_std():
    assert mean_std([]) == {"mean": None, "std": None, "n": 0}
    assert mean_std([3.0]) == {"mean": 3.0, "std": 0.0, "n": 1}
    stats = mean_std([1.0, 2.0, 3.0])
    assert stats["mean"] == 2.0 and math.isclose(stats["std"], 1.0)


def test_normalise_drops_parameters_a_controller_does_not_read():
    params = {"PredictorNode": {"lane_change.threshold": 1.5, "horizon_s": 10.0},
              "SumoBridge": {"lockstep_timeout_s": 5.0}}
    base = dict(scenario_path=str(default_scenario_path()), seed=1, node_params=params)
    assert normalise(RunConfig(controller="eco-lc", **base)).node_params == params
    assert normalise(RunConfig(controller="eco-nolc", **base)).node_params == {
        "PredictorNode": {"horizon_s": 10.0}, "SumoBridge": {"lockstep_timeout_s": 5.0}}
    assert normalise(RunConfig(controller="krauss", **base)).node_params == {
        "SumoBridge": {"lockstep_timeout_s": 5.0}}


def test_changes_are_computed_per_identical_seed_pair(tmp_path):
    outcomes = volume_outcomes(tmp_path)
    rows = paired_changes(outcomes, "eco-lc", "eco-nolc", "volume_vphpl", normalise)
    entry = next(r for r in rows if r["x"] == 1300.0)["metrics"]["energy_road_load_J"]
    assert entry["n"] == 3 and entry["seeds"] == [1, 2, 3]
    assert all(math.isclose(c, -5.0) for c in entry["change_pct"])
    assert math.isclose(entry["mean"], -5.0) and entry["std"] < 1e-9
    assert math.isclose(entry["ratio_of_means_pct"], -5.0)


def test_a_failed_run_drops_its_seed_pair_only(tmp_path):
    outcomes = [o for o in volume_outcomes(tmp_path, volumes=(1300,))
                if not (o.config.controller == "eco-nolc" and o.config.seed == 2)]
    outcomes.append(outcome(tmp_path, "eco-nolc", 2, 0.0, ok=False))
    doc = build_document(by_name()["volume_sweep"], outcomes, quick=True)
    change = find_change(doc["comparisons"], "eco-lc", "eco-nolc", 1300.0)
    assert change["seeds"] == [1, 3] and change["n"] == 2
    assert doc["n_ok"] == len(outcomes) - 1 and doc["failed"][0]["error"] == "boom"
    assert find_point(doc["points"], "eco-nolc", None)["n_valid"] == 2 or \
        find_point(doc["points"], "eco-nolc", 1300.0)["n_valid"] == 2


def test_threshold_sweep_shares_one_baseline(tmp_path):
    doc = build_document(by_name()["lc_threshold_sweep"], threshold_outcomes(tmp_path), quick=True)
    baselines = [p for p in doc["points"] if p["controller"] == "eco-nolc"]
    assert len(baselines) == 1 and baselines[0]["x"] is None
    xs = sorted(r["x"] for r in doc["comparisons"])
    assert xs == [1.0, 2.5, 3.5]
    change = find_change(doc["comparisons"], "eco-lc", "eco-nolc", 3.5)
    assert math.isclose(change["mean"], -7.0)
    assert doc["x_key"] == THRESHOLD_KEY
    json.dumps(doc)   # plain JSON


# -- figures ----------------------------------------------------------------------------------
def test_sweep_figures_are_pngs(tmp_path):
    doc = json.loads(json.dumps(build_document(by_name()["volume_sweep"], volume_outcomes(tmp_path),
                                               quick=True)))
    paths = figures.render(doc, tmp_path / "out")
    assert [p.name for p in paths] == ["volume_sweep_benefit.png", "volume_sweep_energy.png"]
    assert all(is_png(p) for p in paths)


def test_mpr_benefit_figure_is_annotated_with_energies(tmp_path):
    outcomes = [o for m in (0.3, 0.7) for o in volume_outcomes(tmp_path, volumes=(1300,))]
    outcomes = [outcome(tmp_path, o.config.controller, o.config.seed, o.metrics["energy_road_load_J"],
                        mpr=m, node_params=o.config.node_params)
                for m in (0.3, 0.7) for o in volume_outcomes(tmp_path, volumes=(1300,))]
    doc = build_document(by_name()["mpr_sweep"], outcomes, quick=True)
    path = figures.benefit_vs_x(doc, tmp_path / "mpr.png", annotate_energy=True)
    assert is_png(path)


def test_threshold_energy_figure_draws_the_baseline_as_a_band(tmp_path):
    doc = build_document(by_name()["lc_threshold_sweep"], threshold_outcomes(tmp_path), quick=True)
    assert all(is_png(p) for p in figures.render(doc, tmp_path))


def test_pair_travel_time_and_trajectory_figures(tmp_path):
    pair = [outcome(tmp_path, c, s, BASE_ENERGY_J[s] * FACTOR[c]) for c in ("eco-nolc", "krauss", "glosa")
            for s in SEEDS]
    doc = build_document(by_name()["speed_control_vs_krauss"], pair, quick=True)
    assert math.isclose(find_change(doc["comparisons"], "eco-nolc", "krauss")["mean"],
                        100 * (1 / 1.1 - 1))
    assert is_png(figures.render(doc, tmp_path)[0])
    travel = build_document(by_name()["travel_time"], volume_outcomes(tmp_path), quick=True)
    assert is_png(figures.render(travel, tmp_path)[0])
    times = [0.5 * k for k in range(200)]
    track = {"time_s": times, "position_m": [12.0 * t for t in times],
             "speed_mps": [12.0] * len(times), "red_intervals_s": [[20.0, 42.0], [62.0, 84.0]],
             "stop_line_m": 500.0, "solve_time_s": [0.05, 0.06]}
    trajectory = {"experiment": "trajectory", "kind": "trajectory", "title": "t",
                  "runs": [{"controller": c, "track": track, "energy_road_load_J": 2e5,
                            "cut_ins": [{"time_s": 30.0, "position_m": 380.0}]}
                           for c in ("eco-lc", "eco-nolc")]}
    assert is_png(figures.render(trajectory, tmp_path)[0])


def test_trajectory_experiment_draws_the_time_space_diagram_of_each_plot_seed_run(tmp_path):
    """(vi): one time-space PNG per recorded run of the plot seed, drawn from its bag; a run
    whose bag is not on disk, and a run without a track (not the plot seed), get none."""
    times = [0.5 * k for k in range(40)]
    track = {"time_s": times, "position_m": [12.0 * t for t in times], "speed_mps": [12.0] * 40,
             "red_intervals_s": [], "stop_line_m": 500.0}
    for name in ("lc", "nolc"):
        (tmp_path / name / "bag").mkdir(parents=True)
    runs = [{"controller": "eco-lc", "seed": 1, "track": track, "out_dir": str(tmp_path / "lc"),
             "cut_ins": [{"time_s": 3.0, "position_m": 40.0, "to_lane": 1}], "energy_road_load_J": 2e5},
            {"controller": "eco-nolc", "seed": 1, "track": track, "out_dir": str(tmp_path / "nolc")},
            {"controller": "krauss", "seed": 1, "track": track, "out_dir": str(tmp_path / "gone")},
            {"controller": "eco-lc", "seed": 2, "track": {}, "out_dir": str(tmp_path / "lc")}]
    doc = {"experiment": "trajectory", "kind": "trajectory", "title": "t", "runs": runs}
    read = []

    def fake_read_run(bag):
        read.append(Path(bag))
        return {"vehicles": {"cav": {"type": 3, "t": times[:3], "x": [0, 6, 12], "lane": [1, 1, 1],
                                     "v": [12, 12, 12]}},
                "cav_id": "cav", "stop_line_m": 45.0, "signal": [], "predicted": []}

    paths = figures.time_space_of_plot_seed(doc, tmp_path, read_run=fake_read_run)
    assert [p.name for p in paths] == ["trajectory_time_space_eco-lc.png", "trajectory_time_space_eco-nolc.png"]
    assert read == [tmp_path / "lc" / "bag", tmp_path / "nolc" / "bag"]
    assert all(is_png(p) for p in paths)


def test_unknown_figure_kind_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="no figure"):
        figures.render({"experiment": "x", "kind": "pie"}, tmp_path)


# -- report -----------------------------------------------------------------------------------
def test_report_puts_our_numbers_beside_the_papers(tmp_path):
    docs = {"volume_sweep": build_document(by_name()["volume_sweep"], volume_outcomes(tmp_path), True),
            "lc_threshold_sweep": build_document(by_name()["lc_threshold_sweep"],
                                                 threshold_outcomes(tmp_path), True)}
    rows = {(r[0], r[2]): r[3] for r in main_rows(docs, None)}
    assert rows[("iii", "-9.2 %")] == "-5.0 ± 0.0 % (n=3)"
    assert rows[("iii", "1300 veh/h/lane")].endswith("at 2000")     # the largest synthetic benefit
    assert rows[("ii", "2-2.5 (peak)")].startswith("3.5 ")
    assert rows[("i", "-10.6 %")] == "not measured"
    assert rows[("vii", "0.49 -> 0.465")].startswith("missing")
    info = {"quick": True, "command": "python -m ecolc_eval.reproduce --quick", "wall_time_s": 600.0,
            "workers": 2, "n_configs": 10, "n_executed": 10, "n_cached": 0, "n_failed": 0,
            "run_wall_s": {"eco-lc": mean_std([20.0, 22.0])}, "full_estimate_s": 7200.0,
            "full_n_configs": 700}
    text = build_report(docs, info)
    assert "| iii | energy, eco-lc vs eco-nolc at 1300 veh/h/lane" in text
    assert "10.0 min" in text and "2.0 h" in text
    assert "## Where ours differ" in text and "LC prediction precision / recall" in text


def test_report_shows_raw_and_boundary_corrected_energy_side_by_side(tmp_path):
    """eco-lc's synthetic saving is all boundary kinetic energy: the raw measure shows -5 %
    at 1300, the energy at equal boundary states 0 %; rows that are not energy show "-"."""
    from ecolc_eval.report.report_md import main_section

    outcomes = volume_outcomes(tmp_path)
    for o in outcomes:
        f = FACTOR[o.config.controller] if o.config.controller != "eco-lc" else 1.0
        o.metrics["energy_road_load_dissipated_J"] = 0.5 * BASE_ENERGY_J[o.config.seed] * f
    docs = {"volume_sweep": build_document(by_name()["volume_sweep"], outcomes, True)}
    line = next(ln for ln in main_section(docs, None).splitlines() if ln.startswith("| iii | energy"))
    cells = [c.strip() for c in line.strip("|").split("|")]
    assert cells[3] == "-5.0 ± 0.0 % (n=3)" and cells[4] == "+0.0 ± 0.0 % (n=3)"
    rmse = next(ln for ln in main_section(docs, None).splitlines() if ln.startswith("| vii |"))
    assert [c.strip() for c in rmse.strip("|").split("|")][4] == "-"
    no_fair = {"volume_sweep": build_document(by_name()["volume_sweep"], volume_outcomes(tmp_path), True)}
    line = next(ln for ln in main_section(no_fair, None).splitlines() if ln.startswith("| iii | energy"))
    assert [c.strip() for c in line.strip("|").split("|")][4] == "not measured"


def test_report_reads_rmse_rows_from_the_accuracy_file(tmp_path):
    """The layout of ``python -m ecolc_eval.studies.accuracy``'s JSON (prediction_rmse.table)."""
    stat = lambda mean: {"mean": mean, "std": 0.01, "n": 3}   # noqa: E731
    accuracy = {"mode": "quick", "command": "python -m ecolc_eval.studies.accuracy --quick",
                "wall_time_s": 200.0,
                "prediction_rmse": {"table": {"density_veh_per_cell": {"all_cells": {
                    "standard_pw": stat(0.5), "modified_pw_true_lc": stat(0.45),
                    "improvement_pct": 10.0, "paper": {"standard_pw": 0.49, "modified_pw": 0.465}}}}},
                "lane_change_prediction": {"by_threshold": [
                    {"threshold": 2.5, "precision": 0.4, "recall": 0.3, "timing_error_s_mean": -0.5,
                     "n_predicted": 20, "n_true": 25}]}}
    rows = {(r[0], r[2]): r[3] for r in main_rows({}, accuracy)}
    assert rows[("vii", "0.49 -> 0.465")] == "0.5 ± 0.01 -> 0.45 ± 0.01 (n=3)"
    assert rows[("vii", "0.76 -> 0.61")] == "not found in results/accuracy.json"
    text = build_report({}, {"quick": True}, accuracy)
    assert "| density_veh_per_cell | all_cells | 0.500 ± 0.010 (n=3) | 0.450 ± 0.010 (n=3) | +10.0 % |" in text
    assert "| 2.5 | 0.40 | 0.30 | -0.50 s | 20 | 25 |" in text


def test_cut_in_scores_match_predictions_to_true_cut_ins():
    from ecolc_eval.report.trajectory import cut_in_scores

    prediction = {"cycles": 10, "lane_changes": 7, "cut_in_cycles_s": [60.0, 61.0],
                  # [issued at, predicted time, position]
                  "in_front": [[56.0, 61.0, 300.0], [60.0, 61.5, 300.0], [80.0, 95.0, 400.0]]}
    cut_ins = [{"time_s": 61.0}, {"time_s": 90.0}]
    scores = cut_in_scores(prediction, cut_ins)
    assert scores == {"true_cut_ins": 2, "anticipated": 1, "predicted_in_front": 3, "confirmed": 2,
                      "prediction_cycles": 10, "predicted_lane_changes": 7,
                      "cut_in_planned_cycles": 2}
    assert cut_in_scores({}, cut_ins)["anticipated"] == 0


def test_a_word_axis_the_energy_objective_gets_its_figures_and_table(tmp_path):
    from ecolc_eval.studies.experiments import OBJECTIVE_KEY
    from ecolc_eval.report.report_md import experiment_section

    out = []
    for objective, lc_factor in (("paper", 0.95), ("traction", 1.04)):
        params = {"ControllerNode": {"mpc.energy_objective": objective}}
        for controller in ("eco-lc", "eco-nolc"):
            for seed in SEEDS:
                f = lc_factor if controller == "eco-lc" else 1.0
                out.append(outcome(tmp_path, controller, seed, BASE_ENERGY_J[seed] * f,
                                   node_params=params))
    out += [outcome(tmp_path, "krauss", s, BASE_ENERGY_J[s] * 1.1) for s in SEEDS]
    doc = build_document(by_name()["energy_objective"], out, quick=True)
    assert doc["x_key"] == OBJECTIVE_KEY
    assert find_change(doc["comparisons"], "eco-lc", "eco-nolc", "traction")["mean"] == \
        pytest.approx(4.0)
    assert find_change(doc["comparisons"], "eco-lc", "eco-nolc", "paper")["mean"] == \
        pytest.approx(-5.0)
    paths = figures.render(doc, tmp_path)
    assert len(paths) == 2 and all(is_png(p) for p in paths)
    section = experiment_section({**doc, "command": "x"})
    assert "| eco-lc vs eco-nolc (peer) | paper | -5.0" in section
    assert "| eco-lc vs eco-nolc (peer) | traction | +4.0" in section
