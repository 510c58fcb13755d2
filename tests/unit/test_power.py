"""ecolc_eval.stats.power: seed pairs needed per comparison, from the measured paired spreads."""
from __future__ import annotations

from ecolc_eval.stats.power import rows


def _doc(x):
    return {"experiment": "e", "roman": "x", "comparisons": [
        {"x": x, "treatment": "eco-lc", "baseline": "eco-nolc",
         "metrics": {"energy_road_load_J": {"n": 20, "std": 10.0, "mean": 1.0}}}]}


def test_a_point_whose_axis_value_is_a_list_of_lane_volumes_gets_a_row():
    # per-lane volumes ([[1300, 780]] in a sweep file) made the table crash
    (row,) = rows([_doc([1300, 780])])
    assert row["x_text"] == "[1300, 780]" and row["n"] == 20


def test_numbers_are_scaled_words_kept():
    assert rows([_doc(0.7) | {"x_scale": 100.0}])[0]["x_text"] == "70"
    assert rows([_doc("paper")])[0]["x_text"] == "paper"
