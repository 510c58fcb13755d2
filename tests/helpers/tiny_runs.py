"""A short, thin run of the default scenario, and a run's result without its wall times:
what the sweep, worker and loopback tests build and compare."""
from __future__ import annotations

import json

from ecolc_eval.runner.metrics import METRICS_FILE
from ecolc_eval.runner.run_config import RunConfig
from sumo_bridge.scenario import default_scenario_path

#: Few vehicles (400 veh/h/lane over 10 s), stop at 120 s (the CAV is done by ~70 s).
TINY_OVERRIDES = {"simulation.end_s": 120, "demand.window_s": 10}


def tiny(seed: int, controller: str = "krauss", **changes) -> RunConfig:
    """The default scenario at 400 veh/h/lane with :data:`TINY_OVERRIDES`; ``changes``
    replace any field (``volume_vphpl=None, overrides={}``: the default scenario itself)."""
    fields = dict(scenario_path=str(default_scenario_path()), seed=seed, controller=controller,
                  volume_vphpl=400, overrides=TINY_OVERRIDES)
    fields.update(changes)
    return RunConfig(**fields)


def summary_of(out_dir) -> dict:
    """The bridge summary of a run folder without its wall-time figures (the rest is the
    run's result)."""
    summary = json.loads((out_dir / METRICS_FILE).read_text())["summary"]
    bridge = {k: v for k, v in summary.pop("bridge").items()
              if k not in ("wall_time_s", "sim_seconds_per_wall_second")}
    return {**{k: v for k, v in summary.items() if "wall" not in k}, "bridge": bridge}
