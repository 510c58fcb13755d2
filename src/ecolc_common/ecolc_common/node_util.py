"""Small rclpy helpers shared by the vehicle-side nodes: parameters from dataclass
defaults, and the standard ``main()`` spin loop."""
from __future__ import annotations

import rclpy


def declare_dataclass_params(node, prefix: str, cls, names) -> dict:
    """Declare ROS parameters ``<prefix>.<name>`` with the dataclass ``cls`` defaults
    (the paper's values) and return ``{name: value}`` for constructing ``cls``."""
    fields = cls.__dataclass_fields__
    return {name: node.declare_parameter(f"{prefix}.{name}", fields[name].default).value
            for name in names}


def spin_node(node_class, args=None) -> int:
    """``rclpy.init``, spin one node until Ctrl-C / SIGTERM / shutdown, clean up; exit code 0."""
    rclpy.init(args=args)
    node = node_class()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0
