"""rclpy-side helpers shared by the recorder and replay nodes: types and QoS.

``import_message_type`` finds a message class from its type name the way
``rosidl_runtime_py.utilities.get_message`` does (``rosidl_runtime_py`` is not among
the PyPI wheels, so it is done with importlib here). The QoS helpers translate
between ``rclpy.qos.QoSProfile`` and rosbag2's version-9 profile dicts
(:mod:`ecolc_bag.qos_yaml`) and implement rosbag2's QoS adaptation rules.
"""
from __future__ import annotations

import importlib
from typing import Iterable

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)

from . import qos_yaml
from .msgdefs import split_type_name


def import_message_type(type_name: str):
    """The Python class of ``pkg/msg/Name`` (or ``pkg/Name``); None if unavailable."""
    try:
        package, namespace, name = split_type_name(type_name)
        module = importlib.import_module(f"{package}.{namespace}")
        cls = getattr(module, name)
    except (ValueError, ImportError, AttributeError):
        return None
    # A generated message class carries its type support (needed for raw pub/sub).
    return cls if hasattr(cls, "_TYPE_SUPPORT") or hasattr(type(cls), "_TYPE_SUPPORT") else None


def _duration_ns(value) -> int:
    try:
        return int(value.nanoseconds)
    except AttributeError:
        return 0


def profile_to_dict(profile: QoSProfile) -> dict:
    """An rclpy QoS profile as a rosbag2 version-9 profile dict."""
    return qos_yaml.make_profile(
        history=profile.history.name, depth=profile.depth,
        reliability=profile.reliability.name, durability=profile.durability.name,
        deadline_ns=_duration_ns(profile.deadline), lifespan_ns=_duration_ns(profile.lifespan),
        liveliness=profile.liveliness.name,
        liveliness_lease_duration_ns=_duration_ns(profile.liveliness_lease_duration),
        avoid_ros_namespace_conventions=profile.avoid_ros_namespace_conventions,
    )


def request_qos_for_offers(offered: Iterable[QoSProfile], depth: int) -> QoSProfile:
    """Subscription QoS that matches every publisher (rosbag2's adaptation rule).

    Reliable if all publishers are reliable, else best effort; transient local if all
    are transient local (so latched messages are recorded), else volatile; keep last
    ``depth``. Deadline and liveliness are left at their defaults (always compatible).
    """
    offered = list(offered)
    reliable = bool(offered) and all(p.reliability == ReliabilityPolicy.RELIABLE
                                     for p in offered)
    latched = bool(offered) and all(p.durability == DurabilityPolicy.TRANSIENT_LOCAL
                                    for p in offered)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=max(1, int(depth)),
        reliability=ReliabilityPolicy.RELIABLE if reliable or not offered
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def offer_qos_for_recorded(profiles: list[dict], depth: int) -> QoSProfile:
    """Publisher QoS for replaying a topic recorded with ``profiles`` (rosbag2's rule).

    The recorded reliability and durability when all recorded publishers agreed,
    else reliable + volatile; keep last ``depth``.
    """
    reliability = qos_yaml.common_policy(profiles, "reliability")
    durability = qos_yaml.common_policy(profiles, "durability")
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=max(1, int(depth)),
        reliability=ReliabilityPolicy.BEST_EFFORT if reliability == "best_effort"
        else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if durability == "transient_local"
        else DurabilityPolicy.VOLATILE,
    )


__all__ = ["import_message_type", "offer_qos_for_recorded", "profile_to_dict",
           "request_qos_for_offers"]
