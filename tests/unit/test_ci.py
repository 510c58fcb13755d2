"""ecolc_eval.ci: the Student-t half-width of a mean's confidence interval."""
from __future__ import annotations

import math

import pytest

from ecolc_eval.ci import half_width, t_quantile


def test_half_width_hand_computed():
    assert t_quantile(0.975, 2) == pytest.approx(4.302652729911275)
    assert half_width(1.0, 3) == pytest.approx(4.302652729911275 / math.sqrt(3))
    assert half_width(2.0, 20) == pytest.approx(2.093024054408263 * 2.0 / math.sqrt(20))


def test_half_width_of_one_value_is_unbounded():
    assert half_width(1.0, 1) == math.inf
