"""The direct lockstep path (:class:`ecolc_system.loopback.LoopbackGraph`): real nodes,
messages handed over in process instead of by DDS.

Two kinds of test: the loopback's own rules on small nodes (CDR round trip, order,
timers, what it refuses), and the identity it exists for — every controller's run on
the loopback has the metrics and the bridge summary of the same run on the DDS graph
with the single-threaded executor (the tests' and demo's), on several seeds.
"""
from __future__ import annotations

import json
import math

import pytest
from rclpy.clock import Clock, ClockType
from builtin_interfaces.msg import Time as TimeMsg
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from std_msgs.msg import Float32, String

from ecolc_eval.runner import single_run
from ecolc_eval.runner.metrics import METRICS_FILE
from ecolc_eval.runner.run_config import RunConfig
from ecolc_system.loopback import LoopbackError, LoopbackGraph
from helpers.tiny_runs import summary_of, tiny

pytestmark = [pytest.mark.dds]

# -- the loopback's rules, on small nodes ---------------------------------------------
class Echo(Node):
    """Answers every /ping with a /pong of the same text (and keeps what it saw)."""

    def __init__(self, **kwargs):
        super().__init__("echo", **kwargs)
        self.seen = []
        self.pub = self.create_publisher(String, "/pong", 10)
        self.create_subscription(String, "/ping", self._on_ping, 10)
        self.create_subscription(Float32, "/number", lambda m: self.seen.append(m.data), 10)

    def _on_ping(self, msg):
        self.seen.append(msg.data)
        self.pub.publish(String(data="re " + msg.data))


class Caller(Node):
    """Publishes /ping and /number; records /pong."""

    def __init__(self, **kwargs):
        super().__init__("caller", **kwargs)
        self.pongs = []
        self.ping = self.create_publisher(String, "/ping", 10)
        self.number = self.create_publisher(Float32, "/number", 10)
        self.unheard = self.create_publisher(String, "/nobody", 10)
        self.create_subscription(String, "/pong", lambda m: self.pongs.append(m.data), 10)


class Driver(Node):
    """A stand-in bridge: ``steps`` lockstep steps, each a /ping that waits for a /pong
    (``awaiting``) that may never come; counts the timeouts as the bridge does."""

    clock_mode = "lockstep"

    def __init__(self, steps: int, timeout_s: float = 30.0, **kwargs):
        super().__init__("driver", **kwargs)
        self.n_steps, self.timeout_s = steps, timeout_s
        self.step, self.summary, self.awaiting, self.timeouts, self.started = 0, None, False, 0, False
        self.ping = self.create_publisher(String, "/ping", 10)
        self.create_subscription(String, "/pong", self._on_pong, 10)

    @property
    def steps(self):
        return self.step

    def start(self):
        self.started = True

    def _on_pong(self, _msg):
        self.awaiting = False

    def lockstep_wait_left_s(self):
        return self.timeout_s if self.awaiting else math.inf

    def interrupt(self):
        self.summary = {"interrupted": True}

    def poll(self, wait_expired: bool = False):
        if self.awaiting:
            if not wait_expired:
                return
            self.timeouts += 1
        if self.step == self.n_steps:
            self.summary = {"steps": self.step, "timeouts": self.timeouts}
            return
        self.step += 1
        self.awaiting = True
        self.ping.publish(String(data=f"step {self.step}"))


def test_a_subscriber_gets_the_bytes_dds_would_carry_in_publication_order():
    with LoopbackGraph() as graph:
        echo, caller = graph.add(Echo), graph.add(Caller)
        caller.number.publish(Float32(data=0.1))
        caller.ping.publish(String(data="a"))
        caller.ping.publish(String(data="b"))
        caller.unheard.publish(String(data="lost"))
        assert graph.deliver_all() == 5              # 3 published + 2 answers, each taken once
        # float32 on the wire: the subscriber sees 0.1 rounded, as after DDS
        assert echo.seen == [pytest.approx(0.10000000149011612, abs=0.0), "a", "b"]
        assert echo.seen[0] != 0.1
        assert caller.pongs == ["re a", "re b"]      # answers after what they answer, in order
        assert "/nobody" not in graph.delivered     # no subscriber: never serialized or queued


def test_the_driver_steps_when_every_answer_is_in_and_times_out_only_when_nothing_else_can():
    with LoopbackGraph() as graph:
        echo, driver = graph.add(Echo), graph.add(Driver, 3)
        assert graph.run_bridge(driver, timeout_s=10.0)
        assert driver.started and driver.summary == {"steps": 3, "timeouts": 0}
        assert echo.seen == ["step 1", "step 2", "step 3"]
    with LoopbackGraph() as graph:                  # nobody answers: each step times out at once
        driver = graph.add(Driver, 2)
        assert graph.run_bridge(driver, timeout_s=10.0)
        assert driver.summary == {"steps": 2, "timeouts": 2}


class Waiter(Node):
    """On /ping, waits (a wall-clock one-shot of ``wait_s``) before it answers /pong."""

    def __init__(self, wait_s: float, **kwargs):
        super().__init__("waiter", **kwargs)
        self.wait_s, self.timer, self.fired = wait_s, None, 0
        self.pub = self.create_publisher(String, "/pong", 10)
        self.create_subscription(String, "/ping", self._on_ping, 10)

    def _on_ping(self, _msg):
        self.timer = self.create_timer(self.wait_s, self._done, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _done(self):
        self.fired += 1
        self.timer.cancel()
        self.destroy_timer(self.timer)
        self.pub.publish(String(data="late"))


@pytest.mark.parametrize("wait_s, driver_timeout_s, expected_timeouts", [(5.0, 30.0, 0), (30.0, 5.0, 2)])
def test_a_wall_clock_wait_ends_at_once_if_it_is_due_before_the_bridge_gives_up(wait_s, driver_timeout_s,
                                                                               expected_timeouts):
    with LoopbackGraph() as graph:
        waiter = graph.add(Waiter, wait_s)
        driver = graph.add(Driver, 2, timeout_s=driver_timeout_s)
        assert graph.run_bridge(driver, timeout_s=5.0)   # no wait is slept: well within 5 s
        assert driver.summary == {"steps": 2, "timeouts": expected_timeouts}
        assert waiter.fired == (2 if expected_timeouts == 0 else 0)


class Chain(Node):
    """On /ping, waits through a chain of wall-clock one-shots (each started when the one
    before fired), then answers /pong; ``every_s`` > 0: also a periodic wall-clock timer
    that never answers."""

    def __init__(self, chain_s=(), every_s: float = 0.0, **kwargs):
        super().__init__("chain", **kwargs)
        self.chain_s, self.fired, self.ticks, self._timer = tuple(chain_s), [], 0, None
        self.pub = self.create_publisher(String, "/pong", 10)
        if self.chain_s:
            self.create_subscription(String, "/ping", lambda _msg: self._next(0), 10)
        if every_s > 0:
            self.create_timer(every_s, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _tick(self):
        self.ticks += 1

    def _next(self, i: int):
        if i == len(self.chain_s):
            self.pub.publish(String(data="done"))
            return

        def fired():
            self._timer.cancel()
            self.destroy_timer(self._timer)
            self.fired.append(self.chain_s[i])
            self._next(i + 1)

        self._timer = self.create_timer(self.chain_s[i], fired, clock=Clock(clock_type=ClockType.STEADY_TIME))


@pytest.mark.parametrize("chain_s, expected_timeouts", [((5.0, 6.0), 0), ((5.0, 8.0), 1)],
                         ids=["done-at-11s", "due-at-13s"])
def test_the_time_skipped_to_a_wait_counts_for_the_waits_after_it(chain_s, expected_timeouts):
    """The bridge waits 12 s; the chain answers at 5 + 6 = 11 s (in time) or would at
    5 + 8 = 13 s (too late: the bridge times out first), though 8 s < 12 s."""
    with LoopbackGraph() as graph:
        chain = graph.add(Chain, chain_s)
        driver = graph.add(Driver, 1, timeout_s=12.0)
        assert graph.run_bridge(driver, timeout_s=5.0)
        assert driver.summary == {"steps": 1, "timeouts": expected_timeouts}
        assert chain.fired == [5.0, 6.0][:2 - expected_timeouts]


def test_a_periodic_wall_clock_timer_fires_as_often_as_the_bridge_would_wait_for_it():
    with LoopbackGraph() as graph:
        chain = graph.add(Chain, (), every_s=1.0)
        driver = graph.add(Driver, 2, timeout_s=5.0)
        assert graph.run_bridge(driver, timeout_s=5.0)   # bounded: no real wall time waited
        assert driver.summary == {"steps": 2, "timeouts": 2}
        assert 8 <= chain.ticks <= 12                    # about 5 per 5 s wait


class SimTicker(Node):
    """``use_sim_time``: a 1 s timer on ROS time, and a log of it and of /ping."""

    def __init__(self, **kwargs):
        super().__init__("ticker", parameter_overrides=[Parameter("use_sim_time", value=True)], **kwargs)
        self.log = []
        self.pub = self.create_publisher(String, "/pong", 10)
        self.create_timer(1.0, lambda: self.log.append(f"tick {self.get_clock().now().nanoseconds * 1e-9:g}"))
        self.create_subscription(String, "/ping", self._on_ping, 10)

    def _on_ping(self, msg):
        self.log.append(msg.data)
        self.pub.publish(String(data="ok"))


class ClockDriver(Driver):
    """A :class:`Driver` whose steps are 0.5 s of ``/clock``, published before the /ping."""

    def __init__(self, steps: int, **kwargs):
        super().__init__(steps, **kwargs)
        self.clock_pub = self.create_publisher(ClockMsg, "/clock", 10)

    def poll(self, wait_expired: bool = False):
        if not self.awaiting and self.step < self.n_steps:
            t_ns = (self.step + 1) * 500_000_000
            self.clock_pub.publish(ClockMsg(clock=TimeMsg(sec=t_ns // 10**9, nanosec=t_ns % 10**9)))
        super().poll(wait_expired)


def test_a_timer_on_ros_time_fires_when_clock_makes_it_due_after_the_steps_other_messages():
    with LoopbackGraph() as graph:
        ticker = graph.add(SimTicker)
        driver = graph.add(ClockDriver, 4)
        assert graph.run_bridge(driver, timeout_s=5.0)
        assert driver.summary == {"steps": 4, "timeouts": 0}
        assert ticker.log == ["step 1", "step 2", "tick 1", "step 3", "step 4", "tick 2"]


def test_what_the_loopback_cannot_run_is_refused_with_the_reason():
    class Realtime(Driver):
        clock_mode = "realtime"

    class WithInfo(Node):
        def __init__(self, **kwargs):
            super().__init__("with_info", **kwargs)
            self.create_subscription(String, "/ping", lambda msg, info: None, 10)

    with LoopbackGraph() as graph:
        with pytest.raises(LoopbackError, match="lockstep"):
            graph.run_bridge(graph.add(Realtime, 1))
        with pytest.raises(LoopbackError, match="message info"):
            graph.add(WithInfo)
    from ecolc_system.run_graph import run_scenario
    with pytest.raises(LoopbackError, match="recorded run needs DDS"):
        run_scenario(None, "krauss", "/tmp/never", record=True, executor="loopback")


# -- identity with the DDS graph ------------------------------------------------------
def result_of(out_dir) -> tuple[dict, dict]:
    """(metrics, bridge summary without its wall-time figures) of a finished run folder."""
    document = json.loads((out_dir / METRICS_FILE).read_text())
    assert document["status"] == "ok", document["error"]
    return document["metrics"], summary_of(out_dir)


def both(config: RunConfig, tmp_path, name: str):
    for executor in ("single", "loopback"):
        assert single_run.run(config, tmp_path / f"{name}-{executor}", executor=executor) == 0
    return result_of(tmp_path / f"{name}-single"), result_of(tmp_path / f"{name}-loopback")


@pytest.mark.sumo
@pytest.mark.parametrize("config", [
    tiny(1, "krauss"),
    tiny(2, "glosa"),
    tiny(1, "eco-lc"),
    tiny(3, "eco-lc", mpr=0.5),
    tiny(2, "eco-nolc", mpr=0.5),
    tiny(5, "eco-lc", volume_vphpl=None, overrides={},
         node_params={"PredictorNode": {"lane_change.threshold": 2.5}}),   # the default scenario
    tiny(4, "eco-nolc", volume_vphpl=None, overrides={}),
], ids=["krauss", "glosa", "eco-lc-tiny", "eco-lc-tiny-mpr50", "eco-nolc-tiny", "eco-lc-default",
        "eco-nolc-default"])
def test_a_run_on_the_loopback_equals_the_same_run_over_dds(config, tmp_path):
    (dds_metrics, dds_summary), (lb_metrics, lb_summary) = both(config, tmp_path, "run")
    assert lb_metrics == dds_metrics
    assert lb_summary == dds_summary
    assert lb_metrics["travel_time_s"] > 0
    assert lb_summary["bridge"]["lockstep_timeouts"] == 0


@pytest.mark.sumo
def test_an_oracle_run_on_the_loopback_equals_the_same_run_over_dds(tmp_path):
    told = tiny(6, "eco-lc", volume_vphpl=None, overrides={})
    assert single_run.run(told, tmp_path / "told", executor="loopback") == 0
    events = (tmp_path / "told" / "lane_changes.json").resolve()
    assert json.loads(events.read_text()), "the default scenario has lane changes to tell"
    oracle = tiny(6, "eco-oracle", volume_vphpl=None, overrides={},
                  node_params={"SumoBridge": {"oracle_events_file": str(events)}})
    (dds_metrics, dds_summary), (lb_metrics, lb_summary) = both(oracle, tmp_path, "oracle")
    assert lb_metrics == dds_metrics and lb_summary == dds_summary
