"""Summarize a bag: topics, types, message counts, duration (no rclpy).

    python -m ecolc_bag.inspect runs/demo/bag            # table
    python -m ecolc_bag.inspect runs/demo/bag --json     # machine-readable

Works on complete bags and on bags cut short by a killed recorder (it then says so
and counts what is readable; ``python -m ecolc_bag.recover`` repairs the file).
"""
from __future__ import annotations

import argparse
import json
from typing import Sequence

from ecolc_common.cli import debug_requested, entry_point, print_user_error

from .bag_reader import BagFormatError, BagInfo, BagReader


def describe(path: str) -> dict:
    """The bag's summary as a JSON-ready mapping."""
    info: BagInfo = BagReader(path).info()
    return {
        "path": str(path),
        "files": [str(p) for p in info.paths],
        "complete": info.complete,
        "stop_reason": info.stop_reason,
        "message_count": info.message_count,
        "start_time_ns": info.start_time_ns,
        "end_time_ns": info.end_time_ns,
        "duration_s": info.duration_ns * 1e-9,
        "topics": {
            name: {"type": t.type, "message_count": t.message_count}
            for name, t in sorted(info.topics.items())
        },
    }


def format_description(desc: dict) -> str:
    """A human-readable table of :func:`describe`'s result."""
    lines = [
        f"bag:       {desc['path']}",
        f"files:     {', '.join(desc['files'])}",
        f"complete:  {'yes' if desc['complete'] else 'no (' + desc['stop_reason'] + ')'}",
        f"duration:  {desc['duration_s']:.3f} s",
        f"messages:  {desc['message_count']}",
        "topics:",
    ]
    width = max((len(n) for n in desc["topics"]), default=5)
    type_width = max((len(t["type"]) for t in desc["topics"].values()), default=4)
    for name, topic in desc["topics"].items():
        lines.append(f"  {name:<{width}}  {topic['type']:<{type_width}}  "
                     f"{topic['message_count']:>8d}")
    return "\n".join(lines)


@entry_point
def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="inspect", description="Summarize an MCAP bag.")
    parser.add_argument("bag", help="bag directory or .mcap file")
    parser.add_argument("--json", action="store_true", help="print JSON instead of a table")
    args = parser.parse_args(argv)
    try:
        desc = describe(args.bag)
    except (OSError, BagFormatError) as exc:
        if debug_requested():
            raise
        return print_user_error(exc)
    print(json.dumps(desc, indent=2) if args.json else format_description(desc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
