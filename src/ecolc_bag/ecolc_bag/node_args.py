"""What the bag nodes share: their constructor arguments as parameter overrides, and
the topic lists of their parameters (names or fnmatch patterns)."""
from __future__ import annotations

import fnmatch
from typing import Sequence

from rclpy.node import Node
from rclpy.parameter import Parameter


def absolute_name(name: str) -> str:
    """``name`` as an absolute topic name."""
    name = name.strip()
    return name if name.startswith("/") else "/" + name


def init_node(node: Node, node_name: str, given: dict, node_kwargs: dict) -> None:
    """``Node.__init__`` of ``node`` with the ``given`` values that are not None as
    parameter overrides (replacing those of the same name in
    ``node_kwargs["parameter_overrides"]``), then ``node._setup()``; if that fails, the
    half-built node is destroyed and the error raised."""
    overrides = list(node_kwargs.pop("parameter_overrides", None) or [])
    for name, value in given.items():
        if value is not None:
            overrides = [p for p in overrides if p.name != name]
            overrides.append(Parameter(name, value=value))
    Node.__init__(node, node_name, parameter_overrides=overrides, **node_kwargs)
    try:
        node._setup()
    except BaseException:
        Node.destroy_node(node)  # e.g. bad parameters: leave no half node
        raise


def topic_selected(name: str, include: Sequence[str], exclude: Sequence[str]) -> bool:
    """Whether ``name`` passes the include list (empty = all) and not the exclude list."""
    def matches(patterns: Sequence[str]) -> bool:
        return any(fnmatch.fnmatchcase(name, absolute_name(p)) for p in patterns)

    return (not include or matches(include)) and not matches(exclude)


def string_list(value) -> list[str]:
    """A string-array parameter's value as a list ([] for unset/empty byte arrays)."""
    if not value:
        return []
    if isinstance(value, str):
        return [value]
    return [str(v) for v in value if str(v).strip()]
