"""Run one scenario through the real node graph, in one process, in lockstep.

This is the single code path behind ``make demo``, the in-process integration
tests and the evaluation runner: the same node classes a vehicle runs, spun in an
:class:`~ecolc_system.graph.InProcessGraph` on a private DDS domain. The nodes, their
parameter files and parameters are those of ``launch/ecolc.launch.yaml``
(:mod:`ecolc_system.launch_file`), so the graph started by hand or by ``ros2 launch``
from that file is this one.

Controllers (docs/method.md, Evaluation protocol):

* ``krauss`` — SUMO drives the CAV (Krauss car following);
* ``glosa`` — SUMO's GLOSA device drives the CAV;
* ``eco-nolc`` / ``eco-lc`` — estimator, predictor and MPC controller drive it
  (standard PW baseline / modified PW with lane-change prediction); these need the
  node packages ``ecolc_estimator``, ``ecolc_predictor`` and ``ecolc_controller``.
* ``eco-oracle`` — evaluation only: eco-lc whose predictor gets the true lane changes of
  the lane-change horizon (``LaneChangeParams.horizon_s``) instead of predicting them, from a previous lockstep run's
  ``lane_changes.json`` (node parameter ``SumoBridge.oracle_events_file``; made and
  iterated by ``python -m ecolc_eval.studies.oracle_replay``).
"""
from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

from rclpy.parameter import Parameter

from ecolc_common.node_util import build_checked
from ecolc_model.params import LaneChangeParams

from ecolc_system.graph import InProcessGraph, start_when_matched, wait_recorded
from ecolc_system.loopback import LoopbackError, LoopbackGraph
from ecolc_system.launch_file import check_horizon, load_launch, node_class, resolved_params, vehicle_node_names

CONTROLLERS = ("krauss", "glosa", "eco-nolc", "eco-lc", "eco-oracle")

#: Exit code of a run stopped by ``run_scenario``'s wall-time limit (the bridge's own
#: failures exit 2; an interrupted run is incomplete, so it is never 0).
EXIT_TIMED_OUT = 3

#: Controllers whose CAV the vehicle-side nodes of the launch file drive.
ECO_CONTROLLERS = ("eco-nolc", "eco-lc", "eco-oracle")

#: Evaluation only: eco-lc whose predictor is given the true lane changes of the next
#: lane-change horizon (``LaneChangeParams.horizon_s``, 6 s; the bridge answers them from a
#: previous run, see SumoSession.future_lane_changes).
ORACLE_PARAMS = {"PredictorNode": {"oracle": True},
                 "SumoBridge": {"oracle_horizon_s": LaneChangeParams().horizon_s}}


def launch_args(controller: str, **more) -> dict:
    """Arguments of ``launch/ecolc.launch.yaml`` that select ``controller``."""
    eco = controller in ECO_CONTROLLERS
    return {"vehicle_nodes": eco, "lane_change_model": controller in ("eco-lc", "eco-oracle"),
            "cav_mode": "external" if eco else controller, "clock_mode": "lockstep", **more}


def vehicle_nodes(controller: str) -> list:
    """(module, class name, extra params) of the vehicle-side nodes of ``controller``, in
    launch-file order; extra: the ``lane_change_model`` switch (the rest of a node's
    parameters are its defaults, equal to its parameter file)."""
    if controller not in ECO_CONTROLLERS:
        return []
    names = vehicle_node_names()
    out = []
    for spec in load_launch(args=launch_args(controller)).nodes:
        if spec.name in names:
            cls = node_class(spec)
            extra = {k: v for k, v in spec.params.items() if k == "lane_change_model"}
            out.append((cls.__module__, cls.__name__, extra))
    return out


@dataclass
class GraphRun:
    """What one run produced."""
    run_dir: Path
    summary: dict
    bag_path: Path | None
    exit_code: int
    wall_time_s: float
    topic_counts: dict = field(default_factory=dict)


@dataclass
class GraphNode:
    """One node of a run's graph as the launch file gives it: the ROS node name, its
    executable (``bridge``, ``estimator``, ``predictor``, ``controller``, ``record``), its
    class, every ROS parameter (parameter files, launch values, the run's own) and its
    command-line remappings."""
    name: str
    executable: str
    cls: type
    params: dict
    cli_args: list | None = None


def graph_nodes(controller: str, run_dir: Path, *, scenario: str | Path | None = None,
                overrides: dict | None = None, node_params: dict | None = None, record: bool = False,
                bag_path: Path | None = None, key_file: Path | str | None = None) -> list[GraphNode]:
    """The nodes of an in-process lockstep run of ``controller`` (launch-file order), from
    ``launch/ecolc.launch.yaml``: the launch's parameters with the run's arguments, the
    scenario's road layout (:func:`road_node_params`), the eco-oracle extras, then
    ``node_params`` (node class name -> ROS parameters; they win). The bridge gets the scenario ``overrides`` and is paused (``start_paused``:
    :func:`~ecolc_system.graph.start_when_matched` starts it); ``key_file``: the launch's
    authentication key (None: off). :func:`run_scenario` and
    :func:`ecolc_system.v2v_relay.add_eco_graph` build their graphs from this."""
    node_params = node_params or {}
    eco = controller in ECO_CONTROLLERS
    stop_line_m = map_stop_line_m(scenario, overrides) if eco else math.nan
    road = road_node_params(scenario, overrides) if eco else {}
    launch = load_launch(args=launch_args(
        controller, record=record, bag=str(bag_path or ""), map_stop_line_m=stop_line_m,
        scenario=str(scenario) if scenario else "", run_dir=str(run_dir), start_delay_s=0.0,
        auth_key_file=str(key_file or "")))
    extra = ORACLE_PARAMS if controller == "eco-oracle" else {}
    out = []
    for spec in launch.nodes:
        cls = node_class(spec)
        params = {**resolved_params(spec), **road.get(cls.__name__, {}), **extra.get(cls.__name__, {}),
                  **node_params.get(cls.__name__, {})}
        remaps = [a for src, dst in spec.remaps for a in ("-r", f"{src}:={dst}")]
        out.append(GraphNode(spec.name, spec.exec, cls, params, ["--ros-args", *remaps] if remaps else None))
    check_horizon([(n.name, n.params["horizon_s"]) for n in out if "horizon_s" in n.params], str(launch.path))
    items = [f"{k}={v}" for k, v in (overrides or {}).items()]
    for node in out:
        if node.name == "sumo_bridge":
            if items:
                node.params["overrides"] = items
            node.params["start_paused"] = True
    return out


#: Lockstep runs must not depend on how busy the machine is: wall-clock limits that
#: protect a real vehicle (solver time limit, waiting for a prediction or a command)
#: are generous here, so a slow machine gives the same result, only later. Solve
#: times are still measured and reported; the real-time limits are the nodes' defaults.
#: Taken from the launch file's defaults (the parameters of these names).
WALL_LIMITS = ("mpc.timeout_s", "prediction_wait_s", "lockstep_timeout_s", "ego_wait_s", "input_wait_s")


_LOCKSTEP: dict = {}


def lockstep_node_params() -> dict:
    """Node class name -> the lockstep wall limits the launch file gives it. Computed on
    first use; a node whose package is not installed is left out (a krauss run needs
    no vehicle node)."""
    if not _LOCKSTEP:
        for spec in load_launch().nodes:
            limits = {k: v for k, v in spec.params.items() if k in WALL_LIMITS}
            if limits:
                try:
                    _LOCKSTEP[node_class(spec).__name__] = limits
                except ImportError:
                    continue
    return _LOCKSTEP


def __getattr__(name: str):
    if name == "LOCKSTEP_NODE_PARAMS":     # ``LOCKSTEP_NODE_PARAMS`` of the module: lockstep_node_params()
        return lockstep_node_params()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def map_stop_line_m(scenario, overrides: dict | None = None) -> float:
    """The stop line's corridor position [m] from the scenario, as a vehicle's map
    would give it (the controller's ``map_stop_line_m``: with a signal known to exist,
    a SPaT that never arrives counts as red instead of as "no signal"). NaN when the
    scenario does not load; the bridge then reports why."""
    from sumo_bridge.scenario import ScenarioError, load_scenario

    try:
        return float(load_scenario(scenario or None, overrides).geometry.signal_m)
    except (ScenarioError, OSError):
        return math.nan


def scenario_road_layout(scenario, overrides: dict | None = None):
    """The lanes that end in the scenario, as the vehicle side's map gives them
    (:class:`ecolc_model.road_layout.RoadLayout`): a lane drop's lane from its ``end_m``.
    An on-ramp adds none: it joins lane 0 through a junction, so no lane of the corridor's
    cells ends (its vehicles appear in lane 0 at the merge). Empty when the scenario has
    neither or does not load (the bridge then reports why)."""
    from ecolc_model.road_layout import LaneEnd, RoadLayout
    from sumo_bridge.scenario import ScenarioError, load_scenario

    try:
        s = load_scenario(scenario or None, overrides)
    except (ScenarioError, OSError):
        return RoadLayout()
    drop = s.lane_drop
    return RoadLayout((LaneEnd(int(drop.lane), float(drop.end_m)),) if drop is not None else ())


def road_node_params(scenario, overrides: dict | None = None) -> dict:
    """Node class name -> ``road.lane_ends`` of the scenario's road layout (the predictor;
    nothing when no lane ends, so the paper's world runs the nodes' defaults)."""
    road = scenario_road_layout(scenario, overrides)
    return {} if road.empty else {"PredictorNode": {"road.lane_ends": road.items()}}


#: Name of the key file a launch writes into its run folder (removed after the run).
KEY_FILE = ".auth.key"


def new_launch_key(run_dir: Path) -> Path:
    """A fresh per-launch key file (mode 0600) in ``run_dir``, replacing an old one."""
    from ecolc_common.msg_auth import generate_key_file

    path = Path(run_dir) / KEY_FILE
    path.unlink(missing_ok=True)
    return generate_key_file(path)


def auth_node_params(key_file: Path | str | None, v2v_source: str = "sumo_bridge") -> dict:
    """ROS parameters that bind the graph's nodes (README "Trust at the vehicle
    interface"), by node class: controller and bridge (and the radio relay) share
    ``key_file``, the bridge accepts commands from ``ecolc_controller`` only, estimator
    and predictor V2V from ``v2v_source`` only. ``key_file`` None: authentication off."""
    key = {"auth_key_file": str(key_file) if key_file else ""}
    vehicle = {**key, "v2v_source_node": v2v_source}
    return {"SumoBridge": {**key, "controller_node": "ecolc_controller"}, "ControllerNode": dict(key),
            "EstimatorNode": vehicle, "PredictorNode": dict(vehicle), "V2VRelay": dict(key)}


#: After the bridge finished, the recorder is waited for until it recorded every message
#: the graph published on the topics it records and nothing was published for
#: RECORDER_QUIET_S (the last step's answers come after the bridge finished), at most
#: RECORDER_DRAIN_TIMEOUT_S (was a fixed 1 s, then 0.2 s without a recorded sample).
RECORDER_QUIET_S = 0.2
RECORDER_DRAIN_TIMEOUT_S = 10.0


def _params(values: dict) -> list[Parameter]:
    return [Parameter(k, value=v) for k, v in values.items()]


def run_scenario(scenario: str | Path | None, controller: str, run_dir: Path, *,
                 record: bool = True, overrides: dict | None = None,
                 node_params: dict | None = None, domain_id: int | None = None,
                 timeout_s: float = 3600.0, authenticate: bool = True,
                 executor: str = "single") -> GraphRun:
    """Run ``scenario`` with ``controller`` until the bridge finishes; return its results.

    ``overrides`` are dotted scenario keys (``{"demand.mpr": 0.5}``); ``node_params``
    maps a node class name to extra ROS parameters. ``authenticate``: commands and
    V2V arrays carry HMAC tags under a per-launch key in the run folder (removed after
    the run); the bridge, estimator and predictor accept only their bound sources.
    ``executor`` is the graph's (:class:`~ecolc_system.graph.InProcessGraph`: ``single``
    or ``events``), or ``loopback``: the same nodes without DDS transport
    (:class:`~ecolc_system.loopback.LoopbackGraph`; lockstep, not recorded).
    """
    if controller not in CONTROLLERS:
        raise ValueError(f"controller '{controller}' is not one of {', '.join(CONTROLLERS)}")
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    node_params = node_params or {}
    wall_start = time.monotonic()
    bag_path = run_dir / "bag" if record else None
    key_file = new_launch_key(run_dir) if authenticate else None
    try:
        return _run(scenario, controller, run_dir, record, overrides, node_params, domain_id, timeout_s,
                    wall_start, bag_path, key_file, executor)
    finally:
        if key_file is not None:
            key_file.unlink(missing_ok=True)


def _add_nodes(graph, specs) -> dict:
    """Node name -> the node, each spec's class added to ``graph`` with its parameters and
    remaps; its parameters checked as at a node's start (a misspelt ``node_params`` name
    or a value out of its schema is a ``ParameterError``, never silently ignored)."""
    return {spec.name: graph.add(build_checked, spec.cls, parameter_overrides=_params(spec.params),
                                 cli_args=spec.cli_args)
            for spec in specs}


def _log_timed_out(timeout_s: float) -> None:
    logging.getLogger(__name__).error(
        "run did not finish within %.0f s wall time: interrupted (exit code %d)", timeout_s, EXIT_TIMED_OUT)


def _run(scenario, controller, run_dir, record, overrides, node_params, domain_id, timeout_s,
         wall_start, bag_path, key_file, executor="single") -> GraphRun:
    specs = graph_nodes(controller, run_dir, scenario=scenario, overrides=overrides, node_params=node_params,
                        record=record, bag_path=bag_path, key_file=key_file)
    if executor == "loopback":
        if record:
            raise LoopbackError("a recorded run needs DDS (the recorder subscribes by discovery): "
                                "use executor 'single'")
        return _run_loopback(specs, run_dir, domain_id, timeout_s, wall_start)
    with InProcessGraph(domain_id=domain_id, executor=executor, count_published=record) as graph:
        nodes = _add_nodes(graph, specs)
        recorder, bridge = nodes.get("ecolc_recorder"), nodes["sumo_bridge"]
        since = {}

        def counts_at_start():
            if recorder is not None:
                since.update(published=graph.published_counts(), recorded=dict(recorder.counts))

        # The first step waits for the DDS match of every node (and the recorder's
        # subscriptions to the topics it records), not for a guessed delay.
        start_when_matched(graph, bridge, recorder, on_matched=counts_at_start)
        # ``finished`` is set as the bridge starts to wind down (in an executor thread);
        # its summary exists only once SUMO is closed and summary.json written.
        graph.spin_until(lambda: bridge.summary is not None, timeout_s=timeout_s, poll_s=0.005)
        timed_out = not bridge.finished
        if timed_out:
            _log_timed_out(timeout_s)
            bridge.interrupt()
        graph.spin_until(lambda: bridge.summary is not None, timeout_s=30.0, poll_s=0.005)
        counts = {}
        if recorder is not None:
            # the executor keeps spinning until the recorder has every message published
            # on the topics it records (counted at the publishers) and the graph is quiet
            missing = wait_recorded(graph, recorder, since["published"], since["recorded"],
                                    quiet_s=RECORDER_QUIET_S, timeout_s=RECORDER_DRAIN_TIMEOUT_S)
            if missing:
                logging.getLogger(__name__).warning(
                    "recorder still missed messages after %.0f s: %s", RECORDER_DRAIN_TIMEOUT_S, missing)
            counts = dict(recorder.counts)
            graph.remove(recorder)   # closes the bag
    return GraphRun(run_dir=run_dir, summary=bridge.summary or {}, bag_path=bag_path,
                    exit_code=bridge.exit_code or (EXIT_TIMED_OUT if timed_out else 0), wall_time_s=time.monotonic() - wall_start,
                    topic_counts=counts)


def _run_loopback(specs, run_dir, domain_id, timeout_s, wall_start) -> GraphRun:
    """The same nodes on :class:`~ecolc_system.loopback.LoopbackGraph`: messages handed over
    in process, no DDS transport, no executor (docs/evaluation_runner.md)."""
    with LoopbackGraph(domain_id=domain_id) as graph:
        bridge = _add_nodes(graph, specs)["sumo_bridge"]
        timed_out = not graph.run_bridge(bridge, timeout_s=timeout_s)   # it interrupts the bridge
        if timed_out:
            _log_timed_out(timeout_s)
    return GraphRun(run_dir=run_dir, summary=bridge.summary or {}, bag_path=None,
                    exit_code=bridge.exit_code or (EXIT_TIMED_OUT if timed_out else 0),
                    wall_time_s=time.monotonic() - wall_start)
