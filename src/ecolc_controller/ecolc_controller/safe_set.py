"""The CAV's safe set: one invariant for the MPC, the plan check, the safety filter and
the safe law (no rclpy import).

A state is *safe* behind a leader when the CAV, braking at ``b_e`` from the next step
on, stops at least ``d_min`` behind the point where the leader stops if it brakes at
``b_l`` right now (the safe-state idea of responsibility-sensitive safety, and the form
of the paper's safe speed, eqsafespeed)::

    R = gap + v_l^2 / (2 b_l) - D(v) - d_min >= 0,     D(v) = v^2 / (2 b_e) + v dt / 2

``D`` is the CAV's stopping distance in the plan's discrete model: with the MPC's
eqxstate ``x' = x + v dt``, braking at ``b_e`` from ``v`` covers exactly
``v^2/(2 b_e) + v dt/2``, so R does not fall while the CAV brakes at ``b_e``; with
SUMO's Euler update ``x' = x + v' dt`` it covers ``v dt`` less.  The set is therefore
invariant under full braking in both discretisations, which is what lets a plan that
ends inside it be followed by another one.

A *plan* is inside the safe set (``plan_in_safe_set``) when, over the steps that will
be applied before the next re-plan, with the measured leader braking at ``b_l`` from
now, (i) the gap never falls below ``d_min`` and (ii) every state has ``R >= 0`` — for
the further-ahead of the two discretisations.  The MPC carries exactly these rows as
hard constraints (:func:`ecolc_controller.mpc_problem.build_problem`), so a converged
plan passes the check by construction; the safety filter and the safe law use
:func:`max_safe_speed_after_step`, the same condition for one step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Tuple

import numpy as np

__all__ = ["SafeSetParams", "stopping_distance_m", "leader_stop_distance_m",
           "leader_advance_m", "stopping_room_m", "max_safe_speed_after_step",
           "plan_in_safe_set"]


@dataclass(frozen=True)
class SafeSetParams:
    """Constants of the invariant (paper table ``tableparameters``: d_min, b = 4.5 m/s^2)."""

    gap_min_m: float = 2.5  # d_min
    leader_decel_mps2: float = 4.5  # b_l, the leader's worst-case braking
    ego_decel_mps2: float = 4.5  # b_e = |a_min|
    dt_s: float = 0.5  # the plan's step


def stopping_distance_m(speed_mps, p: SafeSetParams = SafeSetParams()):
    """D(v) = v^2 / (2 b_e) + v dt / 2: the CAV's discrete stopping distance (module)."""
    v = np.maximum(speed_mps, 0.0)
    return v * v / (2.0 * p.ego_decel_mps2) + 0.5 * p.dt_s * v


def leader_stop_distance_m(leader_speed_mps: float, p: SafeSetParams = SafeSetParams()) -> float:
    """v_l^2 / (2 b_l): how far the leader still goes when it brakes at b_l now."""
    vl = max(leader_speed_mps, 0.0)
    return vl * vl / (2.0 * p.leader_decel_mps2)


def leader_advance_m(leader_speed_mps: float, tau_s, p: SafeSetParams = SafeSetParams()):
    """The leader's advance after ``tau_s`` of braking at b_l from now (0 once stopped)."""
    vl, bl = max(leader_speed_mps, 0.0), p.leader_decel_mps2
    tau = np.minimum(tau_s, vl / bl)
    return vl * tau - 0.5 * bl * tau * tau


def stopping_room_m(gap_m: float, speed_mps, leader_speed_mps: float,
                    p: SafeSetParams = SafeSetParams()):
    """R of the module docstring [m]; the state is safe when R >= 0."""
    return gap_m + leader_stop_distance_m(leader_speed_mps, p) - stopping_distance_m(speed_mps, p) \
        - p.gap_min_m


def max_safe_speed_after_step(gap_m: float, leader_speed_mps: float, speed_mps: float,
                              p: SafeSetParams = SafeSetParams()) -> float:
    """Largest speed v' after one step of ``dt`` that keeps the plan inside the safe set.

    With L = gap + v_l^2/(2 b_l) - d_min, both discretisations:

    * MPC ``x' = x + v dt``:  v dt + D(v') <= L;
    * SUMO ``x' = x + v' dt``: v' dt + D(v') <= L, and the gap at the end of the step
      with the leader braking, gap + adv_l(dt) - v' dt >= d_min (for the MPC's advance
      this is v dt <= gap + adv_l(dt) - d_min, independent of v').

    Returns ``-inf`` when no v' >= 0 satisfies them: the state cannot be made safe in
    one step (the caller brakes as hard as it may).
    """
    b, dt = p.ego_decel_mps2, p.dt_s
    v = max(speed_mps, 0.0)
    room = gap_m + leader_stop_distance_m(leader_speed_mps, p) - p.gap_min_m
    gap_room = gap_m + float(leader_advance_m(leader_speed_mps, dt, p)) - p.gap_min_m
    if room < 0.0 or gap_room < v * dt - 1e-12:
        return -math.inf

    def largest(lin: float, rest: float) -> float:
        # v'^2 / (2 b) + lin v' <= rest
        if rest < 0.0:
            return -math.inf
        return b * (-lin + math.sqrt(lin * lin + 2.0 * rest / b))

    v_mpc = largest(0.5 * dt, room - v * dt)
    v_sumo = min(largest(1.5 * dt, room), gap_room / dt)
    return min(v_mpc, v_sumo)


def plan_in_safe_set(gap_m: float, leader_speed_mps: float, times_s: np.ndarray,
                     advance_m: np.ndarray, speeds_mps: np.ndarray,
                     p: SafeSetParams = SafeSetParams()) -> Tuple[float, float]:
    """(smallest worst-case gap, smallest R) over the applied steps k = 1..n.

    ``times_s``, ``advance_m`` and ``speeds_mps`` are the applied steps' times after
    the plan's start, the CAV's advance since then (the further-ahead discretisation)
    and its speeds.  The plan is inside the safe set when the first value is
    >= d_min and the second >= 0."""
    gaps = gap_m + leader_advance_m(leader_speed_mps, np.asarray(times_s, float), p) \
        - np.asarray(advance_m, float)
    rooms = gap_m + leader_stop_distance_m(leader_speed_mps, p) - np.asarray(advance_m, float) \
        - stopping_distance_m(np.asarray(speeds_mps, float), p) - p.gap_min_m
    return float(np.min(gaps)), float(np.min(rooms))
