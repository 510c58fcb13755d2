"""The CAV's own future position, for telling whether a lane change lands in front of it
(no rclpy).

Two readings of where the CAV will be at a time ``t``:

* constant speed (the default of the lane-change prediction): ``x + v (t - t_ego)``;
* the CAV's last plan (:class:`EgoPlan`), as the controller knows it: the accelerations of
  the last ``/ego/accel_cmd`` (``planned_accel_mps2``, step ``plan_dt_s``, the first one
  applied from the command's stamp on), integrated from the measured state with the MPC's
  own Euler kinematics (eqdynamcisspd, eqxstate: ``x_{k+1} = x_k + v_k dt``,
  ``v_{k+1} = max(v_k + a_k dt, 0)``); past the plan's end the speed is held. A braking
  CAV is then found behind an entrant that constant speed would put behind it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence


@dataclass(frozen=True)
class EgoPlan:
    """The accelerations of the CAV's last plan: ``accels_mps2[j]`` applies during
    ``[t_s + j dt_s, t_s + (j + 1) dt_s)``."""
    t_s: float
    dt_s: float
    accels_mps2: tuple

    @classmethod
    def from_command(cls, t_s: float, dt_s: float, accels_mps2: Sequence[float]) -> Optional["EgoPlan"]:
        """A plan from a command's fields; None when it holds nothing usable."""
        acc = tuple(float(a) for a in accels_mps2)
        if not (math.isfinite(t_s) and math.isfinite(dt_s) and dt_s > 0.0 and acc
                and all(math.isfinite(a) for a in acc)):
            return None
        return cls(float(t_s), float(dt_s), acc)


def ego_position_at(position_m: float, speed_mps: float, t_ego_s: float, t_s: float,
                    plan: Optional[EgoPlan] = None) -> float:
    """Front-bumper position at ``t_s`` of the CAV measured at ``position_m``, ``speed_mps``
    at ``t_ego_s`` (module docstring): along ``plan``, or at constant speed without a plan
    (or with one that starts after the measurement)."""
    dt_ahead = t_s - t_ego_s
    if plan is None or not dt_ahead > 0.0 or plan.t_s > t_ego_s + 1e-9:
        return position_m + speed_mps * dt_ahead
    x, v, t = position_m, max(speed_mps, 0.0), t_ego_s
    acc = plan.accels_mps2
    while t < t_s - 1e-9:
        j = int(math.floor((t - plan.t_s) / plan.dt_s + 1e-9))
        t_next = min(plan.t_s + (j + 1) * plan.dt_s, t_s)
        a = acc[j] if j < len(acc) else 0.0
        h = t_next - t
        x += v * h
        v = max(v + a * h, 0.0)
        t = t_next
    return x
