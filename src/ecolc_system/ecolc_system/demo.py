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

from ecolc_common.cli import UserError, entry_point
from ecolc_system.run_graph import CONTROLLERS, run_scenario
from sumo_bridge.paths import new_run_dir
from sumo_bridge.scenario import ScenarioError, default_scenario_path, load_scenario


def default_controller() -> str:
    """The paper's method when the controller package is present, else SUMO's Krauss."""
    return "eco-lc" if importlib.util.find_spec("ecolc_controller.node") else "krauss"


def parse_sets(items) -> dict:
    """``--set KEY=VALUE`` items to scenario overrides (values read as YAML) and the
    problems of the items that are not of that form."""
    import yaml

    overrides, problems = {}, []
    for item in items:
        key, eq, value = item.partition("=")
        if not eq or not key:
            problems.append(f"--set {item}: expected KEY=VALUE, e.g. demand.mpr=0.5")
            continue
        try:
            overrides[key] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            problems.append(f"--set {item}: value is not valid YAML ({getattr(exc, 'problem', exc)})")
    return overrides, problems


@entry_point
def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(default_scenario_path()))
    parser.add_argument("--controller", default="auto", choices=("auto",) + CONTROLLERS)
    parser.add_argument("--no-record", action="store_true", help="do not write an MCAP bag")
    parser.add_argument("--compare", default="auto",
                        help="also run these controllers (comma-separated) on the same seed and print "
                             "each beside the first (auto: eco-nolc and krauss for eco-lc, krauss for "
                             "the other eco ones; none: no comparison)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="scenario override, e.g. --set demand.mpr=0.5 (repeatable)")
    args = parser.parse_args(argv)
    controller = default_controller() if args.controller == "auto" else args.controller
    others = compared_controllers(args.compare, controller)   # a bad name: one line, before any run

    overrides, problems = parse_sets(args.set)
    try:   # every invalid field as an error line, before anything runs
        load_scenario(args.scenario, overrides)
    except ScenarioError as exc:
        problems += list(exc.problems)
    if problems:
        raise UserError(problems=problems)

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
    print(f"\nwall time {result.wall_time_s:.1f} s", flush=True)
    exit_code = result.exit_code
    for other_controller in others:
        other_dir = new_run_dir(scenario_name, other_controller)
        other = run_scenario(args.scenario, other_controller, other_dir, record=False, overrides=overrides)
        print(f"\n{controller} beside {other_controller} on the same seed ({other_dir / 'summary.json'}):")
        print(side_by_side({controller: result.summary, other_controller: other.summary}))
        exit_code = exit_code or other.exit_code
    if controller == "eco-lc" and args.compare == "auto":
        print("\n(one seed: eco-lc vs eco-nolc is what lane-change prediction adds, eco-lc vs krauss "
              "is mostly the speed control; results/REPORT.md gives both over 100 seed pairs)")
    return exit_code


def compared_controllers(compare: str, controller: str) -> list:
    """The controllers ``--compare`` names (see its help)."""
    if compare == "auto":
        if controller == "eco-lc":
            return ["eco-nolc", "krauss"]
        return ["krauss"] if controller.startswith("eco") else []
    if compare == "none":
        return []
    names = [c.strip() for c in compare.split(",") if c.strip()]
    bad = [c for c in names if c not in CONTROLLERS]
    if bad:
        raise UserError(f"--compare: unknown controller(s) {', '.join(bad)}; choose from {', '.join(CONTROLLERS)}")
    return names


#: (summary key, label, scale, format) of the side-by-side table.
_ROWS = (("energy_road_load_J", "CAV energy, road-load model [kJ]", 1e-3, "{:.1f}"),
         ("energy_road_load_dissipated_J", "... less kinetic-energy change [kJ]", 1e-3, "{:.1f}"),
         ("v_entry_mps", "speed at segment entry [m/s]", 1.0, "{:.2f}"),
         ("v_exit_mps", "speed at segment exit [m/s]", 1.0, "{:.2f}"),
         ("energy_battery_consumed_J", "CAV energy, SUMO battery [kJ]", 1e-3, "{:.1f}"),
         ("travel_time_s", "travel time over 700 m [s]", 1.0, "{:.1f}"),
         ("stops", "stops", 1, "{:d}"),
         ("min_speed_mps", "minimum speed [m/s]", 1.0, "{:.2f}"),
         ("safety_interventions", "safety interventions", 1, "{:d}"),
         ("min_gap_m", "minimum gap [m]", 1.0, "{:.2f}"),
         ("min_ttc_s", "minimum time to collision [s]", 1.0, "{:.2f}"),
         ("collisions", "collisions", 1, "{:d}"),
         ("overrides", "SUMO overrides of the command", 1, "{:d}"),
         ("lane_changes_in_front", "lane changes in front of the CAV", 1, "{:d}"))


def side_by_side(summaries: dict) -> str:
    """A text table of the main metrics of several runs, plus the change of the first vs the others."""
    names = list(summaries)
    lines = [f"  {'':36s}" + "".join(f"{n:>12s}" for n in names) + (f"{'change':>10s}" if len(names) == 2 else "")]
    for key, label, scale, fmt in _ROWS:
        values = [summaries[n].get(key) for n in names]
        cells = []
        for v in values:
            if v is None:
                cells.append(f"{'-':>12s}")
            else:
                x = v * scale if not isinstance(v, int) else v
                cells.append(f"{fmt.format(x):>12s}")
        change = ""
        if len(names) == 2 and all(isinstance(v, (int, float)) for v in values) and values[1]:
            change = f"{100.0 * (values[0] - values[1]) / values[1]:+9.1f}%"
        lines.append(f"  {label:36s}" + "".join(cells) + f"{change:>10s}")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
