"""One run in a child process, into the cache: the task of local and Dask sweeps.

:func:`execute_run` is importable on Dask workers and needs nothing but the run's plain
configuration, its hash and the (shared) cache folder. It starts
``python -m ecolc_eval.single_run`` — a fresh process per run, because libsumo is a
per-process singleton and each run needs a DDS domain of its own — waits for it with a
wall-time limit, and returns a :class:`~ecolc_eval.outcome.RunOutcome`. It never raises
for a failed run: a crash, a non-zero exit or a timeout becomes a failed outcome (and a
``metrics.json`` with status ``failed``) carrying the tail of the run's log.
"""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from ecolc_eval.cache import finished_document, run_dir, run_lock
from ecolc_eval.metrics import (CONFIG_FILE, LOG_FILE, METRICS_FILE, metrics_document,
                                read_document, write_json_atomic)
from ecolc_eval.outcome import RunOutcome
from ecolc_eval.run_config import RunConfig

#: Extra wall time the child gets beyond its own limit before it is killed.
KILL_GRACE_S = 30.0


def _launch(out_dir: Path, config_hash: str, run_index: int, timeout_s: float,
            python: str) -> tuple[int | None, str | None]:
    """Run single_run in a child process; (exit code or None if killed, error or None)."""
    command = [python, "-m", "ecolc_eval.single_run", str(out_dir / CONFIG_FILE), str(out_dir),
               "--domain-hint", str(run_index), "--timeout-s", str(timeout_s),
               "--config-hash", config_hash]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    with open(out_dir / LOG_FILE, "ab") as log:
        # The child re-opens run.log itself; anything before that (interpreter start-up
        # errors) lands here through the inherited descriptors.
        process = subprocess.Popen(command, stdin=subprocess.DEVNULL, stdout=log,
                                   stderr=subprocess.STDOUT, env=env)
        try:
            return process.wait(timeout=timeout_s + KILL_GRACE_S), None
        except subprocess.TimeoutExpired:
            process.terminate()
            try:
                process.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
            return None, f"timed out: killed after {timeout_s + KILL_GRACE_S:g} s wall time"
        except BaseException:
            process.kill()   # interrupted sweep: leave no orphan behind
            process.wait()
            raise


def execute_run(config_data: dict, config_hash: str, cache_dir: str | Path, run_index: int = 0,
                timeout_s: float = 3600.0, python: str | None = None) -> RunOutcome:
    """Run one configuration into ``cache_dir/<config_hash>/`` unless it is already there.

    ``config_data`` is ``RunConfig.to_dict()``; ``run_index`` seeds the search for a free
    DDS domain id; ``python`` defaults to this interpreter.
    """
    config = RunConfig.from_dict(config_data)
    cache_dir = Path(cache_dir)
    out_dir = run_dir(cache_dir, config_hash)
    with run_lock(cache_dir, config_hash):
        document = finished_document(out_dir)
        if document is not None:   # another sweep finished it while we waited
            return RunOutcome.from_document(config, config_hash, out_dir, document, cached=True)
        if out_dir.exists():
            shutil.rmtree(out_dir)   # a failed or interrupted earlier attempt
        out_dir.mkdir(parents=True)
        (out_dir / CONFIG_FILE).write_text(json.dumps(config.to_dict(), indent=2) + "\n")
        wall_start = time.monotonic()
        exit_code, error = _launch(out_dir, config_hash, run_index, timeout_s,
                                   python or sys.executable)
        document = read_document(out_dir)
        if error is None and document is None:
            error = f"run process exited with code {exit_code} without writing {METRICS_FILE}"
        elif error is None and exit_code != 0 and document.get("status") == "ok":
            error = f"run process exited with code {exit_code} after writing {METRICS_FILE}"
        if error is not None:
            document = metrics_document(
                status="failed", config=config.to_dict(), label=config.label(),
                config_hash=config_hash, exit_code=exit_code, error=error,
                wall_time_s=time.monotonic() - wall_start,
                summary=(document or {}).get("summary"))
            write_json_atomic(out_dir / METRICS_FILE, document)
        return RunOutcome.from_document(config, config_hash, out_dir, document, cached=False)
