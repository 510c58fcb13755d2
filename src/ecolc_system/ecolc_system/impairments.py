"""V2V channel impairments for fault injection (no rclpy import).

Each function takes the report list of one ``ecolc_msgs/V2VArray`` (any objects
with the ``V2VReport`` fields) and a seeded ``numpy.random.Generator`` and returns a
new list; the input reports are never modified (changed reports are copies).
:class:`V2VImpairer` chains them for one stream of arrays and counts what it did,
so a test can compare the counts with what the receiver reports on
``/diagnostics``. The relay node :mod:`ecolc_system.v2v_relay` applies it between
the bridge and the vehicle nodes.

Order in :meth:`V2VImpairer.process`: drop, stale, corrupt, jump, duplicate, delay
(with jitter), reorder. Each bad value of :data:`CORRUPTIONS` is chosen to fail
exactly one check of :class:`ecolc_model.report_filter.ReportFilter`, named in
:data:`EXPECTED_REASON`.
"""
from __future__ import annotations

import copy
import math
from collections import Counter
from dataclasses import dataclass
from typing import Sequence

import numpy as np

#: corruption kind -> (field, bad value); "future_stamp" moves the stamp instead.
CORRUPTIONS: dict[str, tuple[str, float]] = {
    "nan_position": ("position_m", math.nan),
    "inf_speed": ("speed_mps", math.inf),
    "neg_inf_accel": ("accel_mps2", -math.inf),
    "negative_speed": ("speed_mps", -5.0),
    "absurd_speed": ("speed_mps", 1.0e6),
    "absurd_position": ("position_m", 1.0e7),
    "negative_position": ("position_m", -250.0),
    "absurd_accel": ("accel_mps2", 1.0e3),
    "absurd_lane": ("lane", 255),
    "bad_leader_gap": ("gap_m", -1.0),
    "nan_leader_speed": ("leader_speed_mps", math.nan),
    "future_stamp": ("stamp", 10.0),
}

#: corruption kind -> reason counted by the receiver's ReportFilter
#: ("leader_dropped": the report is kept without its leader part).
EXPECTED_REASON = {
    "nan_position": "nonfinite", "inf_speed": "nonfinite", "neg_inf_accel": "nonfinite",
    "negative_speed": "speed_out_of_range", "absurd_speed": "speed_out_of_range",
    "absurd_position": "outside_corridor", "negative_position": "outside_corridor",
    "absurd_accel": "accel_out_of_range", "absurd_lane": "lane_out_of_range",
    "bad_leader_gap": "leader_dropped", "nan_leader_speed": "leader_dropped",
    "future_stamp": "future_stamp",
}


def _stamp_s(report) -> float:
    return report.stamp.sec + report.stamp.nanosec * 1e-9


def shift_stamp(report, offset_s: float):
    """A copy of ``report`` whose stamp is ``offset_s`` later (earlier if negative; not
    before 0)."""
    out = copy.copy(report)
    t = max(_stamp_s(report) + offset_s, 0.0)
    sec = int(math.floor(t))
    nanosec = min(int(round((t - sec) * 1e9)), 999_999_999)
    out.stamp = type(report.stamp)(sec=sec, nanosec=nanosec)
    return out


def _pick(n: int, p: float, rng: np.random.Generator) -> np.ndarray:
    """Bool mask: each of n items with probability p."""
    if n == 0 or p <= 0.0:
        return np.zeros(n, bool)
    return rng.random(n) < p


def drop(reports: Sequence, p: float, rng: np.random.Generator) -> list:
    """Lose each report with probability ``p``."""
    lost = _pick(len(reports), p, rng)
    return [r for r, x in zip(reports, lost) if not x]


def duplicate(reports: Sequence, p: float, rng: np.random.Generator) -> list:
    """Receive each report a second time (right after the first) with probability ``p``."""
    twice = _pick(len(reports), p, rng)
    out = []
    for r, x in zip(reports, twice):
        out.append(r)
        if x:
            out.append(copy.copy(r))
    return out


def reorder(reports: Sequence, rng: np.random.Generator) -> list:
    """The reports in a random order."""
    return [reports[i] for i in rng.permutation(len(reports))]


def make_stale(reports: Sequence, p: float, age_s: float, rng: np.random.Generator) -> list:
    """With probability ``p`` a report carries a stamp ``age_s`` older than it should."""
    old = _pick(len(reports), p, rng)
    return [shift_stamp(r, -age_s) if x else r for r, x in zip(reports, old)]


def corrupt_report(report, kind: str):
    """A copy of ``report`` with the bad value of corruption ``kind``."""
    field, value = CORRUPTIONS[kind]
    if field == "stamp":
        return shift_stamp(report, value)
    out = copy.copy(report)
    if field in ("gap_m", "leader_speed_mps"):
        out.has_leader = True
    setattr(out, field, value)
    return out


def corrupt(reports: Sequence, p: float, rng: np.random.Generator,
            kinds: Sequence[str] = tuple(CORRUPTIONS), counts: Counter | None = None) -> list:
    """With probability ``p`` a report gets one bad value, its kind drawn from ``kinds``;
    the kinds used are added to ``counts``."""
    bad = _pick(len(reports), p, rng)
    out = []
    for r, x in zip(reports, bad):
        if x:
            kind = kinds[int(rng.integers(len(kinds)))]
            r = corrupt_report(r, kind)
            if counts is not None:
                counts[kind] += 1
        out.append(r)
    return out


def jump(reports: Sequence, p: float, rng: np.random.Generator, position_m: float = 0.0,
         speed_mps: float = 0.0, speed_cap_mps: float = 24.0) -> list:
    """With probability ``p`` a report's position moves by ``position_m`` and its speed by
    ``speed_mps`` (capped at ``speed_cap_mps``, so that only the jump is implausible,
    not the value itself)."""
    hit = _pick(len(reports), p, rng)
    out = []
    for r, x in zip(reports, hit):
        if x:
            r = copy.copy(r)
            r.position_m = float(r.position_m + position_m)
            r.speed_mps = float(min(r.speed_mps + speed_mps, speed_cap_mps))
        out.append(r)
    return out


class DelayLine:
    """Deliver each report ``delay_steps`` (+ 0..``jitter_steps`` at random) arrays late.

    Reports keep their stamps, so late ones look older to the receiver, and jitter
    delivers some of a vehicle's reports after newer ones (out of order).
    """

    def __init__(self, delay_steps: int = 0, jitter_steps: int = 0):
        self.delay_steps = int(delay_steps)
        self.jitter_steps = int(jitter_steps)
        self._step = 0
        self._held: dict[int, list] = {}

    def push(self, reports: Sequence, rng: np.random.Generator) -> list:
        """Put this array's reports on the line; return those due now (oldest first)."""
        n = len(reports)
        extra = rng.integers(0, self.jitter_steps + 1, n) if self.jitter_steps > 0 else np.zeros(n, int)
        for r, e in zip(reports, extra):
            self._held.setdefault(self._step + self.delay_steps + int(e), []).append(r)
        out = self._held.pop(self._step, [])
        self._step += 1
        return out

    @property
    def n_held(self) -> int:
        return sum(len(v) for v in self._held.values())


@dataclass(frozen=True)
class ImpairmentSpec:
    """What :class:`V2VImpairer` does to each array (probabilities per report)."""
    drop_p: float = 0.0
    stale_p: float = 0.0
    stale_age_s: float = 5.0          # older than ReportLimits.max_age_s (1.5 s)
    corrupt_p: float = 0.0
    corrupt_kinds: tuple[str, ...] = tuple(CORRUPTIONS)
    jump_p: float = 0.0
    jump_position_m: float = 0.0
    jump_speed_mps: float = 0.0
    duplicate_p: float = 0.0
    delay_steps: int = 0
    jitter_steps: int = 0
    reorder: bool = False

    def __post_init__(self):
        unknown = set(self.corrupt_kinds) - set(CORRUPTIONS)
        if unknown:
            raise ValueError(f"unknown corruption kinds {sorted(unknown)}; known: {sorted(CORRUPTIONS)}")
        for name in ("drop_p", "stale_p", "corrupt_p", "jump_p", "duplicate_p"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1]")

    @property
    def active(self) -> bool:
        return any((self.drop_p, self.stale_p, self.corrupt_p, self.jump_p, self.duplicate_p,
                    self.delay_steps, self.jitter_steps, self.reorder))


class V2VImpairer:
    """Apply an :class:`ImpairmentSpec` to a stream of report lists, counting each effect.

    ``counts`` keys: ``received``, ``dropped``, ``stale``, ``corrupt_<kind>``,
    ``jumped``, ``duplicated``, ``delivered``.
    """

    def __init__(self, spec: ImpairmentSpec, seed: int = 0):
        self.spec = spec
        self.rng = np.random.default_rng(seed)
        self.delay = DelayLine(spec.delay_steps, spec.jitter_steps)
        self.counts: Counter[str] = Counter()

    def process(self, reports: Sequence) -> list:
        s, rng, c = self.spec, self.rng, self.counts
        c["received"] += len(reports)
        out = drop(reports, s.drop_p, rng)
        c["dropped"] += len(reports) - len(out)
        if s.stale_p:
            marked = make_stale(out, s.stale_p, s.stale_age_s, rng)
            c["stale"] += sum(a is not b for a, b in zip(marked, out))
            out = marked
        if s.corrupt_p:
            kinds = Counter()
            out = corrupt(out, s.corrupt_p, rng, s.corrupt_kinds, kinds)
            c.update({f"corrupt_{k}": n for k, n in kinds.items()})
        if s.jump_p:
            moved = jump(out, s.jump_p, rng, s.jump_position_m, s.jump_speed_mps)
            c["jumped"] += sum(a is not b for a, b in zip(moved, out))
            out = moved
        n = len(out)
        out = duplicate(out, s.duplicate_p, rng)
        c["duplicated"] += len(out) - n
        if s.delay_steps or s.jitter_steps:
            out = self.delay.push(out, rng)
        if s.reorder:
            out = reorder(out, rng)
        c["delivered"] += len(out)
        return out

    def expected_rejections(self) -> Counter:
        """Receiver rejections implied by the corruptions so far (per ReportFilter reason).

        Exact only for a stream whose other impairments cannot also reject the same
        report (tests inject one kind of fault at a time)."""
        out: Counter[str] = Counter()
        for key, n in self.counts.items():
            if key.startswith("corrupt_"):
                out[EXPECTED_REASON[key[len("corrupt_"):]]] += n
        return out
