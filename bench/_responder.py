"""Run :class:`bench_bridge_lockstep.Responder` as a node process of its own.

The latency benchmark's reference: it answers every ``/ego/state`` at once with a
command for that step, so bridge -> responder -> probe is the DDS + rclpy floor of the
graph's round trip, without estimation, prediction or planning.

    python bench/_responder.py      (ROS_DOMAIN_ID from the environment)
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def main() -> int:
    import rclpy

    from bench_bridge_lockstep import Responder

    rclpy.init()
    node = Responder()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
