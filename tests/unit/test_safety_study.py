"""ecolc_eval.studies.safety_study on hand-made runs: interventions, clean share, paired changes."""
import pytest

from ecolc_eval.studies.safety_study import format_study, study


def run(ctrl, seed, energy, interventions=0, cut_ins=0, causes=None, travel=60.0):
    return {"status": "ok", "config": {"controller": ctrl, "seed": seed},
            "metrics": {"segment_completed": True, "energy_road_load_J": energy, "travel_time_s": travel,
                        "stops": 0, "min_speed_mps": 8.0, "safety_interventions": interventions,
                        "safety_interventions_by_cause": causes or {}, "lane_changes_in_front": cut_ins}}


def test_study_by_hand():
    runs = [run("krauss", 1, 100e3), run("krauss", 2, 200e3), run("krauss", 3, 100e3),
            run("eco-nolc", 1, 90e3), run("eco-nolc", 2, 220e3, 1, 0, {"stopping_room": 1}),
            run("eco-nolc", 3, 80e3, 1, 2, {"leader_gap": 1}),
            {"status": "failed", "config": {"controller": "eco-nolc", "seed": 4}, "metrics": {}}]
    s = study(runs)
    eco = next(r for r in s["controllers"] if r["controller"] == "eco-nolc")
    assert eco["n"] == 3 and eco["runs_with_interventions"] == 2
    assert eco["interventions_by_cause"] == {"leader_gap": 1, "stopping_room": 1}
    # runs without a cut-in in front: seeds 1 and 2, one of them clean
    assert eco["runs_without_cut_in"] == 2 and eco["clean_share_without_cut_in"] == 0.5
    comp = next(c for c in s["comparisons"] if c["treatment"] == "eco-nolc")
    # per seed: -10 %, +10 %, -20 % -> mean -6.667 %
    assert comp["energy"]["mean"] == pytest.approx(-20.0 / 3.0) and comp["energy"]["n"] == 3
    assert [w["seed"] for w in comp["worst_seeds"]] == [2, 1, 3]
    assert "eco-nolc vs krauss" in format_study(s)
