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
    from bench_bridge_lockstep import Responder
    from ecolc_common.node_util import spin_node

    return spin_node(Responder)


if __name__ == "__main__":
    sys.exit(main())
