"""Open-loop replay: a recorded run's inputs into fresh estimator, predictor and controller.

The inputs of the vehicle-side nodes (``/clock``, ``/spat``, ``/ego/state``, ``/v2v``)
are read from a recorded bag and fed, step by step in lockstep, into newly started
``EstimatorNode``, ``PredictorNode`` and ``ControllerNode`` (``use_sim_time``); their
outputs (``/traffic/estimate``, ``/traffic/prediction``, ``/ego/accel_cmd``,
``/diagnostics``, plus ``/parameter_events``) are recorded to a new bag. Compare the
two bags with :mod:`ecolc_system.compare`.

Lockstep, not recorded timing: each step is published only after the nodes produced
their outputs for the previous one (see :mod:`ecolc_system.open_loop_node`), so the
result does not depend on machine load. With unchanged code and parameters it
reproduces a lockstep recording.

The nodes start with the parameters recorded in the bag, then the overrides
(:mod:`ecolc_system.open_loop_params`)::

    python -m ecolc_system.open_loop runs/x/bag runs/x/open_loop_bag
    python -m ecolc_system.open_loop BAG OUT --lane-change-model off
    python -m ecolc_system.open_loop BAG OUT --set predictor.lane_change.threshold=3.5
    python -m ecolc_system.open_loop BAG OUT --params-file config/predictor.yaml

A summary (steps, timeouts, output counts, parameters used) is printed and written to
``OUT/open_loop.json``.
"""
from __future__ import annotations

import argparse
import importlib
import json
import shutil
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ecolc_common.cli import UserError, debug_requested, entry_point, print_user_error
from ecolc_system.open_loop_bag import (COMMAND, DIAGNOSTICS, ESTIMATE, INPUT_TOPICS, OUTPUT_TOPICS, PREDICTION,
                                        OutputSchedule, read_steps, recorded_parameters)
from ecolc_system.open_loop_params import (VEHICLE_NODES, lane_change_layer, load_params_file, merge,
                                           parse_set)

SUMMARY_FILE = "open_loop.json"


@dataclass
class OpenLoopResult:
    """What an open-loop replay did."""

    out_bag: Path
    steps: int
    timeouts: list[dict] = field(default_factory=list)   # {"t_s": .., "missing": [...]}
    output_counts: dict = field(default_factory=dict)    # per output topic, as recorded
    parameters: dict = field(default_factory=dict)       # node -> every parameter it ran with
    wall_time_s: float = 0.0

    def to_dict(self) -> dict:
        d = asdict(self)
        d["out_bag"] = str(self.out_bag)
        return d


def node_parameters(bag: str | Path, *, params_file: str | Path | None = None, sets=(),
                    lane_change_model: str | bool | None = None, overrides: dict | None = None,
                    use_recorded: bool = True) -> dict[str, dict]:
    """The parameter overrides of each vehicle node for a replay of ``bag`` (see module doc)."""
    return merge(recorded_parameters(bag) if use_recorded else {},
                 load_params_file(params_file) if params_file else {},
                 overrides or {}, parse_set(sets), lane_change_layer(lane_change_model))


def _start_nodes(graph, parameters: dict[str, dict], defer_controller_ego: bool) -> dict:
    from rclpy.parameter import Parameter

    from ecolc_system.open_loop_node import CONTROLLER_EGO_TOPIC, FEEDER_NODE

    nodes = {}
    for name, (module, cls_name) in VEHICLE_NODES.items():
        # The feeder is these nodes' only input source; recorded tags belong to the
        # recorded run's key, which is gone: authentication off, bound to the feeder.
        params = {**parameters.get(name, {}), "use_sim_time": True, "auth_key_file": ""}
        if name != "ecolc_controller":
            params["v2v_source_node"] = FEEDER_NODE
        kwargs = {}
        if name == "ecolc_controller" and defer_controller_ego:
            kwargs["cli_args"] = ["--ros-args", "-r", f"/ego/state:={CONTROLLER_EGO_TOPIC}"]
        node_class = getattr(importlib.import_module(module), cls_name)
        node = graph.add(node_class, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()],
                         **kwargs)
        unknown = sorted(k for k in params if not node.has_parameter(k))
        if unknown:
            raise UserError(f"{name} has no parameter(s) {', '.join(unknown)}")
        nodes[name] = node
    return nodes


def _all_parameters(node) -> dict:
    return {k: p.value for k, p in sorted(node.get_parameters_by_prefix("").items())}


def replay_open_loop(bag: str | Path, out_bag: str | Path, *, parameters: dict[str, dict] | None = None,
                     step_timeout_s: float = 10.0, settle_s: float = 0.02, defer_controller_ego: bool = True,
                     until_s: float | None = None, domain_id: int | None = None, log=print) -> OpenLoopResult:
    """Replay the inputs of ``bag`` into fresh nodes in lockstep; record their outputs to ``out_bag``.

    ``parameters`` are the nodes' parameter overrides (``{node name: {name: value}}``,
    e.g. from :func:`node_parameters`; None = those recorded in ``bag``).
    ``until_s`` stops after the step at that time. A step whose outputs do not all
    arrive within ``step_timeout_s`` (wall time) is logged and listed in the result.
    """
    wall_start = time.monotonic()
    out_bag = Path(out_bag)
    steps = read_steps(bag)
    if until_s is not None:
        steps = [s for s in steps if s.t_s <= until_s + 1e-9]
    if not steps:
        raise UserError(f"{bag}: no {', '.join(INPUT_TOPICS)} messages to replay")
    parameters = node_parameters(bag) if parameters is None else parameters
    created = not out_bag.exists()
    try:
        result = _replay(steps, out_bag, parameters, step_timeout_s, settle_s, defer_controller_ego, domain_id, log)
    except Exception:
        if created:
            shutil.rmtree(out_bag, ignore_errors=True)   # no half bag from a failed replay
        raise
    result.wall_time_s = time.monotonic() - wall_start
    (out_bag / SUMMARY_FILE).write_text(json.dumps(result.to_dict(), indent=2, default=str) + "\n",
                                        encoding="utf-8")
    return result


def _replay(steps, out_bag: Path, parameters, step_timeout_s, settle_s, defer_controller_ego, domain_id,
            log) -> OpenLoopResult:
    from ecolc_bag.recorder_node import Recorder
    from ecolc_system.graph import InProcessGraph
    from ecolc_system.open_loop_node import CONTROLLER_EGO_TOPIC, LockstepFeeder

    result = OpenLoopResult(out_bag=out_bag, steps=len(steps))
    with InProcessGraph(domain_id=domain_id) as graph:
        recorder = graph.add(Recorder, output=str(out_bag), topics=[*OUTPUT_TOPICS, "/parameter_events"])
        nodes = _start_nodes(graph, parameters, defer_controller_ego)
        feeder = graph.add(LockstepFeeder, clocks=[n.get_clock() for n in nodes.values()], settle_s=settle_s,
                           defer_controller_ego=defer_controller_ego)
        if not graph.spin_until(lambda: set(OUTPUT_TOPICS) <= recorder.subscribed_topics, timeout_s=10.0):
            log(f"open_loop: warning: recorder subscribed to {sorted(recorder.subscribed_topics)} only")
        topics = {*INPUT_TOPICS, *OUTPUT_TOPICS, CONTROLLER_EGO_TOPIC}
        short = graph.wait_matched(topics, timeout_s=10.0)
        if short:
            log(f"open_loop: warning: not all subscriptions matched before start: {short}")
        result.parameters = {name: _all_parameters(n) for name, n in nodes.items()}
        ctrl = result.parameters["ecolc_controller"]
        command_timeout_s = step_timeout_s + float(ctrl.get("prediction_wait_s", 0.0))
        schedule = OutputSchedule(float(result.parameters["ecolc_estimator"].get("period_s", 0.5)),
                                  float(result.parameters["ecolc_predictor"].get("period_s", 1.0)))
        for i, step in enumerate(steps):
            expected = schedule.expect(step)
            missing = feeder.feed(step, expected, clock_last=(i == 0), timeout_s=step_timeout_s,
                                  command_timeout_s=command_timeout_s)
            if missing:
                result.timeouts.append({"t_s": round(step.t_s, 9), "missing": sorted(missing)})
                log(f"open_loop: t={step.t_s:.3f} s: no {' and '.join(sorted(missing))} "
                    f"within the step timeout; going on")
        # Let the recorder catch up with everything the feeder saw, then close the bag.
        graph.spin_until(lambda: all(recorder.counts.get(t, 0) >= feeder.counts[t]
                                     for t in (ESTIMATE, PREDICTION, COMMAND, DIAGNOSTICS)), timeout_s=10.0)
        time.sleep(0.2)
        graph.remove(recorder)
        result.output_counts = {t: recorder.counts.get(t, 0) for t in OUTPUT_TOPICS}
    return result


def parse_args(argv) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m ecolc_system.open_loop",
                                 description="Replay a recorded run's inputs into fresh estimator, predictor and "
                                             "controller in lockstep and record their outputs to a new bag.")
    ap.add_argument("bag", help="recorded bag (directory or .mcap)")
    ap.add_argument("out_bag", help="new bag directory (must not exist or be empty)")
    ap.add_argument("--params-file", help="ROS 2 parameter YAML for the nodes (applied over the recorded ones)")
    ap.add_argument("--set", dest="sets", action="append", default=[], metavar="NODE.param=value",
                    help="one parameter, e.g. predictor.lane_change.threshold=3.0 (repeatable)")
    ap.add_argument("--lane-change-model", choices=("on", "off"), help="predictor lane_change_model")
    ap.add_argument("--no-recorded-params", action="store_true",
                    help="start from the node defaults, not the parameters recorded in the bag")
    ap.add_argument("--step-timeout", type=float, default=10.0, help="wall-time limit per step [s] (10)")
    ap.add_argument("--until", type=float, help="stop after the step at this ROS time [s]")
    ap.add_argument("--domain-id", type=int, help="DDS domain id (default: derived from the pid)")
    return ap.parse_args(argv)


@entry_point
def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        params = node_parameters(args.bag, params_file=args.params_file, sets=args.sets,
                                 lane_change_model=args.lane_change_model, use_recorded=not args.no_recorded_params)
        result = replay_open_loop(args.bag, args.out_bag, parameters=params, step_timeout_s=args.step_timeout,
                                  until_s=args.until, domain_id=args.domain_id)
    except (ValueError, OSError) as exc:
        if debug_requested():
            raise
        return print_user_error(exc)
    counts = ", ".join(f"{t} {n}" for t, n in result.output_counts.items())
    print(f"open_loop: {result.steps} steps in {result.wall_time_s:.1f} s -> {result.out_bag} ({counts}); "
          f"{len(result.timeouts)} step timeouts")
    return 1 if result.timeouts else 0


if __name__ == "__main__":
    sys.exit(main())
