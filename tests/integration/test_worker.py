"""Persistent run workers: one process, many runs, each as if it were the first.

A worker (:mod:`ecolc_eval.worker`) imports once and runs the runs one after another
(libsumo: one session per process at a time). These tests check that a run's metrics do
not depend on what ran before it in the same worker, that they equal a fresh process's
(``persistent=False``, the former runner), and that a worker that dies during a run is
reported and replaced.
"""
from __future__ import annotations

import json
import os
import signal
import threading
import time

import pytest

from ecolc_eval.runner.execute import WorkerPool, execute_run
from ecolc_eval.runner.metrics import LOG_FILE, METRICS_FILE
from ecolc_eval.runner.run_config import RunConfig
from helpers.tiny_runs import summary_of, tiny

pytestmark = [pytest.mark.sumo, pytest.mark.dds]

def run(config: RunConfig, cache_dir, **kwargs):
    return execute_run(config.to_dict(), config.config_hash(), cache_dir, **kwargs)


def test_a_run_does_not_depend_on_what_ran_before_it_in_the_worker(tmp_path):
    first = tiny(1, "eco-lc")
    others = [tiny(2, "eco-nolc", mpr=0.5), tiny(3, "krauss"), tiny(4, "eco-lc")]
    with WorkerPool() as pool:
        a = run(first, tmp_path / "a", pool=pool)
        between = [run(c, tmp_path / "between", pool=pool) for c in others]
        again = run(first, tmp_path / "again", pool=pool)
        workers = pool.workers
    assert len(workers) == 1 and workers[0].processes_started == 1   # one process did all
    for outcome in [a, *between, again]:
        assert outcome.ok and not outcome.cached, outcome.error
    log = (again.out_dir / LOG_FILE).read_text()
    assert "run 5 in this process" in log
    assert again.metrics == a.metrics
    assert again.metrics["energy_battery_consumed_J"] > 0
    assert summary_of(again.out_dir) == summary_of(a.out_dir)
    fresh = run(first, tmp_path / "fresh", persistent=False)   # a child process of its own
    assert fresh.ok, fresh.error
    assert fresh.metrics == a.metrics and summary_of(fresh.out_dir) == summary_of(a.out_dir)


def test_a_worker_killed_during_a_run_is_reported_and_replaced(tmp_path):
    with WorkerPool() as pool:
        warm = run(tiny(1, "krauss"), tmp_path / "c", pool=pool)
        assert warm.ok, warm.error
        worker, = pool.workers
        first_pid = worker.pid
        victim = tiny(2, "eco-lc", volume_vphpl=None, overrides={})   # the default scenario: seconds
        result = {}
        thread = threading.Thread(target=lambda: result.update(
            outcome=run(victim, tmp_path / "c", pool=pool)))
        thread.start()
        log = tmp_path / "c" / victim.config_hash() / LOG_FILE
        deadline = time.monotonic() + 60.0
        while time.monotonic() < deadline and "run 2 in this process" not in (
                log.read_text() if log.exists() else ""):
            time.sleep(0.05)
        os.kill(first_pid, signal.SIGKILL)
        thread.join(timeout=60.0)
        killed = result["outcome"]
        assert killed.status == "failed" and "without writing metrics.json" in killed.error
        assert killed.exit_code == -signal.SIGKILL
        document = json.loads((killed.out_dir / METRICS_FILE).read_text())
        assert document["status"] == "failed" and document["config"] == victim.to_dict()
        after = run(tiny(3, "krauss"), tmp_path / "c", pool=pool)
        assert after.ok, after.error
        assert worker.pid != first_pid and worker.processes_started == 2


@pytest.mark.parametrize("config", [
    tiny(1, "eco-lc"),
    tiny(2, "eco-nolc", mpr=0.5),
], ids=["eco-lc-tiny", "eco-nolc-tiny"])
def test_the_events_executor_gives_the_runners_metrics(config, tmp_path):
    """The evaluation runner's default (``single_run.EXECUTOR``, the loopback of
    test_loopback.py) and the DDS graph on rclpy's ``EventsExecutor`` (what
    ``ECOLC_RUN_EXECUTOR=events`` selects) give the same results, run by a worker."""
    from ecolc_eval.runner import single_run

    assert single_run.EXECUTOR == "loopback"
    with WorkerPool() as pool:
        default = run(config, tmp_path / "default", pool=pool)
    assert default.ok, default.error
    assert ", loopback -> " in (default.out_dir / LOG_FILE).read_text()
    code = single_run.run(config, tmp_path / "events", executor="events")
    assert code == 0
    events = json.loads((tmp_path / "events" / METRICS_FILE).read_text())
    assert events["status"] == "ok"
    assert events["metrics"] == default.metrics
    assert default.metrics["energy_battery_consumed_J"] > 0
    assert summary_of(tmp_path / "events") == summary_of(default.out_dir)


def test_the_executor_comes_from_the_environment_and_a_wrong_one_fails_the_run(tmp_path, monkeypatch):
    from ecolc_eval.runner import single_run

    monkeypatch.setenv("ECOLC_RUN_EXECUTOR", "events")
    assert single_run.default_executor() == "events"
    monkeypatch.setenv("ECOLC_RUN_EXECUTOR", "grpc")
    code = single_run.run(tiny(1, "krauss"), tmp_path / "bad")
    document = json.loads((tmp_path / "bad" / METRICS_FILE).read_text())
    assert code == single_run.EXIT_EXCEPTION and document["status"] == "failed"
    assert "ECOLC_RUN_EXECUTOR='grpc' is not one of loopback, events, single" in document["error"]
