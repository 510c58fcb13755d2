"""ecolc_eval.stats.analysis: paired changes over identical seeds."""
from __future__ import annotations

import math

import pytest

from ecolc_eval.stats.analysis import paired_change


def test_paired_change_hand_computed():
    treatment = {1: {"e": 90.0}, 2: {"e": 110.0}, 3: {"e": 95.0}, 4: {"e": None}}
    baseline = {1: {"e": 100.0}, 2: {"e": 100.0}, 3: {"e": 100.0}, 4: {"e": 100.0}}
    c = paired_change(treatment, baseline, "e")
    assert c["seeds"] == [1, 2, 3] and c["change_pct"] == pytest.approx([-10.0, 10.0, -5.0])
    assert c["mean"] == pytest.approx(-5 / 3)
    sd = math.sqrt(((-10 + 5 / 3) ** 2 + (10 + 5 / 3) ** 2 + (-5 + 5 / 3) ** 2) / 2)
    half = 4.302652729911275 * sd / math.sqrt(3)      # t(0.975, 2)
    assert c["ci95"] == pytest.approx([-5 / 3 - half, -5 / 3 + half])


def test_paired_change_of_one_pair_has_no_interval():
    c = paired_change({1: {"e": 90.0}}, {1: {"e": 100.0}, 2: {"e": 100.0}}, "e")
    assert c["seeds"] == [1] and c["n"] == 1 and c["ci95"] is None
