"""ecolc_eval.stats.ci: the Student-t half-width of a mean's confidence interval."""
from __future__ import annotations

import math

import pytest

from ecolc_eval.stats.ci import half_width, t_quantile


def test_half_width_hand_computed():
    assert t_quantile(0.975, 2) == pytest.approx(4.302652729911275)
    assert half_width(1.0, 3) == pytest.approx(4.302652729911275 / math.sqrt(3))
    assert half_width(2.0, 20) == pytest.approx(2.093024054408263 * 2.0 / math.sqrt(20))


def test_half_width_of_one_value_is_unbounded():
    assert half_width(1.0, 1) == math.inf


def test_interval_and_mean_ci_share_the_half_width():
    from ecolc_eval.stats.ci import interval, mean_ci, mean_std

    # 1, 2, 3: mean 2, sd 1, t(0.975, 2) = 4.302653 -> half-width 4.302653 / sqrt 3 = 2.48414
    entry = mean_ci([1.0, 2.0, 3.0])
    assert entry["mean"] == 2.0 and entry["std"] == 1.0 and entry["n"] == 3
    assert entry["ci95"] == pytest.approx([2.0 - 2.48414, 2.0 + 2.48414], abs=1e-5)
    assert list(interval(mean_std([1.0, 2.0, 3.0]))) == entry["ci95"]
    assert mean_ci([5.0])["ci95"] is None and interval({"mean": 5.0, "std": 0.0, "n": 1}) is None
    assert mean_std([]) == {"mean": None, "std": None, "n": 0}
