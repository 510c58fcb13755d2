"""ecolc_eval.studies.pareto: per-seed pairing with the baselines and the 95 % interval."""
import pytest

from ecolc_eval.studies.pareto import ci95, markdown, summarise


def _o(ctrl, seed, e, tt, w=None):
    params = {} if w is None else {"ControllerNode": {"mpc.pace_weight": w}}
    return {"status": "ok", "config": {"controller": ctrl, "seed": seed, "node_params": params},
            "metrics": {"segment_completed": True, "energy_road_load_J": e, "travel_time_s": tt,
                        "lane_changes_in_front": 1}}


def test_ci95_of_two_values():
    c = ci95([1.0, 3.0])
    assert c["mean"] == 2.0 and c["n"] == 2
    assert c["ci95"] == pytest.approx(12.706 * 1.41421 / 1.41421, rel=1e-3)   # t(0.975, 1) * s / sqrt(2)


def test_changes_are_paired_by_seed():
    outs = [_o("krauss", 1, 100.0, 50.0), _o("krauss", 2, 200.0, 60.0),
            _o("glosa", 1, 100.0, 50.0), _o("glosa", 2, 200.0, 60.0),
            _o("eco-nolc", 1, 80.0, 55.0, 10.0), _o("eco-nolc", 2, 180.0, 60.0, 10.0)]
    doc = summarise(outs)
    eco = next(p for p in doc["points"] if p["controller"] == "eco-nolc")
    assert eco["mpc.pace_weight"] == 10.0
    assert eco["energy_road_load_J_vs_krauss_pct"]["mean"] == pytest.approx((-20.0 - 10.0) / 2)
    assert eco["travel_time_s_vs_krauss_pct"]["mean"] == pytest.approx(5.0)
    assert "eco-nolc | 10 (default) |" in markdown(doc)


def test_a_run_without_the_weight_counts_at_the_shipped_default():
    from ecolc_controller.mpc_params import MpcParams

    shipped = MpcParams().pace_weight
    outs = [_o("krauss", 1, 100.0, 50.0), _o("krauss", 2, 200.0, 60.0),
            _o("eco-nolc", 1, 80.0, 55.0), _o("eco-nolc", 2, 180.0, 60.0, shipped),
            _o("eco-nolc", 1, 90.0, 50.0, shipped + 5.0)]
    points = [p for p in summarise(outs)["points"] if p["controller"] == "eco-nolc"]
    assert [(p["mpc.pace_weight"], p["n_runs"], p["default"]) for p in points] == \
        [(shipped, 2, True), (shipped + 5.0, 1, False)]


def test_the_energy_at_equal_boundary_states_is_paired_beside_the_raw_one():
    outs = [_o("krauss", 1, 100.0, 50.0), _o("krauss", 2, 200.0, 60.0),
            _o("eco-nolc", 1, 80.0, 55.0, 10.0), _o("eco-nolc", 2, 180.0, 60.0, 10.0)]
    for o, diss in zip(outs, (90.0, 150.0, 90.0, 150.0)):     # eco-nolc only exits faster
        o["metrics"]["energy_road_load_dissipated_J"] = diss
    doc = summarise(outs)
    eco = next(p for p in doc["points"] if p["controller"] == "eco-nolc")
    assert eco["energy_road_load_dissipated_J_vs_krauss_pct"]["mean"] == pytest.approx(0.0)
    assert eco["energy_road_load_J_vs_krauss_pct"]["mean"] == pytest.approx(-15.0)
    table = markdown(doc)
    assert "at equal boundary states vs Krauss [%]" in table and "| -15.0 [" in table and "| +0.0 [" in table
