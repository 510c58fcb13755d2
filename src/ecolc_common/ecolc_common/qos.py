"""QoS profiles of the ecolc topics (one place, so publishers and subscribers match)."""
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: Data topics of the graph (/v2v, /ego/state, /spat, /traffic/*, /ego/accel_cmd):
#: reliable, keep the last few; a late sample is worth less than a fresh one.
DATA_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=10,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)

#: /clock as rclpy's TimeSource subscribes to it.
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE)

#: Deep reliable queue for subscribers that must not lose samples (recorder, tests).
LOSSLESS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1000,
    reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE)
