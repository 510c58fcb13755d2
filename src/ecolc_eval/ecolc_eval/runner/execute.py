"""One run into the cache, in a persistent worker or a child of its own: the task of sweeps.

:func:`execute_run` is importable on Dask workers and needs nothing but the run's plain
configuration, its hash and the (shared) cache folder. By default it hands the run to
a persistent worker process (:mod:`ecolc_eval.worker`, :class:`RunWorker`) that has
imported everything once and runs one run after another — libsumo allows one session
per process at a time — each still in its own rclpy context on a DDS domain of its own.
Workers come from a :class:`WorkerPool`: the sweep's own (local pool) or, on a Dask
worker, one per Dask worker process. ``persistent=False`` starts
``python -m ecolc_eval.runner.single_run`` for the run instead (a fresh process per run, the
former behaviour). Either way it waits with a wall-time limit and returns a
:class:`~ecolc_eval.runner.outcome.RunOutcome`. It never raises for a failed run: a crash, a
non-zero exit or a timeout becomes a failed outcome (and a ``metrics.json`` with
status ``failed``) carrying the tail of the run's log; a worker that crashed or timed
out is killed and replaced by a new one for the next run.
"""
from __future__ import annotations

import atexit
import json
import os
import select
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

from ecolc_eval.runner.cache import finished_document, run_dir, run_lock
from ecolc_eval.runner.metrics import (CONFIG_FILE, LOG_FILE, METRICS_FILE, metrics_document,
                                read_document, write_json_atomic)
from ecolc_eval.runner.outcome import RunOutcome
from ecolc_eval.runner.run_config import RunConfig

#: Extra wall time the child gets beyond its own limit before it is killed.
KILL_GRACE_S = 30.0


def _launch(out_dir: Path, config_hash: str, run_index: int, timeout_s: float,
            python: str) -> tuple[int | None, str | None]:
    """Run single_run in a child process; (exit code or None if killed, error or None)."""
    command = [python, "-m", "ecolc_eval.runner.single_run", str(out_dir / CONFIG_FILE), str(out_dir),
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


class RunWorker:
    """One persistent worker process (``python -m ecolc_eval.worker``), one run at a time.

    Started lazily by :meth:`run`; replaced (a new process) after it crashed, timed out
    or asked to be recycled. Its own output between runs goes to a temporary log that
    is appended to the run's log when the worker dies during the run.
    """

    def __init__(self, python: str | None = None):
        self.python = python or sys.executable
        self._process: subprocess.Popen | None = None
        self._log_path: Path | None = None
        self.runs_done = 0          # runs answered by the current process
        self.processes_started = 0

    @property
    def pid(self) -> int | None:
        return self._process.pid if self._process is not None else None

    def _start(self) -> None:
        fd, log_path = tempfile.mkstemp(prefix="ecolc-worker-", suffix=".log")
        self._log_path = Path(log_path)
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        try:
            self._process = subprocess.Popen(
                [self.python, "-m", "ecolc_eval.worker"], stdin=subprocess.PIPE,
                stdout=subprocess.PIPE, stderr=fd, env=env, bufsize=0)
        finally:
            os.close(fd)
        self.runs_done = 0
        self.processes_started += 1

    def _stop(self, kill: bool) -> int | None:
        """End the current process (closing its input, or killing it); its exit code."""
        process, self._process = self._process, None
        if process is None:
            return None
        try:
            if kill:
                process.terminate()
            elif process.stdin:
                process.stdin.close()
            try:
                code = process.wait(timeout=5.0)
            except subprocess.TimeoutExpired:
                process.kill()
                code = process.wait()
        finally:
            for stream in (process.stdin, process.stdout):
                try:
                    if stream:
                        stream.close()
                except OSError:
                    pass
            if self._log_path is not None:
                self._log_path.unlink(missing_ok=True)
                self._log_path = None
        return code

    def close(self) -> None:
        """Let the worker finish (end of input) and reap it (idempotent)."""
        self._stop(kill=False)

    def _worker_log(self) -> bytes:
        try:
            return self._log_path.read_bytes() if self._log_path else b""
        except OSError:
            return b""

    def _read_answer(self, deadline: float) -> dict | None:
        """The worker's answer line; None if it died; TimeoutError past ``deadline``."""
        stream = self._process.stdout
        data = b""
        while not data.endswith(b"\n"):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError
            ready, _, _ = select.select([stream], [], [], min(remaining, 1.0))
            if not ready:
                continue
            chunk = os.read(stream.fileno(), 4096)
            if not chunk:
                return None
            data += chunk
        return json.loads(data.decode())

    def run(self, request: dict, timeout_s: float, log_path: Path) -> tuple[int | None, str | None]:
        """Run ``request`` (see :mod:`ecolc_eval.worker`); (exit code, error or None).

        The worker gets ``timeout_s`` wall time; it is killed (and replaced for the next
        run) when it gives no answer by then, or when it dies during the run.
        """
        if self._process is None or self._process.poll() is not None:
            if self._process is not None:
                self._stop(kill=True)
            self._start()
        try:
            self._process.stdin.write((json.dumps(request) + "\n").encode())
            self._process.stdin.flush()
        except (BrokenPipeError, OSError):
            pass    # it died already: reported below as a death during the run
        try:
            answer = self._read_answer(time.monotonic() + timeout_s)
        except TimeoutError:
            self._stop(kill=True)
            return None, f"timed out: killed after {timeout_s:g} s wall time"
        except BaseException:
            self._stop(kill=True)    # interrupted sweep: leave no orphan behind
            raise
        if answer is None:
            log = self._worker_log()
            code = self._stop(kill=True)
            if log:
                with open(log_path, "ab") as f:
                    f.write(b"--- worker process output ---\n" + log)
            return code, None
        self.runs_done += 1
        if answer.get("recycle"):
            self._stop(kill=False)
        return int(answer["exit_code"]), None


class WorkerPool:
    """Idle :class:`RunWorker` objects by interpreter, shared by the threads of a sweep.

    :meth:`acquire` hands out an idle worker (a new one if none is idle), :meth:`release`
    takes it back; :meth:`close` ends every worker. Use as a context manager.
    """

    def __init__(self):
        self._idle: dict[str, list[RunWorker]] = {}
        self._all: list[RunWorker] = []
        self._lock = threading.Lock()

    def acquire(self, python: str | None = None) -> RunWorker:
        python = python or sys.executable
        with self._lock:
            idle = self._idle.setdefault(python, [])
            if idle:
                return idle.pop()
            worker = RunWorker(python)
            self._all.append(worker)
            return worker

    def release(self, worker: RunWorker) -> None:
        with self._lock:
            self._idle.setdefault(worker.python, []).append(worker)

    @property
    def workers(self) -> list[RunWorker]:
        with self._lock:
            return list(self._all)

    def close(self) -> None:
        with self._lock:
            workers, self._all, self._idle = self._all, [], {}
        for worker in workers:
            worker.close()

    def __enter__(self) -> "WorkerPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_process_pool: WorkerPool | None = None


def process_pool() -> WorkerPool:
    """The pool of this process (a Dask worker's), created on first use, closed at exit."""
    global _process_pool
    if _process_pool is None:
        _process_pool = WorkerPool()
        atexit.register(_process_pool.close)
    return _process_pool


def _run_in_worker(pool: WorkerPool, out_dir: Path, config: RunConfig, config_hash: str,
                   run_index: int, timeout_s: float, python: str | None) -> tuple[int | None, str | None]:
    request = {"config": config.to_dict(), "config_hash": config_hash, "out_dir": str(out_dir),
               "domain_hint": run_index, "timeout_s": timeout_s}
    worker = pool.acquire(python)
    try:
        return worker.run(request, timeout_s + KILL_GRACE_S, out_dir / LOG_FILE)
    finally:
        pool.release(worker)


def execute_run(config_data: dict, config_hash: str, cache_dir: str | Path, run_index: int = 0,
                timeout_s: float = 3600.0, python: str | None = None, *,
                persistent: bool = True, pool: WorkerPool | None = None) -> RunOutcome:
    """Run one configuration into ``cache_dir/<config_hash>/`` unless it is already there.

    ``config_data`` is ``RunConfig.to_dict()``; ``run_index`` seeds the search for a free
    DDS domain id; ``python`` defaults to this interpreter. ``persistent``: run it in a
    worker of ``pool`` (default: this process's :func:`process_pool`), else in a child
    process of its own.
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
        if persistent:
            exit_code, error = _run_in_worker(pool or process_pool(), out_dir, config,
                                              config_hash, run_index, timeout_s, python)
        else:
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
