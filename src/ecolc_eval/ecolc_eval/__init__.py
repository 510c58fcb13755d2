"""Evaluation of ecolc (docs/method.md, Evaluation protocol).

One run = scenario + seed + MPR + volume + controller + parameter overrides, executed
through the real node graph (:func:`ecolc_system.run_graph.run_scenario`) in lockstep on
a DDS domain of its own, and reduced to a ``metrics.json``. A sweep runs many of them on
a local process pool or a Dask cluster and caches finished runs by the hash of their
configuration. Entry points: ``python -m ecolc_eval.reproduce`` (every study of the
registry into ``results/``), ``python -m ecolc_eval.sweep`` (one sweep file) and the
worker it starts; the studies below with their own command are listed by
``python -m ecolc_eval.reproduce --list``.

Runner:

* :mod:`ecolc_eval.run_config` — :class:`RunConfig` and its cache key;
* :mod:`ecolc_eval.code_version` — hash of the source code a run depends on;
* :mod:`ecolc_eval.sweep_file` — a sweep YAML file to a list of run configurations;
* :mod:`ecolc_eval.single_run` — one run in this process;
* :mod:`ecolc_eval.worker` — a persistent process that runs one run after another;
* :mod:`ecolc_eval.execute` — one run into the cache, in a worker or a child process;
* :mod:`ecolc_eval.outcome` — :class:`RunOutcome`, what a sweep reports per run;
* :mod:`ecolc_eval.cache` — which runs are finished;
* :mod:`ecolc_eval.metrics` — the per-run metrics picked out of a bridge summary;
* :mod:`ecolc_eval.progress` — a progress bar with an ETA;
* :mod:`ecolc_eval.table` — mean ± std per grid point of a sweep;
* :mod:`ecolc_eval.sweep` — :func:`run_sweep` and its command line.

Statistics:

* :mod:`ecolc_eval.ci` — mean, sample std and the Student-t interval every table uses;
* :mod:`ecolc_eval.analysis` — per-point statistics and identical-seed comparisons;
* :mod:`ecolc_eval.power` — seed pairs needed for a given CI half-width.

Studies:

* :mod:`ecolc_eval.experiments` — the registry (``experiments/*.yaml`` and their ``study:``);
* :mod:`ecolc_eval.reproduce` — every reported study in one command;
* :mod:`ecolc_eval.accuracy` (with :mod:`accuracy_run`, :mod:`accuracy_metrics`) — estimation
  and prediction accuracy against SUMO, experiment (vii);
* :mod:`ecolc_eval.filter_study` — the dense vs the banded UKF against SUMO truth;
* :mod:`ecolc_eval.calibrate_lc` (with :mod:`lc_runs`, :mod:`lc_replay`, :mod:`lc_diagnose`,
  :mod:`lc_closed_loop`) — the lane-change model's calibration and per-event scores;
* :mod:`ecolc_eval.oracle_replay` — the ceiling of lane-change prediction (told the truth);
* :mod:`ecolc_eval.safety_study` — the controller's safety interventions;
* :mod:`ecolc_eval.pareto` — energy vs travel time over a controller parameter;
* :mod:`ecolc_eval.reference_change` — the same runs made by two versions of the code.

Report:

* :mod:`ecolc_eval.results` — a study's results document (``results/<name>.json``);
* :mod:`ecolc_eval.trajectory` — the CAV's track and cut-in predictions from a bag;
* :mod:`ecolc_eval.figures` / :mod:`ecolc_eval.plot_run` — PNG figures, time-space diagrams;
* :mod:`ecolc_eval.paper_values` — the paper's published numbers;
* :mod:`ecolc_eval.finding` — REPORT.md's first paragraph;
* :mod:`ecolc_eval.report` / :mod:`ecolc_eval.discussion` / :mod:`ecolc_eval.oracle_report` /
  :mod:`ecolc_eval.markdown` — ``results/REPORT.md``.
"""
