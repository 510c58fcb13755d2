"""ecolc_controller.safe_set: the invariant against hand-computed values, its invariance
under full braking, and the one-step safe speed's tightness."""
import math

import numpy as np
import pytest

from ecolc_controller.safe_set import (SafeSetParams, leader_advance_m, max_safe_speed_after_step,
                                       plan_in_safe_set, stopping_distance_m, stopping_room_m)

P = SafeSetParams()  # d_min 2.5 m, b_l = b_e = 4.5 m/s^2, dt 0.5 s


def test_stopping_distance_by_hand():
    # 10^2 / (2 * 4.5) + 10 * 0.5 / 2 = 11.111 + 2.5
    assert stopping_distance_m(10.0, P) == pytest.approx(13.6111, abs=1e-4)
    assert stopping_distance_m(-1.0, P) == 0.0


def test_stopping_distance_is_the_discrete_one_of_the_mpc_model():
    # x' = x + v dt, v' = v - b dt: braking from 9 m/s (a whole number of steps)
    v, x = 9.0, 0.0
    while v > 0.0:
        x += v * P.dt_s
        v -= P.ego_decel_mps2 * P.dt_s
    assert x == pytest.approx(stopping_distance_m(9.0, P))


def test_room_does_not_fall_while_braking_in_either_discretisation():
    gap, v, vl = 20.0, 12.0, 9.0
    r0 = stopping_room_m(gap, v, vl, P)
    for sumo in (False, True):
        g, u = gap, v
        for _ in range(4):  # the leader's stopping point is fixed (worst case from now)
            u_new = max(u - P.ego_decel_mps2 * P.dt_s, 0.0)
            g -= (u_new if sumo else u) * P.dt_s
            u = u_new
            assert stopping_room_m(g, u, vl, P) >= r0 - 1e-9


def test_max_safe_speed_by_hand():
    # gap 10 m, leader 10.06 m/s, CAV 9.2 m/s (the engagement scene of seed 7012):
    # room L = 10 + 10.06^2/9 - 2.5 = 18.7448 m
    # MPC:  v'^2/9 + 0.25 v' <= L - 4.6  ->  v' = 10.2139
    # SUMO: v'^2/9 + 0.75 v' <= L        ->  v' = 10.0449 (the smaller)
    assert max_safe_speed_after_step(10.0, 10.06, 9.2, P) == pytest.approx(10.0449, abs=1e-3)
    assert max_safe_speed_after_step(1.0, 0.0, 5.0, P) == -math.inf  # inside d_min already


def test_max_safe_speed_is_tight_and_safe():
    rng = np.random.default_rng(5)
    for _ in range(200):
        gap, vl, v = rng.uniform(3.0, 40.0), rng.uniform(0.0, 15.0), rng.uniform(0.0, 15.0)
        vmax = max_safe_speed_after_step(gap, vl, v, P)
        if not math.isfinite(vmax):
            continue
        for v1, ok in ((max(vmax, 0.0), True), (vmax + 0.05, False)):
            adv_mpc, adv_sumo = v * P.dt_s, v1 * P.dt_s
            worst_gap = gap + float(leader_advance_m(vl, P.dt_s, P)) - max(adv_mpc, adv_sumo)
            room = min(stopping_room_m(gap - adv_mpc, v1, vl, P), stopping_room_m(gap - adv_sumo, v1, vl, P))
            inside = room >= -1e-9 and worst_gap >= P.gap_min_m - 1e-9
            if vmax >= 0.0:
                assert inside == ok, (gap, vl, v, vmax, v1)


def test_plan_in_safe_set_by_hand():
    # 1 s at 10 m/s behind a 10 m/s leader 14 m ahead (braking 4.5 m/s^2 from now)
    tau = np.array([0.5, 1.0])
    adv = np.array([5.0, 10.0])
    min_gap, min_room = plan_in_safe_set(14.0, 10.0, tau, adv, np.array([10.0, 10.0]), P)
    # leader advance after 1 s: 10 - 2.25 = 7.75 -> gap 14 + 7.75 - 10 = 11.75
    assert min_gap == pytest.approx(11.75)
    # R after 1 s: 14 + 11.111 - 10 - 13.611 - 2.5 = -1.0
    assert min_room == pytest.approx(-1.0, abs=1e-3)
