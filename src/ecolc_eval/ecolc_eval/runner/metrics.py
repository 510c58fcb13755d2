"""The per-run evaluation metrics (docs/method.md), picked out of a bridge summary, and the metrics.json document.

The bridge's ``summary.json`` holds most of them (energy, travel time, stops, gaps,
collisions, SUMO interventions, lane changes in front of the CAV); the lane-change
prediction scores, cell-state RMSE and compute time per cycle will join it under the
prefixes of :data:`METRIC_PREFIXES`. Whatever of them a summary has is copied; the whole
summary is kept in the document as well, so nothing is lost for later analysis.
"""
from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path
from typing import Any

#: Evaluation metrics (docs/method.md) by their summary names (units in the names).
METRIC_KEYS = (
    "energy_road_load_J",            # CAV energy, road-load model (the paper's measure)
    "energy_road_load_dissipated_J",  # ... less the kinetic-energy change entry -> exit
    "segment_kinetic_energy_change_J",
    "v_entry_mps",                   # CAV speed at the segment's start and end
    "v_exit_mps",
    "energy_battery_consumed_J",     # CAV energy, SUMO battery device (consumed)
    "energy_battery_J",              # ... net of recuperation
    "energy_mmpevem_J",              # CAV energy, SUMO's MMPEVEM (VW ID.3), net
    "fuel_hbefa4_petrol_g",          # CAV fuel, SUMO's HBEFA4 Euro 6ab petrol car
    "energy_all_road_load_J_per_m",  # every vehicle on the segment while the CAV is on it
    "energy_all_road_load_J",
    "travel_time_s",                 # over the evaluated segment
    "segment_completed",
    "stops",                         # falls below stop_speed_mps (2 m/s) inside the segment
    "min_speed_mps",
    "min_gap_m",
    "min_ttc_s",
    "collisions",
    "cav_collisions",
    "overrides",                     # SUMO interventions on the commanded acceleration
    "commanded_steps",
    "max_override_mps",
    "lane_changes_in_front",         # ground truth
    "cut_ins",
    "safety_interventions",          # runs of filtered / safe-law commands, by cause:
    "safety_interventions_by_cause",
    "controller_mode_steps",
)

#: Metrics still to come (lane-change prediction, state estimation, compute time).
METRIC_PREFIXES = ("lc_prediction_", "rmse_", "compute_time_")

METRICS_FILE = "metrics.json"
LOG_FILE = "run.log"
CONFIG_FILE = "config.json"


def extract_metrics(summary: dict) -> dict:
    """The evaluation metrics (docs/method.md) present in a bridge summary."""
    out = {k: summary[k] for k in METRIC_KEYS if k in summary}
    out.update({k: v for k, v in summary.items() if k.startswith(METRIC_PREFIXES)})
    return out


def metrics_document(*, status: str, config: dict, label: str, config_hash: str,
                     exit_code: int | None, wall_time_s: float, error: str | None = None,
                     summary: dict | None = None, **extra: Any) -> dict:
    """The content of a run's metrics.json (``status`` is ``"ok"`` or ``"failed"``)."""
    summary = summary or {}
    return {
        "status": status,
        "error": error,
        "label": label,
        "config_hash": config_hash,
        "config": config,
        "exit_code": exit_code,
        "wall_time_s": round(float(wall_time_s), 3),
        "metrics": extract_metrics(summary),
        **extra,
        "host": socket.gethostname(),
        "finished_at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "summary": summary,
    }


def write_json_atomic(path: Path, document: dict) -> None:
    """Write JSON so that a reader sees the old file or the whole new one, never a part."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(document, indent=2, default=float) + "\n")
    os.replace(tmp, path)


def read_document(out_dir: Path) -> dict | None:
    """A run folder's metrics.json, or None if it is missing or unreadable."""
    try:
        return json.loads((Path(out_dir) / METRICS_FILE).read_text())
    except (OSError, ValueError):
        return None
