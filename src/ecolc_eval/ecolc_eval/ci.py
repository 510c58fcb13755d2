"""Student-t confidence intervals of a mean (the one implementation the power table and the
paired comparisons share)."""
from __future__ import annotations

import math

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
