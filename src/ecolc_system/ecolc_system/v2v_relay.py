"""V2V relay node: an impaired radio channel between the bridge and the vehicle nodes.

The bridge is started with its ``/v2v`` remapped to ``/v2v_raw``
(``cli_args=["--ros-args", "-r", "/v2v:=/v2v_raw"]``); the relay subscribes there,
applies :class:`~ecolc_system.impairments.V2VImpairer` to each array's reports
(loss, delay and jitter, duplicates, reordering, stale stamps, bad values,
impossible jumps) and republishes the array, with its header, on ``/v2v``. Every
array is forwarded (possibly empty), so the estimator's lockstep cycle still runs.
What it did is counted on ``/diagnostics`` (node ``v2v_relay``) and in
:attr:`V2VRelay.impairer`.

The relay is the radio node of the graph: the vehicle nodes are bound to it
(``v2v_source_node: v2v_relay``) and, with ``auth_key_file`` set, it signs what it
republishes (:mod:`ecolc_common.msg_auth`).

Parameters: ``auth_key_file``, ``seed`` and one per :class:`~ecolc_system.impairments.ImpairmentSpec`
field (``drop_p``, ``delay_steps``, ``corrupt_kinds`` ...).

:func:`add_eco_graph` builds the closed loop (bridge, optional relay, estimator,
predictor, controller) in an :class:`~ecolc_system.graph.InProcessGraph`, which is
how the fault-injection tests run it.
"""
from __future__ import annotations

import dataclasses
import importlib
from pathlib import Path

from rclpy.node import Node
from rclpy.parameter import Parameter

from ecolc_common import msg_auth
from ecolc_common.diagnostics import OK, DiagnosticsReporter
from ecolc_common.node_util import build_checked
from ecolc_common.qos import DATA_QOS
from ecolc_msgs.msg import V2VArray
from ecolc_system.impairments import ImpairmentSpec, V2VImpairer

RAW_TOPIC = "/v2v_raw"
#: remap the bridge's output so that the relay sits in between
BRIDGE_REMAP = ["--ros-args", "-r", f"/v2v:={RAW_TOPIC}"]


class V2VRelay(Node):
    """``/v2v_raw`` -> impairments -> ``/v2v``."""

    def __init__(self, **kwargs):
        super().__init__("v2v_relay", **kwargs)
        seed = int(self.declare_parameter("seed", 0).value)
        key_file = self.declare_parameter("auth_key_file", "").value
        self._signer = msg_auth.Signer(msg_auth.load_key(key_file), msg_auth.v2v_array_payload) if key_file else None
        values = {}
        for f in dataclasses.fields(ImpairmentSpec):
            default = f.default
            value = self.declare_parameter(f.name, list(default) if isinstance(default, tuple) else default).value
            values[f.name] = tuple(value) if isinstance(default, tuple) else value
        self.spec = ImpairmentSpec(**values)
        self.impairer = V2VImpairer(self.spec, seed=seed)
        self.n_arrays = 0
        self.pub = self.create_publisher(V2VArray, "/v2v", DATA_QOS)
        self.diagnostics = DiagnosticsReporter(self)
        self.create_subscription(V2VArray, RAW_TOPIC, self._on_raw, DATA_QOS)
        self.get_logger().info(f"relaying {RAW_TOPIC} -> /v2v with {self.spec}")

    def _on_raw(self, msg: V2VArray) -> None:
        out = V2VArray(header=msg.header, reports=self.impairer.process(list(msg.reports)))
        self.pub.publish(self._signer.sign(out) if self._signer is not None else out)
        self.n_arrays += 1
        if self.n_arrays % 2 == 0:
            for key, n in self.impairer.counts.items():
                self.diagnostics.set(key, n)
            self.diagnostics.set_level(OK, "relaying")
            self.diagnostics.publish(msg.header.stamp)


def spec_params(spec: ImpairmentSpec, seed: int = 0) -> list[Parameter]:
    """ROS parameters of a :class:`V2VRelay` for ``spec``."""
    params = [Parameter("seed", value=int(seed))]
    for f in dataclasses.fields(spec):
        value = getattr(spec, f.name)
        if isinstance(f.default, float):
            value = float(value)   # a declared double rejects an int override
        params.append(Parameter(f.name, value=list(value) if isinstance(value, tuple) else value))
    return params


def add_eco_graph(graph, run_dir: Path, *, controller: str = "eco-lc", overrides: dict | None = None,
                  impairment: ImpairmentSpec | None = None, seed: int = 0,
                  node_params: dict | None = None, authenticate: bool = True) -> dict:
    """Add the closed loop of ``controller`` (``eco-lc`` or ``eco-nolc``) to ``graph``,
    with a :class:`V2VRelay` between bridge and vehicle nodes if ``impairment`` is given.

    The nodes and their parameters are those of an in-process lockstep run
    (:func:`ecolc_system.run_graph.graph_nodes`, i.e. ``launch/ecolc.launch.yaml``)
    without the recorder: the bridge waits for each step's command, estimate and (on
    its 1 s grid) prediction, with the launch file's machine-independent wall limits
    unless ``node_params`` says otherwise, and is paused (``start_paused``): add the
    nodes that must see every step (a collector, a recorder), then start it with
    ``ecolc_system.graph.start_when_matched``, which waits for their DDS match.
    ``node_params`` maps a node class name (``SumoBridge``, ``EstimatorNode`` ...) to
    extra ROS parameters. Returns the nodes by role (the launch file's executable
    names): ``estimator``, ``predictor``, ``controller``, ``relay`` (if any),
    ``bridge``. ``authenticate``: a per-launch key in ``run_dir`` signs commands and
    V2V arrays (:func:`~ecolc_system.run_graph.auth_node_params`); the vehicle nodes
    are bound to the relay if there is one, else to the bridge.
    """
    from ecolc_system.run_graph import auth_node_params, graph_nodes, new_launch_key

    Path(run_dir).mkdir(parents=True, exist_ok=True)
    key_file = new_launch_key(run_dir) if authenticate else None
    auth = auth_node_params(key_file, v2v_source="v2v_relay" if impairment is not None else "sumo_bridge")
    params = dict(node_params or {})
    for cls_name in ("EstimatorNode", "PredictorNode"):    # their V2V source: bridge or relay
        params[cls_name] = {"v2v_source_node": auth[cls_name]["v2v_source_node"], **params.get(cls_name, {})}
    nodes = {}
    if impairment is not None:
        nodes["relay"] = graph.add(V2VRelay, parameter_overrides=spec_params(impairment, seed) + [
            Parameter(k, value=v) for k, v in auth["V2VRelay"].items()])
    for spec in graph_nodes(controller, run_dir, overrides=overrides, node_params=params, key_file=key_file):
        cli_args = spec.cli_args
        if spec.executable == "bridge" and impairment is not None:
            cli_args = BRIDGE_REMAP + (spec.cli_args or [])[1:]
        nodes[spec.executable] = graph.add(build_checked, spec.cls, cli_args=cli_args, parameter_overrides=[
            Parameter(k, value=v) for k, v in spec.params.items()])
    return nodes


def vehicle_node_factory(controller: str, role: str):
    """(class, default extra params) of the vehicle node ``role`` of ``controller``,
    to re-add a peer after it was removed."""
    from ecolc_system.run_graph import vehicle_nodes

    index = ("estimator", "predictor", "controller").index(role)
    module_name, class_name, extra = vehicle_nodes(controller)[index]
    return getattr(importlib.import_module(module_name), class_name), dict(extra)
