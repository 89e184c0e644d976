# Source me: sets up the hrc workspace environment (the make targets do this for you).
# Works from any directory; respects values you already exported.
HRC_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
export HRC_ROOT
# shellcheck disable=SC1091
source "$HRC_ROOT/.venv/bin/activate"
# colcon's setup script adds every workspace package to AMENT_PREFIX_PATH and PYTHONPATH.
# (colcon's scripts read unset variables: relax `set -u` while they run.)
case "$-" in *u*) _hrc_nounset=1; set +u ;; *) _hrc_nounset= ;; esac
# shellcheck disable=SC1091
[ -f "$HRC_ROOT/install/setup.bash" ] && source "$HRC_ROOT/install/setup.bash"
[ -n "$_hrc_nounset" ] && set -u
unset _hrc_nounset
# The ROS wheels live in the venv, which colcon does not chain: add it so ament_index finds
# rosidl_typesupport_c, rclpy's message packages and friends.
case ":${AMENT_PREFIX_PATH:-}:" in
  *":$VIRTUAL_ENV:"*) ;;
  *) export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+$AMENT_PREFIX_PATH:}$VIRTUAL_ENV" ;;
esac
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# DDS discovery stays on this machine unless you deliberately widen it (see README, Security).
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
export PYTHONUNBUFFERED=1
# Ray (hrc_task_rl.core.parallel, `ray start`): token authentication, said explicitly so Ray
# prints no notice about it; every node and driver of a cluster shares ~/.ray/auth_token.
export RAY_AUTH_MODE="${RAY_AUTH_MODE:-token}"
