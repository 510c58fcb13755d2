"""Statistics of the runs: intervals, per-point tables, seed-pair comparisons, power.

* :mod:`ecolc_eval.stats.ci` — mean, sample std and the Student-t interval every table uses;
* :mod:`ecolc_eval.stats.analysis` — per-point statistics and identical-seed comparisons;
* :mod:`ecolc_eval.stats.table` — mean ± std per grid point of a sweep, as a text table;
* :mod:`ecolc_eval.stats.power` — seed pairs needed for a given CI half-width (a tool that
  only reads results: ``python -m ecolc_eval.stats.power``).
"""
