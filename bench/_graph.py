"""The node graph with every node in its own process, and a probe to watch it.

Used by ``bench_latency.py``, ``bench_throughput.py`` and ``soak.py`` (not a benchmark
itself).

* :func:`node_command` - the ``tools/run <pkg> <exe> --ros-args --params-file ...``
  command of one node (what a user types, see README "Running nodes by hand");
* :class:`NodeProcesses` - start / watch / stop such processes on one DDS domain;
* :class:`Probe` - an rclpy node (in the benchmark's own process) that takes the
  receive time of every step's ``/spat``, ``/ego/state``, ``/v2v`` and of the
  ``/ego/accel_cmd`` for it, counts command modes and fallback reasons, and flags
  stop-line crossings on red;
* :class:`RssSampler` - psutil RSS of given processes every few seconds, with the
  simulated time, and :func:`rss_report` (start / end / max / slope per simulated hour).

Domain ids come from :func:`ecolc_system.domain_lease.lease_domain` (exclusive on this
machine), so parallel benchmark, test or sweep processes never mix DDS traffic.
"""
from __future__ import annotations

import collections
import contextlib
import json
import math
import os
import re
import signal
import subprocess
import tempfile
import threading
import time
from pathlib import Path

import yaml

from _util import REPO

def _launch_nodes() -> dict:
    from ecolc_system.launch_file import load_launch

    return {spec.exec: (spec.pkg, spec.exec, spec.name) for spec in load_launch().nodes}


def _vehicle_nodes() -> tuple:
    from ecolc_system.launch_file import vehicle_node_names

    names = vehicle_node_names()
    return tuple(name for name, (_, _, ros_name) in NODES.items() if ros_name in names)


#: executable -> (package, executable, ROS node name), from launch/ecolc.launch.yaml
#: (``bridge``, ``estimator``, ``predictor``, ``controller``, ``record``)
NODES = _launch_nodes()
VEHICLE_NODES = _vehicle_nodes()


def node_command(name: str, params: dict, params_dir: Path) -> list[str]:
    """``tools/run`` command of node ``name`` with ``params`` in a parameter file."""
    pkg, exe, ros_name = NODES[name]
    path = Path(params_dir) / f"{name}.yaml"
    path.write_text(yaml.safe_dump({ros_name: {"ros__parameters": params}}), encoding="utf-8")
    return [str(REPO / "tools" / "run"), pkg, exe, "--ros-args", "--params-file", str(path)]


class NodeProcesses:
    """Node processes on one domain; stdout/stderr go to ``log_dir/<name>.log``."""

    def __init__(self, domain_id: int, log_dir: Path):
        self.domain_id = int(domain_id)
        self.log_dir = Path(log_dir)
        self.log_dir.mkdir(parents=True, exist_ok=True)
        self.procs: dict[str, subprocess.Popen] = {}
        self._logs = {}

    def start(self, name: str, params: dict | None = None, cmd: list[str] | None = None) -> subprocess.Popen:
        """Start node ``name`` of :data:`NODES` with ``params``, or any ``cmd`` under that name."""
        env = dict(os.environ, ROS_DOMAIN_ID=str(self.domain_id))
        log = open(self.log_dir / f"{name}.log", "ab")
        cmd = cmd or node_command(name, params or {}, self.log_dir)
        proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=env, cwd=REPO)
        self.procs[name], self._logs[name] = proc, log
        return proc

    def pids(self) -> dict[str, int]:
        return {name: p.pid for name, p in self.procs.items() if p.poll() is None}

    def exited(self) -> dict[str, int]:
        """name -> exit code of the processes that ended."""
        return {name: p.returncode for name, p in self.procs.items() if p.poll() is not None}

    def wait(self, name: str, timeout_s: float) -> int | None:
        try:
            return self.procs[name].wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            return None

    def stop(self, name: str, timeout_s: float = 10.0) -> int:
        """SIGINT, then SIGTERM, then SIGKILL; returns the exit code."""
        proc = self.procs[name]
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            if proc.poll() is not None:
                break
            proc.send_signal(sig)
            try:
                proc.wait(timeout=timeout_s)
            except subprocess.TimeoutExpired:
                continue
        self._logs[name].close()
        return proc.returncode

    def stop_all(self) -> dict[str, int]:
        return {name: self.stop(name) for name in list(self.procs)}

    def __enter__(self) -> "NodeProcesses":
        return self

    def __exit__(self, *exc) -> None:
        self.stop_all()


def launch_params(**args) -> dict[str, dict]:
    """Executable -> every parameter ``launch/ecolc.launch.yaml`` gives that node (its
    parameter files, then its launch values) for eco-lc in lockstep with the launch
    arguments ``args``: what ``ros2 launch`` would start (the generous lockstep wall
    limits, the bridge's waits for the estimate and prediction, 3 s start delay)."""
    from ecolc_system.launch_file import load_launch, resolved_params
    from ecolc_system.run_graph import launch_args

    launch = load_launch(args=launch_args("eco-lc", record=False, **args))
    return {spec.exec: resolved_params(spec) for spec in launch.nodes}


def vehicle_params(estimator: dict | None = None, predictor: dict | None = None,
                   controller: dict | None = None) -> dict[str, dict]:
    """Parameters of the three vehicle nodes from the launch file (eco-lc in lockstep:
    ``use_sim_time``, generous wall limits, the default scenario's map stop line), plus
    the given ones."""
    launch = launch_params()
    return {name: {**launch[name], **(more or {})}
            for name, more in (("estimator", estimator), ("predictor", predictor), ("controller", controller))}


def bridge_params(run_dir: Path, overrides: dict, **extra) -> dict:
    """Lockstep bridge parameters of the eco graph from the launch file (waits for the
    command, the estimate and, on its grid, the prediction of every step), with the
    scenario ``overrides`` and ``extra`` parameters.

    The launch file's ``start_delay_s`` (3 s): a bridge in a process of its own must have
    been discovered by the other processes before its first step, or that step's inputs
    are lost."""
    items = [f"{k}={json.dumps(v)}" for k, v in overrides.items()] or [""]
    return {**launch_params(run_dir=str(run_dir))["bridge"], "overrides": items, **extra}


# --------------------------------------------------------------------------- probe
def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


_NUMBER = re.compile(r"[-+]?\d+(\.\d+)?(e[-+]?\d+)?")


class Probe:
    """Factory of the probe node (rclpy imported lazily, so this module loads without it).

    ``Probe.create(context=...)`` returns the node; its ``stats`` attribute is a
    :class:`ProbeStats`.
    """

    @staticmethod
    def create(hops: bool = False, **kwargs):
        """``hops``: also take the receive times of ``/traffic/estimate`` and
        ``/traffic/prediction`` (the hops of a re-plan step)."""
        from rclpy.node import Node

        from ecolc_common.qos import LOSSLESS_QOS
        from ecolc_common.spat_conv import state_name
        from ecolc_msgs.msg import AccelCommand, EgoState, SPaT, TrafficPrediction, TrafficState, V2VArray

        class _ProbeNode(Node):
            def __init__(self, **kw):
                super().__init__("bench_probe", **kw)
                self.stats = ProbeStats(state_name, AccelCommand)
                st = self.stats
                for topic, cls, cb in (("/spat", SPaT, st.on_spat), ("/ego/state", EgoState, st.on_ego),
                                       ("/v2v", V2VArray, st.on_v2v), ("/ego/accel_cmd", AccelCommand, st.on_command)):
                    self.create_subscription(cls, topic, cb, LOSSLESS_QOS)
                if hops:
                    for topic, cls in (("/traffic/estimate", TrafficState), ("/traffic/prediction", TrafficPrediction)):
                        self.create_subscription(cls, topic, lambda m, t=topic: self.stats.on_output(t, m), LOSSLESS_QOS)

        return _ProbeNode(**kwargs)


class ProbeStats:
    """What the probe saw; bounded memory (latency samples are floats, reasons normalised)."""

    def __init__(self, state_name, accel_cmd_cls):
        self._state_name = state_name
        self._mode_names = {accel_cmd_cls.MODE_OPTIMAL: "optimal", accel_cmd_cls.MODE_FALLBACK: "fallback",
                            accel_cmd_cls.MODE_HOLD: "hold"}
        self.lock = threading.Lock()
        self.first_rx: dict[int, float] = {}        # stamp -> first receive time of the step's inputs
        self.ego_rx: dict[int, float] = {}          # stamp -> receive time of /ego/state
        self.latency_s: list[tuple[float, bool]] = []   # (command rx - first input rx, re-plan step)
        self.outputs_rx: dict[str, dict[int, float]] = {"/traffic/estimate": {}, "/traffic/prediction": {}}
        self.hops_s: list[tuple[float, float, float]] = []   # re-plan: inputs->estimate->prediction->command
        self.modes: collections.Counter = collections.Counter()
        self.fallback_reasons: collections.Counter = collections.Counter()
        self.commands = 0
        self.unmatched_commands = 0
        self.episode_stamp_ns = 0                   # newest stamp of the current episode
        self.crossings: collections.Counter = collections.Counter()   # state at the stop-line crossing
        self.red_crossings: list[dict] = []
        self._prev_ego = None                       # (stamp, position) of the previous ego state
        self._ended_at_ns = None                    # last stamp of an episode that ended
        self._spat_by_stamp: collections.OrderedDict = collections.OrderedDict()

    # -- inputs ------------------------------------------------------------------
    def _mark(self, stamp_ns: int) -> bool:
        """Note the first receipt of a step's input; False for a late sample of an ended episode."""
        now = time.perf_counter()
        with self.lock:
            if self._ended_at_ns is not None:
                if stamp_ns >= self._ended_at_ns - 5_000_000_000:
                    return False
                self._ended_at_ns = None
            if stamp_ns < self.episode_stamp_ns - 5_000_000_000:
                self._new_episode()
            self.episode_stamp_ns = max(self.episode_stamp_ns, stamp_ns)
            self.first_rx.setdefault(stamp_ns, now)
            while len(self.first_rx) > 64:
                self.first_rx.pop(next(iter(self.first_rx)))
        return True

    def _new_episode(self) -> None:
        """The clock went back: a new episode started (keep the counters, drop the step state)."""
        self.first_rx.clear()
        self.ego_rx.clear()
        self._spat_by_stamp.clear()
        for rx in self.outputs_rx.values():
            rx.clear()
        self._prev_ego = None
        self.episode_stamp_ns = 0

    def end_episode(self) -> None:
        """The episode's bridge finished: the next stamps start from 0 again; samples of
        the ended episode still in flight are ignored."""
        with self.lock:
            self._ended_at_ns = self.episode_stamp_ns
            self._new_episode()

    def on_v2v(self, msg) -> None:
        self._mark(_ns(msg.header.stamp))

    def on_spat(self, msg) -> None:
        stamp = _ns(msg.header.stamp)
        if not self._mark(stamp):
            return
        state = self._state_name(msg.movements[0].event_state) if msg.movements else "unknown"
        with self.lock:
            self._spat_by_stamp[stamp] = (state, msg.stop_line_position_m)
            while len(self._spat_by_stamp) > 8:
                self._spat_by_stamp.popitem(last=False)

    def on_ego(self, msg) -> None:
        stamp = _ns(msg.header.stamp)
        if not self._mark(stamp):
            return
        with self.lock:
            self.ego_rx[stamp] = self.first_rx.get(stamp, time.perf_counter())
            while len(self.ego_rx) > 64:
                self.ego_rx.pop(next(iter(self.ego_rx)))
            prev, self._prev_ego = self._prev_ego, (stamp, float(msg.position_m))
            if prev is None:
                return
            spat = self._spat_by_stamp.get(prev[0])
            line = spat[1] if spat is not None else None
            if line is None:
                return
            if prev[1] < line <= msg.position_m:
                # SPaT of step k-1 gives the state in force until step k: the state
                # the CAV crossed the line in.
                state = spat[0]
                self.crossings[state] += 1
                if state == "red":
                    self.red_crossings.append({"stamp_s": stamp * 1e-9, "from_m": prev[1], "to_m": msg.position_m})

    def on_output(self, topic: str, msg) -> None:
        now = time.perf_counter()
        with self.lock:
            rx = self.outputs_rx[topic]
            rx[_ns(msg.header.stamp)] = now
            while len(rx) > 64:
                rx.pop(next(iter(rx)))

    def on_command(self, msg) -> None:
        now = time.perf_counter()
        stamp = _ns(msg.header.stamp)
        mode = self._mode_names.get(msg.mode, str(msg.mode))
        with self.lock:
            self.commands += 1
            self.modes[mode] += 1
            if mode == "fallback":
                self.fallback_reasons[_NUMBER.sub("#", msg.reason)[:160]] += 1
            start = self.ego_rx.pop(stamp, None)
            if start is None:
                self.unmatched_commands += 1
                return
            replan = stamp % 1_000_000_000 == 0
            self.latency_s.append((now - start, replan))
            est = self.outputs_rx["/traffic/estimate"].get(stamp)
            pred = self.outputs_rx["/traffic/prediction"].get(stamp)
            if replan and est is not None and pred is not None:
                self.hops_s.append((est - start, pred - est, now - pred))

    def sim_time_s(self) -> float:
        return self.episode_stamp_ns * 1e-9

    def snapshot(self) -> dict:
        with self.lock:
            return {"commands": self.commands, "modes": dict(self.modes),
                    "fallback_reasons": dict(self.fallback_reasons.most_common(20)),
                    "unmatched_commands": self.unmatched_commands,
                    "stop_line_crossings": dict(self.crossings), "red_light_violations": len(self.red_crossings),
                    "red_crossings": list(self.red_crossings)}


# --------------------------------------------------------------------------- RSS
class RssSampler:
    """Sample the RSS of named processes every ``period_s`` in a thread.

    ``pids`` is a callable returning ``{name: pid}`` (processes may come and go);
    ``sim_time`` a callable returning the cumulative simulated time [s].
    """

    def __init__(self, pids, sim_time, period_s: float = 5.0):
        import psutil

        self._psutil = psutil
        self._pids, self._sim_time, self.period_s = pids, sim_time, period_s
        self.samples: list[dict] = []    # {"wall_s", "sim_s", "rss_mb": {name: MB}}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="rss-sampler", daemon=True)
        self._t0 = time.monotonic()

    def sample(self) -> dict:
        rss = {}
        for name, pid in self._pids().items():
            try:
                rss[name] = self._psutil.Process(pid).memory_info().rss / 2**20
            except (self._psutil.NoSuchProcess, self._psutil.AccessDenied):
                pass
        s = {"wall_s": round(time.monotonic() - self._t0, 2), "sim_s": round(self._sim_time(), 2),
             "rss_mb": {k: round(v, 2) for k, v in rss.items()}}
        self.samples.append(s)
        return s

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            self.sample()

    def start(self) -> "RssSampler":
        self.sample()
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=self.period_s + 1.0)
        self.sample()


def _slope(xs, ys) -> float:
    n = len(xs)
    if n < 3:
        return math.nan
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    return sum((x - mx) * (y - my) for x, y in zip(xs, ys)) / sxx if sxx > 0 else math.nan


def rss_report(samples: list[dict]) -> dict:
    """Per process: start / end / max RSS [MB] and the least-squares slope in MB per
    simulated hour, over the whole run and over its second half (after warm-up)."""
    names = sorted({k for s in samples for k in s["rss_mb"]})
    out = {}
    for name in names:
        pts = [(s["sim_s"] / 3600.0, s["rss_mb"][name]) for s in samples if name in s["rss_mb"]]
        if not pts:
            continue
        xs, ys = zip(*pts)
        half = [(x, y) for x, y in pts if x >= xs[-1] / 2.0]
        out[name] = {"start_mb": ys[0], "end_mb": ys[-1], "max_mb": max(ys), "n_samples": len(ys),
                     "slope_mb_per_sim_hour": _slope(xs, ys),
                     "slope_second_half_mb_per_sim_hour": _slope(*zip(*half)) if len(half) >= 3 else math.nan}
    return out


def print_rss(report: dict, indent: str = "  ") -> None:
    print(f"{indent}{'process':12s}{'start MB':>10s}{'end MB':>10s}{'max MB':>10s}"
          f"{'slope MB/sim-h':>16s}{'2nd half':>10s}")
    for name, r in report.items():
        print(f"{indent}{name:12s}{r['start_mb']:10.1f}{r['end_mb']:10.1f}{r['max_mb']:10.1f}"
              f"{r['slope_mb_per_sim_hour']:16.2f}{r['slope_second_half_mb_per_sim_hour']:10.2f}")


@contextlib.contextmanager
def work_dir(keep: str | None, prefix: str):
    """``keep`` (created, kept afterwards) or a temporary folder removed at the end."""
    if keep:
        Path(keep).mkdir(parents=True, exist_ok=True)
        yield str(keep)
        return
    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        yield tmp
