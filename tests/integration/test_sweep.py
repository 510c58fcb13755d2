"""The evaluation runner end to end: real runs in child processes, the cache, failures, Dask.

Every run is the real node graph (krauss or glosa: SUMO drives the CAV) on a short, thin
version of the default scenario, about 1.5 s each.
"""
from __future__ import annotations

import dataclasses
import io
import json
import os
import shutil
import subprocess
import sys
import time

import pytest

from ecolc_eval.runner import code_version as code_version_module
from ecolc_eval.runner import execute as execute_module
from ecolc_eval import sweep as sweep_module
from ecolc_system.domain_lease import PREFERRED_DOMAINS, lease_domain
from ecolc_eval.runner.metrics import LOG_FILE, METRICS_FILE
from ecolc_eval.runner.run_config import RunConfig
from ecolc_eval.sweep import run_sweep
from helpers.tiny_runs import tiny

pytestmark = [pytest.mark.sumo, pytest.mark.dds]

SEGMENT_M = 700.0
SPEED_LIMIT_MPS = 15.0


def metrics_mtimes(outcomes) -> dict:
    return {o.config_hash: (o.out_dir / METRICS_FILE).stat().st_mtime_ns for o in outcomes}


@pytest.fixture(scope="module")
def cache_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("sweep-cache")


@pytest.fixture(scope="module")
def first_sweep(cache_dir):
    """Two seeds of the tiny configuration, run once for the tests of this module."""
    configs = [tiny(1), tiny(2)]
    start = time.monotonic()
    outcomes = run_sweep(configs, cache_dir, workers=2, progress=False)
    return configs, outcomes, time.monotonic() - start


def test_tiny_sweep_gives_plausible_metrics(first_sweep, cache_dir):
    configs, outcomes, _ = first_sweep
    assert [o.config for o in outcomes] == configs
    for outcome in outcomes:
        assert outcome.ok and not outcome.cached, outcome.error
        assert outcome.out_dir == cache_dir / outcome.config_hash
        m = outcome.metrics
        assert m["segment_completed"] is True
        assert SEGMENT_M / SPEED_LIMIT_MPS <= m["travel_time_s"] <= 120.0
        assert 50e3 < m["energy_road_load_J"] < 2e6
        assert 50e3 < m["energy_battery_consumed_J"] < 2e6
        assert m["collisions"] == 0 and m["overrides"] == 0
        assert isinstance(m["stops"], int) and m["stops"] >= 0
        document = json.loads((outcome.out_dir / METRICS_FILE).read_text())
        assert document["status"] == "ok" and document["exit_code"] == 0
        assert document["config"] == outcome.config.to_dict()
        assert document["config_hash"] == outcome.config_hash
        assert document["wall_time_s"] > 0
        assert document["summary"]["seed"] == outcome.config.seed
        assert "single_run: ok" in (outcome.out_dir / LOG_FILE).read_text()
        assert outcome.lockstep_timeouts == 0   # read from the run's bridge summary: held
    assert outcomes[0].metrics != outcomes[1].metrics   # the seeds draw different traffic


def test_runs_that_broke_lockstep_are_named_in_a_warning(first_sweep, cache_dir, tmp_path):
    configs, outcomes, _ = first_sweep
    assert sweep_module.lockstep_warning(outcomes) == ""
    failed = dataclasses.replace(outcomes[1], status="failed", lockstep_timeouts=5)
    assert sweep_module.lockstep_warning([failed]) == ""      # a failed run is reported as failed
    # the same finished runs, one of them with a broken lockstep in its bridge summary
    copy = tmp_path / "cache"
    shutil.copytree(cache_dir, copy)
    metrics_path = copy / outcomes[0].config_hash / METRICS_FILE
    document = json.loads(metrics_path.read_text())
    document["summary"]["bridge"]["lockstep_timeouts"] = 2
    metrics_path.write_text(json.dumps(document))
    stream = io.StringIO()
    again = run_sweep(configs, copy, workers=1, progress=False, stream=stream)
    assert all(o.cached for o in again)
    assert [o.lockstep_timeouts for o in again] == [2, 0]
    text = stream.getvalue()
    assert "WARNING: 1 run(s) broke lockstep" in text
    assert f"{configs[0].label()}: 2 step(s)" in text and configs[1].label() not in text


def test_second_call_runs_nothing(first_sweep, cache_dir, monkeypatch):
    configs, outcomes, _ = first_sweep
    before = metrics_mtimes(outcomes)
    entries = sorted(p.name for p in cache_dir.iterdir())

    started = []

    def no_run(config, *args, **kwargs):
        started.append(config)
        raise AssertionError("a cached configuration was run again")

    # nothing is started, whatever the machine's load (not a wall-time bound)
    monkeypatch.setattr(sweep_module, "execute_run", no_run)
    again = run_sweep(configs, cache_dir, progress=False)
    assert started == []
    assert all(o.cached and o.ok for o in again)
    assert [o.metrics for o in again] == [o.metrics for o in outcomes]
    assert metrics_mtimes(again) == before
    assert sorted(p.name for p in cache_dir.iterdir()) == entries


def test_changed_parameter_reruns_only_that_run(first_sweep, cache_dir):
    _, outcomes, _ = first_sweep
    before = metrics_mtimes(outcomes)
    changed = run_sweep([tiny(1), tiny(2, mpr=0.5)], cache_dir, progress=False)
    assert changed[0].cached and changed[0].config_hash == outcomes[0].config_hash
    assert not changed[1].cached and changed[1].ok, changed[1].error
    assert changed[1].config_hash not in before
    assert metrics_mtimes(outcomes) == before   # the earlier runs were left alone


def test_failed_runs_are_reported_and_the_sweep_goes_on(first_sweep, cache_dir, tmp_path,
                                                        monkeypatch):
    # Hide the estimator's node module from the runs: eco-nolc's nodes are then missing.
    shadow = tmp_path / "shadow" / "ecolc_estimator"
    shadow.mkdir(parents=True)
    (shadow / "__init__.py").write_text("")
    monkeypatch.setenv("PYTHONPATH", f"{shadow.parent}{os.pathsep}{os.environ['PYTHONPATH']}")
    invalid = tiny(3, mpr=7.0)
    missing_nodes = tiny(3, controller="eco-nolc")
    configs = [invalid, missing_nodes, tiny(4), tiny(1)]
    report = io.StringIO()
    outcomes = run_sweep(configs, cache_dir, workers=1, progress=False, stream=report)

    assert [o.status for o in outcomes] == ["failed", "failed", "ok", "ok"]
    assert not outcomes[2].cached and outcomes[3].cached   # failures did not stop the runs after
    bad, missing = outcomes[0], outcomes[1]
    assert "demand.mpr" in bad.error and "out of range" in bad.error
    assert "ScenarioError" in bad.log_tail
    assert "ecolc_estimator.node" in missing.error and "missing" in missing.error
    assert "ModuleNotFoundError" in missing.log_tail
    for outcome in (bad, missing):
        assert outcome.exit_code != 0
        document = json.loads((outcome.out_dir / METRICS_FILE).read_text())
        assert document["status"] == "failed" and document["error"] == outcome.error
    text = report.getvalue()
    assert text.count("FAILED") == 2
    assert json.dumps(invalid.to_dict(), sort_keys=True) in text
    assert str(missing.out_dir) in text and "ModuleNotFoundError" in text

    rerun = run_sweep([invalid], cache_dir, progress=False, stream=io.StringIO())
    assert not rerun[0].cached and rerun[0].status == "failed"   # failures are retried


def test_timed_out_run_is_a_failure(tmp_path):
    slow = tiny(1, controller="eco-lc", volume_vphpl=None, overrides={})   # the default scenario: ~5 s
    outcome, = run_sweep([slow], tmp_path / "cache", progress=False, timeout_s=0.5,
                         stream=io.StringIO())
    assert outcome.status == "failed" and "timed out" in outcome.error
    assert outcome.exit_code == 3


@pytest.mark.parametrize("script, error", [
    ("exec sleep 30", "timed out: killed"),
    ("echo 'interpreter broke' >&2; exit 7", "exited with code 7 without writing metrics.json"),
])
def test_child_that_hangs_or_dies_is_a_failure(tmp_path, monkeypatch, script, error):
    fake_python = tmp_path / "python"
    fake_python.write_text(f"#!/bin/sh\n{script}\n")
    fake_python.chmod(0o755)
    monkeypatch.setattr(execute_module, "KILL_GRACE_S", 0.3)
    config = tiny(1)
    outcome = execute_module.execute_run(config.to_dict(), config.config_hash(), tmp_path / "c",
                                         timeout_s=0.2, python=str(fake_python))
    assert outcome.status == "failed" and error in outcome.error
    document = json.loads((outcome.out_dir / METRICS_FILE).read_text())
    assert document["status"] == "failed" and document["config"] == config.to_dict()
    if "exit 7" in script:
        assert outcome.exit_code == 7 and "interpreter broke" in outcome.log_tail


def test_code_change_reruns_unless_ignored(first_sweep, cache_dir, monkeypatch):
    _, outcomes, _ = first_sweep
    monkeypatch.setattr(code_version_module, "code_version", lambda controller: "edited code")
    reused, = run_sweep([tiny(1)], cache_dir, progress=False, ignore_code_changes=True)
    assert reused.cached and reused.out_dir == outcomes[0].out_dir
    assert reused.config_hash != outcomes[0].config_hash
    rerun, = run_sweep([tiny(1)], cache_dir, progress=False)
    assert not rerun.cached and rerun.ok and rerun.out_dir != outcomes[0].out_dir
    assert rerun.metrics == outcomes[0].metrics     # same code really: same result


def test_dask_path_runs_on_a_local_cluster(first_sweep, cache_dir, monkeypatch):
    from distributed import LocalCluster

    def no_local_pool(*args, **kwargs):
        raise AssertionError("the local pool was used instead of the Dask cluster")

    monkeypatch.setattr(sweep_module, "_run_local", no_local_pool)
    configs = [tiny(1), tiny(5, controller="glosa")]
    with LocalCluster(n_workers=1, processes=True, threads_per_worker=1,
                      dashboard_address=None) as cluster:
        outcomes = run_sweep(configs, cache_dir, scheduler=cluster.scheduler_address,
                             progress=False)
    assert outcomes[0].cached and outcomes[0].ok
    fresh = outcomes[1]
    assert fresh.ok and not fresh.cached, fresh.error
    assert fresh.metrics["segment_completed"] is True
    document = json.loads((cache_dir / fresh.config_hash / METRICS_FILE).read_text())
    assert document["config"]["controller"] == "glosa" and document["status"] == "ok"


def test_command_line_reads_a_grid_and_prints_the_table(first_sweep, cache_dir, tmp_path):
    grid = tmp_path / "tiny.yaml"
    grid.write_text("controllers: [krauss]\nseeds: 2\nvolumes_vphpl: [400]\n"
                    "overrides: {simulation.end_s: 120, demand.window_s: 10}\n")
    result = subprocess.run([sys.executable, "-m", "ecolc_eval.sweep", str(grid), "--cache",
                             str(cache_dir), "--output", str(tmp_path / "out.json")],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert "0 to run, 2 cached" in result.stderr        # the same runs as the fixture's
    assert "krauss vol=400" in result.stdout and "2/2" in result.stdout and "±" in result.stdout
    assert len(json.loads((tmp_path / "out.json").read_text())) == 2


def test_domain_leases_are_exclusive():
    with lease_domain(3) as first, lease_domain(3) as second:
        assert first.domain_id != second.domain_id
        assert {first.domain_id, second.domain_id} <= set(PREFERRED_DOMAINS) | set(range(1, 101))


def test_long_runs_are_started_first_and_otherwise_in_their_order():
    def work(index, controller):
        return (index, f"h{index}", RunConfig(scenario_path="default", seed=index, controller=controller))

    todo = [work(0, "krauss"), work(1, "eco-lc"), work(2, "glosa"), work(3, "eco-nolc"), work(4, "eco-oracle"),
            work(5, "krauss")]
    assert [w[0] for w in sweep_module.longest_first(todo)] == [1, 3, 4, 0, 2, 5]
