"""The controller experiments' sweep files say what they run (experiments/*.yaml)."""
from pathlib import Path

import pytest

from ecolc_eval.runner.sweep_file import load_grid
from ecolc_eval.runner.run_config import canonical_json

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"
PAPER_CONTROLLER = {"mpc.energy_objective": "paper", "mpc.cut_in_mode": "replace",
                    "mpc.pace_weight": 0.0, "mpc.queue_aware_arrival": False}
MPC = ("eco-lc", "eco-nolc")


def _configs(name, quick=False):
    return load_grid(EXPERIMENTS / f"{name}.yaml", quick=quick)


@pytest.mark.parametrize("name", ["speed_control_vs_krauss", "lc_threshold_sweep", "volume_sweep",
                                  "mpr_sweep", "travel_time", "trajectory"])
def test_the_paper_experiments_run_the_papers_controller(name):
    mpc_runs = [c for c in _configs(name) if c.controller in MPC]
    assert mpc_runs
    for c in mpc_runs:
        assert dict(c.node_params["ControllerNode"]) == PAPER_CONTROLLER, c.label()


def test_energy_objective_differs_from_volume_sweep_at_1300_only_in_the_objective():
    from ecolc_eval.studies.experiments import by_name, load_configs

    objective = load_configs(by_name()["energy_objective"])
    volume = {canonical_json(c.to_dict()) for c in load_configs(by_name()["volume_sweep"])}
    by_objective = {}
    for c in objective:
        value = c.node_params.get("ControllerNode", {}).get("mpc.energy_objective")
        by_objective.setdefault(value, []).append(c)
    assert set(by_objective) == {None, "paper", "traction"}
    # the paper arm and the baselines are (iii)'s runs at 1300 veh/h/lane: one cache entry each
    for c in by_objective["paper"] + by_objective[None]:
        assert canonical_json(c.to_dict()) in volume, c.label()
    assert {c.controller for c in by_objective[None]} == {"krauss", "glosa"}
    for c in by_objective["traction"]:
        assert c.controller in MPC
        assert {**c.node_params["ControllerNode"], "mpc.energy_objective": "paper"} == PAPER_CONTROLLER
    assert len(by_objective["traction"]) == len(by_objective["paper"]) == 2 * 20


def test_target_lane_less_congested_gives_the_cavs_lane_60_percent_of_the_other():
    import yaml

    from sumo_bridge.scenario import default_scenario_path

    cav_lane = yaml.safe_load(default_scenario_path().read_text())["controlled_cav"]["lane"]
    configs = _configs("target_lane_less_congested")
    assert {c.controller for c in configs} == {"krauss", "glosa", "eco-nolc", "eco-lc"}
    assert {c.seed for c in configs} == set(range(1, 21))
    for c in configs:
        volumes = c.to_overrides()["demand.volumes_vphpl"]
        other = volumes[1 - cav_lane]
        assert other == 1300
        assert volumes[cav_lane] == pytest.approx(0.6 * other)
        assert c.node_params == {} and c.mpr == 0.7   # shipped controller, not tuned


def test_pace_pareto_default_runs_are_the_combined_default_runs():
    from ecolc_controller.mpc_params import MpcParams

    from ecolc_eval.studies.pareto import shipped_default

    pareto = _configs("pace_pareto")
    combined = {canonical_json(c.to_dict()) for c in _configs("combined_default")}
    plain = [c for c in pareto if not c.node_params]
    assert {canonical_json(c.to_dict()) for c in plain} == combined
    weights = {c.node_params["ControllerNode"]["mpc.pace_weight"] for c in pareto if c.node_params}
    assert MpcParams().pace_weight not in weights and 5.0 in weights and 20.0 in weights
    assert shipped_default("mpc.pace_weight") == MpcParams().pace_weight
    assert {c.controller for c in pareto if c.node_params} == set(MPC)


def test_shipped_default_100_is_combined_default_with_100_seeds():
    combined = {canonical_json(c.to_dict()) for c in _configs("combined_default")}
    configs = _configs("shipped_default_100")
    assert {c.seed for c in configs} == set(range(1, 101))
    assert len(configs) == 4 * 100
    first_20 = {canonical_json(c.to_dict()) for c in configs if c.seed <= 20}
    assert first_20 == combined      # its seeds 1-20 are combined_default's runs (one cache entry)
    assert all(c.node_params == {} and c.mpr == 0.7 for c in configs)   # shipped controller


@pytest.mark.parametrize("world", ["lane_drop", "bus_stop", "on_ramp"])
def test_the_pre_declared_world_grids_use_fresh_seeds_and_their_world(world):
    from ecolc_eval.studies.experiments import registry

    shipped, paper = _configs(f"worlds_{world}_shipped"), _configs(f"worlds_{world}_paper")
    studies = [e for e in registry() if not e.name.startswith("worlds_")]
    other = {c.seed for e in studies if not e.runs_a_command for c in load_grid(EXPERIMENTS / f"{e.name}.yaml")}
    other |= {int(s) for e in studies for k, v in e.arguments if k == "seeds" and isinstance(v, tuple) for s in v}
    assert 1 in other and 601 in other       # the grids' seeds and the command studies' seed lists
    for configs in (shipped, paper):
        # fresh seeds from 401: at least 100 pairs, more where the power check asked for them
        seeds = {c.seed for c in configs}
        assert seeds == set(range(401, 401 + len(seeds))) and len(seeds) >= 100 and not other & seeds
        assert {c.controller for c in configs} == {"krauss", "eco-nolc", "eco-lc"}
        assert {Path(c.scenario_path).name for c in configs} == {f"{world}.yaml"}
    assert all(not c.node_params for c in shipped)
    assert all(dict(c.node_params["ControllerNode"]) == PAPER_CONTROLLER for c in paper if c.controller in MPC)


def test_every_sweep_file_declares_its_study_and_the_registry_is_one_list():
    from ecolc_eval.studies.experiments import OTHER_KINDS, REPORT_KINDS, registry, reproduced

    studies = registry()
    assert {e.name for e in studies} == {p.stem for p in EXPERIMENTS.glob("*.yaml")}
    assert all(e.kind in REPORT_KINDS + OTHER_KINDS for e in studies)
    assert all(e.command for e in studies if not e.runnable)        # each says how it runs
    assert {e.name for e in studies if not e.runnable} == {p.stem for p in EXPERIMENTS.glob("worlds_*.yaml")}
    names = [e.name for e in reproduced()]
    assert names[:6] == ["speed_control_vs_krauss", "lc_threshold_sweep", "volume_sweep",
                         "mpr_sweep", "travel_time", "trajectory"]     # the paper's (i)-(vi)
    assert "shipped_default_100" in names                             # REPORT's first paragraph
    (iii,) = [e for e in studies if e.name == "volume_sweep"]
    assert iii.x_key == "volume_vphpl" and iii.comparisons[0].paper
    assert [c.paper for c in iii.comparisons[1:]] == [False, False, False]


def test_a_malformed_study_block_is_a_user_error_naming_the_file(tmp_path):
    from ecolc_eval.studies.experiments import RegistryError, registry

    (tmp_path / "a.yaml").write_text("name: a\ncontrollers: [krauss]\nseeds: 1\n")
    with pytest.raises(RegistryError, match="a.yaml: a 'study:' mapping is required"):
        registry(tmp_path)
    (tmp_path / "a.yaml").write_text("study: {kind: pre_declared}\n")
    with pytest.raises(RegistryError, match="names its command"):
        registry(tmp_path)
    (tmp_path / "a.yaml").write_text("study: {kind: pair, comparisons: [[eco-lc, krauss]]}\n")
    with pytest.raises(RegistryError, match="comparison"):
        registry(tmp_path)
