# Sourced by start_node.sh and launch_graph.sh: the graph's ROS 2 discovery and Fast DDS profile. On this
# machine only (LOCALHOST) unless the script got --network (SUBNET) or the user set
# ROS_AUTOMATIC_DISCOVERY_RANGE; says which, and the domain, on stdout (an error stays one line on stderr).
# LOCALHOST runs on config/fastdds_loopback.xml (UDP on 127.0.0.1, no shared memory; the file says why)
# with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT, so that rmw_fastrtps adds no transport of its own,
# unless the user brings a profile (FASTRTPS_DEFAULT_PROFILES_FILE): then rmw's own LOCALHOST. Every other
# range runs on config/fastdds.xml unless the user brings a profile.
# sapleg_discovery PROG NETWORK(0|1); needs $root; exits 2 on a value rcl does not know.
sapleg_discovery() {
  local prog=$1 network=$2 loopback="$root/config/fastdds_loopback.xml" shown
  if [ "$network" = 1 ]; then
    export ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET
    [ "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" = "$loopback" ] && unset FASTRTPS_DEFAULT_PROFILES_FILE
  elif [ -z "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" ]; then
    export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
  fi
  case "$ROS_AUTOMATIC_DISCOVERY_RANGE" in
    OFF|LOCALHOST|SUBNET|SYSTEM_DEFAULT) ;;
    *) echo "$prog: ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE is not one of OFF, LOCALHOST, SUBNET, SYSTEM_DEFAULT" >&2; exit 2;;
  esac
  shown=$ROS_AUTOMATIC_DISCOVERY_RANGE
  if [ "$shown" = LOCALHOST ] && [ -z "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" ]; then
    export FASTRTPS_DEFAULT_PROFILES_FILE=$loopback ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
  fi
  if [ "${FASTRTPS_DEFAULT_PROFILES_FILE:-}" = "$loopback" ] && [ "$ROS_AUTOMATIC_DISCOVERY_RANGE" = SYSTEM_DEFAULT ]; then
    shown="LOCALHOST (UDP on 127.0.0.1 only, config/fastdds_loopback.xml)"  # also as a child of launch_graph.sh
  fi
  # the graph's Fast DDS profile (config/fastdds.xml: why each setting), unless the user brings one
  export FASTRTPS_DEFAULT_PROFILES_FILE=${FASTRTPS_DEFAULT_PROFILES_FILE:-$root/config/fastdds.xml}
  echo "$prog: discovery $shown, ROS_DOMAIN_ID ${ROS_DOMAIN_ID:-0}"
}
