"""Reproduce the paper's numerical results and the studies beyond it: every study of the
registry, its JSON, figures and REPORT.md.

    python -m ecolc_eval.reproduce [--quick] [--workers N] [--scheduler ADDRESS]
                                   [--only NAME ...] [--cache DIR] [--results DIR]
                                   [--experiments DIR] [--timeout-s S]
                                   [--ignore-code-changes] [--no-progress] [--no-accuracy]
                                   [--render-only] [--list] [--all]

One of the package's three entry points (with :mod:`ecolc_eval.sweep` and
:mod:`ecolc_eval.worker`): every result of ``results/`` comes from a study of the registry
this command runs.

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
* per study of a command kind (accuracy, safety, filter, lc_calibration, lc_closed_loop,
  mandatory_calibration, entrant_fit, oracle; :mod:`ecolc_eval.studies.command_studies`)
  its results file, written by its command in a child process after the sweep, with the
  arguments of its ``study:`` block;
* ``REPORT.md`` — its first paragraph, the paper's numbers beside ours, the command, the
  wall time and, in QUICK mode, the estimated wall time of the full grid
  (:mod:`ecolc_eval.report.report_md`); a study not run now keeps its section from its earlier
  results document.

Without ``--only``, the studies ``make reproduce`` runs: every grid study and, of the
command kinds, the cheap ones and those it always ran (accuracy, safety); the long
calibration, filter and oracle studies run with ``--only NAME`` (or all of them with
``--all``, hours of CPU); ``pre_declared`` studies never. ``--quick`` uses each grid's
``quick:`` variant (3 seeds, coarse sweeps) and, unless ``--only`` names them, runs the
reported studies and the accuracy study (its own ``--quick``) only. The RMSE table (vii)
is the study ``accuracy`` (``--no-accuracy``: do not run it, only read
``<results>/accuracy.json`` if it exists; the report says when it is missing).
``--render-only`` redraws figures and report from the JSON files of an earlier run. Exit
code 0 when every run and study succeeded, 1 when some failed (the outputs are written
anyway), 2 on a bad experiment selection.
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
from ecolc_eval.studies.command_studies import COMMAND_KINDS, run_study
from ecolc_eval.studies.experiments import (Experiment, by_name, experiments_dir, load_configs, reproduced,
                                            runnable)
from ecolc_eval.runner.metrics import write_json_atomic
from ecolc_eval.sweep import DEFAULT_TIMEOUT_S, default_cache_dir, run_sweep

REPORT_FILE = "REPORT.md"
RUN_FILE = "reproduce_run.json"
ACCURACY_FILE = "accuracy.json"


def default_results_dir() -> Path:
    from ecolc_common.checkout import project_root

    return (project_root() or Path.cwd()) / "results"


def runs_under_quick(e: Experiment) -> bool:
    """``make reproduce QUICK=1`` (no ``--only``) runs it: a reported study, or a command
    study with a quick variant of its own (accuracy)."""
    return e.reported or (e.runs_a_command and COMMAND_KINDS[e.kind].quick_flag is not None)


def select(names: Sequence[str] | None, directory: Path | None = None,
           quick: bool = False, everything: bool = False) -> list[Experiment]:
    """The studies named (when ``names`` is empty: all that ``make reproduce`` runs, under
    ``quick`` only :func:`runs_under_quick`, the pipeline's smoke test; ``everything``: every
    study but the pre-declared ones); ValueError for an unknown one or a pre-declared one."""
    wanted = [n for item in names or [] for n in item.split(",") if n]
    known = by_name(directory)
    can_run = [e.name for e in runnable(directory)]
    unknown = [n for n in wanted if n not in known]
    if unknown:
        raise ValueError(f"unknown experiment(s) {unknown}; known: {', '.join(can_run)}")
    other = [f"{n} (a {known[n].kind} study: {known[n].command})" for n in wanted if n not in can_run]
    if other:
        raise ValueError(f"not run by this command: {'; '.join(other)}")
    if everything:
        return list(runnable(directory))
    if not wanted:
        return [e for e in reproduced(directory) if runs_under_quick(e) or not quick]
    return [e for e in runnable(directory) if e.name in wanted]


def registry_text(directory: Path | None = None) -> str:
    """One line per study: name, kind, what runs it and, for a command study, its results
    file and its cost."""
    from ecolc_eval.studies.experiments import registry

    lines = []
    for e in registry(directory):
        if e.kind == "pre_declared":
            runner = " ".join(e.command.split())
        elif e.reproduced:
            runner = "make reproduce" + ("" if runs_under_quick(e) else " (not QUICK)")
        else:
            runner = f"python -m ecolc_eval.reproduce --only {e.name}"
        if e.runs_a_command:
            runner += f" -> results/{e.output}; {COMMAND_KINDS[e.kind].cost}"
        lines.append(f"{e.name:32s} {e.kind:21s} {runner}")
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
    """Run the experiments and write their outputs; returns the report's run facts.

    The grid studies' runs go through one sweep; then the command studies run one after
    another in the registry's order (``accuracy``: not when ``accuracy`` is false). When
    only command studies are chosen, the report keeps the run facts of the earlier run
    (``reproduce_run.json``) and adds theirs."""
    from ecolc_eval.report.results import build_document

    stream = stream or sys.stderr
    start = time.monotonic()
    grid_dir = Path(grid_dir or experiments_dir())
    results_dir = Path(results_dir)
    results_dir.mkdir(parents=True, exist_ok=True)
    present = [e for e in experiments if (grid_dir / f"{e.name}.yaml").is_file()]
    for e in experiments:
        if e not in present:
            stream.write(f"reproduce: {e.name}: no grid file {grid_dir / (e.name + '.yaml')}, "
                         f"skipped\n")
    commands = [e for e in present if e.runs_a_command and (accuracy or e.kind != "accuracy")]
    chosen = [e for e in present if not e.runs_a_command]
    parallel = workers or os.cpu_count() or 1
    if not chosen:
        info = earlier_run_facts(results_dir)
        ran = run_command_studies(commands, results_dir, quick, parallel, Path(cache_dir), stream)
        info["study_runs"] = {**(info.get("study_runs") or {}), **ran.pop("study_runs")}
        info.update(ran)
        write_report({}, info, results_dir, grid_dir)
        return info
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
        if e.runs_file:
            write_runs_file(e, [by_key[config_key(c)] for c in configs[e.name]], results_dir)
        doc = build_document(e, [by_key[config_key(c)] for c in configs[e.name]], quick)
        doc["command"] = f"python -m ecolc_eval.reproduce{' --quick' if quick else ''} --only {e.name}"
        write_json_atomic(results_dir / f"{e.name}.json", doc)
        docs[e.name] = doc
        figures += render_figures(doc, results_dir, stream)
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
    info.update(run_command_studies(commands, results_dir, quick, parallel, Path(cache_dir), stream))
    info["wall_time_s"] = time.monotonic() - start
    write_report(docs, info, results_dir, grid_dir)
    return info


def run_command_studies(studies: Sequence[Experiment], results_dir: Path, quick: bool, workers: int,
                        log_dir: Path, stream) -> dict:
    """Run each command study (:func:`~ecolc_eval.studies.command_studies.run_study`); the run
    facts for the report: ``accuracy_run`` for the accuracy study (experiment (vii)),
    ``study_runs`` (name -> facts) for the others, ``n_studies_failed``."""
    facts: dict = {"study_runs": {}, "n_studies_failed": 0}
    for e in studies:
        stream.write(f"reproduce: {e.name} ({e.kind}) -> {results_dir / e.output} "
                     f"(log: {log_dir / (e.name + '.log')})\n")
        ran = run_study(e, results_dir, quick=quick, workers=workers, log_dir=log_dir)
        if ran["error"]:
            stream.write(f"reproduce: {e.name} failed: {ran['error']}\n")
            facts["n_studies_failed"] += 1
        if e.kind == "accuracy":
            facts["accuracy_run"] = ran
        else:
            facts["study_runs"][e.name] = ran
    return facts


def earlier_run_facts(results_dir: Path) -> dict:
    """The run facts an earlier run recorded (``reproduce_run.json``)."""
    try:
        return json.loads((Path(results_dir) / RUN_FILE).read_text())
    except (OSError, ValueError):
        return {"command": "?"}


def write_runs_file(e: Experiment, outcomes: Sequence, results_dir: Path) -> Path:
    """``<name>_runs.json``: a study's runs, as ``sweep --output`` writes them."""
    runs_path = results_dir / f"{e.name}_runs.json"
    runs_path.write_text(json.dumps([o.to_dict() for o in outcomes], indent=2, default=float) + "\n")
    return runs_path


def time_space_figures(outcomes: Sequence, results_dir: Path) -> list[str]:
    """``time_space_<controller>_seed<seed>.png`` of each finished run with a bag
    (:func:`ecolc_eval.report.plot_run.draw_run`); the figures' file names."""
    from ecolc_eval.report.plot_run import draw_run

    names = []
    for o in outcomes:
        if o.ok and (Path(o.out_dir) / "bag").exists():
            name = f"time_space_{o.config.controller.replace('-', '_')}_seed{o.config.seed}.png"
            names.append(draw_run(Path(o.out_dir), out=results_dir / name).name)
    return names


def write_table_study(e: Experiment, outcomes: Sequence, results_dir: Path, quick: bool) -> list[str]:
    """A study of a table kind: ``<name>_runs.json`` (the runs, as ``sweep --output``
    writes them) and, for a Pareto or tuning study, ``<name>.json/.md/.png``
    (:mod:`ecolc_eval.studies.pareto`); a runs study with ``time_space``: the time-space
    diagram of each recorded run (:func:`time_space_figures`). Returns the file names of
    the figures REPORT.md lists under "Figures" (the Pareto plot)."""
    from ecolc_eval.studies.pareto import DEFAULT_PARAM, summarise, write_outputs

    stem = results_dir / e.name
    runs_path = write_runs_file(e, outcomes, results_dir)
    if e.kind == "runs":
        if e.time_space:       # REPORT.md's kept sections show them; not listed under "Figures"
            time_space_figures(outcomes, results_dir)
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
    for e in (e for e in experiments if not e.runs_a_command):
        path = results_dir / f"{e.name}.json"
        if not e.reported and e.kind != "runs" and (results_dir / f"{e.name}.png").is_file():
            figures.append(f"{e.name}.png")       # a table study's figure, drawn by its run
        if e.reported and path.is_file():
            docs[e.name] = json.loads(path.read_text())
            figures += render_figures(docs[e.name], results_dir, stream)
    info = earlier_run_facts(results_dir)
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
                        help=f"do not run the accuracy study for (vii); read an existing "
                             f"<results>/{ACCURACY_FILE} if there is one")
    parser.add_argument("--list", action="store_true",
                        help="print the registry (every study of experiments/, its kind, what "
                             "runs it and, for a command study, its results file and cost) and exit")
    parser.add_argument("--all", action="store_true",
                        help="every study but the pre-declared ones, the long calibration, filter "
                             "and oracle studies too (hours of CPU)")
    parser.add_argument("--render-only", action="store_true",
                        help="run nothing: redraw the figures and REPORT.md from the results "
                             "JSON files of an earlier run")
    args = parser.parse_args(argv)
    try:
        if args.list:
            print(registry_text(args.experiments))
            return 0
        experiments = select(args.only, args.experiments, quick=args.quick, everything=args.all)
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
    commands = [e for e in experiments if e.runs_a_command and (e.kind != "accuracy" or not args.no_accuracy)]
    for e in commands:
        facts = info.get("accuracy_run") if e.kind == "accuracy" else (info.get("study_runs") or {}).get(e.name)
        if facts:
            print(f"reproduce: study {e.name}: {'failed: ' + facts['error'] if facts['error'] else 'ok'} "
                  f"in {facts['wall_time_s']:.0f} s ({facts['command']})")
    if all(e.runs_a_command for e in experiments):
        return 1 if info.get("n_studies_failed") else 0
    report = (Path(results_dir) / REPORT_FILE).read_text()
    main_table = report.split("## Paper vs ours", 1)[-1].split("\n## ", 1)[0]
    print("## Paper vs ours" + main_table)
    print(f"reproduce: {info['n_configs']} runs ({info['n_executed']} executed, {info['n_cached']} "
          f"cached, {info['n_failed']} failed) in {info['wall_time_s']:.0f} s; outputs in "
          f"{results_dir}")
    return 1 if info["n_failed"] or info.get("n_studies_failed") else 0


if __name__ == "__main__":
    sys.exit(main())
