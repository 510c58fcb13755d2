"""Scenario as data: schema, validation and loading of scenario YAML files.

A scenario describes the corridor (geometry, signal plan, V2I/V2V ranges), the traffic
demand (volumes per lane, market-penetration rate, slow-vehicle share), the vehicle
types (paper, tables ``tableparams`` and ``tableparameters``), the controlled CAV and
the simulation settings.  It is loaded into frozen dataclasses; every field has a
type and an allowed range, and a wrong file raises :class:`ScenarioError` whose message
names the dotted field path and the allowed range or type, for example::

    demand.mpr: 1.7 is out of range [0, 1]

Unknown keys are errors too.  Missing keys take the paper's values (the dataclass
defaults), so a scenario file may be partial; the shipped ``scenarios/default.yaml``
spells every field out and equals the defaults.

:func:`sumo_bridge.run_files.generate_run_files` turns a scenario into the SUMO files
of one run (this module is the schema only and imports no generation code).

Lane indices are SUMO's: 0 is the rightmost lane (the paper's slow "lane 1"), 1 the
fast target lane (the paper's "lane 2").  Positions are metres along the corridor from
its entrance.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import os
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, Optional, Tuple, Union

import yaml

from ecolc_common.cli import UserError
from ecolc_model.vehicle import CAV as _CAV

__all__ = [
    "ScenarioError",
    "parse_override_items",
    "SimulationSettings",
    "Geometry",
    "FixedTimeProgram",
    "V2I",
    "V2V",
    "Demand",
    "ControlledCav",
    "VehicleType",
    "CavEnergy",
    "Glosa",
    "VehicleTypes",
    "LaneDrop",
    "BusStop",
    "OnRamp",
    "Scenario",
    "load_scenario",
    "default_scenario_path",
    "scenario_to_dict",
    "apply_overrides",
]


class ScenarioError(UserError):
    """A scenario file or dict is invalid. ``problems`` holds one ``"<field>: <what>"``
    text per invalid field (prefixed with the file when it came from one), all of them,
    not just the first; ``str()`` joins them with newlines. A ``ValueError``."""

    def prefixed(self, origin: str) -> "ScenarioError":
        """The same problems, each prefixed with ``origin`` (``"path: "``)."""
        return ScenarioError(problems=[f"{origin}{p}" for p in self.problems])


# --------------------------------------------------------------------------------------
# field specification helpers
# --------------------------------------------------------------------------------------


def _spec(default: Any, lo: Optional[float] = None, hi: Optional[float] = None, *,
          lo_open: bool = False, hi_open: bool = False,
          choices: Optional[Tuple[str, ...]] = None, doc: str = "") -> Any:
    """A dataclass field with its validation rule stored in the metadata."""
    meta = {"lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open,
            "choices": choices, "doc": doc}
    if isinstance(default, (list, dict)):
        raise TypeError("mutable defaults are not allowed; use tuples")
    return field(default=default, metadata=meta)


def _range_text(meta: Mapping[str, Any]) -> str:
    lo, hi = meta.get("lo"), meta.get("hi")
    left = "(" if (meta.get("lo_open") or lo is None) else "["
    right = ")" if (meta.get("hi_open") or hi is None) else "]"
    lo_s = "-inf" if lo is None else _num_text(lo)
    hi_s = "inf" if hi is None else _num_text(hi)
    return f"{left}{lo_s}, {hi_s}{right}"


def _num_text(x: float) -> str:
    if isinstance(x, float) and x.is_integer():
        return str(int(x))
    return str(x)


# --------------------------------------------------------------------------------------
# schema
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SimulationSettings:
    """SUMO run settings."""

    step_s: float = _spec(0.5, 0.01, 5.0, doc="SUMO step length; the estimator runs every 0.5 s")
    end_s: float = _spec(300.0, 1.0, 86400.0, doc="simulation end time")
    done_margin_m: float = _spec(
        10.0, 0.0, 1000.0,
        doc="the run is done once the CAV is this far past the end of the 700 m segment")
    collision_check_junctions: bool = _spec(True, doc="SUMO --collision.check-junctions")
    eager_insert: bool = _spec(
        True, doc="SUMO --eager-insert: a vehicle blocked in one lane does not delay "
                  "insertions in the other lane")


@dataclass(frozen=True)
class Geometry:
    """One-way multi-lane corridor with one signal.

    Layout along the corridor: ``approach_m`` (before the V2I range) + ``before_signal_m``
    (inside the V2I range, up to the stop line) + ``after_signal_m`` + ``runout_m``
    (a short exit beyond the evaluated segment so the CAV can leave it cleanly).
    """

    approach_m: float = _spec(150.0, 0.0, 10000.0)
    before_signal_m: float = _spec(350.0, 10.0, 10000.0)
    after_signal_m: float = _spec(350.0, 10.0, 10000.0)
    runout_m: float = _spec(50.0, 0.0, 10000.0)
    lanes: int = _spec(2, 1, 6)
    lane_width_m: float = _spec(3.2, 2.0, 5.0)
    speed_limit_mps: float = _spec(15.0, 1.0, 70.0)

    @property
    def signal_m(self) -> float:
        """Nominal stop-line position (the generated network places it exactly here)."""
        return self.approach_m + self.before_signal_m

    @property
    def segment_start_m(self) -> float:
        """Start of the evaluated segment (before_signal_m upstream of the signal)."""
        return self.approach_m

    @property
    def segment_end_m(self) -> float:
        """End of the evaluated segment (after_signal_m downstream of the signal)."""
        return self.signal_m + self.after_signal_m

    @property
    def length_m(self) -> float:
        """Total corridor length."""
        return self.segment_end_m + self.runout_m


@dataclass(frozen=True)
class FixedTimeProgram:
    """Fixed-time plan: green, then yellow, then red; ``offset_s`` as in SUMO's tlLogic."""

    intersection_id: str = _spec("tls")
    green_s: float = _spec(20.0, 1.0, 600.0)
    yellow_s: float = _spec(2.0, 0.0, 60.0)
    red_s: float = _spec(20.0, 1.0, 600.0)
    offset_s: float = _spec(0.0, -3600.0, 3600.0)

    @property
    def cycle_s(self) -> float:
        return self.green_s + self.yellow_s + self.red_s


@dataclass(frozen=True)
class V2I:
    """Vehicle-to-infrastructure (SPaT) range, measured upstream of the stop line."""

    range_m: float = _spec(350.0, 0.0, 10000.0)


@dataclass(frozen=True)
class V2V:
    """What connected vehicles report."""

    sensing_range_m: float = _spec(
        150.0, 1.0, 1000.0, doc="how far a CV's own sensor sees its leader")
    comm_range_m: Optional[float] = _spec(
        None, 1.0, 10000.0,
        doc="reports from CVs farther than this from the CAV are not received; "
            "null = the whole corridor")


@dataclass(frozen=True)
class Demand:
    """Random departures over ``window_s``; one volume and one slow share per lane."""

    window_s: float = _spec(50.0, 1.0, 86400.0)
    volumes_vphpl: Tuple[float, ...] = _spec((1300.0, 1300.0), 0.0, 3600.0,
                                             doc="veh/h per lane, one value per lane index")
    mpr: float = _spec(0.7, 0.0, 1.0, doc="expected share of connected vehicles per lane")
    slow_share: Tuple[float, ...] = _spec((0.15, 0.0), 0.0, 1.0,
                                          doc="share of slow vehicles, one value per lane")
    depart_speed: str = _spec("max", choices=("max", "desired", "speedLimit", "0"))


@dataclass(frozen=True)
class ControlledCav:
    """Which generated vehicle becomes the controlled CAV.

    Rule ``last_connected``: in ``lane``, take the connected vehicles in departure
    order and pick the ``index_from_end``-th from the end (0 = the last connected
    vehicle of the platoon, as in the paper).  If the lane has fewer connected
    vehicles than that, the last vehicle of the lane is taken instead (and counted
    as connected).
    """

    vehicle_id: str = _spec("cav")
    lane: int = _spec(1, 0, 5)
    rule: str = _spec("last_connected", choices=("last_connected",))
    index_from_end: int = _spec(0, 0, 1000)
    allow_lane_change: bool = _spec(False, doc="if false the CAV keeps its lane")


@dataclass(frozen=True)
class VehicleType:
    """SUMO vType parameters (Krauss car following, LC2013 lane changing)."""

    length_m: float = _spec(5.0, 1.0, 30.0)
    min_gap_m: float = _spec(2.5, 0.0, 20.0)
    accel_mps2: float = _spec(2.6, 0.1, 10.0)
    decel_mps2: float = _spec(4.5, 0.1, 15.0)
    emergency_decel_mps2: float = _spec(9.0, 0.1, 15.0)
    tau_s: float = _spec(1.0, 0.1, 5.0)
    sigma: float = _spec(0.5, 0.0, 1.0, doc="Krauss driver imperfection")
    max_speed_mps: float = _spec(15.0, 0.5, 70.0)
    speed_factor: float = _spec(1.0, 0.1, 2.0)
    speed_dev: float = _spec(0.1, 0.0, 1.0)
    lc_model: str = _spec("LC2013", choices=("LC2013",))
    lc_speed_gain: float = _spec(1.0, 0.0, 100.0, doc="LC2013 lcSpeedGain")
    lc_keep_right: float = _spec(0.0, 0.0, 100.0, doc="LC2013 lcKeepRight")
    lc_cooperative: float = _spec(1.0, 0.0, 1.0, doc="LC2013 lcCooperative")
    lc_strategic: float = _spec(
        1.0, -1.0, 100.0, doc="LC2013 lcStrategic: eagerness for mandatory (route) lane "
                              "changes, higher = earlier; -1 switches them off")
    lc_assertive: float = _spec(
        1.0, 0.0, 100.0, lo_open=True,
        doc="LC2013 lcAssertive: > 1 accepts smaller gaps in the target lane")
    color: str = _spec("1,1,0")


@dataclass(frozen=True)
class CavEnergy:
    """Electric powertrain of the CAV, shared by SUMO's battery device and the
    road-load model used in the summary (docs/method.md: m = 1550 kg, k_m = 1.1,
    C_RR = 0.8 % = 0.008; C_D and A_f are our choice: a compact EV)."""

    emission_class: str = _spec("Energy/unknown", choices=("Energy/unknown",))
    # defaults: the one vehicle description, ecolc_model.vehicle.CAV
    mass_kg: float = _spec(_CAV.mass_kg, 100.0, 50000.0)
    rotating_mass_factor: float = _spec(_CAV.rotating_mass_factor, 1.0, 2.0, doc="k_m")
    rolling_resistance: float = _spec(_CAV.rolling_resistance, 0.0, 0.1, doc="C_RR (0.8 %)")
    drag_coefficient: float = _spec(_CAV.drag_coefficient, 0.0, 2.0, doc="C_D")
    frontal_area_m2: float = _spec(_CAV.frontal_area_m2, 0.1, 15.0, doc="A_f")
    air_density_kgpm3: float = _spec(_CAV.air_density_kgpm3, 0.5, 2.0)
    propulsion_efficiency: float = _spec(0.9, 0.01, 1.0)
    recuperation_efficiency: float = _spec(0.6, 0.0, 1.0)
    auxiliary_power_W: float = _spec(0.0, 0.0, 20000.0)
    battery_capacity_Wh: float = _spec(60000.0, 1.0, 1.0e6)
    initial_charge_Wh: float = _spec(30000.0, 0.0, 1.0e6)


@dataclass(frozen=True)
class Glosa:
    """SUMO GLOSA device settings for ``cav_mode='glosa'``."""

    range_m: float = _spec(350.0, 1.0, 10000.0)
    min_speed_mps: float = _spec(5.0, 0.0, 70.0)
    max_speedfactor: float = _spec(1.0, 1.0, 2.0)


def _hv() -> VehicleType:
    return VehicleType()


def _cv() -> VehicleType:
    # Paper Table "tableparameters": headway 0.9 s; "imperfection 1" read as driving
    # perfection 1 (sigma = 0): the text says CVs are partially automated and less
    # imperfect than HVs (HV 0.5 is the same under both readings).
    return VehicleType(tau_s=0.9, sigma=0.0, color="0,0.6,1")


def _slow() -> VehicleType:
    # The paper's "bus" row: decel 3 m/s^2; slower maximum speed.
    return VehicleType(decel_mps2=3.0, max_speed_mps=8.0, speed_dev=0.0, color="0.5,0.5,0.5")


def _cav() -> VehicleType:
    return VehicleType(sigma=0.0, speed_dev=0.0, lc_speed_gain=0.0, lc_cooperative=0.0,
                       accel_mps2=_CAV.accel_max_mps2, decel_mps2=_CAV.decel_max_mps2,
                       color="1,0,0")


@dataclass(frozen=True)
class VehicleTypes:
    """The four vehicle types; their SUMO vType ids are the field names."""

    hv: VehicleType = field(default_factory=_hv)
    cv: VehicleType = field(default_factory=_cv)
    slow: VehicleType = field(default_factory=_slow)
    cav: VehicleType = field(default_factory=_cav)


@dataclass(frozen=True)
class LaneDrop:
    """A lane that ends before the signal: from ``end_m`` to the corridor's end it is
    closed (SUMO ``disallow="all"``), so its vehicles must change lanes before ``end_m``
    (LC2013's strategic changes)."""

    lane: int = _spec(0, 0, 5, doc="the lane that ends (SUMO index)")
    end_m: float = _spec(350.0, 1.0, 10000.0, doc="where it ends, metres along the corridor")


@dataclass(frozen=True)
class BusStop:
    """A bus stop (SUMO ``busStop``) in one lane upstream of the signal; every vehicle of
    ``vehicle_type`` stops there for ``dwell_s``, and the vehicles behind it wait or
    change lanes (LC2013)."""

    lane: int = _spec(0, 0, 5, doc="the stop's lane (SUMO index)")
    start_m: float = _spec(300.0, 1.0, 10000.0, doc="its upstream end, corridor metres")
    length_m: float = _spec(20.0, 5.0, 200.0)
    dwell_s: float = _spec(15.0, 0.5, 600.0, doc="how long each bus stands at it")
    vehicle_type: str = _spec("slow", choices=("slow", "hv", "cv"), doc="the vehicles that stop")


@dataclass(frozen=True)
class OnRamp:
    """A one-lane on-ramp that joins the rightmost lane at ``merge_m`` (a priority
    junction: the ramp yields to the main road).  Its vehicles depart at random times
    over ``demand.window_s``, connected with the probability of ``demand.mpr``."""

    merge_m: float = _spec(300.0, 1.0, 10000.0, doc="where the ramp joins lane 0, corridor metres")
    length_m: float = _spec(150.0, 20.0, 2000.0, doc="ramp length up to the merge")
    volume_vph: float = _spec(400.0, 0.0, 3600.0, doc="veh/h on the ramp")
    slow_share: float = _spec(0.0, 0.0, 1.0, doc="share of slow vehicles on the ramp")
    speed_limit_mps: float = _spec(15.0, 1.0, 70.0)


@dataclass(frozen=True)
class Scenario:
    """A complete scenario.  Build it with :func:`load_scenario`."""

    version: int = _spec(1, 1, 1)
    name: str = _spec("paper_two_lane")
    seed: int = _spec(1, 0, 2**31 - 1)
    simulation: SimulationSettings = field(default_factory=SimulationSettings)
    geometry: Geometry = field(default_factory=Geometry)
    signal: FixedTimeProgram = field(default_factory=FixedTimeProgram)
    v2i: V2I = field(default_factory=V2I)
    v2v: V2V = field(default_factory=V2V)
    demand: Demand = field(default_factory=Demand)
    controlled_cav: ControlledCav = field(default_factory=ControlledCav)
    vehicle_types: VehicleTypes = field(default_factory=VehicleTypes)
    cav_energy: CavEnergy = field(default_factory=CavEnergy)
    glosa: Glosa = field(default_factory=Glosa)
    # worlds with mandatory lane changes; null (the paper's world) = none
    lane_drop: Optional[LaneDrop] = _spec(None)
    bus_stop: Optional[BusStop] = _spec(None)
    on_ramp: Optional[OnRamp] = _spec(None)

    def with_overrides(self, overrides: Mapping[str, Any]) -> "Scenario":
        """A copy with dotted-key overrides applied (validated)."""
        return load_scenario(scenario_to_dict(self), overrides)


# --------------------------------------------------------------------------------------
# conversion: dict -> dataclasses with validation
# --------------------------------------------------------------------------------------


def _type_name(value: Any) -> str:
    return type(value).__name__


def _check_number(path: str, value: Any, meta: Mapping[str, Any], integer: bool) -> Any:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        kind = "an integer" if integer else "a number"
        raise ScenarioError(f"{path}: expected {kind} in {_range_text(meta)}, "
                            f"got {value!r} ({_type_name(value)})")
    if integer:
        if isinstance(value, float):
            if not value.is_integer():
                raise ScenarioError(f"{path}: expected an integer in {_range_text(meta)}, "
                                    f"got {value!r}")
            value = int(value)
    else:
        value = float(value)
        if not math.isfinite(value):
            raise ScenarioError(f"{path}: {value!r} is not a finite number; "
                                f"allowed range {_range_text(meta)}")
    lo, hi = meta.get("lo"), meta.get("hi")
    bad_lo = lo is not None and (value <= lo if meta.get("lo_open") else value < lo)
    bad_hi = hi is not None and (value >= hi if meta.get("hi_open") else value > hi)
    if bad_lo or bad_hi:
        raise ScenarioError(f"{path}: {_num_text(value)} is out of range {_range_text(meta)}")
    return value


def _convert(path: str, value: Any, hint: Any, meta: Mapping[str, Any],
             base: Any = None) -> Any:
    origin = typing.get_origin(hint)
    args = typing.get_args(hint)
    if origin is Union:  # Optional[X]
        inner = [a for a in args if a is not type(None)]
        if value is None:
            return None
        return _convert(path, value, inner[0], meta)
    if dataclasses.is_dataclass(hint):
        return _build(hint, value, path, base)
    if origin in (tuple, Tuple):
        if not isinstance(value, (list, tuple)):
            raise ScenarioError(f"{path}: expected a list of numbers in {_range_text(meta)}, "
                                f"got {value!r} ({_type_name(value)})")
        return tuple(_convert(f"{path}[{i}]", v, args[0], meta) for i, v in enumerate(value))
    if hint is bool:
        if not isinstance(value, bool):
            raise ScenarioError(f"{path}: expected true or false, got {value!r} "
                                f"({_type_name(value)})")
        return value
    if hint is int:
        return _check_number(path, value, meta, integer=True)
    if hint is float:
        return _check_number(path, value, meta, integer=False)
    if hint is str:
        if not isinstance(value, str) or value == "":
            raise ScenarioError(f"{path}: expected a non-empty string, got {value!r} "
                                f"({_type_name(value)})")
        choices = meta.get("choices")
        if choices and value not in choices:
            raise ScenarioError(f"{path}: {value!r} is not one of {', '.join(choices)}")
        return value
    raise TypeError(f"unsupported field type {hint!r} at {path}")  # pragma: no cover


def _build(cls: type, data: Any, path: str, base: Any = None) -> Any:
    """Validate ``data`` into ``cls``; missing keys keep the values of ``base``
    (default: ``cls()``), so a partial ``vehicle_types.cv`` keeps the CV defaults."""
    where = path or "scenario"
    if base is None:
        base = cls()
    if data is None:
        data = {}
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{where}: expected a mapping of keys, got {data!r} "
                            f"({_type_name(data)})")
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    problems = []      # every invalid key and field of this mapping, not just the first
    for key in data:
        if key not in names:
            sub = f"{path}.{key}" if path else str(key)
            problems.append(f"{sub}: unknown key; allowed keys in {where}: {', '.join(names)}")
    kwargs = {}
    for f in dataclasses.fields(cls):
        if f.name in data:
            sub = f"{path}.{f.name}" if path else f.name
            try:
                kwargs[f.name] = _convert(sub, data[f.name], hints[f.name], f.metadata,
                                          getattr(base, f.name))
            except ScenarioError as exc:
                problems.extend(exc.problems)
    if problems:
        raise ScenarioError(problems=problems)
    return dataclasses.replace(base, **kwargs)


def _cross_check(s: Scenario) -> None:
    """Checks that involve more than one field (all of them, then one error)."""
    problems = []
    lanes = s.geometry.lanes
    for name in ("volumes_vphpl", "slow_share"):
        values = getattr(s.demand, name)
        if len(values) != lanes:
            problems.append(f"demand.{name}: expected {lanes} values (one per lane, "
                                f"geometry.lanes = {lanes}), got {len(values)}")
    if not 0 <= s.controlled_cav.lane < lanes:
        problems.append(f"controlled_cav.lane: {s.controlled_cav.lane} is out of range "
                        f"[0, {lanes - 1}] (geometry.lanes = {lanes})")
    for tname in ("hv", "cv", "slow", "cav"):
        vt: VehicleType = getattr(s.vehicle_types, tname)
        if vt.emergency_decel_mps2 < vt.decel_mps2:
            problems.append(
                f"vehicle_types.{tname}.emergency_decel_mps2: {_num_text(vt.emergency_decel_mps2)}"
                f" is out of range [{_num_text(vt.decel_mps2)}, 15] (must be >= decel_mps2)")
    if s.simulation.end_s <= s.demand.window_s:
        problems.append(f"simulation.end_s: {_num_text(s.simulation.end_s)} is out of range "
                        f"({_num_text(s.demand.window_s)}, 86400] (must exceed "
                        f"demand.window_s)")
    if s.cav_energy.initial_charge_Wh > s.cav_energy.battery_capacity_Wh:
        problems.append(
            f"cav_energy.initial_charge_Wh: {_num_text(s.cav_energy.initial_charge_Wh)} is out "
            f"of range [0, {_num_text(s.cav_energy.battery_capacity_Wh)}] "
            f"(battery_capacity_Wh)")
    problems += _feature_problems(s)
    if "." in s.controlled_cav.vehicle_id:
        problems.append(f"controlled_cav.vehicle_id: {s.controlled_cav.vehicle_id!r} "
                        f"must not contain '.' (reserved for generated ids like 'l0.003')")
    if problems:
        raise ScenarioError(problems=problems)


def _feature_problems(s: Scenario) -> list:
    """Cross-checks of the lane drop, bus stop and on-ramp against the corridor."""
    problems = []
    lanes, signal = s.geometry.lanes, s.geometry.signal_m
    n = _num_text
    for name in ("lane_drop", "bus_stop"):
        f = getattr(s, name)
        if f is not None and not 0 <= f.lane < lanes:
            problems.append(f"{name}.lane: {f.lane} is out of range [0, {lanes - 1}] "
                            f"(geometry.lanes = {lanes})")
    if s.lane_drop is not None:
        d = s.lane_drop
        if d.lane == s.controlled_cav.lane:
            problems.append(f"lane_drop.lane: {d.lane} is the CAV's lane (controlled_cav.lane); "
                            f"the CAV keeps its lane")
        if lanes < 2:
            problems.append("lane_drop.lane: a lane drop needs geometry.lanes >= 2")
        if not d.end_m < signal - 10.0:
            problems.append(f"lane_drop.end_m: {n(d.end_m)} is out of range [1, {n(signal - 10.0)}) "
                            f"(at least 10 m before the stop line, geometry.signal_m = {n(signal)})")
    if s.bus_stop is not None:
        b = s.bus_stop
        if not b.start_m + b.length_m <= signal - 10.0:
            problems.append(f"bus_stop.start_m: {n(b.start_m)} is out of range [1, "
                            f"{n(signal - 10.0 - b.length_m)}] (the stop, {n(b.length_m)} m, ends "
                            f"at least 10 m before the stop line at {n(signal)})")
        d = s.lane_drop
        if d is not None and d.lane == b.lane and b.start_m + b.length_m > d.end_m:
            problems.append(f"bus_stop.start_m: {n(b.start_m)} is out of range [1, "
                            f"{n(d.end_m - b.length_m)}] (lane {b.lane} ends at lane_drop.end_m "
                            f"= {n(d.end_m)})")
    if s.on_ramp is not None:
        r = s.on_ramp
        if not r.merge_m < signal - 10.0:
            problems.append(f"on_ramp.merge_m: {n(r.merge_m)} is out of range [1, {n(signal - 10.0)}) "
                            f"(at least 10 m before the stop line at {n(signal)})")
        if s.lane_drop is not None and abs(r.merge_m - s.lane_drop.end_m) < 1.0:
            problems.append(f"on_ramp.merge_m: {n(r.merge_m)} must differ from lane_drop.end_m "
                            f"by at least 1 m (two junctions)")
        if s.bus_stop is not None and s.bus_stop.start_m < r.merge_m < s.bus_stop.start_m + s.bus_stop.length_m:
            problems.append(f"on_ramp.merge_m: {n(r.merge_m)} lies inside the bus stop "
                            f"[{n(s.bus_stop.start_m)}, {n(s.bus_stop.start_m + s.bus_stop.length_m)}]")
    return problems


# --------------------------------------------------------------------------------------
# overrides, loading, serialisation
# --------------------------------------------------------------------------------------


def apply_overrides(data: Mapping[str, Any], overrides: Optional[Mapping[str, Any]]) -> dict:
    """Return a deep copy of ``data`` with dotted-key overrides applied.

    ``{"demand.mpr": 0.5}`` sets ``data["demand"]["mpr"]``; an integer segment indexes a
    list (``{"demand.volumes_vphpl.1": 900}``).  Unknown keys are not created silently:
    they are set and then rejected by validation with their full path.
    """
    result: dict = copy.deepcopy(dict(data))
    for dotted, value in (overrides or {}).items():
        parts = str(dotted).split(".")
        if not all(parts):
            raise ScenarioError(f"{dotted}: malformed override key")
        node: Any = result
        for i, part in enumerate(parts):
            last = i == len(parts) - 1
            sub_path = ".".join(parts[: i + 1])
            if isinstance(node, list):
                if not part.isdigit() or int(part) >= len(node):
                    raise ScenarioError(f"{sub_path}: index out of range [0, {len(node) - 1}]")
                if last:
                    node[int(part)] = value
                else:
                    node = node[int(part)]
                continue
            if not isinstance(node, dict):
                raise ScenarioError(f"{sub_path}: cannot set a key inside a "
                                    f"{_type_name(node)}")
            if last:
                node[part] = value
            else:
                child = node.get(part)
                if child is None:
                    child = {}
                elif isinstance(child, tuple):
                    child = list(child)
                node[part] = child
                node = child
    return result


def _deep_merge(base: Mapping[str, Any], data: Mapping[str, Any]) -> dict:
    """``data`` laid over ``base`` (mappings merge key by key; anything else replaces).

    Loading merges a file over the built-in defaults before the overrides are applied,
    so an override may address any field (``demand.volumes_vphpl.1``) even when the
    file omits it; unknown keys survive the merge and are rejected by validation.
    """
    out = dict(base)
    for key, value in data.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _deep_merge(out[key], value)
        else:
            out[key] = value
    return out


def default_scenario_path() -> Path:
    """Path of the shipped default scenario.

    Looked up, in order: ``$ECOLC_SCENARIO_DIR/default.yaml``, the source tree
    (``<repo>/scenarios/default.yaml``) and the installed share directory
    (``share/sumo_bridge/scenarios/default.yaml``).
    """
    candidates = []
    env = os.environ.get("ECOLC_SCENARIO_DIR")
    if env:
        candidates.append(Path(env) / "default.yaml")
    candidates.append(Path(__file__).resolve().parents[3] / "scenarios" / "default.yaml")
    try:  # installed by colcon (no rclpy needed)
        from ament_index_python.packages import get_package_share_directory

        candidates.append(Path(get_package_share_directory("sumo_bridge"))
                          / "scenarios" / "default.yaml")
    except Exception:  # noqa: BLE001 - not installed / ament index missing
        pass
    for c in candidates:
        if c.is_file():
            return c
    raise ScenarioError("default scenario not found; looked in: "
                        + ", ".join(str(c) for c in candidates))


def _read_yaml(path: Path) -> Any:
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read scenario file: {exc}") from exc
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{path}: not valid YAML: {exc}") from exc


def parse_override_items(items) -> dict:
    """``["demand.mpr=0.5", ...]`` (the bridge's ``overrides`` parameter) ->
    ``{"demand.mpr": 0.5}``, values parsed as YAML; "" entries are ignored."""
    out = {}
    for item in items:
        if not item.strip():
            continue
        key, sep, value = item.partition("=")
        if not sep:
            raise ScenarioError(f"overrides: '{item}' is not of the form key=value")
        out[key.strip()] = yaml.safe_load(value)
    return out


def load_scenario(source: Union[str, os.PathLike, Mapping[str, Any], Scenario, None] = None,
                  overrides: Optional[Mapping[str, Any]] = None) -> Scenario:
    """Load and validate a scenario.

    ``source`` is a YAML path, a mapping, a :class:`Scenario`, or ``None`` for the
    shipped default.  ``overrides`` are dotted keys (``{"demand.mpr": 0.5}``).
    Raises :class:`ScenarioError` naming the field path and the allowed range/type.
    """
    origin = ""
    if source is None:
        source = default_scenario_path()
    if isinstance(source, Scenario):
        data: Any = scenario_to_dict(source)
    elif isinstance(source, Mapping):
        data = source
    else:
        path = Path(source)
        origin = f"{path}: "
        data = _read_yaml(path)
        if data is None:   # an empty file is a mistake, never "the default scenario"
            raise ScenarioError(f"{path}: scenario file is empty (no key given; the shipped default is "
                                f"{default_scenario_path()})")
    if not isinstance(data, Mapping):
        raise ScenarioError(f"{origin}scenario: expected a mapping at the top level, "
                            f"got {_type_name(data)}")
    try:
        merged = apply_overrides(_deep_merge(scenario_to_dict(Scenario()), data), overrides)
        scenario = _build(Scenario, merged, "")
        _cross_check(scenario)
    except ScenarioError as exc:
        if origin:
            raise exc.prefixed(origin) from None
        raise
    return scenario


def scenario_to_dict(scenario: Any) -> dict:
    """Plain-data form (tuples become lists) suitable for YAML/JSON."""
    def conv(x: Any) -> Any:
        if dataclasses.is_dataclass(x):
            return {f.name: conv(getattr(x, f.name)) for f in dataclasses.fields(x)}
        if isinstance(x, tuple):
            return [conv(v) for v in x]
        return x

    return conv(scenario)
