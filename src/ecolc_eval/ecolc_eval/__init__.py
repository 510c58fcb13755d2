"""Evaluation of ecolc (docs/method.md, Evaluation protocol).

One run = scenario + seed + MPR + volume + controller + parameter overrides, executed
through the real node graph (:func:`ecolc_system.run_graph.run_scenario`) in lockstep on
a DDS domain of its own, and reduced to a ``metrics.json``. A sweep runs many of them on
a local process pool or a Dask cluster and caches finished runs by the hash of their
configuration.

The three entry points are the modules at this level:

* :mod:`ecolc_eval.reproduce` — every study of the registry (``experiments/*.yaml``) into
  ``results/``; ``--list`` prints the registry, ``--only NAME`` runs one study;
* :mod:`ecolc_eval.sweep` — one sweep file (:func:`~ecolc_eval.sweep.run_sweep` and its
  command line);
* :mod:`ecolc_eval.worker` — the persistent process a sweep starts, one run after another.

Everything else lives in a subpackage, each with an index of its modules:

* :mod:`ecolc_eval.runner` — one run, its configuration, cache key and metrics;
* :mod:`ecolc_eval.stats` — intervals, per-point tables, seed-pair comparisons, power;
* :mod:`ecolc_eval.studies` — the registry and the studies beyond a plain sweep;
* :mod:`ecolc_eval.report` — results documents, figures and ``results/REPORT.md``.
"""
