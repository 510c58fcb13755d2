"""Run one :class:`~ecolc_eval.runner.run_config.RunConfig` in this process and write its metrics.

    python -m ecolc_eval.runner.single_run CONFIG_JSON OUT_DIR [--domain-hint N] [--timeout-s S]

``CONFIG_JSON`` is a JSON file (or inline JSON text) of ``RunConfig.to_dict()``. The run
goes through the real node graph (:func:`ecolc_system.run_graph.run_scenario`) in
lockstep. By default (:data:`EXECUTOR`, ``loopback``) its nodes hand their messages to
each other in process (:class:`ecolc_system.loopback.LoopbackGraph`: the same nodes and
CDR bytes, no DDS transport, no executor; metric for metric the DDS graph's results,
tests/integration/test_loopback.py, with less CPU, docs/evaluation_runner.md).
``--executor events`` or ``single`` (or the environment variable
``ECOLC_RUN_EXECUTOR``, which reaches the workers of a sweep) runs it over DDS instead,
spun by rclpy's ``EventsExecutor`` or the single-threaded executor of tests and demo.
The run's DDS domain is leased for the run (:mod:`ecolc_system.domain_lease`;
``--domain-id`` forces one). A recorded run always uses the single-threaded
executor: with the recorder, which subscribes to topics from its discovery timer, a
graph on the ``EventsExecutor`` stalled before the bridge's first step (observed with
rclpy 7.1.5, not investigated further). It writes into ``OUT_DIR``:

* ``metrics.json`` — status (``ok``/``failed``), error, the evaluation metrics (docs/method.md) present in
  the bridge summary, the configuration and its hash, wall time, exit code, the summary;
* ``run.log`` — this process's stdout and stderr (C-level output of SUMO and rcl too);
* the bridge's ``summary.json`` and generated SUMO files, and ``bag/`` if recording.

Exit code: 0 ok, 1 exception (e.g. invalid scenario override, missing controller
nodes), 2 the bridge reported an error, 3 the run timed out. One process runs one run
at a time (libsumo is a per-process singleton); :mod:`ecolc_eval.worker` calls
:func:`run` for many runs in turn.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
import traceback
from pathlib import Path

from ecolc_common.cli import UserError, entry_point
from ecolc_eval.runner.metrics import LOG_FILE, METRICS_FILE, metrics_document, write_json_atomic
from ecolc_eval.runner.run_config import RunConfig

#: EXIT_TIMEOUT is ``ecolc_system.run_graph.EXIT_TIMED_OUT`` (not imported: this module
#: loads without ROS; tests/unit/test_run_graph_params.py checks they agree).
EXIT_OK, EXIT_EXCEPTION, EXIT_BRIDGE_ERROR, EXIT_TIMEOUT = 0, 1, 2, 3

#: How evaluation runs spin their node graph (``ecolc_system.run_graph.run_scenario``):
#: ``loopback`` (no DDS transport), or ``events`` / ``single`` (rclpy executors over DDS).
EXECUTORS = ("loopback", "events", "single")
EXECUTOR = "loopback"


def default_executor() -> str:
    """``ECOLC_RUN_EXECUTOR`` if set (one of :data:`EXECUTORS`), else :data:`EXECUTOR`."""
    value = os.environ.get("ECOLC_RUN_EXECUTOR", "").strip() or EXECUTOR
    if value not in EXECUTORS:
        raise ValueError(f"ECOLC_RUN_EXECUTOR='{value}' is not one of {', '.join(EXECUTORS)}")
    return value


def describe_exception(exc: BaseException, config: RunConfig) -> str:
    """A one-line cause of a failed run that says what to fix."""
    name = getattr(exc, "name", None) or ""
    if isinstance(exc, ModuleNotFoundError) and name.split(".")[0].startswith("ecolc_"):
        return (f"controller '{config.controller}' cannot run: its node module '{name}' is "
                f"missing (package not built or not written yet): {exc}")
    if type(exc).__name__ == "ScenarioError":
        return f"invalid scenario or override: {exc}"
    return f"{type(exc).__name__}: {exc}"


def _run_error(summary: dict, exit_code: int, timeout_s: float) -> tuple[str | None, int]:
    """(error text or None, exit code) of a run that returned."""
    if summary.get("interrupted"):
        return (f"timed out: interrupted after {timeout_s:g} s wall time at simulation time "
                f"{summary.get('sim_time_s', '?')} s"), EXIT_TIMEOUT
    if exit_code != 0 or summary.get("error"):
        return f"bridge failed (exit code {exit_code}): {summary.get('error')}", \
            exit_code or EXIT_BRIDGE_ERROR
    if not summary:
        return "the bridge wrote no summary", EXIT_BRIDGE_ERROR
    return None, EXIT_OK


def _run_key(config: RunConfig) -> str | None:
    try:
        return config.run_key()
    except OSError:   # the scenario file is gone: the run failed anyway
        return None


def run(config: RunConfig, out_dir: Path, *, config_hash: str | None = None,
        domain_id: int | None = None, domain_hint: int = 0, timeout_s: float = 3600.0,
        executor: str | None = None) -> int:
    """Run ``config`` into ``out_dir``, write ``metrics.json``; return the exit code.
    ``executor``: one of :data:`EXECUTORS` (None: :func:`default_executor`)."""
    wall_start = time.monotonic()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    config_hash = config_hash or config.config_hash()
    summary: dict = {}
    lease = None
    try:
        if domain_id is None:
            from ecolc_system.domain_lease import lease_domain

            lease = lease_domain(domain_hint)
            domain_id = lease.domain_id
        executor = "single" if config.record else (executor or default_executor())
        print(f"single_run: {config.label()} (hash {config_hash[:12]}) on DDS domain "
              f"{domain_id}, {executor} -> {out_dir}", flush=True)
        from ecolc_system.run_graph import run_scenario

        result = run_scenario(config.scenario_path, config.controller, out_dir,
                              record=config.record, overrides=config.to_overrides(),
                              node_params=config.node_params, domain_id=domain_id,
                              timeout_s=timeout_s, executor=executor)
        summary = result.summary or {}
        error, exit_code = _run_error(summary, result.exit_code, timeout_s)
    except Exception as exc:  # noqa: BLE001 - every failure becomes a failed-run record
        traceback.print_exc()
        error, exit_code = describe_exception(exc, config), EXIT_EXCEPTION
    finally:
        if lease is not None:
            lease.release()
    document = metrics_document(
        status="failed" if error else "ok", config=config.to_dict(), label=config.label(),
        config_hash=config_hash, exit_code=exit_code, error=error, summary=summary,
        wall_time_s=time.monotonic() - wall_start, run_key=_run_key(config),
        domain_id=domain_id)
    write_json_atomic(out_dir / METRICS_FILE, document)
    print(f"single_run: {document['status']}" + (f": {error}" if error else "") +
          f" ({document['wall_time_s']:.1f} s)", flush=True)
    return exit_code


def capture_output(log_path: Path) -> None:
    """Send this process's stdout and stderr (file descriptors 1 and 2) to ``log_path``."""
    sys.stdout.flush()
    sys.stderr.flush()
    fd = os.open(log_path, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o644)
    os.dup2(fd, 1)
    os.dup2(fd, 2)
    os.close(fd)
    sys.stdout.reconfigure(line_buffering=True)
    sys.stderr.reconfigure(line_buffering=True)


def _load_config(text_or_path: str) -> RunConfig:
    origin = "config" if text_or_path.lstrip().startswith("{") else text_or_path
    text = text_or_path if origin == "config" else Path(text_or_path).read_text()
    try:
        return RunConfig.from_dict(json.loads(text))
    except (ValueError, TypeError) as exc:     # JSON syntax, an invalid or a missing field
        raise UserError(f"{origin}: {exc}") from exc


@entry_point
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", help="RunConfig as a JSON file or inline JSON text")
    parser.add_argument("out_dir", type=Path)
    parser.add_argument("--domain-id", type=int, default=None,
                        help="use this DDS domain id instead of leasing a free one")
    parser.add_argument("--domain-hint", type=int, default=0,
                        help="where to start looking for a free domain id (the run index)")
    parser.add_argument("--timeout-s", type=float, default=3600.0, help="wall-time limit")
    parser.add_argument("--config-hash", default=None,
                        help="cache key computed by the caller (default: computed here)")
    parser.add_argument("--executor", choices=EXECUTORS, default=None,
                        help="how the node graph runs: loopback (no DDS; the default), or over DDS with "
                             "rclpy's events or single-threaded executor (same results); default "
                             "$ECOLC_RUN_EXECUTOR or loopback")
    parser.add_argument("--no-log-file", action="store_true",
                        help=f"print to the terminal instead of OUT_DIR/{LOG_FILE}")
    args = parser.parse_args(argv)
    args.out_dir.mkdir(parents=True, exist_ok=True)
    if not args.no_log_file:
        if sys.stderr.isatty():
            print(f"single_run: output goes to {args.out_dir / LOG_FILE}", file=sys.stderr)
        capture_output(args.out_dir / LOG_FILE)
    config = _load_config(args.config)
    return run(config, args.out_dir, config_hash=args.config_hash, domain_id=args.domain_id,
               domain_hint=args.domain_hint, timeout_s=args.timeout_s, executor=args.executor)


if __name__ == "__main__":
    sys.exit(main())
