"""What an open-loop replay needs from a recorded bag: the input steps and the parameters.

* :func:`read_steps` groups the recorded inputs of the vehicle-side nodes (``/clock``,
  ``/spat``, ``/ego/state``, ``/v2v``) by their step time (header stamp; the clock
  value for ``/clock``). Within a step the messages come in the bridge's publishing
  order (clock, SPaT, ego, V2V), not in the order the recorder happened to receive
  them. Payloads stay the recorded CDR bytes.
* :func:`recorded_parameters` reads the parameters the recorded nodes declared or
  changed from ``/parameter_events``, so a replay runs with the recorded settings.
* :class:`OutputSchedule` mirrors the nodes' cycle rules (``ecolc_common.schedule``) to
  tell which outputs a step must produce: the estimate, on the prediction grid the
  prediction, and one command per ego state.

No node is created here; ``rclpy.serialization`` is used to read stamps only.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from ecolc_bag.bag_reader import BagReader
from ecolc_bag.ros_types import import_message_type
from ecolc_common.schedule import is_due, on_grid

CLOCK, SPAT, EGO, V2V = "/clock", "/spat", "/ego/state", "/v2v"
#: Inputs of estimator, predictor and controller, in the bridge's publishing order.
INPUT_TOPICS = (CLOCK, SPAT, EGO, V2V)
ESTIMATE, PREDICTION, COMMAND, DIAGNOSTICS = ("/traffic/estimate", "/traffic/prediction", "/ego/accel_cmd",
                                              "/diagnostics")
OUTPUT_TOPICS = (ESTIMATE, PREDICTION, COMMAND, DIAGNOSTICS)
#: Output kind (what a step waits for) -> topic.
OUTPUT_KINDS = {"estimate": ESTIMATE, "prediction": PREDICTION, "command": COMMAND}
#: Parameters every node has that say nothing about the algorithm.
GENERIC_PARAMETERS = frozenset({"use_sim_time", "start_type_description_service"})


@dataclass(frozen=True)
class RawMessage:
    """One recorded message, still serialized."""

    topic: str
    type: str
    data: bytes


@dataclass
class Step:
    """The inputs of one step time, in publishing order."""

    stamp_ns: int
    messages: list[RawMessage] = field(default_factory=list)

    @property
    def t_s(self) -> float:
        return self.stamp_ns * 1e-9

    def of(self, topic: str) -> list[RawMessage]:
        return [m for m in self.messages if m.topic == topic]

    def has(self, topic: str) -> bool:
        return any(m.topic == topic for m in self.messages)


def stamp_ns(stamp) -> int:
    """Nanoseconds of a ``builtin_interfaces/Time``."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def message_stamp_ns(topic: str, msg) -> int:
    """Step time of an input or output message: the clock value or the header stamp."""
    return stamp_ns(msg.clock if topic == CLOCK else msg.header.stamp)


def read_steps(bag_path: str | Path, topics=INPUT_TOPICS) -> list[Step]:
    """The recorded inputs of ``bag_path`` as steps sorted by time."""
    from rclpy.serialization import deserialize_message

    order = {t: i for i, t in enumerate(topics)}
    grouped: dict[int, list[tuple[int, int, RawMessage]]] = {}
    classes: dict[str, type] = {}
    for seq, m in enumerate(BagReader(bag_path).messages(topics=topics)):
        cls = classes.get(m.type) or classes.setdefault(m.type, import_message_type(m.type))
        if cls is None:
            raise ValueError(f"{m.topic}: message type {m.type} cannot be imported")
        t_ns = message_stamp_ns(m.topic, deserialize_message(m.data, cls))
        grouped.setdefault(t_ns, []).append((order[m.topic], seq, RawMessage(m.topic, m.type, m.data)))
    return [Step(t_ns, [raw for _, _, raw in sorted(items, key=lambda x: x[:2])])
            for t_ns, items in sorted(grouped.items())]


def recorded_parameters(bag_path: str | Path) -> dict[str, dict]:
    """``{node name: {parameter: value}}`` from the bag's ``/parameter_events``.

    New and changed parameters are applied in recorded order; deleted ones are
    dropped. Generic parameters (``use_sim_time`` ...) are left out. Empty when the
    bag has no ``/parameter_events``.
    """
    from rclpy.parameter import parameter_value_to_python
    from rclpy.serialization import deserialize_message

    result: dict[str, dict] = {}
    cls = None
    for m in BagReader(bag_path).messages(topics=["/parameter_events"]):
        cls = cls or import_message_type(m.type)
        event = deserialize_message(m.data, cls)
        params = result.setdefault(event.node.lstrip("/"), {})
        for p in list(event.new_parameters) + list(event.changed_parameters):
            if p.name not in GENERIC_PARAMETERS:
                params[p.name] = parameter_value_to_python(p.value)
        for p in event.deleted_parameters:
            params.pop(p.name, None)
    return {node: params for node, params in result.items() if params}


class OutputSchedule:
    """Which outputs the estimator, predictor and controller produce for a step.

    Mirrors their node rules: the estimator cycles on a ``/v2v`` stamped in a later
    estimation period than its last cycle; the predictor runs on the estimates stamped
    on its grid (and on the first one); the controller answers every ego state.
    """

    def __init__(self, estimate_period_s: float = 0.5, prediction_period_s: float = 1.0):
        self.estimate_period_s = estimate_period_s
        self.prediction_period_s = prediction_period_s
        self._last_estimate_s: float | None = None
        self._last_prediction_s: float | None = None

    def expect(self, step: Step) -> set[str]:
        """The output kinds (keys of :data:`OUTPUT_KINDS`) ``step`` should produce."""
        t_s = step.t_s
        kinds = set()
        if step.has(V2V) and is_due(t_s, self._last_estimate_s, self.estimate_period_s):
            kinds.add("estimate")
            self._last_estimate_s = t_s
            p = self.prediction_period_s
            if (on_grid(t_s, p) or self._last_prediction_s is None) and is_due(t_s, self._last_prediction_s, p):
                kinds.add("prediction")
                self._last_prediction_s = t_s
        if step.has(EGO):
            kinds.add("command")
        return kinds
