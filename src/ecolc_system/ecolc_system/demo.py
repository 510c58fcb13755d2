"""``make demo``: run the shipped default scenario end to end and report.

Runs the node graph in-process in lockstep (see :mod:`ecolc_system.run_graph`),
records every topic to an MCAP bag under ``runs/``, and prints the bag path, the
message count per topic and the run's summary JSON.

    python -m ecolc_system.demo [--scenario FILE] [--controller NAME] [--no-record]
"""
from __future__ import annotations

import argparse
import importlib.util
import json
import sys
from pathlib import Path

from ecolc_system.run_graph import CONTROLLERS, run_scenario
from sumo_bridge.paths import new_run_dir
from sumo_bridge.scenario import default_scenario_path


def default_controller() -> str:
    """The paper's method when the controller package is present, else SUMO's Krauss."""
    return "eco-lc" if importlib.util.find_spec("ecolc_controller.node") else "krauss"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(default_scenario_path()))
    parser.add_argument("--controller", default="auto", choices=("auto",) + CONTROLLERS)
    parser.add_argument("--no-record", action="store_true", help="do not write an MCAP bag")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="scenario override, e.g. --set demand.mpr=0.5 (repeatable)")
    args = parser.parse_args(argv)
    controller = default_controller() if args.controller == "auto" else args.controller

    import yaml
    overrides = {}
    for item in args.set:
        key, _, value = item.partition("=")
        overrides[key] = yaml.safe_load(value)

    scenario_name = Path(args.scenario).stem
    run_dir = new_run_dir(scenario_name, controller)
    print(f"demo: scenario {args.scenario}, controller {controller}, run folder {run_dir}", flush=True)
    result = run_scenario(args.scenario, controller, run_dir, record=not args.no_record,
                          overrides=overrides)
    if result.bag_path is not None:
        print(f"\nbag: {result.bag_path}")
        print("messages per topic:")
        for topic, n in sorted(result.topic_counts.items()):
            print(f"  {topic:28s} {n:7d}")
    print(f"\nsummary ({run_dir / 'summary.json'}):")
    print(json.dumps(result.summary, indent=2, default=float))
    print(f"\nwall time {result.wall_time_s:.1f} s")
    return result.exit_code


if __name__ == "__main__":
    sys.exit(main())
