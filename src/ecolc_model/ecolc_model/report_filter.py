"""Validation of received V2V reports before they reach the UKF (no rclpy import).

Every report is checked in this order; the first failed check names the reason it
is dropped, and the reason is counted (the node publishes the counts on
``/diagnostics``). Nothing that fails a check is ever fed to the filter.

=====================  ==========================================================
reason                 rule
=====================  ==========================================================
``nonfinite``          position, speed, acceleration or stamp is NaN or inf
``lane_out_of_range``  lane index not in [0, n_lanes)
``outside_corridor``   position not in [0, corridor_length_m]
``speed_out_of_range`` speed < 0 or > ``speed_max_mps``
``accel_out_of_range`` |acceleration| > ``accel_abs_max_mps2``
``future_stamp``       stamp later than now + ``future_tolerance_s``
``stale``              stamp older than now - ``max_age_s``
``duplicate``          same vehicle and same stamp as a report already accepted
``out_of_order``       stamp older than the newest accepted report of that vehicle
``implausible_jump``   position moved further than the reported speeds allow, or
                       speed changed faster than ``accel_abs_max_mps2`` allows
=====================  ==========================================================

A report whose own state is good but whose leader part (gap, leader speed) is not
finite, negative or absurd keeps its own state and loses the leader part
(counted as ``leader_dropped``).
"""
from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass

from ecolc_model.reports import VehicleReport


@dataclass(frozen=True)
class ReportLimits:
    """Physical and timing limits of :class:`ReportFilter` (SI units)."""
    corridor_length_m: float
    n_lanes: int
    speed_max_mps: float = 25.0         # 15 m/s limit + margin for speeding drivers
    accel_abs_max_mps2: float = 10.0    # beyond any car's braking ability (~9 m/s^2)
    gap_max_m: float = 500.0            # longer than any sensor range
    max_age_s: float = 1.5              # three estimator periods of 0.5 s
    future_tolerance_s: float = 0.05    # clock skew allowed
    jump_margin_m: float = 5.0          # slack over the speed-bound displacement
    speed_jump_margin_mps: float = 1.0  # slack over the acceleration-bound speed change
    forget_after_s: float = 30.0        # per-vehicle history kept this long


@dataclass
class _Track:
    stamp_s: float
    position_m: float
    speed_mps: float


class ReportFilter:
    """Drop bad V2V reports, count why, and turn the good ones into ``VehicleReport``."""

    def __init__(self, limits: ReportLimits):
        self.limits = limits
        self.rejected: Counter[str] = Counter()   # cumulative counts per reason
        self._tracks: dict[str, _Track] = {}

    def filter(self, reports, now_s: float) -> tuple[list[VehicleReport], Counter]:
        """Validate ``reports`` (:class:`~ecolc_model.reports.V2VReport`) received at ``now_s``.

        Returns the accepted reports and this call's rejection counts.
        """
        batch: Counter[str] = Counter()
        accepted: list[VehicleReport] = []
        for report in reports:
            reason = self._check(report, now_s)
            if reason is not None:
                batch[reason] += 1
                continue
            leader_ok = self._leader_ok(report)
            if report.has_leader and not leader_ok:
                batch["leader_dropped"] += 1
            self._tracks[report.vehicle_id] = _Track(report.stamp_s, report.position_m, report.speed_mps)
            accepted.append(VehicleReport(
                vehicle_id=report.vehicle_id, lane=int(report.lane),
                position_m=float(report.position_m), speed_mps=float(report.speed_mps),
                has_leader=leader_ok,
                gap_m=float(report.gap_m) if leader_ok else math.nan,
                leader_speed_mps=float(report.leader_speed_mps) if leader_ok else math.nan,
                leader_dropped=bool(report.has_leader) and not leader_ok))
        self._forget(now_s)
        self.rejected.update(batch)
        return accepted, batch

    def _check(self, r, now_s: float) -> str | None:
        lim = self.limits
        if not all(math.isfinite(x) for x in (r.position_m, r.speed_mps, r.accel_mps2, r.stamp_s)):
            return "nonfinite"
        if not 0 <= r.lane < lim.n_lanes:
            return "lane_out_of_range"
        if not 0.0 <= r.position_m <= lim.corridor_length_m:
            return "outside_corridor"
        if not 0.0 <= r.speed_mps <= lim.speed_max_mps:
            return "speed_out_of_range"
        if abs(r.accel_mps2) > lim.accel_abs_max_mps2:
            return "accel_out_of_range"
        if r.stamp_s > now_s + lim.future_tolerance_s:
            return "future_stamp"
        if r.stamp_s < now_s - lim.max_age_s:
            return "stale"
        track = self._tracks.get(r.vehicle_id)
        if track is not None:
            if r.stamp_s == track.stamp_s:
                return "duplicate"
            if r.stamp_s < track.stamp_s:
                return "out_of_order"
            dt_s = r.stamp_s - track.stamp_s
            # Largest forward / backward displacement the two reported speeds allow.
            v_bound = max(track.speed_mps, r.speed_mps) + lim.accel_abs_max_mps2 * dt_s
            moved_m = r.position_m - track.position_m
            if moved_m > v_bound * dt_s + lim.jump_margin_m or moved_m < -lim.jump_margin_m:
                return "implausible_jump"
            if abs(r.speed_mps - track.speed_mps) > lim.accel_abs_max_mps2 * dt_s + lim.speed_jump_margin_mps:
                return "implausible_jump"
        return None

    def _leader_ok(self, r) -> bool:
        return (bool(r.has_leader) and math.isfinite(r.gap_m) and math.isfinite(r.leader_speed_mps)
                and 0.0 <= r.gap_m <= self.limits.gap_max_m
                and 0.0 <= r.leader_speed_mps <= self.limits.speed_max_mps)

    def _forget(self, now_s: float) -> None:
        horizon = now_s - self.limits.forget_after_s
        for vid in [v for v, t in self._tracks.items() if t.stamp_s < horizon]:
            del self._tracks[vid]

    @property
    def n_tracked(self) -> int:
        return len(self._tracks)
