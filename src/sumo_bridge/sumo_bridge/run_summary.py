"""The run folder's ``summary.json`` and ``lane_changes.json`` (no rclpy import).

``lane_changes.json`` holds every lane change on the corridor (the truth); an oracle
replay (``ecolc_eval.studies.oracle_replay``) gives a later run a previous run's file to answer
from (:func:`oracle_events`).

When a run ends (the CAV left the segment, end time, a signal or a SUMO error) the
bridge writes one summary. Its keys, in this order:

* the SUMO session's own (:meth:`sumo_bridge.sim.SumoSession.summary`): the CAV's
  energies (road-load, SUMO's models, the fixed segment's), travel time, stops, gaps,
  collisions, SUMO overrides of the commands, lane changes and cut-ins in front;
  ``summary_error`` instead when they could not be read;
* ``bridge``: the bridge's own counts (:class:`BridgeCounts`), clock and CAV mode, wall
  and simulated time;
* the controller's safety interventions and steps per mode, as the bridge received
  them (:class:`sumo_bridge.interventions.InterventionLog`);
* ``gate``: the command gate's rejections, safe-action steps, timeouts and alarms
  (:meth:`sumo_bridge.command_input.CommandInput.summary`);
* ``scenario`` (name, seed), ``driven_by`` (:class:`sumo_bridge.drive_log.DriveLog`),
  ``error`` (None when the run is the one asked for) and ``interrupted``.
"""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import Callable, List, Optional

from ecolc_model.lane_change_truth import TrueLaneChange, lane_changes_from_json, lane_changes_to_json
from sumo_bridge.interventions import InterventionLog


@dataclasses.dataclass
class BridgeCounts:
    """What the bridge counted over a run (also published on ``/diagnostics``)."""

    commands_received: int = 0      # accepted by the command gate
    commands_rejected: int = 0      # refused by the gate (source or bounds checks)
    commands_late: int = 0          # stamped before the step a lockstep bridge awaited
    lockstep_timeouts: int = 0      # steps that advanced without all their answers
    steps: int = 0                  # simulation steps taken
    safe_action_steps: int = 0      # steps with the gate's safe action applied
    ego_states: int = 0             # /ego/state messages published

    def as_dict(self) -> dict:
        return dataclasses.asdict(self)


def close_session(session, run_dir: Path, warn: Callable[[str], None]) -> dict:
    """The session's summary, its lane changes written to ``lane_changes.json`` (the
    truth an oracle replay reads), SUMO closed. A failure of one part is a warning
    (or the summary's ``summary_error``); the others still happen. No session (SUMO
    never started): an empty summary, no file."""
    if session is None:
        return {}
    try:
        summary = session.summary()
    except Exception as exc:  # noqa: BLE001 - the summary must still be written
        summary = {"summary_error": str(exc)}
    try:
        (run_dir / "lane_changes.json").write_text(lane_changes_to_json(session.lane_changes))
    except OSError as exc:   # the summary must still be written and SUMO closed
        warn(f"could not write lane_changes.json: {exc}")
    try:
        session.close()
    except Exception as exc:  # noqa: BLE001
        warn(f"closing SUMO: {exc}")
    return summary


def oracle_events(horizon_s: float, events_file: str) -> Optional[List[TrueLaneChange]]:
    """The true lane changes an oracle bridge (``horizon_s`` > 0) answers from: those of
    ``events_file``, a previous lockstep run's ``lane_changes.json``; None without an
    oracle. ValueError: an oracle without a file, or a file that is not such a list;
    OSError: one that cannot be read."""
    if horizon_s <= 0.0:
        return None
    if not events_file:
        raise ValueError("oracle_horizon_s > 0 needs oracle_events_file (a previous run's "
                         "lane_changes.json; python -m ecolc_eval.studies.oracle_replay makes them)")
    return lane_changes_from_json(Path(events_file).read_text())


def bridge_section(counts: BridgeCounts, params, wall_s: float, sim_time_s: float) -> dict:
    """The summary's ``bridge``: the counts, the modes of ``params``
    (:class:`~sumo_bridge.bridge_params.BridgeParams`), wall and simulated time [s]."""
    return dict(counts.as_dict(), cav_mode=params.cav_mode, clock_mode=params.clock_mode,
                wall_time_s=round(wall_s, 3),
                sim_time_s=sim_time_s,
                sim_seconds_per_wall_second=round(sim_time_s / wall_s, 2) if wall_s > 0 else None)


def run_summary(session_summary: dict, bridge: dict, interventions: InterventionLog, gate: dict,
                scenario_name: str, seed: int, driven_by: dict, error: Optional[str],
                interrupted: bool) -> dict:
    """The whole summary, keys in the order of the module docstring."""
    summary = dict(session_summary)
    summary["bridge"] = bridge
    summary.update(interventions.as_dict())
    summary["gate"] = gate
    summary["scenario"] = {"name": scenario_name, "seed": seed}
    summary["driven_by"] = driven_by
    summary["error"] = error
    summary["interrupted"] = interrupted
    return summary


def write_summary(run_dir: Path, summary: dict) -> Path:
    """``<run_dir>/summary.json`` (numpy scalars as floats); returns its path."""
    path = run_dir / "summary.json"
    path.write_text(json.dumps(summary, indent=2, default=float) + "\n")
    return path
