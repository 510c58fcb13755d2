"""Running configurations: one run through the real node graph, a sweep of many, the cache.

* :mod:`ecolc_eval.runner.run_config` — :class:`~ecolc_eval.runner.run_config.RunConfig` and its cache key;
* :mod:`ecolc_eval.runner.code_version` — hash of the source code a run depends on;
* :mod:`ecolc_eval.runner.sweep_file` — a sweep YAML file to a list of run configurations;
* :mod:`ecolc_eval.runner.single_run` — one run in this process, into its ``metrics.json``;
* :mod:`ecolc_eval.runner.execute` — one run into the cache, in a worker or a child process;
* :mod:`ecolc_eval.runner.outcome` — :class:`~ecolc_eval.runner.outcome.RunOutcome`, what a sweep reports per run;
* :mod:`ecolc_eval.runner.cache` — which runs are finished;
* :mod:`ecolc_eval.runner.metrics` — the per-run metrics picked out of a bridge summary;
* :mod:`ecolc_eval.runner.progress` — a progress bar with an ETA.

The sweep itself and the worker process are entry points of the package:
:mod:`ecolc_eval.sweep`, :mod:`ecolc_eval.worker`.
"""
