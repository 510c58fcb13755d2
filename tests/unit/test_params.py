"""Unit tests of src/ecolc_model/ecolc_model/params.py (no rclpy).

The paper's values (Table tableparams, "Method implementation process"), the derived
quantities worked out by hand in the comments, and every validation of
``CellModelParams`` and ``LaneChangeParams``.
"""
import math

import pytest

from ecolc_model.params import CellModelParams, LaneChangeParams


# ---------------------------------------------------------------- CellModelParams
def test_cell_model_defaults_are_the_papers_values():
    p = CellModelParams()
    # Table tableparams: v0 15 m/s, rho_jam 130 veh/km, c 10.14, tau 1 s;
    # "Method implementation process": 15 m cells, red light on the last 6 cells
    assert (p.cell_length_m, p.v0_mps, p.rho_jam_veh_per_m, p.c_mps, p.tau_s) == (15.0, 15.0, 0.130, 10.14, 1.0)
    assert p.red_light_cells == 6 and p.red_light_cells * p.cell_length_m == 90.0
    assert p.lc_duration_s == 1.0 and p.max_substep_s == 0.5 and p.flux_limiter is True


def test_critical_density_by_hand():
    # rho_c = rho_jam / (v0 / c + 1) = 0.130 / (15 / 10.14 + 1) = 0.130 / 2.479290 = 0.0524343
    assert CellModelParams().rho_c_veh_per_m == pytest.approx(0.130 / (15.0 / 10.14 + 1.0), rel=1e-12)
    assert CellModelParams().rho_c_veh_per_m == pytest.approx(0.0524343, abs=1e-7)
    # v0 = c: half the jam density, 0.2 / 2 = 0.1; v0 = 3 c: 0.2 / 4 = 0.05
    assert CellModelParams(v0_mps=10.0, c_mps=10.0, rho_jam_veh_per_m=0.2).rho_c_veh_per_m == pytest.approx(0.1)
    assert CellModelParams(v0_mps=30.0, c_mps=10.0, rho_jam_veh_per_m=0.2).rho_c_veh_per_m == pytest.approx(0.05)


def test_pressure_wave_speed_is_the_root_of_c0_squared():
    assert CellModelParams().c0_mps == pytest.approx(10.0)                   # sqrt(100)
    assert CellModelParams(c0_sq_m2_per_s2=2.25).c0_mps == pytest.approx(1.5)
    assert CellModelParams(c0_sq_m2_per_s2=0.0).c0_mps == 0.0                # allowed: no pressure


_POSITIVE = ("cell_length_m", "v0_mps", "rho_jam_veh_per_m", "c_mps", "tau_s",
             "epsilon_veh_per_m", "lc_duration_s", "cfl_max", "max_substep_s")


@pytest.mark.parametrize("name", _POSITIVE)
@pytest.mark.parametrize("value", [0.0, -1.0, math.nan])
def test_cell_model_positive_fields_are_checked(name, value):
    with pytest.raises(ValueError, match=f"CellModelParams.{name} must be > 0"):
        CellModelParams(**{name: value})


def test_cell_model_c0_squared_and_red_light_cells_are_checked():
    with pytest.raises(ValueError, match="c0_sq_m2_per_s2 must be >= 0"):
        CellModelParams(c0_sq_m2_per_s2=-0.01)
    with pytest.raises(ValueError, match="red_light_cells must be >= 1"):
        CellModelParams(red_light_cells=0)
    assert CellModelParams(red_light_cells=1).red_light_cells == 1


# ---------------------------------------------------------------- LaneChangeParams
def test_lane_change_defaults_cited_from_the_paper():
    lc = LaneChangeParams()
    # "LC model performance": threshold 2.5; Table tableparams: b = 4.5, gap_min = 2.5;
    # vehicle tables: 5 m; "Method implementation process": 4-6 s horizon (6 s used)
    assert (lc.threshold, lc.decel_mps2, lc.min_gap_m, lc.vehicle_length_m, lc.horizon_s) == \
        (2.5, 4.5, 2.5, 5.0, 6.0)
    assert lc.v_max_mps is None            # None = the cell model's free-flow speed


def test_lc2013_speed_gain_thresholds():
    lc = LaneChangeParams()
    # defaults lcSpeedGain 1, lcSpeedGainRight 0.1: left 0.2 / 1 = 0.2 s, right 0.2 / (1 * 0.1) = 2 s
    assert lc.left_threshold_s == pytest.approx(0.2)
    assert lc.right_threshold_s == pytest.approx(2.0)
    # speed_gain 2, speed_gain_right 0.5: left 0.2 / 2 = 0.1, right 0.2 / (2 * 0.5) = 0.2
    lc2 = LaneChangeParams(speed_gain=2.0, speed_gain_right=0.5)
    assert lc2.left_threshold_s == pytest.approx(0.1)
    assert lc2.right_threshold_s == pytest.approx(0.2)


def test_event_probability_linear_between_near_and_far_at_the_defaults():
    lc = LaneChangeParams()      # near 0.458, far 0.385, horizon 6 s
    # lead 0: 0.458; lead 3 (half the horizon): 0.458 + 0.5 (0.385 - 0.458) = 0.4215;
    # lead 1.5: 0.458 - 0.25 * 0.073 = 0.43975; lead 6: 0.385
    assert lc.event_probability(0.0) == pytest.approx(0.458)
    assert lc.event_probability(1.5) == pytest.approx(0.43975)
    assert lc.event_probability(3.0) == pytest.approx(0.4215)
    assert lc.event_probability(6.0) == pytest.approx(0.385)
    # the lead fraction is clipped to [0, 1]: past the horizon the far value, before now the near one
    assert lc.event_probability(12.0) == pytest.approx(0.385)
    assert lc.event_probability(-2.0) == pytest.approx(0.458)


def test_event_probability_of_a_located_vehicle_and_its_cap():
    lc = LaneChangeParams()      # located factor 0.521
    # lead 0: 0.458 * 0.521 = 0.238618; lead 6: 0.385 * 0.521 = 0.200585
    assert lc.event_probability(0.0, measured=False) == pytest.approx(0.238618)
    assert lc.event_probability(6.0, measured=False) == pytest.approx(0.200585)
    # a factor > 1 raises it: 0.5 * 1.5 = 0.75 ... but never above 1: 0.9 * 1.5 = 1.35 -> 1
    assert LaneChangeParams(probability_near=0.5, probability_located_factor=1.5) \
        .event_probability(0.0, measured=False) == pytest.approx(0.75)
    capped = LaneChangeParams(probability_near=0.9, probability_located_factor=1.5)
    assert capped.event_probability(0.0, measured=False) == 1.0
    assert capped.event_probability(0.0, measured=True) == pytest.approx(0.9)   # the CV: no factor


def test_event_probability_with_a_zero_horizon_is_the_near_value():
    lc = LaneChangeParams(horizon_s=0.0, probability_near=0.7, probability_far=0.1)
    assert lc.event_probability(0.0) == pytest.approx(0.7)
    assert lc.event_probability(5.0) == pytest.approx(0.7)


def test_event_probability_rising_with_lead_time():
    # near < far is allowed: lead 2 of 4 s -> 0.2 + 0.5 (0.6 - 0.2) = 0.4
    lc = LaneChangeParams(horizon_s=4.0, probability_near=0.2, probability_far=0.6)
    assert lc.event_probability(2.0) == pytest.approx(0.4)


def test_paper_variant_is_always_certain():
    lc = LaneChangeParams(variant="paper", probability_near=0.1, probability_far=0.2,
                          probability_located_factor=0.5)
    assert lc.event_probability(0.0) == 1.0
    assert lc.event_probability(3.0, measured=False) == 1.0


def test_required_space_is_length_plus_two_min_gaps():
    assert LaneChangeParams().required_space_m == pytest.approx(10.0)             # 5 + 2 * 2.5
    assert LaneChangeParams(vehicle_length_m=4.0, min_gap_m=1.0).required_space_m == pytest.approx(6.0)
    assert LaneChangeParams(min_gap_m=0.0).required_space_m == pytest.approx(5.0)


_LC_INVALID = [
    ({"variant": "sumo"}, "variant must be"),
    ({"speed_gain": 0.0}, "speed_gain must be > 0"),
    ({"speed_gain_right": -0.1}, "speed_gain_right must be > 0"),
    ({"relgain_min_speed_mps": 0.0}, "relgain_min_speed_mps must be > 0"),
    ({"follower_reaction_time_s": 0.0}, "follower_reaction_time_s must be > 0"),
    ({"cav_reaction_time_s": 0.0}, "cav_reaction_time_s must be > 0"),
    ({"assertive": 0.0}, "assertive must be > 0"),
    ({"blocked_holdoff_s": -0.1}, "blocked_holdoff_s must be >= 0"),
    ({"probability_near": -0.01}, "probability_near must be in"),
    ({"probability_near": 1.01}, "probability_near must be in"),
    ({"probability_far": 1.5}, "probability_far must be in"),
    ({"reaction_time_s": 0.0}, "reaction_time_s must be > 0"),
    ({"decel_mps2": -4.5}, "decel_mps2 must be > 0"),
    ({"vehicle_length_m": 0.0}, "vehicle_length_m must be > 0"),
    ({"leader_range_m": 0.0}, "leader_range_m must be > 0"),
    ({"match_radius_m": 0.0}, "match_radius_m must be > 0"),
    ({"min_gap_m": -0.1}, "min_gap_m, horizon_s, threshold"),
    ({"horizon_s": -1.0}, "min_gap_m, horizon_s, threshold"),
    ({"threshold": -0.5}, "min_gap_m, horizon_s, threshold"),
    ({"assertive_first_step": 0.0}, "assertive_first_step must be > 0"),
    ({"probability_located_factor": -0.1}, "probability_located_factor"),
    ({"min_probability": 1.1}, "min_probability in"),
    ({"min_probability": -0.1}, "min_probability in"),
    ({"particle_motion": "idm"}, "particle_motion must be"),
    ({"accel_mps2": -0.1}, "accel_mps2 must be >= 0"),
    ({"transfer": "half"}, "transfer must be"),
    ({"gap_check": "none"}, "gap_check must be"),
]


@pytest.mark.parametrize("kwargs, message", _LC_INVALID,
                         ids=[f"{k}={v}" for kw, _ in _LC_INVALID for k, v in kw.items()])
def test_lane_change_validation(kwargs, message):
    with pytest.raises(ValueError, match=message):
        LaneChangeParams(**kwargs)


def test_lane_change_boundary_values_are_accepted():
    lc = LaneChangeParams(probability_near=0.0, probability_far=1.0, min_gap_m=0.0, horizon_s=0.0,
                          threshold=0.0, blocked_holdoff_s=0.0, accel_mps2=0.0, min_probability=1.0,
                          probability_located_factor=0.0, variant="paper", transfer="one_vehicle",
                          gap_check="safe_speed", particle_motion="cell")
    assert lc.min_probability == 1.0 and lc.variant == "paper"
