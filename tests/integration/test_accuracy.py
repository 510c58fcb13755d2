"""Smoke test of the accuracy command on a tiny configuration (1 seed, 60 s)."""
from __future__ import annotations

import json
import math
import time

import pytest

pytestmark = [pytest.mark.sumo]


def _finite(x) -> bool:
    return x is not None and math.isfinite(x)


def test_accuracy_command_writes_a_sane_json(tmp_path):
    from ecolc_eval.accuracy import main

    out = tmp_path / "accuracy.json"
    t0 = time.perf_counter()
    argv = ["--seeds", "1", "--end-s", "60", "--volumes", "1500", "--thresholds", "1.5", "2.5",
            "--mprs", "0.3", "0.7",
            "--out", str(out), "--quiet"]
    assert main(argv) == 0
    assert time.perf_counter() - t0 < 60.0
    doc = json.loads(out.read_text())
    assert doc["command"] == "python -m ecolc_eval.accuracy " + " ".join(argv)
    assert doc["mode"] == "custom" and doc["full"] is False and doc["wall_time_s"] > 0.0
    assert set(doc["definitions"]) >= {"truth_density", "truth_speed", "all_cells", "lc_cells", "lc_match"}

    # (a) the paper's table: both models, all cells and LC cells, beside the paper's values
    table = doc["prediction_rmse"]["table"]
    assert doc["prediction_rmse"]["n_predictions"] == 31          # t0 = 20 ... 50 s
    assert doc["prediction_rmse"]["n_lc_cell_samples"] > 0        # lane changes happened
    for qty, hi in (("density_veh_per_cell", 2.0), ("speed_mps", 15.0)):
        for cells in ("all_cells", "lc_cells"):
            row = table[qty][cells]
            assert "paper" in row
            for variant in ("standard_pw", "modified_pw_true_lc"):
                st = row[variant]
                assert st["n"] == 1 and len(st["per_seed"]) == 1
                assert _finite(st["mean"]) and 0.0 <= st["mean"] < hi, (qty, cells, variant, st)
    assert len(doc["prediction_rmse"]["by_horizon_step"]["horizon_s"]) == 10
    est = doc["prediction_rmse"]["estimation_at_prediction_runs"]
    assert est["density_veh_per_cell"]["mean"] < est["constant_prior_density_veh_per_cell"]["mean"]

    # (b) LC prediction per threshold
    lc = doc["lane_change_prediction"]
    assert [r["threshold"] for r in lc["by_threshold"]] == [1.5, 2.5]
    for r in lc["by_threshold"]:
        assert r["n_true"] == lc["n_true_lane_changes"]
        for k in ("precision", "recall"):
            assert r[k] is None or 0.0 <= r[k] <= 1.0
    # a lower threshold predicts at least as many lane changes
    assert lc["by_threshold"][0]["n_predicted"] >= lc["by_threshold"][1]["n_predicted"]

    # (c) estimation vs MPR
    rows = doc["estimation_rmse_vs_mpr"]
    assert [r["mpr"] for r in rows] == [0.3, 0.7]
    for r in rows:
        d = r["density_veh_per_cell"]
        assert 0.0 < d["ukf"]["mean"] < 1.5 and 0.0 < d["constant_prior"]["mean"] < 1.5
        assert 0.0 < r["speed_mps"]["ukf"]["mean"] < 8.0
    assert doc["spat_check"]["mismatches"] == 0
