"""The statistics every table shares: mean and sample standard deviation, and the Student-t
confidence interval of a mean (of values, or of a per-seed paired change).

One implementation each: the paired comparisons (:mod:`ecolc_eval.stats.analysis`), the power
table, the Pareto tables, the finding paragraph and the old-vs-new comparison all call
these.
"""
from __future__ import annotations

import math
from typing import Iterable, Mapping

CONFIDENCE = 0.95


def t_quantile(p: float, dof: int) -> float:
    """Student t quantile (scipy)."""
    from scipy.stats import t

    return float(t.ppf(p, dof))


def half_width(sd: float, n: int, confidence: float = CONFIDENCE) -> float:
    """Half-width of the ``confidence`` CI of a mean of ``n`` values with spread ``sd``."""
    if n < 2:
        return math.inf
    return t_quantile(0.5 + confidence / 2, n - 1) * sd / math.sqrt(n)


def mean_std(values: Iterable[float]) -> dict:
    """``{"mean", "std", "n"}`` with the sample std (0 for one value; None without values)."""
    values = list(values)
    n = len(values)
    if n == 0:
        return {"mean": None, "std": None, "n": 0}
    mean = sum(values) / n
    std = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1)) if n > 1 else 0.0
    return {"mean": mean, "std": std, "n": n}


def interval(entry: Mapping, confidence: float = CONFIDENCE) -> tuple[float, float] | None:
    """The two-sided CI of the mean of an entry with ``mean``, ``std`` and ``n`` (None for
    n < 2)."""
    if not entry or (entry.get("n") or 0) < 2 or entry.get("mean") is None:
        return None
    h = half_width(entry["std"], entry["n"], confidence)
    return entry["mean"] - h, entry["mean"] + h


def mean_ci(values: Iterable[float]) -> dict:
    """:func:`mean_std` and ``ci95``: ``[low, high]`` (None below two values)."""
    entry = mean_std(values)
    bounds = interval(entry)
    return {**entry, "ci95": None if bounds is None else list(bounds)}
