"""Signal part of the MPC: which green to aim for, v_optimal and t_green/t_red.

Paper, "Optimal control", eqspdspat and eqdsig:

* the *critical time* is the latest time the CAV can arrive at the stop line in the
  earliest green it can still reach; with the distance left it gives the lower speed
  bound ``v_optimal = (d_signal - d(t0)) / (t_critical - t0)`` (eqspdspat);
* ``d(t_green) <= d_signal <= d(t_red)`` (eqdsig) with t_green / t_red the start of that
  green and the start of the red (here: of the yellow, which may not be crossed) after it;
* in the last cell before the line while green, v_optimal rises uniformly to v0;
* our addition, the *arrival target*: be past the line when the queue in front of the
  CAV has cleared it in that green (:mod:`queue_arrival`; green onset without a queue),
  or when free-flow driving would get there, if later, plus a buffer, or at the minimum
  spacing behind the predicted leader then; it enters the objective as a soft penalty
  (``MpcParams.arrival_target``).  While that moment is ahead the plan also knows its
  *glide speed*, the average speed that reaches the line just then: kinetic energy
  beyond it would be braked away at the queue (see ``MpcProblem``).

Reachability is judged in the MPC's own discrete model (eqdynamcisspd, eqxstate) with
the position after the horizon extrapolated at the terminal speed, which is how the
constraints of :mod:`mpc` evaluate d(t) beyond the horizon.  Yellow counts as "may not
cross" (docs/method.md); unknown times count as red.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Tuple

import numpy as np

from .mpc_params import MpcParams
from .queue_arrival import queue_clear_time_s
from ecolc_model.preceding import PrecedingTrajectory
from ecolc_model.signal import GREEN, SpatInfo

__all__ = ["SignalConstraints", "green_windows", "extreme_positions", "plan_signal",
           "free_flow_arrival_s"]

_LINE_TOL_M = 0.05  # closest the front bumper may be asked to stop to the line


@dataclass(frozen=True)
class SignalConstraints:
    """The signal constraints of one solve (regime "spat")."""

    status: str  # "target_green" | "no_green_known" | "unavoidable"
    t_green_s: Optional[float]  # d(t_green) <= d_signal - margin (None: already green)
    t_red_s: Optional[float]  # d(t_red) >= d_signal + margin (None: no pass required)
    v_optimal_mps: float  # eqspdspat bound before the feasibility cap
    ramp_up: bool
    v_lower_mps: np.ndarray  # per step k = 1..N, the bound actually applied
    stop_position_m: float = float("nan")  # d(t_green) must stay <= this
    reason: str = ""
    # arrival target (our addition, see MpcParams.arrival_target): be at
    # arrival_position_m by arrival_time_s; None = no target
    arrival_time_s: Optional[float] = None
    arrival_position_m: float = float("nan")
    # the queue-aware green onset (>= the green's start) and the glide speed toward it;
    # None = no queue or green already usable
    queue_clear_s: Optional[float] = None
    glide_speed_mps: Optional[float] = None


def green_windows(spat: SpatInfo, after_s: float) -> List[Tuple[float, float]]:
    """Merged green intervals [start, end) of the plan that end after ``after_s``."""
    wins: List[Tuple[float, float]] = []
    for ph in sorted(spat.phases, key=lambda p: p.start_s):
        if ph.state != GREEN or ph.end_s <= ph.start_s:
            continue
        if wins and ph.start_s <= wins[-1][1] + 1e-9:
            wins[-1] = (wins[-1][0], max(wins[-1][1], ph.end_s))
        else:
            wins.append((ph.start_s, ph.end_s))
    return [w for w in wins if w[1] > after_s]


def _position_at(tau_s: float, x: np.ndarray, v: np.ndarray, dt_s: float) -> float:
    """d(t0 + tau) of a discrete plan (piecewise-constant speed, extrapolated at v_N)."""
    n = x.size - 1
    k = int(min(max(np.floor(tau_s / dt_s), 0), n))
    return float(x[k] + v[k] * (tau_s - k * dt_s))


def extreme_positions(x0_m: float, v0_mps: float, p: MpcParams) -> Tuple[np.ndarray, ...]:
    """(x_max, v_max, x_min, v_min) over k = 0..N: full acceleration / full braking."""
    n, dt = p.horizon_steps, p.dt_s
    k = np.arange(n + 1)
    v_hi = np.minimum(v0_mps + p.accel_max_mps2 * dt * k, max(p.speed_max_mps, v0_mps))
    v_lo = np.maximum(v0_mps + p.accel_min_mps2 * dt * k, 0.0)
    x_hi = x0_m + dt * np.concatenate(([0.0], np.cumsum(v_hi[:-1])))
    x_lo = x0_m + dt * np.concatenate(([0.0], np.cumsum(v_lo[:-1])))
    return x_hi, v_hi, x_lo, v_lo


def _leader_clears(leader: Optional[PrecedingTrajectory], t_s: float, line_m: float,
                   p: MpcParams) -> bool:
    """False when the predicted leader is still before the line (+ gap floor) at t_s.

    Beyond the prediction's time span the leader is extrapolated at its last speed
    (as everywhere in the MPC), so a leader predicted to stand still blocks the green;
    the next re-plan, with a moving leader, picks the green again.  This keeps the hard
    eqdsig row consistent with the hard gap floor.
    """
    if leader is None:
        return True
    x, _, _, present = leader.sample(np.array([t_s]))
    if not present[0] or not np.isfinite(x[0]):
        return True
    return bool(x[0] - p.gap_floor_m >= line_m)


def free_flow_arrival_s(t0_s: float, x0_m: float, v0_mps: float, target_m: float,
                        p: MpcParams) -> float:
    """Time at which the free-flow profile (speed min(v0, v + r t), the ramp-up rate r)
    reaches ``target_m`` from (x0, v0)."""
    dist = target_m - x0_m
    if dist <= 0.0:
        return t0_s
    v, vmax, r = max(v0_mps, 0.0), p.speed_max_mps, p.ramp_up_rate_mps2
    if v >= vmax:
        return t0_s + dist / max(v, 1e-6)
    t_ramp = (vmax - v) / r
    d_ramp = v * t_ramp + 0.5 * r * t_ramp ** 2
    if dist <= d_ramp:
        return t0_s + (-v + np.sqrt(v * v + 2.0 * r * dist)) / r
    return t0_s + t_ramp + (dist - d_ramp) / vmax


def _arrival_target(t0_s, x0_m, v0_mps, green_start_s, t_late_s, d_pass_m, leader, p):
    """(time, position) of the arrival target: past the line at the start of the green
    (or as soon as free-flow driving gets there) plus a buffer, unless the predicted
    leader is in the way, then at the minimum spacing behind it."""
    if not p.arrival_target:
        return None, float("nan")
    t_free = free_flow_arrival_s(t0_s, x0_m, v0_mps, d_pass_m, p)
    t_arr = min(max(green_start_s, t_free) + p.arrival_buffer_s, t_late_s)
    x_arr = d_pass_m
    if leader is not None:
        xp, vp, sp, present = leader.sample(np.array([t_arr]))
        if present[0] and np.isfinite(xp[0]):
            x_arr = min(x_arr, float(xp[0] - p.confidence_beta * max(sp[0], 0.0) - p.gap_min_m
                                     - p.time_headway_min_s * max(vp[0], 0.0)))
    return t_arr, x_arr


def plan_signal(t0_s: float, x0_m: float, v0_mps: float, spat: SpatInfo,
                leader: Optional[PrecedingTrajectory], p: MpcParams,
                ramp_up: Optional[bool] = None, vehicles_ahead: float = 0.0,
                skip_greens: int = 0) -> SignalConstraints:
    """Choose the earliest reachable green and the signal constraints (eqspdspat, eqdsig).

    ``skip_greens`` passes over that many reachable greens (the MPC's second try when the
    first one turned out infeasible, e.g. behind a leader it must keep its safe set to)."""
    n, dt = p.horizon_steps, p.dt_s
    line = spat.stop_line_m
    d_stop = line - p.stop_line_margin_m
    d_pass = line + p.stop_line_margin_m
    x_hi, v_hi, x_lo, v_lo = extreme_positions(x0_m, v0_mps, p)
    t_k = dt * np.arange(1, n + 1)
    cap = np.minimum(p.speed_max_mps, max(v0_mps, 0.0) + p.ramp_up_rate_mps2 * t_k)

    for start, end in green_windows(spat, t0_s):
        # latest arrival: green end - margin, or the green end itself when only that
        # is reachable (better than a dilemma at the end of the green)
        t_late = None
        for cand in (end - p.green_end_margin_s, end):
            if cand > t0_s and _position_at(cand - t0_s, x_hi, v_hi, dt) >= d_pass:
                t_late = cand
                break
        if t_late is None:
            continue  # cannot reach the line before this green ends
        if not _leader_clears(leader, t_late, d_pass, p):
            continue  # the predicted leader still blocks the line then
        if skip_greens > 0:
            skip_greens -= 1
            continue
        d_stop_eff = d_stop
        if start > t0_s:
            x_brake = _position_at(start - t0_s, x_lo, v_lo, dt)
            if x_brake > line - _LINE_TOL_M:
                return SignalConstraints("unavoidable", start, end, 0.0, False, np.zeros(n),
                                  reason="cannot stop before the line before the green starts")
            # already inside the margin: stopping where full braking ends is enough
            d_stop_eff = max(d_stop, min(x_brake + 0.01, line - _LINE_TOL_M))
        v_opt = float(np.clip((d_pass - x0_m) / (t_late - t0_s), 0.0, p.speed_max_mps))
        green_now = start <= t0_s
        if ramp_up is None:
            ramp = green_now and (line - x0_m) <= p.last_cell_length_m
        else:
            ramp = bool(ramp_up) and green_now
        base = v_opt + (p.ramp_up_rate_mps2 * t_k if ramp else 0.0)
        v_low = np.minimum(base, cap)
        t_clear = min(queue_clear_time_s(start, vehicles_ahead if p.queue_aware_arrival else 0.0),
                      t_late)
        t_arr, x_arr = _arrival_target(t0_s, x0_m, v0_mps, max(t_clear, t0_s), t_late,
                                       d_pass, leader, p)
        glide = None
        if p.queue_aware_arrival and t_arr is not None and t_clear > t0_s and t_arr > t0_s:
            glide = float(min(max((d_pass - x0_m) / (t_arr - t0_s), 0.0), p.speed_max_mps))
        return SignalConstraints("target_green", None if green_now else start, t_late, v_opt,
                          ramp, v_low, d_stop_eff, "", t_arr, x_arr,
                          t_clear if t_clear > start else None, glide)

    # no reachable green among the known intervals: do not cross until they end
    known_end = max([ph.end_s for ph in spat.phases] + [t0_s])
    t_hold = max(known_end, t0_s + p.horizon_s)
    x_brake = _position_at(t_hold - t0_s, x_lo, v_lo, dt)
    if x_brake > line - _LINE_TOL_M:
        return SignalConstraints("unavoidable", t_hold, None, 0.0, False, np.zeros(n),
                          reason="no reachable green and cannot stop before the line")
    return SignalConstraints("no_green_known", t_hold, None, 0.0, False, np.zeros(n),
                      max(d_stop, min(x_brake + 0.01, line - _LINE_TOL_M)),
                      "no reachable green in the known phases: stop before the line")
