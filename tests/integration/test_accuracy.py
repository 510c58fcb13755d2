"""Smoke test of the accuracy command on a tiny configuration (1 seed, 60 s)."""
from __future__ import annotations

import json
import math

import pytest

pytestmark = [pytest.mark.sumo]


def _finite(x) -> bool:
    return x is not None and math.isfinite(x)


def test_accuracy_command_writes_a_sane_json(tmp_path):
    from ecolc_eval.studies.accuracy import main

    out = tmp_path / "accuracy.json"
    argv = ["--seeds", "1", "--end-s", "60", "--volumes", "1500", "--thresholds", "1.5", "2.5",
            "--mprs", "0.3", "0.7",
            "--out", str(out), "--quiet"]
    assert main(argv) == 0   # (how long it takes is not checked here: 82 s on a loaded box)
    doc = json.loads(out.read_text())
    assert doc["command"] == "python -m ecolc_eval.studies.accuracy " + " ".join(argv)
    assert doc["mode"] == "custom" and doc["full"] is False and doc["wall_time_s"] > 0.0
    assert set(doc["definitions"]) >= {"truth_density", "truth_speed", "all_cells", "lc_cells", "lc_match"}

    # (a) the paper's table: both models, all cells and LC cells, beside the paper's values
    table = doc["prediction_rmse"]["table"]
    assert doc["prediction_rmse"]["n_predictions"] == 31          # t0 = 20 ... 50 s
    assert doc["prediction_rmse"]["n_lc_cell_samples"] > 0        # lane changes happened
    # Bounds about 1.3x the values this (deterministic) configuration gives, measured with
    # the command above on 2026-12-16: density all cells 0.389 (standard PW) / 0.384
    # (modified PW), LC cells 0.579 / 0.523 veh/cell; speed all cells 2.73 / 2.69, LC
    # cells 3.88 / 3.68 m/s. (The jam density is 1.95 veh/cell and speeds lie in 0-15
    # m/s, so the former bounds 2.0 and 15 could not fail.) The paper's values are
    # 0.49 / 0.465, 0.76 / 0.61 veh/cell and 3.89 / 3.82, 3.06 / 2.93 m/s.
    bounds = {"density_veh_per_cell": {"all_cells": 0.50, "lc_cells": 0.75},
              "speed_mps": {"all_cells": 3.5, "lc_cells": 5.0}}
    for qty, by_cells in bounds.items():
        for cells, hi in by_cells.items():
            row = table[qty][cells]
            assert "paper" in row
            for variant in ("standard_pw", "modified_pw_true_lc"):
                st = row[variant]
                assert st["n"] == 1 and len(st["per_seed"]) == 1
                assert _finite(st["mean"]) and 0.0 <= st["mean"] < hi, (qty, cells, variant, st)
    # the paper's claim on the cells of lane changes: the modified PW model with the
    # true lane changes predicts density better than the standard one (0.523 < 0.579)
    lc_density = table["density_veh_per_cell"]["lc_cells"]
    assert lc_density["modified_pw_true_lc"]["mean"] < lc_density["standard_pw"]["mean"]
    # a 10 s prediction from the estimate beats the constant no-data prior (0.389 < 0.462)
    prior = doc["prediction_rmse"]["estimation_at_prediction_runs"]["constant_prior_density_veh_per_cell"]
    assert table["density_veh_per_cell"]["all_cells"]["standard_pw"]["mean"] < prior["mean"]
    assert len(doc["prediction_rmse"]["by_horizon_step"]["horizon_s"]) == 10
    est = doc["prediction_rmse"]["estimation_at_prediction_runs"]
    assert est["density_veh_per_cell"]["mean"] < est["constant_prior_density_veh_per_cell"]["mean"]

    # (b) LC prediction per threshold
    lc = doc["lane_change_prediction"]
    assert [r["threshold"] for r in lc["by_threshold"]] == [1.5, 2.5]
    assert lc["n_true_lane_changes"] >= 5                          # measured: 9
    for r in lc["by_threshold"]:
        assert r["n_true"] == lc["n_true_lane_changes"]
        # the definitions: matched predictions / predictions, recalled / true changes
        assert r["precision"] == pytest.approx(r["n_matched_predicted"] / r["n_predicted"])
        assert r["recall"] == pytest.approx(r["n_recalled"] / r["n_true"])
    low, high = lc["by_threshold"]
    # a lower threshold predicts more lane changes and finds at least as many true ones
    # (measured: 31 and 15 predicted, 2 and 1 of 9 recalled, precision 0.32 and 0.13)
    assert low["n_predicted"] > high["n_predicted"]
    assert low["n_recalled"] >= high["n_recalled"] >= 1
    assert low["precision"] >= 0.2

    # (c) estimation vs MPR
    rows = doc["estimation_rmse_vs_mpr"]
    assert [r["mpr"] for r in rows] == [0.3, 0.7]
    # measured: density 0.372 / 0.219 veh/cell (prior 0.442 / 0.441), speed 2.04 / 1.22 m/s
    for r in rows:
        d = r["density_veh_per_cell"]
        assert 0.0 < d["ukf"]["mean"] < d["constant_prior"]["mean"] < 0.6
        assert 0.0 < d["ukf"]["mean"] < 0.5 and 0.0 < r["speed_mps"]["ukf"]["mean"] < 2.7
    # more connected vehicles, a better estimate
    assert rows[1]["density_veh_per_cell"]["ukf"]["mean"] < rows[0]["density_veh_per_cell"]["ukf"]["mean"]
    assert rows[1]["speed_mps"]["ukf"]["mean"] < rows[0]["speed_mps"]["ukf"]["mean"]
    assert doc["spat_check"]["mismatches"] == 0
