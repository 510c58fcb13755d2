"""The predicted trajectory of the vehicle the CAV follows (no rclpy): one type for the
predictor's output (measured leader, predicted cut-in) and the controller's input.

Conventions: SI units, absolute ROS times in seconds, positions in metres along the
corridor. A preceding-vehicle position is where the bumper-to-bumper gap ends, i.e. the
leader's *rear* bumper: ``gap = position_m - length_m - ego_position_m``; leave
``length_m = 0`` when the positions already are rear bumpers (the predictor's), set it
to the leader length when they are front bumpers (SUMO's convention).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Tuple

import numpy as np

__all__ = ["SOURCE_NONE", "SOURCE_MEASURED_LEADER", "SOURCE_PREDICTED_CUT_IN", "PrecedingTrajectory"]

#: Per-sample source codes (the values of ``ecolc_msgs/PrecedingTrajectory``).
SOURCE_NONE, SOURCE_MEASURED_LEADER, SOURCE_PREDICTED_CUT_IN = 0, 1, 2


@dataclass(frozen=True)
class PrecedingTrajectory:
    """Predicted trajectory of the vehicle to follow (measured leader or cut-in).

    Arrays of equal length, ``t_s`` increasing.  ``present`` (optional, bool per
    sample) marks samples where there is a preceding vehicle at all; outside the
    sampled times the trajectory is extrapolated at its end speed (sigma held).
    ``source`` (optional, ``SOURCE_*`` per sample, as ``ecolc_msgs/PrecedingTrajectory``)
    says which vehicle a sample is; given without ``present``, ``present`` is
    ``source != SOURCE_NONE``.
    """

    t_s: np.ndarray
    position_m: np.ndarray
    speed_mps: np.ndarray
    sigma_m: np.ndarray
    present: Optional[np.ndarray] = None
    length_m: float = 0.0
    source: Optional[np.ndarray] = None

    @classmethod
    def from_sources(cls, t_s, position_m, speed_mps, sigma_m, source) -> "PrecedingTrajectory":
        """Samples with a ``SOURCE_*`` each (rear-bumper positions, NaN where no vehicle)."""
        return cls(t_s, position_m, speed_mps, sigma_m, source=source)

    def __post_init__(self) -> None:
        for name in ("t_s", "position_m", "speed_mps", "sigma_m"):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float).ravel())
        n = self.t_s.size
        if n == 0:
            raise ValueError("empty preceding trajectory")
        for name in ("position_m", "speed_mps", "sigma_m"):
            if getattr(self, name).size != n:
                raise ValueError(f"{name} has {getattr(self, name).size} samples, t_s has {n}")
        if self.source is not None:
            src = np.asarray(self.source, dtype=np.uint8).ravel()
            if src.size != n:
                raise ValueError("source has the wrong length")
            object.__setattr__(self, "source", src)
            if self.present is None:
                object.__setattr__(self, "present", src != SOURCE_NONE)
        if self.present is not None:
            pres = np.asarray(self.present, dtype=bool).ravel()
            if pres.size != n:
                raise ValueError("present has the wrong length")
            object.__setattr__(self, "present", pres)

    def is_finite(self) -> bool:
        mask = self.present if self.present is not None else slice(None)
        return bool(np.all(np.isfinite(self.t_s))
                    and np.all(np.isfinite(self.position_m[mask]))
                    and np.all(np.isfinite(self.speed_mps[mask]))
                    and np.all(np.isfinite(self.sigma_m[mask]))
                    and math.isfinite(self.length_m))

    def sample(self, t_s: np.ndarray) -> Tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(rear position, speed, sigma, present) at times ``t_s``.

        Linear interpolation inside the samples; before the first sample the first
        state is moved back at its speed, after the last one forward at the last
        speed; sigma is held at the nearest end.  A step where the nearest-earlier
        sample is not ``present`` has no leader.
        """
        t = np.asarray(t_s, dtype=float)
        ts, pos, spd, sig = self.t_s, self.position_m - self.length_m, self.speed_mps, self.sigma_m
        if self.present is not None and not np.all(self.present):
            keep = self.present
            idx = np.clip(np.searchsorted(ts, t, side="right") - 1, 0, ts.size - 1)
            present = keep[idx]
            if not np.any(keep):
                nan = np.full(t.shape, np.nan)
                return nan, nan, nan, present
            ts, pos, spd, sig = ts[keep], pos[keep], spd[keep], sig[keep]
        else:
            present = np.ones(t.shape, dtype=bool)
        x = np.interp(t, ts, pos)
        v = np.interp(t, ts, spd)
        s = np.interp(t, ts, sig)
        after = t > ts[-1]
        x = np.where(after, pos[-1] + spd[-1] * (t - ts[-1]), x)
        before = t < ts[0]
        x = np.where(before, pos[0] + spd[0] * (t - ts[0]), x)
        return x, v, s, present
