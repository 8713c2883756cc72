# Sourced by start_node.sh and launch_graph.sh: the graph's ROS 2 discovery. On this machine only
# (LOCALHOST) unless the script got --network (SUBNET) or the user set ROS_AUTOMATIC_DISCOVERY_RANGE;
# says which, and the domain, on stdout (an error stays one line on stderr).
# sapleg_discovery PROG NETWORK(0|1); exits 2 on a value rcl does not know.
sapleg_discovery() {
  local prog=$1 network=$2
  if [ "$network" = 1 ]; then
    export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
  elif [ -z "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" ]; then
    export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  fi
  case "$ROS_AUTOMATIC_DISCOVERY_RANGE" in
    OFF|LOCALHOST|SUBNET|SYSTEM_DEFAULT) ;;
    *) echo "$prog: ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE is not one of OFF, LOCALHOST, SUBNET, SYSTEM_DEFAULT" >&2; exit 2;;
  esac
  echo "$prog: discovery $ROS_AUTOMATIC_DISCOVERY_RANGE, ROS_DOMAIN_ID ${ROS_DOMAIN_ID:-0}"
}
