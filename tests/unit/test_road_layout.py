"""The static road layout of the vehicle side: lanes that end, parsed from the predictor's
``road.lane_ends`` items, and the cells they close."""
import math

import pytest

from ecolc_model.road_layout import LaneEnd, RoadLayout


def test_lane_ends_parse_from_items_and_back():
    road = RoadLayout.from_items(["0:350.0", ""])
    assert road.lane_ends == (LaneEnd(0, 350.0),)
    assert road.items() == ["0:350.0"]
    assert RoadLayout.from_items([""]).empty and RoadLayout().items() == [""]
    assert road.end_m(0) == 350.0 and road.end_m(1) == math.inf
    assert road.open_target(0, 2) == 1 and road.open_target(1, 2) is None
    for bad in (["0"], ["x:3"], ["0:abc"], ["0:1", "0:2"], ["-1:5"], ["0:inf"]):
        with pytest.raises(ValueError, match="road.lane_ends"):
            RoadLayout.from_items(bad)


def test_closed_cells_start_at_the_end_and_the_cell_holding_it_stays_open():
    road = RoadLayout((LaneEnd(0, 350.0),))
    closed = road.closed_cells(2, 60, 0.0, 15.0)
    # cell 23 covers [345, 360): it holds the end and stays open; 24 ([360, 375)) is closed
    assert not closed[0, :24].any() and closed[0, 24:].all() and not closed[1].any()
    # an end on a cell edge closes the cell that starts there
    assert RoadLayout((LaneEnd(0, 345.0),)).closed_cells(2, 60, 0.0, 15.0)[0, 23]


def test_the_speed_cap_before_a_lane_end_is_the_red_light_ramp():
    cap = RoadLayout((LaneEnd(0, 75.0),)).end_speed_cap_mps(2, 8, 0.0, 15.0, 15.0, 3)
    # last open cell 4 ([60, 75)): cap v0 * k / 3 for k = 0, 1, 2 cells upstream of it
    assert cap[0].tolist() == [15.0, 15.0, 10.0, 5.0, 0.0, 15.0, 15.0, 15.0]
    assert (cap[1] == 15.0).all()
