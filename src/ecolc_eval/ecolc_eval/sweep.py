"""Run many configurations, cached, on a local process pool or a Dask cluster.

    python -m ecolc_eval.sweep CONFIG.yaml [--workers N] [--scheduler ADDRESS] [--cache DIR]
                               [--quick] [--timeout-s S] [--ignore-code-changes]
                               [--output RESULTS.json] [--no-progress] [--fresh-process]

``CONFIG.yaml`` describes a grid (:mod:`ecolc_eval.runner.sweep_file`). Every run goes to a
persistent worker process (:func:`ecolc_eval.runner.execute.execute_run`, :mod:`ecolc_eval.worker`:
imports once, runs one run after another; ``--fresh-process`` starts a child process
per run instead) and writes ``CACHE/<config hash>/metrics.json``; a run whose folder already holds a successful
``metrics.json`` is not run again, and since the hash covers the configuration, the
scenario file's content and the code involved (:mod:`ecolc_eval.runner.run_config`), a changed
parameter reruns exactly the runs it changes. ``--ignore-code-changes`` also accepts
runs made by other code. A failed run (exception, non-zero exit, timeout) is reported
with its configuration and the tail of its log at the end, and the sweep goes on.

By default the runs go to a local pool of ``--workers`` (default: CPU count) parallel
worker processes, started for the sweep and ended with it; a worker that crashes or
times out is replaced and its run reported as failed. With ``--scheduler tcp://HOST:PORT`` the same task is sent to a Dask
distributed cluster instead; its workers must have this project's environment
(``source tools/env.sh``) and see the cache folder at the same path (a shared disk);
each Dask worker process keeps its own persistent run workers (one per thread).

Prints a table of mean ± standard deviation per grid point; exits 1 if any run failed.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import uuid
from concurrent.futures import ThreadPoolExecutor, as_completed
from pathlib import Path
from typing import Iterable, Iterator, Sequence

from ecolc_common.cli import debug_requested, entry_point, print_user_error
from ecolc_eval.runner.cache import finished_document, index_by_run_key, run_dir
from ecolc_eval.runner.execute import WorkerPool, execute_run
from ecolc_eval.runner.outcome import RunOutcome, log_tail
from ecolc_eval.runner.progress import ProgressBar
from ecolc_eval.runner.run_config import RunConfig
from ecolc_eval.stats.table import format_table

DEFAULT_TIMEOUT_S = 3600.0
MAX_DETAILED_FAILURES = 10

#: (run index, config hash, config) of a run still to do.
_Work = tuple[int, str, RunConfig]

#: Controllers whose runs take the longest (the vehicle's nodes run; measured about 7x a
#: Krauss or GLOSA run, docs/evaluation_runner.md): started first.
_LONG_RUNS = ("eco-nolc", "eco-lc", "eco-oracle")


def longest_first(todo: Sequence[_Work]) -> list[_Work]:
    """The runs to do, long ones first, otherwise in their order: the last runs to finish
    are then short ones, so the workers idle less at the end of a sweep (a schedule,
    no result depends on it)."""
    return sorted(todo, key=lambda work: work[2].controller not in _LONG_RUNS)


def default_cache_dir() -> Path:
    """``$ECOLC_CACHE``, else ``results/cache`` of the checkout (or of the current folder)."""
    if os.environ.get("ECOLC_CACHE"):
        return Path(os.environ["ECOLC_CACHE"])
    from ecolc_common.checkout import project_root

    return (project_root() or Path.cwd()) / "results" / "cache"


def _task_failure(work: _Work, cache_dir: Path, exc: BaseException) -> RunOutcome:
    """The outcome of a task that raised instead of returning (e.g. a lost Dask worker)."""
    _, config_hash, config = work
    out_dir = run_dir(cache_dir, config_hash)
    return RunOutcome(config=config, config_hash=config_hash, status="failed", cached=False,
                      out_dir=out_dir, metrics={}, exit_code=None, wall_time_s=0.0,
                      error=f"task raised {type(exc).__name__}: {exc}", log_tail=log_tail(out_dir))


def _run_local(todo: Sequence[_Work], cache_dir: Path, workers: int | None,
               timeout_s: float, persistent: bool = True) -> Iterator[RunOutcome]:
    """Run on a pool of threads, each waiting for one worker (or child) process at a time."""
    with ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1,
                            thread_name_prefix="ecolc-sweep") as pool, WorkerPool() as run_workers:
        futures = {pool.submit(execute_run, config.to_dict(), config_hash, cache_dir, index,
                               timeout_s, persistent=persistent, pool=run_workers):
                   (index, config_hash, config)
                   for index, config_hash, config in todo}
        try:
            for future in as_completed(futures):
                try:
                    yield future.result()
                except Exception as exc:  # noqa: BLE001 - reported as a failed run
                    yield _task_failure(futures[future], cache_dir, exc)
        except BaseException:
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def _run_dask(todo: Sequence[_Work], cache_dir: Path, scheduler, timeout_s: float,
              persistent: bool = True) -> Iterator[RunOutcome]:
    """Submit every run to a Dask cluster (an address or a ``distributed.Client``)."""
    from distributed import Client
    from distributed import as_completed as dask_as_completed

    own_client = not isinstance(scheduler, Client)
    client = Client(scheduler) if own_client else scheduler
    try:
        batch = uuid.uuid4().hex[:8]
        futures = {client.submit(execute_run, config.to_dict(), config_hash, str(cache_dir),
                                 index, timeout_s, persistent=persistent,
                                 key=f"ecolc-run-{config_hash[:16]}-{batch}",
                                 pure=False, retries=0): (index, config_hash, config)
                   for index, config_hash, config in todo}
        for future in dask_as_completed(list(futures)):
            try:
                yield future.result()
            except Exception as exc:  # noqa: BLE001 - reported as a failed run
                yield _task_failure(futures[future], cache_dir, exc)
    finally:
        if own_client:
            client.close()


def _cached_outcome(config: RunConfig, config_hash: str, cache_dir: Path,
                    by_run_key: dict[str, Path] | None) -> RunOutcome | None:
    folder = run_dir(cache_dir, config_hash)
    document = finished_document(folder)
    if document is None and by_run_key is not None and config.run_key() in by_run_key:
        folder = by_run_key[config.run_key()]
        document = finished_document(folder)
    if document is None:
        return None
    return RunOutcome.from_document(config, config_hash, folder, document, cached=True)


def distinct(outcomes: Iterable[RunOutcome], keep) -> list[RunOutcome]:
    """The outcomes for which ``keep(outcome)`` holds, each configuration once (first kept)."""
    kept, seen = [], set()
    for outcome in outcomes:
        if keep(outcome) and outcome.config_hash not in seen:
            seen.add(outcome.config_hash)
            kept.append(outcome)
    return kept


def format_failures(outcomes: Iterable[RunOutcome], detailed: int = MAX_DETAILED_FAILURES) -> str:
    """Each failed run with its error, configuration, folder and the tail of its log.

    The first ``detailed`` failures are shown in full, the others with their error only.
    """
    failed = distinct(outcomes, lambda o: not o.ok)
    blocks = []
    for outcome in failed[:detailed]:
        tail = "\n".join("    " + line for line in outcome.log_tail.splitlines())
        blocks.append(f"FAILED {outcome.config.label()}\n"
                      f"  error:  {outcome.error}\n"
                      f"  config: {json.dumps(outcome.config.to_dict(), sort_keys=True)}\n"
                      f"  folder: {outcome.out_dir}\n"
                      f"  log (last lines):\n{tail or '    (empty)'}")
    if len(failed) > detailed:
        blocks.append(f"... and {len(failed) - detailed} more failed runs:\n" + "\n".join(
            f"FAILED {o.config.label()}: {o.error} ({o.out_dir})" for o in failed[detailed:]))
    return "\n\n".join(blocks)


def lockstep_warning(outcomes: Iterable[RunOutcome], shown: int = MAX_DETAILED_FAILURES) -> str:
    """A warning naming the finished runs whose lockstep was broken ("" if none was).

    Such a run stepped on without its answers at least once (the bridge's
    ``lockstep_timeout_s``, wall seconds), so its result depends on how loaded the
    machine was: rerun it on a quieter machine, or raise ``lockstep_timeout_s``.
    """
    broken = distinct(outcomes, lambda o: o.lockstep_broken)
    if not broken:
        return ""
    lines = [f"WARNING: {len(broken)} run(s) broke lockstep: a step went on without its answers "
             f"(later than the bridge's lockstep_timeout_s), so their results depend on the "
             f"machine's load; rerun them on a quieter machine (delete their cache folders):"]
    lines += [f"  {o.config.label()}: {o.lockstep_timeouts} step(s) ({o.out_dir})" for o in broken[:shown]]
    if len(broken) > shown:
        lines.append(f"  ... and {len(broken) - shown} more")
    return "\n".join(lines)


def run_sweep(configs: Iterable[RunConfig], cache_dir: str | Path, workers: int | None = None,
              scheduler=None, progress: bool = True, *, timeout_s: float = DEFAULT_TIMEOUT_S,
              ignore_code_changes: bool = False, stream=None,
              persistent: bool = True) -> list[RunOutcome]:
    """Run every configuration not yet in ``cache_dir``; one outcome per configuration.

    ``workers``: parallel local runs (default CPU count; ignored with a scheduler).
    ``scheduler``: a Dask scheduler address (``tcp://...``) or ``distributed.Client``.
    ``timeout_s``: wall-time limit per run. ``ignore_code_changes``: accept cached runs
    made by other code. ``persistent``: persistent worker processes (default), else a
    child process per run. Outcomes come in the order of ``configs``; duplicates run once.
    Failed runs are reported on ``stream`` (default stderr) and do not stop the sweep.
    """
    configs = list(configs)
    stream = stream or sys.stderr
    cache_dir = Path(cache_dir).resolve()
    cache_dir.mkdir(parents=True, exist_ok=True)
    hashes = [config.config_hash() for config in configs]
    by_run_key = index_by_run_key(cache_dir) if ignore_code_changes else None
    outcomes: dict[str, RunOutcome] = {}
    todo: list[_Work] = []
    seen: set[str] = set()
    for index, (config, config_hash) in enumerate(zip(configs, hashes)):
        if config_hash in seen:
            continue
        seen.add(config_hash)
        cached = _cached_outcome(config, config_hash, cache_dir, by_run_key)
        if cached is not None:
            outcomes[config_hash] = cached
        else:
            todo.append((index, config_hash, config))
    bar = ProgressBar(len(outcomes) + len(todo), cached=len(outcomes), stream=stream,
                      enabled=progress)
    todo = longest_first(todo)
    results = (_run_dask(todo, cache_dir, scheduler, timeout_s, persistent) if scheduler is not None
               else _run_local(todo, cache_dir, workers, timeout_s, persistent))
    try:
        for outcome in results:
            outcomes[outcome.config_hash] = outcome
            bar.update(outcome.ok, f"{outcome.config.label()} ({outcome.wall_time_s:.1f} s)")
    finally:
        bar.close()
    ordered = [outcomes[h] for h in hashes]
    failures = format_failures(ordered)
    if failures:
        stream.write(f"\n{failures}\n")
    warning = lockstep_warning(ordered)
    if warning:
        stream.write(f"\n{warning}\n")
    stream.flush()
    return ordered


@entry_point
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path, help="sweep YAML file (see ecolc_eval.runner.sweep_file)")
    parser.add_argument("--workers", type=int, default=None,
                        help="parallel local runs (default: CPU count)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="Dask scheduler address, e.g. tcp://10.0.0.5:8786")
    parser.add_argument("--cache", type=Path, default=None, metavar="DIR",
                        help=f"run cache (default: $ECOLC_CACHE or {default_cache_dir()})")
    parser.add_argument("--quick", action="store_true",
                        help="the sweep file's quick variant (default: 3 seeds)")
    parser.add_argument("--timeout-s", type=float, default=DEFAULT_TIMEOUT_S,
                        help="wall-time limit per run")
    parser.add_argument("--ignore-code-changes", action="store_true",
                        help="reuse cached runs made by other code (the code version is "
                             "part of the cache key otherwise)")
    parser.add_argument("--output", type=Path, default=None, metavar="FILE",
                        help="also write every run's outcome to this JSON file")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")
    parser.add_argument("--fresh-process", action="store_true",
                        help="a child process per run instead of persistent workers")
    args = parser.parse_args(argv)

    from ecolc_eval.runner.sweep_file import GridError, load_grid

    try:
        configs = load_grid(args.config, quick=args.quick)
    except GridError as exc:
        if debug_requested():
            raise
        return print_user_error(exc)
    cache_dir = args.cache or default_cache_dir()
    print(f"sweep: {len(configs)} runs from {args.config}, cache {cache_dir}, "
          f"{'Dask scheduler ' + args.scheduler if args.scheduler else 'local pool'}",
          file=sys.stderr)
    outcomes = run_sweep(configs, cache_dir, workers=args.workers, scheduler=args.scheduler,
                         progress=not args.no_progress, timeout_s=args.timeout_s,
                         ignore_code_changes=args.ignore_code_changes,
                         persistent=not args.fresh_process)
    if args.output:
        args.output.parent.mkdir(parents=True, exist_ok=True)
        args.output.write_text(json.dumps([o.to_dict() for o in outcomes], indent=2,
                                          default=float) + "\n")
    print(format_table(outcomes))
    n_failed = sum(not o.ok for o in outcomes)
    if n_failed:
        print(f"\n{n_failed} of {len(outcomes)} runs failed (details above on stderr)")
    return 1 if n_failed else 0


if __name__ == "__main__":
    sys.exit(main())
