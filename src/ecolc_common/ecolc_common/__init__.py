"""rclpy helpers shared by every ecolc node (QoS, time, diagnostics)."""
