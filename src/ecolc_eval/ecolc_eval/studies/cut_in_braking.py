"""What the CAV braked away after each cut-in in front of it, from its recorded track.

A cut-in (the bridge summary's ``cut_ins``: the step a vehicle became the CAV's leader by
changing into its lane) costs the follower the kinetic energy it brakes away in reaction.
Here that is the negative part of the CAV's signed road-load traction power
(eqobjective2's P terms, :func:`ecolc_model.vehicle.traction_power_w`) summed over the
samples of the reaction window that follows the cut-in:

    B = sum_k max(-P(v_k, a_k), 0) dt_k,   t_c <= t_k < min(t_c + W, t_next)

with ``dt_k`` the time to the next sample (left rectangle rule, as
:func:`~ecolc_model.vehicle.traction_energy_j`), ``W`` = :data:`REACTION_WINDOW_S` and
``t_next`` the next cut-in's time: a window ends where the next cut-in's begins, so no
braking counts twice. A run without a recorded track gives no value (None), never 0.
"""
from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from ecolc_model.vehicle import CAV, VehicleParams, traction_power_w

#: How long after a cut-in the CAV's braking counts as its reaction [s]: the MPC's horizon
#: (20 steps of 0.5 s); LC2013 entrants pull away from their new follower well within it
#: (docs/method.md, "The entrant of a predicted cut-in").
REACTION_WINDOW_S = 10.0


def braking_energy_j(time_s: Sequence[float], speed_mps: Sequence[float], accel_mps2: Sequence[float],
                     start_s: float, end_s: float, params: VehicleParams = CAV) -> float:
    """Braking energy [J] of a sampled track between ``start_s`` (inclusive) and ``end_s``
    (exclusive): the sum of ``max(-P, 0) dt`` (module docstring)."""
    t = np.asarray(time_s, dtype=float)
    if t.size == 0:
        return 0.0
    dt = np.diff(t, append=t[-1] + (np.median(np.diff(t)) if t.size > 1 else 0.0))
    braking_w = np.maximum(-np.asarray(traction_power_w(speed_mps, accel_mps2, params)), 0.0)
    inside = (t >= start_s - 1e-9) & (t < end_s - 1e-9)
    return float(np.sum(braking_w[inside] * dt[inside]))


def braking_per_window_j(track: Mapping | None, window_s: float = REACTION_WINDOW_S,
                         params: VehicleParams = CAV) -> float | None:
    """The CAV's braking energy [J] in an average window of ``window_s`` anywhere in its
    track (all of its braking over the track's duration, times ``window_s``): the
    reference a reaction window is read against, since the CAV also brakes for the signal
    and its queue. None without a track."""
    if track is None or len(track.get("time_s") or ()) < 2:
        return None
    t = track["time_s"]
    duration_s = t[-1] - t[0] + (t[1] - t[0])
    total = braking_energy_j(t, track["speed_mps"], track["accel_mps2"], t[0], float("inf"), params)
    return total * window_s / duration_s


def braking_after_cut_ins_j(track: Mapping | None, cut_ins: Sequence[Mapping],
                            window_s: float = REACTION_WINDOW_S,
                            params: VehicleParams = CAV) -> list[float] | None:
    """Per cut-in (in time order), the CAV's braking energy [J] in its reaction window;
    None without a track (``track``: ``time_s``, ``speed_mps``, ``accel_mps2`` lists, as
    :func:`ecolc_eval.report.trajectory.read_track` returns)."""
    if track is None or not track.get("time_s"):
        return None
    times = sorted(float(c["time_s"]) for c in cut_ins)
    ends = [min(t + window_s, nxt) for t, nxt in zip(times, times[1:] + [float("inf")])]
    return [braking_energy_j(track["time_s"], track["speed_mps"], track["accel_mps2"], t, end, params)
            for t, end in zip(times, ends)]
