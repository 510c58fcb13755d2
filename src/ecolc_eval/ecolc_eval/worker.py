"""A persistent run worker: one process that imports once and runs many runs in turn.

    python -m ecolc_eval.worker        (started by :class:`ecolc_eval.runner.execute.RunWorker`)

A fresh process per run pays the interpreter, rclpy, the node packages and libsumo
again every time (about 1.5 s of an eco run's 5 s). libsumo allows one SUMO session per
process *at a time*, not one per process lifetime, so one process can run the runs one
after another: each run is still :func:`ecolc_eval.runner.single_run.run` — its own rclpy
context on a leased DDS domain, new nodes, a new SUMO session — only the process is
reused.

Protocol (one JSON object per line): the parent writes a request on the worker's stdin
``{"config": RunConfig.to_dict(), "config_hash": ..., "out_dir": ..., "domain_hint": N,
"timeout_s": S}``, the worker runs it (everything it prints, C-level output of SUMO and
rcl included, goes to ``OUT_DIR/run.log`` as with a child per run) and answers on its
original stdout ``{"exit_code": N, "recycle": bool}``. Between runs its output goes to
its stderr (the parent gives it a log file). It exits on end of input, and after
answering a run that failed (``recycle``: a failed run may leave state behind, e.g. a
SUMO session that was never closed; the parent starts a new worker for the next run)
or the ``--max-runs``-th run.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import traceback

#: Runs after which a worker exits (and is replaced): bounds slow growth of its memory.
DEFAULT_MAX_RUNS = 200


def _preload() -> None:
    """Import what every run imports, once (a failure shows in the first run instead)."""
    try:
        import libsumo  # noqa: F401
        import rclpy  # noqa: F401
        import ecolc_system.run_graph  # noqa: F401
        import sumo_bridge.node  # noqa: F401
        for name in ("ecolc_estimator.node", "ecolc_predictor.node", "ecolc_controller.node"):
            __import__(name)
    except Exception as exc:  # noqa: BLE001 - reported by the run that needs the module
        print(f"worker: preload: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)


class _Output:
    """fd 1 and 2 go to a run's log during the run and back to the worker log after it."""

    def __init__(self):
        sys.stdout.flush()
        self.control = os.fdopen(os.dup(1), "w", buffering=1)   # the answers
        self.between = os.dup(2)                                # the worker's own log
        os.dup2(self.between, 1)    # a stray print can never corrupt the answers

    def to_file(self, path) -> None:
        from ecolc_eval.runner.single_run import capture_output
        capture_output(path)     # the same redirection a child per run makes

    def restore(self) -> None:
        sys.stdout.flush()
        sys.stderr.flush()
        os.dup2(self.between, 1)
        os.dup2(self.between, 2)


def _run_one(request: dict) -> int:
    from pathlib import Path

    from ecolc_eval.runner.single_run import run
    from ecolc_eval.runner.run_config import RunConfig

    config = RunConfig.from_dict(request["config"])
    return run(config, Path(request["out_dir"]), config_hash=request.get("config_hash"),
               domain_hint=int(request.get("domain_hint", 0)),
               timeout_s=float(request.get("timeout_s", 3600.0)))


def _sumo_session_left_open() -> bool:
    try:
        from sumo_bridge import sim
    except ImportError:
        return False
    return getattr(sim, "_ACTIVE", None) is not None


def serve(max_runs: int = DEFAULT_MAX_RUNS, preload: bool = True) -> int:
    """Answer run requests from stdin until end of input (or a recycle); exit code 0."""
    output = _Output()
    sys.stdout.reconfigure(line_buffering=True)
    sys.stderr.reconfigure(line_buffering=True)
    if preload:
        _preload()
    print(f"worker {os.getpid()}: ready", file=sys.stderr, flush=True)
    done = 0
    for line in sys.stdin:
        if not line.strip():
            continue
        request = json.loads(line)
        from ecolc_eval.runner.metrics import LOG_FILE

        out_dir = request["out_dir"]
        os.makedirs(out_dir, exist_ok=True)
        output.to_file(os.path.join(out_dir, LOG_FILE))
        try:
            print(f"worker {os.getpid()}: run {done + 1} in this process", flush=True)
            exit_code = _run_one(request)
        except Exception:  # noqa: BLE001 - the parent reports the run as failed
            traceback.print_exc()
            exit_code = 1
        finally:
            output.restore()
        done += 1
        recycle = exit_code != 0 or done >= max_runs or _sumo_session_left_open()
        output.control.write(json.dumps({"exit_code": exit_code, "recycle": recycle}) + "\n")
        output.control.flush()
        if recycle:
            break
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--max-runs", type=int, default=DEFAULT_MAX_RUNS,
                        help="exit after this many runs (the parent starts a new worker)")
    parser.add_argument("--no-preload", action="store_true",
                        help="import the run's modules with the first run, not at start")
    args = parser.parse_args(argv)
    return serve(max_runs=args.max_runs, preload=not args.no_preload)


if __name__ == "__main__":
    sys.exit(main())
