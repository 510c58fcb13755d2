"""ecolc_model.vehicle, the one vehicle description: road-load power and energy (eqobjective2's P terms) against hand-computed values."""
import dataclasses

import numpy as np
import pytest

from ecolc_controller.mpc_params import MpcParams
from ecolc_model.vehicle import (VehicleParams, positive_traction_power_w, traction_energy_j,
                                 traction_power_w)

P = VehicleParams()
# hand computation at v = 10 m/s:
#   aero  = 0.5 * 1.2041 * 0.30 * 2.3 * 10^3   = 415.4145 W
#   roll  = 0.008 * 1550 * 9.81 * 10            = 1216.44 W
#   accel = 1.1 * 1550 * a * 10                 = 17050 a W
AERO_10, ROLL_10, INERTIA_10 = 415.4145, 1216.44, 17050.0


def test_defaults_are_documented_values():
    assert (P.mass_kg, P.rotating_mass_factor, P.rolling_resistance) == (1550.0, 1.1, 0.008)
    assert (P.drag_coefficient, P.frontal_area_m2) == (0.30, 2.3)
    assert P.gravity_mps2 == 9.81 and P.road_grade == 0.0


def test_power_at_constant_speed():
    assert traction_power_w(10.0, 0.0) == pytest.approx(AERO_10 + ROLL_10, rel=1e-12)


def test_power_accelerating_and_braking():
    assert traction_power_w(10.0, 1.0) == pytest.approx(AERO_10 + ROLL_10 + INERTIA_10)
    assert traction_power_w(10.0, -1.0) == pytest.approx(AERO_10 + ROLL_10 - INERTIA_10)
    assert positive_traction_power_w(10.0, -1.0) == 0.0
    assert positive_traction_power_w(10.0, 1.0) == pytest.approx(18681.8545)


def test_standstill_needs_no_power():
    assert traction_power_w(0.0, 2.0) == 0.0


def test_grade_term():
    hill = dataclasses.replace(P, road_grade=0.02)  # 0.02 * 1550 * 9.81 * 10 = 3041.1 W
    assert traction_power_w(10.0, 0.0, hill) == pytest.approx(AERO_10 + ROLL_10 + 3041.1)


def test_vectorised_power():
    v = np.array([0.0, 10.0, 10.0])
    a = np.array([1.0, 0.0, 1.0])
    np.testing.assert_allclose(traction_power_w(v, a),
                               [0.0, AERO_10 + ROLL_10, AERO_10 + ROLL_10 + INERTIA_10])


def test_energy_positive_part_and_signed():
    v = [10.0, 10.0, 10.0]
    a = [0.0, 1.0, -1.0]
    base = AERO_10 + ROLL_10
    assert traction_energy_j(v, a, 0.5) == pytest.approx((base + base + INERTIA_10) * 0.5)
    assert traction_energy_j(v, a, 0.5, positive_only=False) == pytest.approx(3 * base * 0.5)
    # per-sample durations
    assert traction_energy_j(v, a, [0.1, 0.2, 0.3]) == pytest.approx(
        base * 0.1 + (base + INERTIA_10) * 0.2)


def test_energy_rejects_mismatched_lengths():
    with pytest.raises(ValueError):
        traction_energy_j([1.0, 2.0], [0.0], 0.5)


def test_mpc_uses_the_same_vehicle():
    assert MpcParams().road_load == VehicleParams()
