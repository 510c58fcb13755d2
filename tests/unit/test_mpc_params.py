"""Unit tests of src/ecolc_controller/ecolc_controller/mpc_params.py (no rclpy).

The paper's values (Table tableparams and the text after it), the derived values worked
out by hand, every ``__post_init__`` validation, the dict (de)serialisation the ROS
adapter uses and ``with_horizon_s``.
"""
import dataclasses
import math

import pytest

from ecolc_common.cli import UserError
from ecolc_controller.mpc_params import MpcParams
from ecolc_model.vehicle import CAV, VehicleParams


# ---------------------------------------------------------------- the paper's values
def test_defaults_are_the_papers_table_values():
    p = MpcParams()
    # Table tableparams: v0 15, a_max 2.6, b 4.5, h_min 1.5, d_min 2.5, m_t 1550,
    # C_RR 0.8 % (= 0.008), w1 3000, w2 150; d_max = 5 v0
    assert p.speed_max_mps == 15.0 and p.speed_min_mps == 0.0
    assert p.accel_max_mps2 == 2.6 and p.accel_min_mps2 == -4.5
    assert p.time_headway_min_s == 1.5 and p.gap_min_m == 2.5
    assert p.d_max_per_v0_s == 5.0
    assert p.mass_kg == 1550.0 and p.rolling_resistance == pytest.approx(0.008)
    assert p.w_accel == 3000.0 and p.w_jerk == 150.0
    # "Weights for slack variables are limited to 5 % of weights on decision variables"
    assert p.slack_weight_fraction == 0.05
    # "Method implementation process": 20 steps of 0.5 s over the 10 s horizon
    assert p.horizon_steps == 20 and p.dt_s == 0.5
    # "Numerical results": V2I range 350 m
    assert p.spat_range_m == 350.0


# ---------------------------------------------------------------- derived values
def test_derived_values_at_the_defaults():
    p = MpcParams()
    assert p.d_max_m == pytest.approx(75.0)                 # 5 * 15
    assert p.w_slack_max_gap == pytest.approx(150.0)        # w3 = 0.05 * 3000
    assert p.w_slack_min_gap == pytest.approx(150.0)        # w4 = 0.05 * 3000
    assert p.ramp_up_rate_mps2 == pytest.approx(1.5)        # v0 / 10 s = 15 / 10
    assert p.horizon_s == pytest.approx(10.0)               # 20 * 0.5


def test_derived_values_follow_their_inputs():
    p = MpcParams(speed_max_mps=12.0, d_max_per_v0_s=4.0, w_accel=1000.0, slack_weight_fraction=0.1,
                  ramp_up_time_s=8.0, horizon_steps=12, dt_s=0.25)
    assert p.d_max_m == pytest.approx(48.0)                 # 4 * 12
    assert p.w_slack_max_gap == pytest.approx(100.0) and p.w_slack_min_gap == pytest.approx(100.0)
    assert p.ramp_up_rate_mps2 == pytest.approx(1.5)        # 12 / 8
    assert p.horizon_s == pytest.approx(3.0)                # 12 * 0.25


def test_road_load_is_the_cav_at_the_defaults():
    assert MpcParams().road_load == CAV
    assert isinstance(MpcParams().road_load, VehicleParams)


def test_road_load_follows_the_mpc_fields():
    rl = MpcParams(mass_kg=1200.0, accel_min_mps2=-3.0, accel_max_mps2=2.0, road_grade=0.02).road_load
    assert rl.mass_kg == 1200.0 and rl.road_grade == 0.02
    assert rl.accel_max_mps2 == 2.0 and rl.decel_max_mps2 == 3.0     # b = -a_min
    assert rl.rotating_mass_factor == CAV.rotating_mass_factor


# ---------------------------------------------------------------- __post_init__
_INVALID = [
    ({"horizon_steps": 1}, "horizon_steps must be >= 2"),
    ({"dt_s": 0.0}, "dt_s must be > 0"),
    ({"dt_s": -0.5}, "dt_s must be > 0"),
    ({"accel_min_mps2": 0.0}, "accel_min < 0 < accel_max"),
    ({"accel_min_mps2": 1.0}, "accel_min < 0 < accel_max"),
    ({"accel_max_mps2": 0.0}, "accel_min < 0 < accel_max"),
    ({"accel_max_mps2": math.nan}, "accel_min < 0 < accel_max"),
    ({"speed_min_mps": -0.1}, "0 <= speed_min < speed_max"),
    ({"speed_min_mps": 15.0}, "0 <= speed_min < speed_max"),
    ({"speed_max_mps": 0.0}, "0 <= speed_min < speed_max"),
    ({"energy_objective": "fuel"}, "energy_objective must be"),
    ({"recuperation_efficiency": -0.1}, r"recuperation_efficiency must be in \[0, 1\]"),
    ({"recuperation_efficiency": 1.1}, r"recuperation_efficiency must be in \[0, 1\]"),
    ({"traction_smoothing_w": 0.0}, "traction_smoothing_w must be > 0"),
    ({"cut_in_mode": "ignore"}, "cut_in_mode must be"),
    ({"pace_weight": -1.0}, "pace_weight and pace_headway_s must be >= 0"),
    ({"pace_headway_s": -0.5}, "pace_weight and pace_headway_s must be >= 0"),
]


@pytest.mark.parametrize("kwargs, message", _INVALID,
                         ids=[f"{k}={v}" for kw, _ in _INVALID for k, v in kw.items()])
def test_post_init_rejects(kwargs, message):
    with pytest.raises(ValueError, match=message):
        MpcParams(**kwargs)


def test_boundary_values_are_accepted():
    p = MpcParams(horizon_steps=2, recuperation_efficiency=1.0, pace_weight=0.0, pace_headway_s=0.0,
                  energy_objective="paper", cut_in_mode="replace", speed_min_mps=0.0)
    assert p.horizon_steps == 2 and p.recuperation_efficiency == 1.0
    assert MpcParams(recuperation_efficiency=0.0).recuperation_efficiency == 0.0


def test_replace_runs_the_validation_too():
    with pytest.raises(ValueError, match="horizon_steps"):
        dataclasses.replace(MpcParams(), horizon_steps=0)


# ---------------------------------------------------------------- from_dict / to_dict
def test_from_dict_rejects_unknown_keys_naming_them():
    with pytest.raises(KeyError) as exc:
        MpcParams.from_dict({"zeta": 1, "dt_s": 0.5, "horizon": 10})
    # the unknown names, sorted; the known one is not named
    assert exc.value.args[0] == "unknown MPC parameter(s): horizon, zeta"


def test_from_dict_overrides_the_defaults_and_validates():
    assert MpcParams.from_dict({}) == MpcParams()
    p = MpcParams.from_dict({"dt_s": 0.25, "cut_in_mode": "replace"})
    assert p.dt_s == 0.25 and p.cut_in_mode == "replace" and p.horizon_steps == 20
    assert p == dataclasses.replace(MpcParams(), dt_s=0.25, cut_in_mode="replace")
    with pytest.raises(ValueError, match="dt_s must be > 0"):
        MpcParams.from_dict({"dt_s": 0.0})


def test_to_dict_round_trip():
    p = MpcParams(horizon_steps=12, dt_s=0.25, cut_in_mode="replace", energy_objective="paper",
                  recuperation_efficiency=0.6, arrival_target=False, pace_weight=0.0)
    d = p.to_dict()
    assert set(d) == {f.name for f in dataclasses.fields(MpcParams)}
    assert d["horizon_steps"] == 12 and d["arrival_target"] is False
    assert MpcParams.from_dict(d) == p
    assert MpcParams.from_dict(MpcParams().to_dict()) == MpcParams()


# ---------------------------------------------------------------- with_horizon_s
def test_with_horizon_s_whole_numbers_of_steps():
    p = MpcParams(w_accel=1234.0)
    q = p.with_horizon_s(10.0)
    assert q.horizon_steps == 20 and q.horizon_s == pytest.approx(10.0)
    assert q == p                                   # nothing else changes
    r = p.with_horizon_s(1.0)                       # 2 steps: the smallest allowed
    assert r.horizon_steps == 2 and r.w_accel == 1234.0
    assert MpcParams(dt_s=0.25).with_horizon_s(10.0).horizon_steps == 40


@pytest.mark.parametrize("horizon_s", [10.2, 0.5, 0.0, 10.25])
def test_with_horizon_s_rejects_fractions_and_too_short(horizon_s):
    # 10.2 / 0.5 = 20.4 and 10.25 / 0.5 = 20.5 are not whole; 0.5 s is 1 step and 0 s none (< 2)
    with pytest.raises(UserError, match="is not a whole number"):
        MpcParams().with_horizon_s(horizon_s)
