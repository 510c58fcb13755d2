"""The braking energy after a cut-in, on hand-made tracks (ecolc_eval.studies.cut_in_braking)."""
import pytest

from ecolc_eval.studies.cut_in_braking import braking_after_cut_ins_j, braking_energy_j, braking_per_window_j
from ecolc_model.vehicle import VehicleParams

#: no aero, no rolling resistance, k_m = 1: the power is m a v, so braking is easy to sum by hand
BARE = VehicleParams(mass_kg=1000.0, rotating_mass_factor=1.0, rolling_resistance=0.0,
                     drag_coefficient=0.0)


def _track(decel_steps=(4, 5), decel_mps2=-2.0, n=30, dt=0.5, speed=10.0):
    t = [k * dt for k in range(n)]
    return {"time_s": t, "speed_mps": [speed] * n,
            "accel_mps2": [decel_mps2 if k in decel_steps else 0.0 for k in range(n)]}


def test_two_braking_steps_sum_to_m_a_v_dt():
    tr = _track()
    # samples at 2.0 s and 2.5 s brake at -2 m/s^2 and 10 m/s for 0.5 s each: 2 * 1000*2*10*0.5
    assert braking_energy_j(tr["time_s"], tr["speed_mps"], tr["accel_mps2"], 0.0, 100.0, BARE) \
        == pytest.approx(20000.0)


def test_traction_is_not_braking_and_the_window_is_half_open():
    tr = _track(decel_mps2=+2.0)
    assert braking_energy_j(tr["time_s"], tr["speed_mps"], tr["accel_mps2"], 0.0, 100.0, BARE) == 0.0
    tr = _track()
    # [2.5, 100): only the second braking sample; [0, 2.0): none
    assert braking_energy_j(tr["time_s"], tr["speed_mps"], tr["accel_mps2"], 2.5, 100.0, BARE) \
        == pytest.approx(10000.0)
    assert braking_energy_j(tr["time_s"], tr["speed_mps"], tr["accel_mps2"], 0.0, 2.0, BARE) == 0.0


def test_a_window_ends_where_the_next_cut_in_begins():
    tr = _track()
    cut_ins = [{"time_s": 2.5}, {"time_s": 1.5}]       # out of order on purpose
    # alone, the cut-in at 1.5 s owns both braking samples; with the second one at 2.5 s,
    # each owns one: nothing counted twice
    assert braking_after_cut_ins_j(tr, cut_ins[1:], 10.0, BARE) == pytest.approx([20000.0])
    assert braking_after_cut_ins_j(tr, cut_ins, 10.0, BARE) == pytest.approx([10000.0, 10000.0])


def test_the_window_length_limits_the_reaction():
    tr = _track()
    assert braking_after_cut_ins_j(tr, [{"time_s": 0.0}], 1.0, BARE) == [0.0]
    assert braking_after_cut_ins_j(tr, [{"time_s": 0.0}], 2.5, BARE) == pytest.approx([10000.0])


def test_no_track_is_no_value_not_zero():
    assert braking_after_cut_ins_j(None, [{"time_s": 1.0}]) is None
    assert braking_after_cut_ins_j({"time_s": []}, [{"time_s": 1.0}]) is None
    assert braking_after_cut_ins_j(_track(), []) == []


def test_the_average_window_spreads_all_braking_over_the_track():
    # 30 samples of 0.5 s = 15 s with 20 kJ of braking: 20 kJ * 10 s / 15 s in an average 10 s
    assert braking_per_window_j(_track(), 10.0, BARE) == pytest.approx(20000.0 * 10.0 / 15.0)
    assert braking_per_window_j(None) is None and braking_per_window_j({"time_s": [1.0]}) is None
