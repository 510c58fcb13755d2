"""Reproduce the paper's numerical results and the studies beyond it: every study of the
registry, its JSON, figures and REPORT.md.

    python -m ecolc_eval.reproduce [--quick] [--workers N] [--scheduler ADDRESS]
                                   [--only NAME ...] [--cache DIR] [--results DIR]
                                   [--experiments DIR] [--timeout-s S]
                                   [--ignore-code-changes] [--no-progress] [--no-accuracy]
                                   [--render-only] [--list]

The runs of all selected studies (:mod:`ecolc_eval.studies.experiments`, the sweep files in
``experiments/`` and their ``study:`` blocks; ``--list`` prints them) go through one
:func:`~ecolc_eval.sweep.run_sweep`: identical runs of several studies run once,
finished runs come from the cache (``results/cache``), a failed run is reported and
left out. Then, into ``--results`` (default ``results/``):

* per reported study (kinds pair, sweep, travel_time, trajectory) ``<name>.json`` —
  per grid point mean, std, n and per-seed values; per identical-seed pair the relative
  change, mean ± std (:mod:`ecolc_eval.report.results`) — and its PNG figures
  (:mod:`ecolc_eval.report.figures`);
* per table study (kinds pareto, tuning, runs) ``<name>_runs.json`` (its runs) and, for
  pareto and tuning, ``<name>.json/.md/.png`` (:mod:`ecolc_eval.studies.pareto`);
* ``REPORT.md`` — its first paragraph, the paper's numbers beside ours, the command, the
  wall time and, in QUICK mode, the estimated wall time of the full grid
  (:mod:`ecolc_eval.report.report_md`); a study not run now keeps its section from its earlier
  results document.

``--quick`` uses each grid's ``quick:`` variant (3 seeds, coarse sweeps) and, unless
``--only`` names them, runs the reported studies only. The RMSE
table (vii) comes from ``python -m ecolc_eval.studies.accuracy [--quick]``, run after the sweep
into ``<results>/accuracy.json`` (``--no-accuracy``: only read that file if it exists;
the report says when it is missing). ``--render-only``
redraws figures and report from the JSON files of an earlier run. Exit code 0 when
every run succeeded, 1 when some failed (the outputs are written anyway), 2 on a bad
experiment selection.
"""
from __future__ import annotations

import argparse
import json
import os
import shlex
import socket
import subprocess
import sys
import time
import traceback
from pathlib import Path
from typing import Sequence

from ecolc_common.cli import debug_requested, entry_point, print_user_error
from ecolc_eval.stats.analysis import config_key
from ecolc_eval.stats.ci import mean_std
from ecolc_eval.studies.experiments import Experiment, by_name, experiments_dir, load_configs, reproduced
from ecolc_eval.runner.metrics import write_json_atomic
from ecolc_eval.sweep import DEFAULT_TIMEOUT_S, default_cache_dir, run_sweep

REPORT_FILE = "REPORT.md"
RUN_FILE = "reproduce_run.json"
ACCURACY_MODULE = "ecolc_eval.studies.accuracy"
ACCURACY_TIMEOUT_S = 4 * 3600.0
ACCURACY_FILE = "accuracy.json"


def default_results_dir() -> Path:
    from ecolc_common.checkout import project_root

    return (project_root() or Path.cwd()) / "results"


def select(names: Sequence[str] | None, directory: Path | None = None,
           quick: bool = False) -> list[Experiment]:
    """The studies named (when ``names`` is empty: all that ``make reproduce`` runs, and
    under ``quick`` only the reported ones, the pipeline's smoke test); ValueError for an
    unknown one or one of a kind it does not run."""
    wanted = [n for item in names or [] for n in item.split(",") if n]
    known = by_name(directory)
    runnable = [e.name for e in reproduced(directory)]
    unknown = [n for n in wanted if n not in known]
    if unknown:
        raise ValueError(f"unknown experiment(s) {unknown}; known: {', '.join(runnable)}")
    other = [f"{n} (a {known[n].kind} study: {known[n].command})" for n in wanted if n not in runnable]
    if other:
        raise ValueError(f"not run by this command: {'; '.join(other)}")
    if not wanted:
        return [e for e in reproduced(directory) if e.reported or not quick]
    return [e for e in reproduced(directory) if e.name in wanted]


def registry_text(directory: Path | None = None) -> str:
    """One line per study: name, kind, and what runs it."""
    from ecolc_eval.studies.experiments import registry

    lines = []
    for e in registry(directory):
        runner = "make reproduce" if e.reproduced else " ".join(e.command.split())
        lines.append(f"{e.name:32s} {e.kind:13s} {runner}")
    return "\n".join(lines)


def unique(configs) -> list:
    """Configurations without repeats, first occurrence kept."""
    seen, out = set(), []
    for config in configs:
        key = config_key(config)
        if key not in seen:
            seen.add(key)
            out.append(config)
    return out


def wall_by_controller(outcomes) -> dict[str, dict]:
    """Mean/std/n of one run's wall time per controller (runs executed now if any, else all)."""
    ok = [o for o in outcomes if o.ok]
    executed = [o for o in ok if not o.cached]
    chosen = executed or ok
    out = {}
    for controller in sorted({o.config.controller for o in chosen}):
        out[controller] = mean_std([o.wall_time_s for o in chosen if o.config.controller == controller])
    return out


def estimate_wall_s(configs, per_controller: dict[str, dict], parallel: int) -> float | None:
    """Wall time of ``configs`` at the measured per-run times, ``parallel`` runs at a time."""
    total = 0.0
    for config in configs:
        stats = per_controller.get(config.controller)
        if not stats or stats.get("mean") is None:
            return None
        total += stats["mean"]
    return total / max(parallel, 1)


def git_facts() -> tuple[str, bool]:
    """(commit hash, whether the working tree has changes outside ``results/``, which the
    reproduction itself writes) of the checkout, read-only."""
    from ecolc_common.checkout import project_root

    root = project_root() or Path.cwd()
    try:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, text=True,
                                capture_output=True, timeout=10).stdout.strip()
        status = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no", "--", ".",
                                 ":(exclude)results"], cwd=root,
                                text=True, capture_output=True, timeout=10).stdout.strip()
        return commit or "?", bool(status)
    except (OSError, subprocess.SubprocessError):
        return "?", False


def read_accuracy(path: Path) -> dict | None:
    """The accuracy evaluation's JSON, or None if it is missing or unreadable."""
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else {"data": data}


def run_accuracy(out_path: Path, quick: bool, jobs: int, log_path: Path,
                 timeout_s: float = ACCURACY_TIMEOUT_S) -> dict:
    """Run ``python -m ecolc_eval.studies.accuracy`` (experiment (vii)) into ``out_path``.

    Returns its facts (command, exit code, wall time, error); a missing module, a failure
    or a timeout is reported there and leaves (vii) to whatever ``out_path`` holds.
    """
    import importlib.util

    command = [sys.executable, "-m", ACCURACY_MODULE, "--out", str(out_path), "--jobs", str(jobs)]
    command += ["--quick"] if quick else []
    text = " ".join(["python"] + command[1:])
    if importlib.util.find_spec(ACCURACY_MODULE) is None:
        return {"command": text, "exit_code": None, "wall_time_s": 0.0,
                "error": f"module {ACCURACY_MODULE} not found"}
    start = time.monotonic()
    log_path.parent.mkdir(parents=True, exist_ok=True)
    try:
        with open(log_path, "wb") as log:
            code = subprocess.run(command, stdin=subprocess.DEVNULL, stdout=log,
                                  stderr=subprocess.STDOUT, timeout=timeout_s).returncode
        error = None if code == 0 else f"exit code {code} (log: {log_path})"
    except subprocess.TimeoutExpired:
        code, error = None, f"timed out after {timeout_s:g} s (log: {log_path})"
    return {"command": text, "exit_code": code, "wall_time_s": time.monotonic() - start,
            "error": error, "log": str(log_path)}


def code_versions() -> dict[str, str]:
    """The code version of every controller's runs, computed afresh from the sources."""
    from ecolc_eval.runner import code_version as cv
    from ecolc_system.run_graph import CONTROLLERS

    cv.clear_cache()
    return {c: cv.code_version(c) for c in CONTROLLERS}


def render_figures(doc: dict, results_dir: Path, stream) -> list[str]:
    """Draw an experiment's figures; a failing figure is reported, not fatal."""
    from ecolc_eval.report.figures import render

    try:
        return [p.name for p in render(doc, results_dir)]
    except Exception:  # noqa: BLE001 - the JSON and the report must still be written
        stream.write(f"reproduce: figure of {doc['experiment']} failed:\n{traceback.format_exc()}")
        return []


def reproduce(experiments: Sequence[Experiment], *, quick: bool, results_dir: Path,
              cache_dir: Path, grid_dir: Path | None = None, workers: int | None = None,
              scheduler=None, progress: bool = True, timeout_s: float = DEFAULT_TIMEOUT_S,
              ignore_code_changes: bool = False, command: str = "", accuracy: bool = True,
              stream=None) -> dict:
    """Run the experiments and write their outputs; returns the report's run facts."""
    from ecolc_eval.report.results import build_document

    stream = stream or sys.stderr
    start = time.monotonic()
    grid_dir = Path(grid_dir or experiments_dir())
    results_dir = Path(results_dir)
    results_dir.mkdir(parents=True, exist_ok=True)
    chosen = [e for e in experiments if (grid_dir / f"{e.name}.yaml").is_file()]
    for e in experiments:
        if e not in chosen:
            stream.write(f"reproduce: {e.name}: no grid file {grid_dir / (e.name + '.yaml')}, "
                         f"skipped\n")
    configs = {e.name: load_configs(e, quick=quick, directory=grid_dir) for e in chosen}
    all_configs = unique(c for e in chosen for c in configs[e.name])
    stream.write(f"reproduce: {len(chosen)} experiments, {len(all_configs)} distinct runs "
                 f"({'quick' if quick else 'full'}), cache {cache_dir}\n")
    versions_before = code_versions()
    outcomes = run_sweep(all_configs, cache_dir, workers=workers, scheduler=scheduler,
                         progress=progress, timeout_s=timeout_s,
                         ignore_code_changes=ignore_code_changes, stream=stream)
    changed = sorted(c for c, v in code_versions().items() if v != versions_before[c])
    if changed:
        stream.write(f"reproduce: WARNING: the code of {', '.join(changed)} runs changed during "
                     f"the sweep; runs after the change may have run old or new code (a "
                     f"persistent worker keeps the modules it imported): rerun to be sure\n")
    by_key = {config_key(o.config): o for o in outcomes}
    docs, figures = {}, []
    for e in chosen:
        if not e.reported:
            figures += write_table_study(e, [by_key[config_key(c)] for c in configs[e.name]],
                                         results_dir, quick)
            continue
        doc = build_document(e, [by_key[config_key(c)] for c in configs[e.name]], quick)
        doc["command"] = f"python -m ecolc_eval.reproduce{' --quick' if quick else ''} --only {e.name}"
        write_json_atomic(results_dir / f"{e.name}.json", doc)
        docs[e.name] = doc
        figures += render_figures(doc, results_dir, stream)
    parallel = workers or os.cpu_count() or 1
    per_controller = wall_by_controller(outcomes)
    full_configs = unique(c for e in chosen for c in load_configs(e, quick=False, directory=grid_dir))
    info = {
        "quick": quick, "command": command, "workers": parallel if scheduler is None else workers,
        "scheduler": str(scheduler) if scheduler else None,
        "n_configs": len(all_configs), "n_executed": sum(not o.cached for o in outcomes),
        "n_cached": sum(o.cached for o in outcomes), "n_failed": sum(not o.ok for o in outcomes),
        "run_wall_s": per_controller, "full_n_configs": len(full_configs),
        "full_estimate_s": estimate_wall_s(full_configs, per_controller, parallel),
        "lockstep_broken": sorted({o.config.label() for o in outcomes if o.lockstep_broken}),
        "lockstep_unknown": sum(o.ok and o.lockstep_timeouts is None for o in outcomes),
        "figures": figures, "host": socket.gethostname(),
        "code_changed_during_run": changed,
        "finished_at": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
    }
    info["git_commit"], info["git_dirty"] = git_facts()
    if accuracy:
        stream.write(f"reproduce: (vii) {ACCURACY_MODULE} -> {results_dir / ACCURACY_FILE}\n")
        info["accuracy_run"] = run_accuracy(results_dir / ACCURACY_FILE, quick, parallel,
                                            Path(cache_dir) / "accuracy.log")
        if info["accuracy_run"]["error"]:
            stream.write(f"reproduce: accuracy evaluation failed: {info['accuracy_run']['error']}\n")
    info["wall_time_s"] = time.monotonic() - start
    write_report(docs, info, results_dir, grid_dir)
    return info


def write_table_study(e: Experiment, outcomes: Sequence, results_dir: Path, quick: bool) -> list[str]:
    """A study of a table kind: ``<name>_runs.json`` (the runs, as ``sweep --output``
    writes them) and, for a Pareto or tuning study, ``<name>.json/.md/.png``
    (:mod:`ecolc_eval.studies.pareto`); returns the figures' file names."""
    from ecolc_eval.studies.pareto import DEFAULT_PARAM, summarise, write_outputs

    stem = results_dir / e.name
    runs_path = results_dir / f"{e.name}_runs.json"
    runs_path.write_text(json.dumps([o.to_dict() for o in outcomes], indent=2, default=float) + "\n")
    if e.kind == "runs":
        return []
    doc = summarise([o.to_dict() for o in outcomes], DEFAULT_PARAM)
    doc["sources"] = [str(_relative(runs_path))]
    doc["command"] = f"python -m ecolc_eval.reproduce{' --quick' if quick else ''} --only {e.name}"
    return [write_outputs(doc, stem).name]


def with_earlier_documents(docs: dict, results_dir: Path, grid_dir: Path | None = None) -> dict:
    """``docs`` and, for the reported studies not run now (``--only``), their results
    documents of an earlier run, so that REPORT.md keeps every section; in registry order."""
    out = {}
    for e in reproduced(grid_dir):
        if not e.reported:
            continue
        if e.name in docs:
            out[e.name] = docs[e.name]
        elif (results_dir / f"{e.name}.json").is_file():
            try:
                out[e.name] = json.loads((results_dir / f"{e.name}.json").read_text())
            except ValueError:
                continue
    return out


def write_report(docs: dict, info: dict, results_dir: Path, grid_dir: Path | None = None) -> None:
    """REPORT.md and reproduce_run.json from the documents and the run facts; a reported
    study without a document here keeps the one of an earlier run (:func:`with_earlier_documents`)."""
    from ecolc_eval.report.markdown import keep_hand_written
    from ecolc_eval.report.report_md import build_report

    accuracy_path = results_dir / ACCURACY_FILE
    accuracy = read_accuracy(accuracy_path)
    info["accuracy_present"] = accuracy is not None
    report = build_report(with_earlier_documents(docs, results_dir, grid_dir), info, accuracy,
                          accuracy_path=_relative(accuracy_path))
    path = results_dir / REPORT_FILE
    if path.is_file():    # sections written by hand or by other commands survive a rerun
        report = keep_hand_written(path.read_text(), report)
    path.write_text(report)
    write_json_atomic(results_dir / RUN_FILE, info)


def render_only(experiments: Sequence[Experiment], results_dir: Path, stream=None,
                grid_dir: Path | None = None) -> dict:
    """Figures and REPORT.md again from the results JSON files of an earlier run.

    The run facts (command, wall time, run counts) are those the earlier run recorded in
    ``reproduce_run.json``; nothing is run.
    """
    stream = stream or sys.stderr
    results_dir = Path(results_dir)
    docs, figures = {}, []
    for e in experiments:
        path = results_dir / f"{e.name}.json"
        if not e.reported and e.kind != "runs" and (results_dir / f"{e.name}.png").is_file():
            figures.append(f"{e.name}.png")       # a table study's figure, drawn by its run
        if e.reported and path.is_file():
            docs[e.name] = json.loads(path.read_text())
            figures += render_figures(docs[e.name], results_dir, stream)
    try:
        info = json.loads((results_dir / RUN_FILE).read_text())
    except (OSError, ValueError):
        info = {"command": "?"}
    info["figures"] = figures
    info["rendered_at"] = time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())
    write_report(docs, info, results_dir, grid_dir)
    return info


def _relative(path: Path) -> str:
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


@entry_point
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="3 seeds, coarse sweeps")
    parser.add_argument("--workers", type=int, default=None,
                        help="parallel local runs (default: CPU count)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="Dask scheduler address, e.g. tcp://10.0.0.5:8786")
    parser.add_argument("--only", action="append", default=[], metavar="NAME",
                        help="run only these studies (--list names them); repeatable")
    parser.add_argument("--cache", type=Path, default=None, metavar="DIR",
                        help=f"run cache (default: {default_cache_dir()})")
    parser.add_argument("--results", type=Path, default=None, metavar="DIR",
                        help=f"output folder (default: {default_results_dir()})")
    parser.add_argument("--experiments", type=Path, default=None, metavar="DIR",
                        help=f"folder of the grid files (default: {experiments_dir()})")
    parser.add_argument("--timeout-s", type=float, default=DEFAULT_TIMEOUT_S,
                        help="wall-time limit per run")
    parser.add_argument("--ignore-code-changes", action="store_true",
                        help="reuse cached runs made by other code")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--no-accuracy", action="store_true",
                        help=f"do not run {ACCURACY_MODULE} for (vii); read an existing "
                             f"<results>/{ACCURACY_FILE} if there is one")
    parser.add_argument("--list", action="store_true",
                        help="print the registry (every study of experiments/, its kind and, "
                             "for one this command does not run, its own command) and exit")
    parser.add_argument("--render-only", action="store_true",
                        help="run nothing: redraw the figures and REPORT.md from the results "
                             "JSON files of an earlier run")
    args = parser.parse_args(argv)
    try:
        if args.list:
            print(registry_text(args.experiments))
            return 0
        experiments = select(args.only, args.experiments, quick=args.quick)
    except ValueError as exc:
        if debug_requested():
            raise
        return print_user_error(exc)
    argv_text = sys.argv[1:] if argv is None else list(argv)
    command = "python -m ecolc_eval.reproduce" + "".join(" " + shlex.quote(a) for a in argv_text)
    results_dir = args.results or default_results_dir()
    if args.render_only:
        render_only(experiments, results_dir, grid_dir=args.experiments)
        print(f"reproduce: figures and {REPORT_FILE} redrawn in {results_dir}")
        return 0
    info = reproduce(experiments, quick=args.quick, results_dir=results_dir,
                     cache_dir=args.cache or default_cache_dir(), grid_dir=args.experiments,
                     workers=args.workers, scheduler=args.scheduler,
                     progress=not args.no_progress, timeout_s=args.timeout_s,
                     ignore_code_changes=args.ignore_code_changes, command=command,
                     accuracy=not args.no_accuracy)
    report = (Path(results_dir) / REPORT_FILE).read_text()
    main_table = report.split("## Paper vs ours", 1)[-1].split("\n## ", 1)[0]
    print("## Paper vs ours" + main_table)
    print(f"reproduce: {info['n_configs']} runs ({info['n_executed']} executed, {info['n_cached']} "
          f"cached, {info['n_failed']} failed) in {info['wall_time_s']:.0f} s; outputs in "
          f"{results_dir}")
    return 1 if info["n_failed"] else 0


if __name__ == "__main__":
    sys.exit(main())
