"""``tools/launch``: the venv's stand-in for ``ros2 launch`` (PyPI has no launch).

    tools/launch [launch/ecolc.launch.yaml] [name:=value ...] [--dry-run] [--debug]

Reads the launch file with :mod:`ecolc_system.launch_file` and starts each node as its
own process, ``tools/run <pkg> <exec> --ros-args -r __node:=<name> --params-file ...
-p ...`` (the arguments ``ros2 launch`` would give it), all on the caller's
``ROS_DOMAIN_ID``. The nodes marked ``on_exit: shutdown`` (the bridge) start last, once
every other node is in the ROS graph (a node still importing its packages on a busy
machine would miss the first steps); ``ros2 launch`` has only the bridge's
``start_delay_s`` for that. Every output line is prefixed with ``[<node name>]``. When a node
marked ``on_exit: shutdown`` ends (the bridge, once the CAV has left the segment),
or on Ctrl-C / SIGTERM, the others get SIGINT (the recorder closes its bag), then
SIGTERM and SIGKILL if they do not end; the exit status is that node's.

Beyond ``ros2 launch``, for by-hand runs that must match the in-process ones: an empty
``run_dir`` becomes ``runs/<UTC time>-<scenario>-<cav_mode>`` here, so that the bridge and
the recorder (``bag`` empty: ``<run_dir>/bag``) write into one folder, and with a
``scenario`` given but no ``map_stop_line_m``, the map's stop line is that scenario's
signal. Before anything starts, the predictor's and the controller's ``horizon_s``
must agree (:func:`~ecolc_system.launch_file.check_horizon`), and every value is
checked as the nodes would check it (:func:`launch_problems`: each node's schema, its
key file, the bridge's scenario and overrides): a mistake is one ``error:`` line per
problem and exit status 2, and no node is started. ``--dry-run`` checks the same and
prints each node's command line quoted for bash.
"""
from __future__ import annotations

import argparse
import math
import shlex
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

from ecolc_common.cli import UserError, entry_point
from ecolc_system.launch_file import LAUNCH_FILE, check_horizon, load_launch, resolved_params

ROOT = Path(__file__).resolve().parents[3]
TOOLS_RUN = ROOT / "tools" / "run"


def parse_args(argv):
    parser = argparse.ArgumentParser(prog="tools/launch", description="Start the nodes of a ROS 2 YAML launch file.")
    parser.add_argument("items", nargs="*", metavar="[FILE] name:=value",
                        help="launch file (default launch/ecolc.launch.yaml), then its arguments")
    parser.add_argument("--dry-run", action="store_true", help="print the node commands, start nothing")
    parser.add_argument("--stop-timeout", type=float, default=15.0, help="seconds a node gets to end on SIGINT")
    parser.add_argument("--start-timeout", type=float, default=300.0,
                        help="seconds the nodes get to appear before the bridge starts")
    args = parser.parse_args(argv)
    path, launch_args, problems = None, {}, []
    for i, item in enumerate(args.items):
        name, sep, value = item.partition(":=")
        if sep and name:
            launch_args[name] = value
        elif i == 0:
            path = item
        else:
            problems.append(f"{item}: expected name:=value")
    if problems:
        raise UserError(problems=problems)
    return Path(path or LAUNCH_FILE), launch_args, args


def launch_problems(desc) -> list[str]:
    """What the nodes of ``desc`` would refuse at start, found before any starts:
    values outside their schema or names not in it (``config/schema``), a key file
    that does not load, the bridge's scenario with its overrides."""
    from ecolc_common.msg_auth import KeyFileError, load_key
    from ecolc_common.param_check import load_schemas, unknown_name_problems, value_problems

    schemas = load_schemas()
    problems: list[str] = []
    for node in desc.nodes:
        params = resolved_params(node)
        schema = schemas.get(node.name)
        if schema:
            problems += unknown_name_problems(node.name, params, schema)
            problems += value_problems(node.name, {k: v for k, v in params.items() if k in schema}, schema)
        key_file = params.get("auth_key_file")
        if isinstance(key_file, str) and key_file:
            try:
                load_key(key_file)
            except KeyFileError as exc:
                problems.append(f"{node.name}.auth_key_file: {exc}")
        if node.name == "sumo_bridge" and not problems:
            problems += _scenario_problems(params)
    return _one_line_per_argument(problems, [n.name for n in desc.nodes])


def _one_line_per_argument(problems: list[str], names: list[str]) -> list[str]:
    """``a.x: why`` and ``b.x: why`` (one launch argument given to two nodes) become
    ``a, b: x: why``."""
    grouped: dict[str, list[str]] = {}
    for text in problems:
        node, dot, rest = text.partition(".")
        if dot and node in names:
            grouped.setdefault(rest, []).append(node)
        else:
            grouped.setdefault(text, [])
    return [f"{', '.join(nodes)}: {rest}" if nodes else rest for rest, nodes in grouped.items()]


def _scenario_problems(params: dict) -> list[str]:
    from sumo_bridge.scenario import ScenarioError, load_scenario, parse_override_items

    try:
        load_scenario(params.get("scenario") or None, overrides=parse_override_items(params.get("overrides") or []))
    except ScenarioError as exc:
        return list(exc.problems)
    return []


def complete_args(path: Path, given: dict) -> dict:
    """The by-hand conveniences of the module docstring (run folder, bag, map stop line)."""
    declared = load_launch(path, {}).args
    args = dict(given)
    if "run_dir" in declared and not args.get("run_dir", declared["run_dir"]):
        from sumo_bridge.paths import new_run_dir

        scenario = args.get("scenario", declared.get("scenario", "")) or "default"
        args["run_dir"] = str(new_run_dir(Path(scenario).stem, args.get("cav_mode", declared.get("cav_mode", ""))))
    if "bag" in declared and not args.get("bag", declared["bag"]) and "run_dir" in args:
        args["bag"] = str(Path(args["run_dir"]) / "bag")
    if "map_stop_line_m" in declared and "map_stop_line_m" not in args and args.get("scenario"):
        from ecolc_system.run_graph import map_stop_line_m

        stop_line = map_stop_line_m(args["scenario"])
        args["map_stop_line_m"] = ".nan" if math.isnan(stop_line) else repr(stop_line)
    return args


class _Prefixer(threading.Thread):
    def __init__(self, name: str, stream):
        super().__init__(daemon=True)
        self.name_, self.stream = name, stream

    def run(self) -> None:
        for line in iter(self.stream.readline, b""):
            sys.stdout.write(f"[{self.name_}] {line.decode(errors='replace')}")
            sys.stdout.flush()


def wait_for_nodes(names, procs: dict, timeout_s: float) -> bool:
    """Wait until every node of ``names`` is in the ROS graph (this process's
    ``ROS_DOMAIN_ID``); False when one of ``procs`` ended first or on timeout."""
    import rclpy

    context = rclpy.Context()
    rclpy.init(context=context)
    probe = rclpy.create_node("_ecolc_launch_probe", context=context)   # hidden: leading underscore
    try:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            seen = {name for name, _ in probe.get_node_names_and_namespaces()}
            if set(names) <= seen:
                return True
            if any(p.poll() is not None for p in procs.values()):
                return False
            time.sleep(0.2)
        return False
    finally:
        probe.destroy_node()
        context.try_shutdown()


def _stop(procs: dict, timeout_s: float) -> None:
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        alive = [p for p in procs.values() if p.poll() is None]
        if not alive:
            return
        for p in alive:
            p.send_signal(sig)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and any(p.poll() is None for p in alive):
            time.sleep(0.1)


@entry_point
def main(argv=None) -> int:
    path, given, opts = parse_args(sys.argv[1:] if argv is None else argv)
    desc = load_launch(path, complete_args(path, given))
    problems = launch_problems(desc)
    if problems:
        raise UserError(problems=problems)
    params = {node.name: resolved_params(node) for node in desc.nodes}
    check_horizon([(name, p["horizon_s"]) for name, p in params.items() if "horizon_s" in p], str(desc.path))
    commands = {node.name: [str(TOOLS_RUN), node.pkg, node.exec, *node.ros_arguments()] for node in desc.nodes}
    if opts.dry_run:
        for name, cmd in commands.items():
            print(f"# {name}\n{shlex.join(cmd)}")
        return 0
    stop = threading.Event()
    for signum in (signal.SIGINT, signal.SIGTERM):
        signal.signal(signum, lambda *_: stop.set())
    procs, prefixers = {}, []

    def start(node) -> None:
        proc = subprocess.Popen(commands[node.name], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                start_new_session=True)   # our SIGINT reaches them through _stop only
        procs[node.name] = proc
        prefixers.append(_Prefixer(node.name, proc.stdout))
        prefixers[-1].start()
        print(f"[launch] started {node.name} (pid {proc.pid})", flush=True)

    first = [n for n in desc.nodes if not n.shutdown_on_exit]
    for node in first:
        start(node)
    if first and not wait_for_nodes([n.name for n in first], procs, opts.start_timeout):
        print(f"[launch] not every node came up within {opts.start_timeout:.0f} s (or one ended): stopping",
              file=sys.stderr, flush=True)
        _stop(procs, opts.stop_timeout)
        return 1
    for node in desc.nodes:
        if node.shutdown_on_exit:
            start(node)
    watched = [n.name for n in desc.nodes if n.shutdown_on_exit]
    ended = None
    while not stop.is_set() and ended is None:
        for name, proc in procs.items():
            if proc.poll() is not None and (name in watched or all(p.poll() is not None for p in procs.values())):
                ended = name
                break
        time.sleep(0.1)
    if ended is not None:
        print(f"[launch] {ended} ended with status {procs[ended].returncode}: stopping the others", flush=True)
    _stop(procs, opts.stop_timeout)
    for t in prefixers:
        t.join(timeout=2.0)
    for name, proc in procs.items():
        print(f"[launch] {name}: exit status {proc.returncode}", flush=True)
    return procs[ended].returncode if ended is not None else 130


if __name__ == "__main__":
    sys.exit(main())
