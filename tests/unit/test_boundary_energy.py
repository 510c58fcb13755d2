"""Energy at equal boundary states on hand-made speed profiles (sumo_bridge.metrics,
ecolc_model.vehicle.dissipated_energy_j).

Segment 100..300 m, steps of 0.5 s, the CAV enters at 10 m/s. The expected values are
worked out by hand from the road load per metre: rolling ``C_RR m g`` [N] (the same on
every run over the same 200 m) and aero ``c v^2`` with ``c = 1/2 rho C_D A_f``; under a
constant acceleration ``a`` from ``v0``, ``v^2 = v0^2 + 2 a s``.
"""
import math

import pytest

from ecolc_model.vehicle import CAV, dissipated_energy_j, kinetic_energy_j, positive_traction_power_w
from sumo_bridge.metrics import CavMetrics

DT = 0.5
START, END = 100.0, 300.0
C_AERO = CAV.aero_coeff_w_per_m3s3          # W per (m/s)^3 = N per (m/s)^2
K = lambda v: 0.5 * CAV.inertia_kg * v * v  # noqa: E731


def _run(accel_of_x, x0=80.0, v0=10.0, x_stop=320.0) -> CavMetrics:
    """Drive the profile ``a = accel_of_x(x, v)`` (held over each 0.5 s step) through CavMetrics."""
    m = CavMetrics(START, END, DT, lambda v, a: float(positive_traction_power_w(v, a, CAV)), CAV)
    t, x, v, a = 0.0, x0, v0, 0.0
    m.observe(t, x, v, a, 0.0, False, math.inf, math.nan)
    while x < x_stop:
        a = accel_of_x(x, v)
        x, v, t = x + v * DT + 0.5 * a * DT * DT, v + a * DT, t + DT
        m.observe(t, x, v, a, 0.0, False, math.inf, math.nan)
    return m


def cruise(x, v):
    return 0.0


def test_the_correction_is_the_kinetic_energy_change_with_the_rotating_mass():
    assert kinetic_energy_j(10.0) == pytest.approx(0.5 * 1.1 * 1550.0 * 100.0)
    assert dissipated_energy_j(1000.0, 10.0, 10.0) == 1000.0
    assert dissipated_energy_j(100e3, 10.0, 12.0) == pytest.approx(100e3 - 0.5 * 1705.0 * 44.0)


def test_cruise_dissipates_its_road_load():
    d = _run(cruise).as_dict()
    assert d["v_entry_mps"] == pytest.approx(10.0) and d["v_exit_mps"] == pytest.approx(10.0)
    road = 200.0 * (CAV.rolling_grade_coeff_n + C_AERO * 100.0)      # 200 m at 10 m/s
    assert d["energy_road_load_J"] == pytest.approx(road)
    assert d["energy_road_load_dissipated_J"] == pytest.approx(road)
    assert d["segment_kinetic_energy_change_J"] == pytest.approx(0.0, abs=1e-6)


def test_a_run_that_only_exits_faster_has_equal_corrected_energy_but_its_extra_road_load():
    # the same cruise, then 1 m/s^2 from 260 m (a step boundary) to the exit: 40 m of acceleration
    late = lambda x, v: 1.0 if x >= 260.0 - 1e-9 else 0.0   # noqa: E731
    base, fast = _run(cruise).as_dict(), _run(late).as_dict()
    v_exit = math.sqrt(100.0 + 2.0 * 1.0 * 40.0)
    assert fast["v_entry_mps"] == pytest.approx(10.0)
    assert fast["v_exit_mps"] == pytest.approx(v_exit)
    # raw traction charges the kinetic energy carried out: 68.2 kJ
    assert fast["energy_road_load_J"] - base["energy_road_load_J"] == pytest.approx(
        K(v_exit) - K(10.0) + C_AERO * 1.0 * 40.0 ** 2, rel=2e-3)
    # corrected: only the extra aero drag of the faster 40 m, c a L^2 = 665 J
    # (rolling resistance is per metre, equal); the step sum's v_mid^3 differs by < 1 %
    extra_road = C_AERO * 1.0 * 40.0 ** 2
    diff = fast["energy_road_load_dissipated_J"] - base["energy_road_load_dissipated_J"]
    assert diff == pytest.approx(extra_road, rel=0.01)
    assert diff < 0.01 * (fast["energy_road_load_J"] - base["energy_road_load_J"])


def test_a_run_that_brakes_and_reaccelerates_pays_its_braking():
    # from 150 m: -1 m/s^2 down to 5 m/s (37.5 m), then +1 m/s^2 back to 10 m/s (37.5 m)
    def brake(x, v):
        if 150.0 - 1e-9 <= x and not brake.low:
            if v <= 5.0 + 1e-9:
                brake.low = True
            else:
                return -1.0
        return 1.0 if brake.low and v < 10.0 - 1e-9 else 0.0
    brake.low = False
    base, dip = _run(cruise).as_dict(), _run(brake).as_dict()
    assert dip["v_exit_mps"] == pytest.approx(10.0) and dip["v_entry_mps"] == pytest.approx(10.0)
    # braking phase: P < 0 throughout (counted 0), so the brakes take K(10) - K(5) less the
    # road load of those 37.5 m; the slower 75 m save aero drag against the cruise
    roll = CAV.rolling_grade_coeff_n
    aero_stretch = C_AERO * (100.0 * 37.5 - 37.5 ** 2)               # c * int (100 - 2 s) ds
    w_brake = K(10.0) - K(5.0) - roll * 37.5 - aero_stretch
    aero_saved = C_AERO * 100.0 * 75.0 - 2.0 * aero_stretch
    expected = w_brake - aero_saved                                    # 57.2 kJ
    diff = dip["energy_road_load_dissipated_J"] - base["energy_road_load_dissipated_J"]
    assert diff == pytest.approx(expected, rel=0.01)
    assert diff > 50e3


def test_an_unfinished_segment_has_no_corrected_energy():
    m = _run(cruise, x_stop=250.0)
    d = m.as_dict()
    assert d["v_entry_mps"] == pytest.approx(10.0)
    assert d["v_exit_mps"] is None and d["energy_road_load_dissipated_J"] is None


def test_the_boundary_speed_is_interpolated_in_v_squared_over_distance():
    # entry inside a step accelerating at 2 m/s^2 from 10 m/s at 95 m: v^2 = 100 + 2*2*5 at 100 m
    m = CavMetrics(START, END, DT, lambda v, a: 0.0, CAV)
    m.observe(0.0, 95.0, 10.0, 0.0, 0.0, False, math.inf, math.nan)
    m.observe(0.5, 95.0 + 5.0 + 0.25, 11.0, 2.0, 0.0, False, math.inf, math.nan)
    assert m.entry_speed_mps == pytest.approx(math.sqrt(120.0))
