"""RunConfig: normalisation, scenario overrides and the cache key (config, scenario, code)."""
from __future__ import annotations

import shutil
import sys
from pathlib import Path

import pytest

from ecolc_eval.runner import code_version as code_version_module
from ecolc_eval.runner.sweep_file import GridError, expand_grid
from ecolc_eval.runner.run_config import RunConfig, canonical_json
from sumo_bridge.scenario import default_scenario_path, load_scenario

DEFAULT = str(default_scenario_path())


def config(**changes) -> RunConfig:
    fields = dict(scenario_path=DEFAULT, seed=1, controller="krauss", mpr=0.7,
                  volume_vphpl=1300, overrides={"simulation.end_s": 120})
    fields.update(changes)
    return RunConfig(**fields)


# -- normalisation and (de)serialisation ---------------------------------------------------
def test_numbers_are_normalised_so_equal_configs_hash_equal():
    a = config(mpr=1, volume_vphpl=1300)
    b = config(mpr=1.0, volume_vphpl=1300.0)
    assert a == b and hash(a) == hash(b)
    assert a.config_hash() == b.config_hash()
    assert config(volume_vphpl=[800, 900]).volume_vphpl == (800.0, 900.0)


def test_round_trip_through_plain_json():
    c = config(volume_vphpl=[800, 900], node_params={"PredictorNode": {"lc_threshold": 2.5}})
    assert RunConfig.from_dict(c.to_dict()) == c
    canonical_json(c.to_dict())   # plain JSON data


def test_unknown_keys_and_non_json_values_are_rejected():
    with pytest.raises(ValueError, match="unknown RunConfig keys"):
        RunConfig.from_dict({**config().to_dict(), "sed": 3})
    with pytest.raises(TypeError, match="overrides"):
        config(overrides={"simulation.end_s": object()})
    with pytest.raises(ValueError, match="seed"):
        config(seed=1.5)


def test_config_is_frozen():
    with pytest.raises(AttributeError):
        config().seed = 2


# -- scenario overrides --------------------------------------------------------------------
def test_to_overrides_maps_seed_mpr_and_a_scalar_volume_to_every_lane():
    overrides = config(seed=4, mpr=0.5, volume_vphpl=900).to_overrides()
    assert overrides == {"simulation.end_s": 120, "seed": 4, "demand.mpr": 0.5,
                         "demand.volumes_vphpl": [900.0, 900.0]}
    scenario = load_scenario(DEFAULT, overrides)     # the bridge accepts them
    assert scenario.seed == 4 and scenario.demand.mpr == 0.5
    assert scenario.demand.volumes_vphpl == (900.0, 900.0)


def test_to_overrides_per_lane_volume_and_scenario_defaults():
    assert config(volume_vphpl=[800, 1200]).to_overrides()["demand.volumes_vphpl"] == [800.0,
                                                                                        1200.0]
    overrides = config(mpr=None, volume_vphpl=None).to_overrides()
    assert "demand.mpr" not in overrides and "demand.volumes_vphpl" not in overrides


def test_scalar_volume_follows_the_lane_count():
    c = config(volume_vphpl=1000, overrides={"geometry.lanes": 3})
    assert c.to_overrides()["demand.volumes_vphpl"] == [1000.0] * 3


def test_dedicated_fields_may_not_be_overridden_twice():
    with pytest.raises(ValueError, match="clash"):
        config(mpr=0.5, overrides={"demand.mpr": 0.6})
    with pytest.raises(ValueError, match="clash"):
        config(volume_vphpl=900, overrides={"demand.volumes_vphpl.1": 800})
    assert config(mpr=None, overrides={"demand.mpr": 0.6}).to_overrides()["demand.mpr"] == 0.6


# -- cache key -----------------------------------------------------------------------------
@pytest.mark.parametrize("change", [
    {"seed": 2}, {"mpr": 0.6}, {"volume_vphpl": 1400}, {"controller": "glosa"},
    {"overrides": {"simulation.end_s": 121}}, {"node_params": {"SumoBridge": {"x": 1}}},
    {"record": True},
])
def test_every_field_changes_the_hash(change):
    assert config(**change).config_hash() != config().config_hash()
    assert config(**change).run_key() != config().run_key()


def test_hash_follows_scenario_content_not_its_path(tmp_path):
    copy = tmp_path / "copy.yaml"
    shutil.copyfile(DEFAULT, copy)
    assert config(scenario_path=copy).config_hash() == config().config_hash()
    copy.write_text(copy.read_text().replace("seed: 1 ", "seed: 2 "))
    assert config(scenario_path=copy).config_hash() != config().config_hash()


def test_code_version_is_part_of_the_hash_but_not_of_the_run_key(monkeypatch):
    before, key = config().config_hash(), config().run_key()
    assert config().config_hash(include_code=False) == key != before
    monkeypatch.setattr(code_version_module, "code_version", lambda controller: "other code")
    assert config().config_hash() != before
    assert config().run_key() == key


def test_involved_packages_follow_the_controller():
    krauss = code_version_module.involved_packages(code_version_module.ROOT_PACKAGES["krauss"])
    eco = code_version_module.involved_packages(code_version_module.ROOT_PACKAGES["eco-lc"])
    assert {"sumo_bridge", "ecolc_system", "ecolc_eval", "ecolc_common"} <= set(krauss)
    # the bridge's energy model is the vehicle description of ecolc_model: the road no
    # longer imports the vehicle
    assert "ecolc_model" in krauss and "ecolc_controller" not in krauss
    assert "ecolc_estimator" not in krauss and "ecolc_estimator" in eco


def test_code_version_changes_with_a_source_file(tmp_path, monkeypatch):
    package = tmp_path / "ecolc_fake_dep"
    package.mkdir()
    (package / "__init__.py").write_text("import ecolc_fake_leaf\n")
    leaf = tmp_path / "ecolc_fake_leaf"
    leaf.mkdir()
    (leaf / "__init__.py").write_text("X = 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    code_version_module.clear_cache()
    try:
        first = code_version_module.involved_packages(("ecolc_fake_dep",))
        assert set(first) == {"ecolc_fake_dep", "ecolc_fake_leaf"}   # imports are followed
        (leaf / "__init__.py").write_text("X = 2\n")
        code_version_module.clear_cache()
        second = code_version_module.involved_packages(("ecolc_fake_dep",))
        assert second["ecolc_fake_leaf"] != first["ecolc_fake_leaf"]
        assert second["ecolc_fake_dep"] == first["ecolc_fake_dep"]
    finally:
        code_version_module.clear_cache()
        for name in ("ecolc_fake_dep", "ecolc_fake_leaf"):
            sys.modules.pop(name, None)


def test_only_the_run_modules_of_an_entry_package_count(tmp_path, monkeypatch):
    package = tmp_path / "ecolc_fake_eval"
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "entry.py").write_text("from ecolc_fake_eval.helper import f\n")
    (package / "helper.py").write_text("def f():\n    return 1\n")
    (package / "report.py").write_text("import ecolc_fake_eval.entry\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setitem(code_version_module.ENTRY_MODULES, "ecolc_fake_eval",
                        "ecolc_fake_eval.entry")

    def digest() -> str:
        code_version_module.clear_cache()
        return code_version_module.involved_packages(("ecolc_fake_eval",))["ecolc_fake_eval"]

    try:
        first = digest()
        (package / "report.py").write_text("# reporting changed\n")
        assert digest() == first          # not imported by a run
        (package / "helper.py").write_text("def f():\n    return 2\n")
        assert digest() != first          # imported by the entry module
    finally:
        code_version_module.clear_cache()


# -- grid files ----------------------------------------------------------------------------
def test_grid_is_the_product_of_its_axes():
    configs = expand_grid({"controllers": ["krauss", "glosa"], "seeds": 3, "mprs": [0.5, 0.7],
                           "volumes_vphpl": [800, [900, 1000]],
                           "axes": {"node_params.SumoBridge.lockstep_timeout_s": [1.0, 2.0]}})
    assert len(configs) == 2 * 3 * 2 * 2 * 2
    assert {c.seed for c in configs} == {1, 2, 3}
    assert {c.volume_vphpl for c in configs} == {800.0, (900.0, 1000.0)}
    assert {c.node_params["SumoBridge"]["lockstep_timeout_s"] for c in configs} == {1.0, 2.0}
    assert len({c.config_hash() for c in configs}) == len(configs)


def test_grid_quick_variant_and_errors():
    spec = {"controllers": ["krauss"], "seeds": 20, "overrides": {"simulation.end_s": 100}}
    assert [c.seed for c in expand_grid(spec, quick=True)] == [1, 2, 3]
    assert len(expand_grid({**spec, "quick": {"seeds": [7]}}, quick=True)) == 1
    with pytest.raises(GridError, match="unknown key"):
        expand_grid({"controler": ["krauss"]})
    with pytest.raises(GridError, match="controllers"):
        expand_grid({"controllers": ["sumo"]})
    with pytest.raises(GridError, match="axes"):
        expand_grid({"axes": {"demand.mpr": [0.5]}})
    with pytest.raises(GridError, match="not found"):
        expand_grid({"scenario": "no/such/file.yaml"}, base_dir=Path("/nonexistent"))


def test_grid_more_seeds_adds_seeds_where_the_entry_says_and_not_under_quick():
    spec = {"controllers": ["eco-lc", "eco-nolc", "glosa"], "seeds": 4, "volumes_vphpl": [800, 1300],
            "more_seeds": [{"seeds": 10, "controllers": ["eco-lc", "eco-nolc"], "volumes_vphpl": [1300]}]}
    configs = expand_grid(spec)
    assert len(configs) == 3 * 2 * 4 + 2 * 6           # seeds 5-10 added at one point only
    seeds = {}
    for c in configs:
        seeds.setdefault((c.controller, c.volume_vphpl), set()).add(c.seed)
    assert seeds[("eco-lc", 1300.0)] == seeds[("eco-nolc", 1300.0)] == set(range(1, 11))
    assert seeds[("glosa", 1300.0)] == seeds[("eco-lc", 800.0)] == set(range(1, 5))
    assert len({c.config_hash() for c in configs}) == len(configs)   # each run once
    assert len(expand_grid(spec, quick=True)) == 3 * 2 * 3
    quick_more = {**spec, "quick": {"more_seeds": [{"seeds": 5, "controllers": ["glosa"]}]}}
    assert len(expand_grid(quick_more, quick=True)) == 3 * 2 * 3 + 2 * 2
    with pytest.raises(GridError, match="more_seeds"):
        expand_grid({**spec, "more_seeds": [{"controllers": ["krauss"]}]})
    with pytest.raises(GridError, match="more_seeds"):
        expand_grid({**spec, "more_seeds": [{"seeds": 5, "record": True}]})


def test_experiment_files_give_headline_comparisons_100_seed_pairs_and_quick_stays_small():
    from ecolc_eval.studies.experiments import by_name, load_configs

    def pairs(name, treatment, baseline, quick=False, **match):
        configs = load_configs(by_name()[name], quick=quick)
        seeds = {}
        for c in configs:
            if all(getattr(c, k) == v for k, v in match.items()):
                seeds.setdefault(c.controller, set()).add(c.seed)
        return len(seeds.get(treatment, set()) & seeds.get(baseline, set()))

    assert pairs("speed_control_vs_krauss", "eco-nolc", "krauss") == 100
    assert pairs("volume_sweep", "eco-lc", "eco-nolc", volume_vphpl=1300.0) == 100
    assert pairs("volume_sweep", "eco-lc", "eco-nolc", volume_vphpl=800.0) == 20
    assert pairs("speed_control_vs_krauss", "eco-nolc", "krauss", quick=True) == 3
    assert pairs("volume_sweep", "eco-lc", "eco-nolc", quick=True, volume_vphpl=1300.0) == 3
