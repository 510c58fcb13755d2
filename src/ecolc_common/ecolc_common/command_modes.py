"""Names of the ``ecolc_msgs/AccelCommand`` mode codes (no rclpy import): the one table
the bridge's summary, the comparison tool and the evaluation read commands with."""

#: mode code -> name (``AccelCommand.MODE_*``)
MODE_NAMES = {0: "optimal", 1: "fallback", 2: "hold", 3: "filtered"}
#: modes in which the applied acceleration is not the plan's: a safety intervention
INTERVENING_MODES = ("filtered", "fallback")
