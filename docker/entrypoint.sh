#!/bin/bash
# Source ROS 2 Jazzy and the ecolc overlay, then run the command.
set -e
source /opt/ros/jazzy/setup.bash
source /ecolc/ros2_ws/install/setup.bash
exec "$@"
