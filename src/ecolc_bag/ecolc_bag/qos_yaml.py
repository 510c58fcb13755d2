"""QoS profiles in rosbag2's metadata form (version 9), without rclpy.

rosbag2 stores the QoS offered by a topic's publishers twice: in ``metadata.yaml``
(``topic_metadata.offered_qos_profiles``, a YAML list) and in the MCAP channel's
``offered_qos_profiles`` metadata entry (the same list dumped as a YAML string). In
version 9 the policies are lower-case names (``keep_last``, ``reliable``,
``transient_local``, ``automatic`` ...) and durations are ``{sec, nsec}``; an infinite
duration is ``{sec: 9223372036, nsec: 854775807}`` (RMW_DURATION_INFINITE).

A profile here is a plain dict with the keys of :data:`QOS_KEYS`.
"""
from __future__ import annotations

from typing import Any, Iterable

import yaml

QOS_KEYS = (
    "history", "depth", "reliability", "durability", "deadline", "lifespan",
    "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions",
)
DURATION_KEYS = ("deadline", "lifespan", "liveliness_lease_duration")
INFINITE_NS = 2**63 - 1
#: Encodings of "infinite" that older RMW implementations wrote (rosbag2 maps them too).
_LEGACY_INFINITE = {(0x7FFFFFFF, 0xFFFFFFFF), (0x7FFFFFFF, 0x7FFFFFFF)}


def duration_to_dict(duration_ns: int) -> dict[str, int]:
    """Nanoseconds -> rosbag2's ``{sec, nsec}`` (infinite stays RMW_DURATION_INFINITE)."""
    duration_ns = int(duration_ns)
    return {"sec": duration_ns // 1_000_000_000, "nsec": duration_ns % 1_000_000_000}


def duration_from_dict(value: Any) -> int:
    """``{sec, nsec}`` -> nanoseconds; legacy infinities -> :data:`INFINITE_NS`."""
    if not isinstance(value, dict):
        return 0
    sec, nsec = int(value.get("sec", 0)), int(value.get("nsec", 0))
    if (sec, nsec) in _LEGACY_INFINITE:
        return INFINITE_NS
    return min(INFINITE_NS, sec * 1_000_000_000 + nsec)


def make_profile(*, history: str = "keep_last", depth: int = 10,
                 reliability: str = "reliable", durability: str = "volatile",
                 deadline_ns: int = 0, lifespan_ns: int = 0, liveliness: str = "automatic",
                 liveliness_lease_duration_ns: int = 0,
                 avoid_ros_namespace_conventions: bool = False) -> dict[str, Any]:
    """A version-9 profile dict; policy names as rmw spells them (lower case)."""
    return {
        "history": history.lower(),
        "depth": int(depth),
        "reliability": reliability.lower(),
        "durability": durability.lower(),
        "deadline": duration_to_dict(deadline_ns),
        "lifespan": duration_to_dict(lifespan_ns),
        "liveliness": liveliness.lower(),
        "liveliness_lease_duration": duration_to_dict(liveliness_lease_duration_ns),
        "avoid_ros_namespace_conventions": bool(avoid_ros_namespace_conventions),
    }


def dump_profiles(profiles: Iterable[dict[str, Any]]) -> str:
    """The channel-metadata string of a list of profiles ('' for none)."""
    profiles = list(profiles)
    if not profiles:
        return ""
    return yaml.safe_dump(profiles, default_flow_style=False, sort_keys=False).strip()


def load_profiles(text: str | list | None) -> list[dict[str, Any]]:
    """Parse a channel-metadata string (or an already parsed list) into profile dicts.

    Accepts versions 8 (integer enums) and 9 (names); integer enums are turned into
    names. Anything unreadable gives ``[]``.
    """
    if not text:
        return []
    try:
        items = yaml.safe_load(text) if isinstance(text, str) else text
    except yaml.YAMLError:
        return []
    if not isinstance(items, list):
        return []
    return [_normalize(item) for item in items if isinstance(item, dict)]


_V8_NAMES = {
    "history": {0: "system_default", 1: "keep_last", 2: "keep_all", 3: "unknown"},
    "reliability": {0: "system_default", 1: "reliable", 2: "best_effort", 3: "unknown",
                    4: "best_available"},
    "durability": {0: "system_default", 1: "transient_local", 2: "volatile", 3: "unknown",
                   4: "best_available"},
    "liveliness": {0: "system_default", 1: "automatic", 2: "manual_by_node",
                   3: "manual_by_topic", 4: "unknown", 5: "best_available"},
}


def _normalize(item: dict[str, Any]) -> dict[str, Any]:
    out = dict(item)
    for key, names in _V8_NAMES.items():
        value = out.get(key, "unknown")
        out[key] = names.get(value, "unknown") if isinstance(value, int) else str(value).lower()
    out["depth"] = int(out.get("depth", 0) or 0)
    for key in DURATION_KEYS:
        out[key] = duration_to_dict(duration_from_dict(out.get(key)))
    out["avoid_ros_namespace_conventions"] = bool(out.get("avoid_ros_namespace_conventions"))
    return out


def common_policy(profiles: list[dict[str, Any]], key: str) -> str | None:
    """The value of ``key`` if every profile has the same one, else None."""
    values = {p.get(key) for p in profiles}
    return values.pop() if len(values) == 1 else None
