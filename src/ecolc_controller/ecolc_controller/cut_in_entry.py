"""The entrant of a predicted cut-in as the MPC sees it (no rclpy).

``MpcParams.entrant_model`` selects how the vehicle predicted to enter between the CAV
and its leader constrains the plan:

* ``"paper"`` (the default; the paper's form): from its entry on the entrant moves as the
  predictor says (along the predicted cell speeds) and asks for the whole eqdmin spacing
  ``d_min + h_min v_k + beta sigma`` at once; with ``cut_in_mode`` "replace" it replaces
  the measured leader (:func:`compose_replace`), with "probabilistic" it has rows of its
  own.
* ``"ramped"``: after entry the entrant drives at its own entry speed with a constant
  acceleration ``entrant_accel_mps2`` (up to ``speed_max_mps``, down to a stop), and the
  time-headway part of its spacing ramps up from 0 at the entry to ``h_min`` over
  ``entrant_headway_ramp_s``:

      x_k <= x_e(t_k) - beta sigma_k - d_min - h(t_k) v_k + s3_k,
      h(t) = h_min min(1, (t - t_entry) / T_ramp)

  (:func:`ramped_headway_s`), always as its own soft constraint (slack s3, weight
  probability * w4), whatever ``cut_in_mode`` says: the measured leader keeps its rows,
  it is still there, ahead of the entrant. A driver who has just been cut in on does not
  brake to restore a full headway at the instant of entry; SUMO's entrants arrive at a
  median 22 m and pull away (docs/method.md, "The entrant model", where the ramp and the
  acceleration are fitted on calibration seeds).

Entry times: the entrant is present from the first MPC step at or after its first present
sample (a told entrant carries a sample at its exact entry time); composing it into the
leader on the MPC's own step times (:func:`compose_replace`, when the two trajectories do
not share their samples) keeps the step before the entry on the old leader alone, with no
interpolation between the old leader and the entrant.
"""
from __future__ import annotations

from typing import Optional, Tuple

import numpy as np

from ecolc_controller.mpc_params import MpcParams
from ecolc_controller.mpc_types import compose_cut_in
from ecolc_model.preceding import PrecedingTrajectory

def ramped_headway_s(t_s: np.ndarray, t_entry_s: float, headway_s: float, ramp_s: float) -> np.ndarray:
    """``h(t) = h_min min(1, (t - t_entry) / T_ramp)``, 0 before the entry; the full
    headway at once when ``ramp_s`` is 0."""
    tau = np.asarray(t_s, dtype=float) - t_entry_s
    if ramp_s <= 0.0:
        return np.where(tau >= -1e-9, headway_s, 0.0)
    return headway_s * np.clip(tau / ramp_s, 0.0, 1.0)


def entrant_position_m(t_s: np.ndarray, t_entry_s: float, x_entry_m: float, v_entry_mps: float,
                       accel_mps2: float, speed_max_mps: float) -> np.ndarray:
    """Rear position of an entrant that leaves ``x_entry_m`` at ``t_entry_s`` with speed
    ``v_entry_mps`` and accelerates at ``accel_mps2`` until ``speed_max_mps`` (or, braking,
    until it stops); constant speed when ``accel_mps2`` is 0."""
    tau = np.maximum(np.asarray(t_s, dtype=float) - t_entry_s, 0.0)
    v0 = max(v_entry_mps, 0.0)
    if accel_mps2 == 0.0:
        return x_entry_m + v0 * tau
    v_end = max(speed_max_mps, v0) if accel_mps2 > 0.0 else 0.0
    t_end = (v_end - v0) / accel_mps2
    tr = np.minimum(tau, t_end)
    return x_entry_m + v0 * tr + 0.5 * accel_mps2 * tr ** 2 + v_end * (tau - tr)


def entrant_rows(cut: PrecedingTrajectory, p: MpcParams, t_k: np.ndarray, x_m: np.ndarray,
                 sigma_m: np.ndarray, present: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(entrant rear position, sigma, present, time headway [s]) at the MPC's step times
    ``t_k``, given the paper's on-grid sampling of ``cut`` (``x_m``, ``sigma_m``,
    ``present``): unchanged with the full headway for ``"paper"``; for ``"ramped"`` the
    entrant's own kinematics and the ramped headway (module docstring)."""
    full = np.full(t_k.shape, p.time_headway_min_s)
    if p.entrant_model == "paper" or not np.any(present):
        return x_m, sigma_m, present, full
    pres = cut.present if cut.present is not None else np.ones(cut.t_s.shape, dtype=bool)
    i = int(np.argmax(pres))
    t_e = float(cut.t_s[i])
    x_e = float(cut.position_m[i] - cut.length_m)
    x = entrant_position_m(t_k, t_e, x_e, float(cut.speed_mps[i]), p.entrant_accel_mps2, p.speed_max_mps)
    h = ramped_headway_s(t_k, t_e, p.time_headway_min_s, p.entrant_headway_ramp_s)
    return np.where(present, x, np.nan), sigma_m, present, h


def compose_replace(leader: Optional[PrecedingTrajectory], cut: Optional[PrecedingTrajectory],
                    now_s: float, p: MpcParams) -> Optional[PrecedingTrajectory]:
    """The paper's replacement (``cut_in_mode`` "replace"): :func:`compose_cut_in` when the
    two trajectories share their samples (the predictor's grid); otherwise (a told entrant
    with its own entry sample) the two are sampled on the MPC's step times ``now_s + k dt``
    and the entrant picked where it is present, so no step interpolates across the
    leader change."""
    if leader is None or cut is None or (leader.t_s.shape == cut.t_s.shape
                                         and np.array_equal(leader.t_s, cut.t_s)):
        return compose_cut_in(leader, cut)
    t = now_s + p.dt_s * np.arange(p.horizon_steps + 1)
    xl, vl, sl, pl = leader.sample(t)
    xc, vc, sc, pc = cut.sample(t)
    pc = pc & np.isfinite(xc)
    pick = lambda c, l: np.where(pc, c, l)  # noqa: E731
    return PrecedingTrajectory(t, pick(xc, xl), pick(vc, vl), pick(sc, sl), present=pc | pl)
