# Source this file (bash/zsh) to work in the project's environment:
#   source tools/env.sh
# It activates .venv and the colcon overlay ros2_ws/install, and keeps DDS
# discovery on this machine unless ROS_AUTOMATIC_DISCOVERY_RANGE is already set.
_ecolc_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")/.." && pwd)"
# shellcheck disable=SC1091
. "$_ecolc_root/.venv/bin/activate"
export AMENT_PREFIX_PATH="$_ecolc_root/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
# colcon's generated scripts reference unset variables; relax nounset while sourcing.
case $- in *u*) _ecolc_nounset=1; set +u;; esac
# shellcheck disable=SC1091
COLCON_CURRENT_PREFIX="$_ecolc_root/ros2_ws/install" . "$_ecolc_root/ros2_ws/install/local_setup.sh"
[ -n "${_ecolc_nounset:-}" ] && set -u
unset _ecolc_nounset
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
unset _ecolc_root
# One BLAS thread per process: the nodes' matrices are small, and on 2 cores a
# multi-threaded BLAS makes the MPC's p99 solve time 164 ms instead of 9 ms.
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}" OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
