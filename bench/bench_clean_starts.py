#!/usr/bin/env python3
"""Graph detection over 50 clean starts: alarms raised by the bound sources joining.

Starts the bound sources of a clean graph (``sumo_bridge`` on ``/v2v``,
``ecolc_controller`` on ``/ego/accel_cmd``, one child process) ``--starts`` times and
polls their publishers every millisecond while each joins, through the same
``SourceGate`` the bridge, estimator and predictor use (``tests/helpers/clean_starts.py``).
Prints the alarms (target 0) beside the reference of the same run: the polls that
listed a publisher still without a name (``_NODE_NAME_UNKNOWN_``), each of which the
graph check raised as an alarm before it told discovery placeholders apart.

    python bench/bench_clean_starts.py [--starts 50] [--no-save]
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from _util import machine, machine_line, write_section  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--starts", type=int, default=50)
    parser.add_argument("--no-save", action="store_true")
    args = parser.parse_args()
    from ecolc_system.domain_lease import lease_domain
    from helpers.clean_starts import watch_starts

    info = machine()
    print(machine_line(info))
    wall = time.monotonic()
    with lease_domain(hint=67) as lease:
        result = watch_starts(args.starts, lease.domain_id)
    result["wall_s"] = round(time.monotonic() - wall, 1)
    print(f"clean starts: {result['starts']}, alarms: {result['alarms']} (target 0); "
          f"reference, polls listing a nameless publisher: {result['unknown_listings']} of {result['polls']}; "
          f"{result['wall_s']} s")
    if not args.no_save:
        write_section("bench_clean_starts", {"machine": info, **result})
    return 0 if result["alarms"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
