"""The studies of the registry that run as a command of their own, and their command lines.

A study of one of :data:`COMMAND_KINDS` (``experiments/<name>.yaml``) has no grid: its
``study:`` block holds the arguments of the study's command, and
``python -m ecolc_eval.reproduce --only NAME`` runs it in a child process (:func:`run_study`)
into ``<results>/<output>``::

    study:
      kind: oracle                      # one of COMMAND_KINDS
      order: 130                        # its place among the studies run (the registry's order)
      title: "The ceiling of cut-in foresight, ..."
      output: oracle_cut_ins.json       # its results file under --results (default <name>.json)
      report_section: true              # oracle: it rewrites its section of REPORT.md (default)
      arguments:                        # the command's options, by their long name
        seeds: [1, 2, 3]                #   --seeds 1 2 3
        oracle_mode: cut_ins            #   --oracle-mode cut_ins
        grid: true                      #   --grid (a flag; false: left out)
        runs: "{results}/x_runs.json"   #   a positional argument (CommandKind.positional);
                                        #   {results} is the --results folder

:func:`command_line` adds the results file (the kind's ``output_flag``), the worker count
of ``reproduce --workers`` (``workers_flag``, unless the arguments set it), the kind's quick
flag under ``--quick`` and the REPORT.md whose section the command rewrites (``''``: none, for ``report_section: false``). The command
checks its arguments itself (argparse): a misspelt one fails the study with exit code 2 and
its log says which.
"""
from __future__ import annotations

import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping


@dataclass(frozen=True)
class CommandKind:
    """How a study kind's command is called.

    ``module``: run as ``python -m module``; ``output_flag``: the option that names its results
    file; ``workers_flag``: the option for its parallel processes; ``quick_flag``: its own
    QUICK variant (only a kind with one runs under ``reproduce --quick``); ``report_flag``:
    the option naming the REPORT.md whose section it rewrites; ``positional``: arguments
    given without an option; ``in_reproduce``: ``make reproduce`` runs it (not only
    ``--only NAME`` / ``--all``); ``timeout_s``: a wall-time limit (None: none);
    ``cost``: what one run of it costs, for ``--list``.
    """
    module: str
    output_flag: str = "--out"
    workers_flag: str | None = "--workers"
    quick_flag: str | None = None
    report_flag: str | None = None
    positional: tuple[str, ...] = ()
    in_reproduce: bool = False
    timeout_s: float | None = None
    cost: str = ""


#: Study kinds that run a command of their own, by kind.
COMMAND_KINDS: dict[str, CommandKind] = {
    "accuracy": CommandKind("ecolc_eval.studies.accuracy", workers_flag="--jobs", quick_flag="--quick",
                            in_reproduce=True, timeout_s=4 * 3600.0,
                            cost="about a minute on 2 cores (SUMO with the cores, no node graph)"),
    "safety": CommandKind("ecolc_eval.studies.safety_study", output_flag="--json", workers_flag=None,
                          positional=("runs",), in_reproduce=True,
                          cost="seconds (reads a runs file of another study)"),
    "filter": CommandKind("ecolc_eval.studies.filter_study", workers_flag="--jobs",
                          cost="long: one SUMO run per seed, every filter configuration on it"),
    "lc_calibration": CommandKind("ecolc_eval.studies.calibrate_lc",
                                  cost="long: 40 recorded runs (kept in --runs-dir), then open-loop replays"),
    "lc_closed_loop": CommandKind("ecolc_eval.studies.lc_closed_loop", output_flag="--calibration",
                                  cost="long: recorded runs on seeds 1-20 per variant (kept in --runs-dir)"),
    "mandatory_calibration": CommandKind("ecolc_eval.studies.calibrate_mandatory", workers_flag=None,
                                         cost="long: 40 recorded runs per world (kept in --runs-dir), then replays"),
    "entrant_fit": CommandKind("ecolc_eval.studies.entrant_fit",
                               cost="long: one recorded run per seed (kept in --runs-dir)"),
    "world": CommandKind("ecolc_eval.studies.world_study", report_flag="--report", workers_flag=None,
                         cost="long: runs every pre-declared world file's command (10-25 min each), "
                              "then reads its bags"),
    "oracle": CommandKind("ecolc_eval.studies.oracle_replay", report_flag="--report",
                          cost="long: two baselines per seed, then up to --passes oracle runs (kept in --runs-dir)"),
}

def _values(value) -> list[str]:
    return [str(v) for v in value] if isinstance(value, (list, tuple)) else [str(value)]


def command_arguments(arguments: Mapping, kind: CommandKind, results_dir: Path) -> list[str]:
    """A study block's ``arguments`` as the command's argument list (positional ones first)."""
    positional, options = [], []
    for key, value in arguments.items():
        if isinstance(value, str):
            value = value.replace("{results}", str(results_dir))
        if key in kind.positional:
            positional += _values(value)
        elif value is True:
            options.append("--" + key.replace("_", "-"))
        elif value is not False and value is not None:
            options += ["--" + key.replace("_", "-")] + _values(value)
    return positional + options


def _option_key(flag: str) -> str:
    return flag.lstrip("-").replace("-", "_")


def command_line(experiment, results_dir: Path, *, quick: bool, workers: int) -> list[str]:
    """The argument list that runs ``experiment`` (a study of a command kind)."""
    kind = COMMAND_KINDS[experiment.kind]
    arguments = dict(experiment.arguments)
    argv = [sys.executable, "-m", kind.module] + command_arguments(arguments, kind, Path(results_dir))
    if kind.output_flag:
        argv += [kind.output_flag, str(Path(results_dir) / experiment.output)]
    if kind.workers_flag and _option_key(kind.workers_flag) not in arguments:
        argv += [kind.workers_flag, str(workers)]
    if quick and kind.quick_flag:
        argv.append(kind.quick_flag)
    if kind.report_flag:
        argv += [kind.report_flag, str(Path(results_dir) / "REPORT.md") if experiment.report_section else ""]
    return argv


def run_study(experiment, results_dir: Path, *, quick: bool, workers: int, log_dir: Path) -> dict:
    """Run a command study in a child process, its output into ``log_dir/<name>.log``.

    Returns its facts (command, exit code, wall time, error, log); a failure or a timeout is
    reported there and leaves the results file as it was (or as far as the command got).
    """
    kind = COMMAND_KINDS[experiment.kind]
    argv = command_line(experiment, results_dir, quick=quick, workers=workers)
    text = " ".join(["python"] + argv[1:])
    log_path = Path(log_dir) / f"{experiment.name}.log"
    log_path.parent.mkdir(parents=True, exist_ok=True)
    Path(results_dir, experiment.output).parent.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    try:
        with open(log_path, "wb") as log:
            code = subprocess.run(argv, stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                                  timeout=kind.timeout_s).returncode
        error = None if code == 0 else f"exit code {code} (log: {log_path})"
    except subprocess.TimeoutExpired:
        code, error = None, f"timed out after {kind.timeout_s:g} s (log: {log_path})"
    return {"command": text, "exit_code": code, "wall_time_s": time.monotonic() - start,
            "error": error, "log": str(log_path)}
