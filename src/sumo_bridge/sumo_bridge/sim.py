"""SUMO session: the rclpy-free core that the ``sumo_bridge`` node wraps.

One :class:`SumoSession` generates the run files of a scenario, runs SUMO in-process
through libsumo (or through TraCI when libsumo is missing or ``backend='traci'``),
and after each :meth:`SumoSession.step` returns a :class:`~sumo_bridge.records.StepResult`:
the V2V reports of the connected vehicles, the CAV's own state, the SPaT (within the
V2I range), the ground truth and the CAV's state (waiting / driving / done).

CAV modes

* ``external`` -- the CAV follows :meth:`SumoSession.apply_accel`.  The command is applied
  on the next step as the target speed ``max(0, v + a*dt)`` (``vehicle.setSpeed``) under
  SUMO's default speed mode 31, i.e. SUMO keeps its safety checks (safe speed to the
  leader, the vehicle's acceleration/deceleration limits, right of way, braking at
  red).  Whenever the realised speed differs from the commanded one by more than
  ``override_tolerance_mps`` SUMO has intervened: that step counts as an *override*.
  Until the first command SUMO drives the CAV; afterwards the last command holds
  (a late command in real-time mode means the previous one is repeated).
* ``krauss`` -- SUMO's Krauss model drives the CAV (baseline).
* ``glosa``  -- as ``krauss`` plus SUMO's GLOSA device on the CAV.

SPaT is published only while the CAV is upstream of the stop line and at most
``v2i.range_m`` from it; once it has crossed, the movement is passed and no SPaT is
sent (the controller has no signal constraint downstream).

libsumo is a process-global singleton: only one session may be started per process at a
time.  A second :meth:`start` raises :class:`SimulationError`; close the first one (or
use the session as a context manager).  SUMO errors (``TraCIException`` /
``FatalTraCIError``) become :class:`SimulationError`; the session never waits on
anything (libsumo runs in-process), so it cannot hang.
"""

from __future__ import annotations

import math
import threading
import time
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence, Tuple

from ecolc_model.ego import EgoState
from ecolc_model.lane_change_truth import TrueLaneChange
from ecolc_model.reports import V2VReport
from ecolc_model.signal import SpatInfo

from .metrics import CavMetrics, SegmentEnergy, road_load_model, road_load_params
from .records import CAV_DONE, CAV_DRIVING, CAV_WAITING, StepResult, VehicleTruth
from .run_files import RunFiles, find_sumo_binary, generate_run_files
from .scenario import Scenario, load_scenario
from .spat import classify_signal, phase_intervals

__all__ = ["SumoSession", "SimulationError", "CAV_MODES"]

CAV_MODES = ("external", "krauss", "glosa")
DEFAULT_OVERRIDE_TOLERANCE_MPS = 0.01
DEFAULT_SPEED_MODE = 31
SPAT_HORIZON_S = 90.0
VTYPES = ("hv", "cv", "slow", "cav")

_GUARD = threading.Lock()
_ACTIVE: Optional["SumoSession"] = None


class SimulationError(RuntimeError):
    """SUMO failed or the session was used wrongly; the message says what happened."""


def _import_backend(backend: str):
    """(module, exception types) of the requested backend."""
    if backend in ("auto", "libsumo"):
        try:
            import libsumo

            return "libsumo", libsumo, (libsumo.TraCIException, libsumo.FatalTraCIError)
        except ImportError:
            if backend == "libsumo":
                raise SimulationError("backend 'libsumo' requested but libsumo is not "
                                      "installed (pip install libsumo)") from None
    try:
        import traci
        from traci.exceptions import FatalTraCIError, TraCIException
    except ImportError:
        raise SimulationError("neither libsumo nor traci is installed "
                              "(pip install libsumo eclipse-sumo)") from None
    return "traci", traci, (TraCIException, FatalTraCIError)


class _Corridor:
    """Maps (road id, lane position) to metres along the corridor.

    ``off_edges`` (the on-ramp) are roads off the corridor: a vehicle there, or on the
    junction lane that leads from one of them onto the corridor, is not on the corridor
    yet (:meth:`on_corridor`), so it is in neither the ground truth nor V2V."""

    def __init__(self, sumo, route_edges: Sequence[str], off_edges: Sequence[str] = ()) -> None:
        self.offset_m: Dict[str, float] = {}
        self.scale: Dict[str, float] = {}
        self.off_roads: set = set(off_edges)
        for edge in off_edges:
            for idx in range(sumo.edge.getLaneNumber(edge)):
                for link in sumo.lane.getLinks(f"{edge}_{idx}"):
                    if link[4] and link[4].startswith(":"):
                        self.off_roads.add(link[4].rsplit("_", 1)[0])
        # the network lies on the x axis (netconvert's normalisation off): an edge starts
        # at the x of its shape, so a junction of some length (the on-ramp's merge) keeps
        # positions right; internal (junction) lanes run at their geometric speed
        x = 0.0
        for edge in route_edges:
            lane0 = f"{edge}_0"
            self.offset_m[edge] = sumo.lane.getShape(lane0)[0][0]
            self.scale[edge] = 1.0
            for idx in range(sumo.edge.getLaneNumber(edge)):
                for link in sumo.lane.getLinks(f"{edge}_{idx}"):
                    internal = link[4]
                    if internal and internal.startswith(":"):
                        iedge = internal.rsplit("_", 1)[0]
                        self.off_roads.discard(iedge)   # shared with the main road: on it
                        ilen = sumo.lane.getLength(internal)
                        shape = sumo.lane.getShape(internal)
                        geo = sum(math.dist(a, b) for a, b in zip(shape[:-1], shape[1:]))
                        self.offset_m[iedge] = shape[0][0]
                        self.scale[iedge] = geo / ilen if ilen > 0 else 0.0
            x = self.offset_m[edge] + sumo.lane.getLength(lane0)
        self.length_m = x

    def on_corridor(self, road_id: str) -> bool:
        return road_id not in self.off_roads

    def position_m(self, road_id: str, lane_pos_m: float) -> float:
        off = self.offset_m.get(road_id)
        if off is None:
            raise SimulationError(f"vehicle on unexpected road {road_id!r}")
        return off + lane_pos_m * self.scale[road_id]


def _oracle_event(e: Any) -> TrueLaneChange:
    """One told lane change, a :class:`TrueLaneChange` or its JSON object with the fields'
    types checked (ValueError: what is wrong)."""
    if isinstance(e, TrueLaneChange):
        return e
    try:
        return TrueLaneChange.from_dict(e)
    except ValueError as exc:
        raise ValueError(f"oracle_events: {exc}") from exc


class SumoSession:
    """One SUMO run of a scenario (see the module docstring).

    ``scenario`` is a :class:`~sumo_bridge.scenario.Scenario` or anything
    :func:`~sumo_bridge.scenario.load_scenario` accepts (path, mapping, ``None`` for the
    default).  ``run_dir`` is the run's folder; the SUMO files go to ``run_dir/sumo``
    (regenerated at :meth:`start`) together with SUMO's log ``sumo.log``, so other
    outputs of the run (bags, summary JSON) may live in ``run_dir`` itself.
    ``sumo_binary`` is used by the TraCI backend only (e.g. ``sumo-gui``); libsumo runs
    in-process.  ``backend`` is ``auto`` (libsumo, else TraCI), ``libsumo`` or ``traci``.
    """

    def __init__(self, scenario: Any, run_dir: Any, cav_mode: str = "external",
                 sumo_binary: Optional[str] = None, *, backend: str = "auto",
                 override_tolerance_mps: float = DEFAULT_OVERRIDE_TOLERANCE_MPS,
                 speed_mode: int = DEFAULT_SPEED_MODE,
                 extra_sumo_args: Sequence[str] = (),
                 record_lc_state: bool = False,
                 oracle_events: Optional[Sequence[Any]] = None) -> None:
        if cav_mode not in CAV_MODES:
            raise ValueError(f"cav_mode: {cav_mode!r} is not one of {', '.join(CAV_MODES)}")
        if backend not in ("auto", "libsumo", "traci"):
            raise ValueError(f"backend: {backend!r} is not one of auto, libsumo, traci")
        if not (override_tolerance_mps > 0):
            raise ValueError("override_tolerance_mps must be > 0")
        self.scenario: Scenario = (scenario if isinstance(scenario, Scenario)
                                   else load_scenario(scenario))
        self.run_dir = Path(run_dir)
        self.cav_mode = cav_mode
        self.sumo_binary = sumo_binary
        self.backend_requested = backend
        self.override_tolerance_mps = float(override_tolerance_mps)
        self.speed_mode = int(speed_mode)
        self.extra_sumo_args = tuple(extra_sumo_args)
        # evaluation only (eco-oracle): future_lane_changes() answers from these lane
        # changes (a previous lockstep run's ``lane_changes``)
        self._replay: Optional[List[TrueLaneChange]] = None
        if oracle_events is not None:
            self._replay = sorted((_oracle_event(e) for e in oracle_events), key=lambda e: e.time_s)
        # evaluation only: LC2013's own decisions per vehicle and step (sumo_bridge.lc_truth);
        # off by default: four extra libsumo calls per vehicle and step
        self.record_lc_state = bool(record_lc_state)
        self.lc_states: List[Any] = []
        self.lc_state_wall_s = 0.0
        self.backend: Optional[str] = None
        self.files: Optional[RunFiles] = None
        self._sumo = None
        self._errors: Tuple[type, ...] = ()
        self._started = False
        self._closed = False
        self._loaded = False
        self._cav_id = self.scenario.controlled_cav.vehicle_id
        self._reset_state()

    # ------------------------------------------------------------------ lifecycle

    def _reset_state(self) -> None:
        self.time_s = 0.0
        self.steps = 0
        self.cav_state = CAV_WAITING
        self._vtype: Dict[str, str] = {}
        self._last_lane: Dict[str, int] = {}
        self._accel_cmd: Optional[float] = None
        self._commanded_steps = 0
        self.overrides = 0
        self._max_override_mps = 0.0
        self._collisions: set = set()
        self._cav_leader_prev: Optional[str] = None
        self._cav_lane_prev: Optional[int] = None
        self.cut_ins: List[Dict[str, Any]] = []
        # every lane change on the corridor's edges (truth, same fields as future_lane_changes)
        self.lane_changes: List[TrueLaneChange] = []
        self._edge_lane: Dict[str, int] = {}
        self._wall_s = 0.0
        self._last_ego: Optional[EgoState] = None
        g = self.scenario.geometry
        power_fn, self.energy_model = road_load_model(self.scenario.cav_energy)
        self._metrics = CavMetrics(g.segment_start_m, g.segment_end_m,
                                   self.scenario.simulation.step_s, power_fn,
                                   road_load_params(self.scenario.cav_energy))
        self._segment_energy = SegmentEnergy(g.segment_start_m, g.segment_end_m, power_fn)

    def start(self) -> "SumoSession":
        """Generate the run files and load SUMO.  Returns ``self``."""
        global _ACTIVE
        if self._started:
            raise SimulationError("session already started")
        with _GUARD:
            if _ACTIVE is not None:
                raise SimulationError(
                    "another SumoSession is active in this process; libsumo is a "
                    "process-global singleton, close the other session first")
            _ACTIVE = self
        try:
            self.backend, self._sumo, self._errors = _import_backend(self.backend_requested)
            self.files = generate_run_files(self.scenario, self.run_dir / "sumo", overwrite=True)
            self._load_sumo()
        except BaseException:
            self._release()
            raise
        self._started = True
        return self

    def _sumo_command(self) -> List[str]:
        binary = self.sumo_binary or (find_sumo_binary("sumo") if self.backend == "traci"
                                      else "sumo")
        cmd = [binary, "-c", str(self.files.sumocfg_file),
               "--log", str(self.files.run_dir / "sumo.log")]
        if self.cav_mode == "glosa":
            cmd += ["--device.glosa.explicit", self._cav_id]
        return cmd + list(self.extra_sumo_args)

    def _load_sumo(self) -> None:
        s = self._sumo
        try:
            s.start(self._sumo_command())
            self._loaded = True
            from .corridor_layout import UPSTREAM_EDGE, corridor_layout
            from .sumo_xml import TLS_PROGRAM_ID

            layout = corridor_layout(self.scenario)
            self._corridor = _Corridor(s, layout.route_edges,
                                       (layout.ramp.edge_id,) if layout.ramp else ())
            tls = self.scenario.signal.intersection_id
            if s.trafficlight.getProgram(tls) != TLS_PROGRAM_ID:
                s.trafficlight.setProgram(tls, TLS_PROGRAM_ID)
            logic = next(lg for lg in s.trafficlight.getAllProgramLogics(tls)
                         if lg.programID == TLS_PROGRAM_ID)
            self._phases = [(p.duration, p.state) for p in logic.phases]
            self._link_of_lane: Dict[int, int] = {}
            for link_index, links in enumerate(s.trafficlight.getControlledLinks(tls)):
                for incoming, _outgoing, _via in links:
                    lane_idx = int(incoming.rsplit("_", 1)[1])
                    self._link_of_lane.setdefault(lane_idx, link_index)
            self.stop_line_m = self._corridor.offset_m[UPSTREAM_EDGE] + s.lane.getLength(
                f"{UPSTREAM_EDGE}_0")
            self.time_s = s.simulation.getTime()
        except self._errors as exc:
            self._shutdown_backend()
            raise SimulationError(f"SUMO failed to start ({self.files.sumocfg_file}): {exc}; "
                                  f"see {self.files.run_dir / 'sumo.log'}") from exc

    def close(self) -> None:
        """Stop SUMO and free the process-wide slot (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._shutdown_backend()
        self._release()

    def _shutdown_backend(self) -> None:
        if self._sumo is not None and getattr(self, "_loaded", False):
            self._loaded = False
            try:
                self._sumo.close()
            except Exception:  # noqa: BLE001 - already closed / connection gone
                pass

    def _release(self) -> None:
        global _ACTIVE
        with _GUARD:
            if _ACTIVE is self:
                _ACTIVE = None

    def __enter__(self) -> "SumoSession":
        return self.start() if not self._started else self

    def __exit__(self, *exc) -> None:
        self.close()

    # ------------------------------------------------------------------ control

    def apply_accel(self, accel_mps2: float) -> None:
        """Command the CAV's acceleration for the next step (``external`` mode only)."""
        if self.cav_mode != "external":
            raise SimulationError(f"apply_accel needs cav_mode 'external' (this session "
                                  f"runs {self.cav_mode!r})")
        a = float(accel_mps2)
        if not math.isfinite(a):
            raise ValueError(f"accel_mps2 must be finite, got {accel_mps2!r}")
        self._accel_cmd = a

    @property
    def done(self) -> bool:
        """The CAV has left the segment (plus the margin), or the end time is reached."""
        end = self.scenario.simulation.end_s
        return self.cav_state == CAV_DONE or self.time_s >= end - 1e-9

    # ------------------------------------------------------------------ stepping

    def step(self) -> StepResult:
        """Advance SUMO by one step and return what is observed after it."""
        if not self._started or self._closed:
            raise SimulationError("step() needs a started, open session")
        if self.time_s >= self.scenario.simulation.end_s - 1e-9:
            raise SimulationError(f"end time {self.scenario.simulation.end_s} s reached")
        wall0 = time.perf_counter()
        try:
            commanded = self._apply_command()
            self._sumo.simulationStep()
            result = self._observe(commanded)
        except self._errors as exc:
            t = self.time_s
            self.close()
            raise SimulationError(f"SUMO error at t = {t:.2f} s: {exc}") from exc
        self._wall_s += time.perf_counter() - wall0
        return result

    def _apply_command(self) -> Optional[float]:
        """Set the CAV's target speed for this step; returns it (None: SUMO drives)."""
        if (self.cav_mode != "external" or self._accel_cmd is None
                or self.cav_state != CAV_DRIVING):
            return None
        v = self._sumo.vehicle.getSpeed(self._cav_id)
        v_cmd = max(0.0, v + self._accel_cmd * self.scenario.simulation.step_s)
        self._sumo.vehicle.setSpeed(self._cav_id, v_cmd)
        return v_cmd

    def _observe(self, commanded: Optional[float]) -> StepResult:
        s = self._sumo
        v = s.vehicle
        self.time_s = t = s.simulation.getTime()
        self.steps += 1
        truth: List[VehicleTruth] = []
        lanes_now: Dict[str, int] = {}
        for vid in v.getIDList():
            vtype = self._vtype.get(vid)
            if vtype is None:
                vtype = self._vtype[vid] = v.getTypeID(vid)
                if vtype not in VTYPES:
                    raise SimulationError(f"vehicle {vid!r} has unknown type {vtype!r}")
            road = v.getRoadID(vid)
            if not self._corridor.on_corridor(road):
                continue            # on the on-ramp: not on the corridor yet
            lane = v.getLaneIndex(vid)
            lanes_now[vid] = lane
            tr = VehicleTruth(vid, vtype, lane, self._corridor.position_m(road, v.getLanePosition(vid)),
                              v.getSpeed(vid), v.getAcceleration(vid))
            truth.append(tr)
            if not road.startswith(":"):    # a junction's internal lane keeps the last edge lane
                before = self._edge_lane.get(vid)
                if before is not None and before != lane:
                    self.lane_changes.append(self._lane_change(t, tr, before))
                self._edge_lane[vid] = lane
        by_id = {tr.vehicle_id: tr for tr in truth}
        if self.record_lc_state:
            self._record_lc_state(t, truth)
        self._update_collisions()

        cav = by_id.get(self._cav_id)
        ego = None
        spat, signal_group = None, 0
        if cav is not None and self.cav_state == CAV_WAITING:
            self.cav_state = CAV_DRIVING
            if not self.scenario.controlled_cav.allow_lane_change:
                v.setLaneChangeMode(self._cav_id, 0)
            if self.cav_mode == "external":
                v.setSpeedMode(self._cav_id, self.speed_mode)
        if self.cav_state == CAV_DRIVING:
            if cav is None:
                self.cav_state = CAV_DONE  # arrived at the end of the corridor
            else:
                ego = self._ego(cav)
                self._metrics.observe(t, cav.position_m, cav.speed_mps, cav.accel_mps2,
                                      v.getElectricityConsumption(self._cav_id),
                                      ego.has_leader, ego.gap_m, ego.leader_speed_mps)
                self._count_override(commanded, cav.speed_mps)
                self._detect_cut_in(t, cav, ego, lanes_now)
                g = self.scenario.geometry
                if cav.position_m >= g.segment_end_m + self.scenario.simulation.done_margin_m:
                    self.cav_state = CAV_DONE
                    ego = None
                else:
                    spat, signal_group = self._spat(cav)
        m = self._metrics
        self._segment_energy.observe(
            t, ((tr.vehicle_id, tr.position_m, tr.speed_mps, tr.accel_mps2) for tr in truth),
            active=m.entry_s is not None and (m.exit_s is None or m.exit_s > t - self.scenario.simulation.step_s))
        self._last_lane = lanes_now
        self._last_ego = ego
        v2v = self._v2v(truth, t, cav if self.cav_state == CAV_DRIVING else None)
        return StepResult(t, v2v, ego, spat, tuple(truth), self.cav_state, signal_group)

    def _lane_change(self, t: float, tr: VehicleTruth, from_lane: int) -> TrueLaneChange:
        """One lane change seen after the step that ended at ``t`` (dated to the step's middle)."""
        return TrueLaneChange(time_s=t - 0.5 * self.scenario.simulation.step_s, vehicle_id=tr.vehicle_id,
                              from_lane=int(from_lane), to_lane=int(tr.lane), speed_mps=float(tr.speed_mps),
                              position_m=float(tr.position_m))

    def _record_lc_state(self, t: float, truth: Sequence[VehicleTruth]) -> None:
        from .lc_truth import LaneChangeStateRecord

        w0 = time.perf_counter()
        v = self._sumo.vehicle
        n_lanes = self.scenario.geometry.lanes
        for tr in truth:
            vid = tr.vehicle_id
            try:
                left = v.getLaneChangeState(vid, 1)[0] if tr.lane < n_lanes - 1 else 0
                right = v.getLaneChangeState(vid, -1)[0] if tr.lane > 0 else 0
                lp = float(v.getParameter(vid, "laneChangeModel.speedGainLP"))
                rp = float(v.getParameter(vid, "laneChangeModel.speedGainRP"))
            except (*self._errors, ValueError):
                continue        # not an LC2013 vehicle, or on a junction's internal lane
            self.lc_states.append(LaneChangeStateRecord(t, vid, tr.lane, int(left), int(right), lp, rp))
        self.lc_state_wall_s += time.perf_counter() - w0

    def future_lane_changes(self, horizon_s: float) -> List[TrueLaneChange]:
        """Evaluation only (the ``eco-oracle`` controller): the lane changes of the session's
        ``oracle_events`` in (now, now + ``horizon_s``], each a
        :class:`~ecolc_model.lane_change_truth.TrueLaneChange` as :attr:`lane_changes` holds them. Exact for a
        run whose traffic is the recorded run's; ``ecolc_eval.studies.oracle_replay`` iterates runs
        towards that and scores how far each got. (Rolling SUMO ahead from
        ``simulation.saveState`` and restoring it is not exact: ``loadState`` does not give
        back the per-lane random draws nor the junction's approach state.)"""
        if self._replay is None:
            raise SimulationError("future_lane_changes needs a session started with oracle_events")
        t0 = self.time_s
        return [e for e in self._replay if t0 < e.time_s <= t0 + horizon_s + 1e-9]

    def _leader(self, vid: str) -> Tuple[str, float, float]:
        """(leader id or "", bumper-to-bumper gap, leader speed) within sensing range."""
        v = self._sumo.vehicle
        rng = self.scenario.v2v.sensing_range_m
        res = v.getLeader(vid, rng)
        if not res or not res[0]:
            return "", math.inf, math.nan
        gap = res[1] + v.getMinGap(vid)  # getLeader's distance excludes the own minGap
        if gap > rng:
            return "", math.inf, math.nan
        return res[0], gap, v.getSpeed(res[0])

    def _ego(self, cav: VehicleTruth) -> EgoState:
        lid, gap, lspeed = self._leader(self._cav_id)
        return EgoState(cav.position_m, cav.speed_mps, cav.accel_mps2, cav.lane, bool(lid),
                        gap, lspeed, lid)

    def _v2v(self, truth: Sequence[VehicleTruth], t: float,
             cav: Optional[VehicleTruth]) -> Tuple[V2VReport, ...]:
        comm = self.scenario.v2v.comm_range_m
        out = []
        for tr in truth:
            if tr.vtype != "cv":
                continue
            if comm is not None and cav is not None and abs(tr.position_m - cav.position_m) > comm:
                continue
            lid, gap, lspeed = self._leader(tr.vehicle_id)
            out.append(V2VReport(tr.vehicle_id, tr.lane, tr.position_m, tr.speed_mps,
                                 tr.accel_mps2, t, bool(lid), gap, lspeed))
        return tuple(out)

    def signal_state(self, lane: int) -> str:
        """State ('green' | 'yellow' | 'red') of the signal for ``lane`` as SUMO applied it
        during the step just taken.  (SPaT's ``state`` is the one in effect from now on;
        they differ only at the instant of a switch.)"""
        state = self._sumo.trafficlight.getRedYellowGreenState(self.scenario.signal.intersection_id)
        return classify_signal(state[self._link_of_lane[lane]])

    def _spat(self, cav: VehicleTruth) -> Tuple[Optional[SpatInfo], int]:
        """The SPaT of the CAV's movement and its signal group (None, 0 out of V2I range)."""
        dist = self.stop_line_m - cav.position_m
        if dist < 0.0 or dist > self.scenario.v2i.range_m:
            return None, 0
        tl = self._sumo.trafficlight
        tls = self.scenario.signal.intersection_id
        link = self._link_of_lane.get(cav.lane, 0)
        intervals = phase_intervals(self._phases, link, tl.getPhase(tls), tl.getNextSwitch(tls),
                                    SPAT_HORIZON_S)
        # SUMO switches at the start of the next step: a phase whose end is "now" is over.
        # Intervals are half-open [start, end); the state is the one in effect from now on.
        now = self.time_s
        intervals = [iv for iv in intervals if iv.end_s > now + 1e-9]
        return SpatInfo(self.stop_line_m, tuple(intervals), now), link + 1

    def _count_override(self, commanded: Optional[float], realised_mps: float) -> None:
        if commanded is None:
            return
        self._commanded_steps += 1
        err = abs(realised_mps - commanded)
        if err > self.override_tolerance_mps:
            self.overrides += 1
            self._max_override_mps = max(self._max_override_mps, err)

    def _detect_cut_in(self, t: float, cav: VehicleTruth, ego: EgoState,
                       lanes_now: Dict[str, int]) -> None:
        """A vehicle that became the CAV's leader by changing into the CAV's lane."""
        lid = ego.leader_id or None
        if (lid and lid != self._cav_leader_prev and self._cav_lane_prev == cav.lane
                and lid in self._last_lane and self._last_lane[lid] != lanes_now.get(lid)):
            self.cut_ins.append({"time_s": t, "vehicle_id": lid,
                                 "from_lane": self._last_lane[lid], "to_lane": cav.lane,
                                 "position_m": cav.position_m + ego.gap_m,
                                 "gap_m": ego.gap_m})
        self._cav_leader_prev = lid
        self._cav_lane_prev = cav.lane

    def _update_collisions(self) -> None:
        for c in self._sumo.simulation.getCollisions():
            self._collisions.add((c.collider, c.victim))

    # ------------------------------------------------------------------ results

    def summary(self) -> Dict[str, Any]:
        """Run summary (JSON-serialisable)."""
        m = self._metrics.as_dict()
        m.update(self._metrics.sumo_model_energy())
        m.update(self._segment_energy.as_dict())
        cav_collisions = sum(1 for pair in self._collisions if self._cav_id in pair)
        return {
            "scenario": self.scenario.name,
            "seed": self.scenario.seed,
            "cav_mode": self.cav_mode,
            "cav_id": self._cav_id,
            "backend": self.backend,
            "cav_state": self.cav_state,
            "sim_time_s": self.time_s,
            "steps": self.steps,
            "wall_time_s": self._wall_s,
            "energy_model": self.energy_model,
            **m,
            "collisions": len(self._collisions),
            "cav_collisions": cav_collisions,
            "overrides": self.overrides,
            "commanded_steps": self._commanded_steps,
            "max_override_mps": self._max_override_mps,
            "override_tolerance_mps": self.override_tolerance_mps,
            "lane_changes_in_front": len(self.cut_ins),
            "lane_changes_total": len(self.lane_changes),
            "cut_ins": list(self.cut_ins),
        }
