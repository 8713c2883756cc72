#!/usr/bin/env bash
# Start one node of the graph in the foreground with a scenario's parameters.
#   scripts/start_node.sh NODE [--scenario NAME] [--mode lockstep|realtime] [--namespace NS]
#                         [--duration S] [--params-dir DIR] [--rt-priority N] [--network]
#                         [--record DIR --record-regex REGEX [--custom KEY=VALUE]...] [-- extra ros args]
# NODE: plant | controller | coordinator | valve_loop, or graph: the four nodes in one process
# (sap_leg.nodes.composed); --record: the graph's process records itself into DIR, the topics matching REGEX
# (sap_leg.tools.bag.inprocess; graph only). Defaults: stage12, lockstep, /sap/leg. The quadruped's nodes (a robot scenario,
# or params files of graph.robot quadruped): plant and coordinator in /sap, one leg's controller or
# valve_loop with --namespace /sap/lf (rf, lh, rh); graph: the whole robot (/sap) or one leg's stack.
# Outside /sap/leg the graph's /clock, /diagnostics and /parameter_events are NS/clock, NS/diagnostics
# and NS/parameter_events.
# The process started is the node itself (exec): its PID is the one a kill reaches.
# --rt-priority N (1-99) runs it under SCHED_FIFO priority N (chrt; root or CAP_SYS_NICE), as the
# hardware's control processes would run; without permission it warns and runs at normal priority.
# Discovery: this machine only (LOCALHOST) unless --network (SUBNET) or your ROS_AUTOMATIC_DISCOVERY_RANGE.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
usage() { sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
. "$root/scripts/discovery.sh"
[ $# -ge 1 ] || usage
node=$1; shift
case "$node" in plant|controller|coordinator|valve_loop|graph) ;; *) echo "start_node.sh: unknown node '$node'; expected plant, controller, coordinator, valve_loop or graph" >&2; exit 2;; esac
scenario=stage12 mode=lockstep namespace=/sap/leg duration="" params_dir="" rt_priority=${SAPLEG_RT_PRIORITY:-} network=0 extra=() record=()
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) scenario=${2:?}; shift 2;;
    --mode) mode=${2:?}; shift 2;;
    --namespace) namespace=${2:?}; shift 2;;
    --duration) duration=${2:?}; shift 2;;
    --params-dir) params_dir=${2:?}; shift 2;;
    --rt-priority) rt_priority=${2:?}; shift 2;;
    --network) network=1; shift;;
    --record) record+=(--record "${2:?}"); shift 2;;
    --record-regex) record+=(--regex "${2:?}"); shift 2;;
    --custom) record+=(--custom "${2:?}"); shift 2;;
    --) shift; extra=("$@"); break;;
    *) echo "start_node.sh: unknown argument '$1'" >&2; usage;;
  esac
done
[ ${#record[@]} -eq 0 ] || [ "$node" = graph ] || { echo "start_node.sh: --record is the composed graph's (NODE graph), not $node's" >&2; exit 2; }
sapleg_discovery "start_node.sh $node" "$network"
[ -x "$root/.venv/bin/sapleg" ] || "$root/scripts/setup.sh" >&2
if [ -z "$params_dir" ]; then
  params_dir=$(mktemp -d "${TMPDIR:-/tmp}/sapleg-params.XXXXXX")
  args=(--scenario "$scenario" --out-dir "$params_dir" --mode "$mode")
  [ -n "$duration" ] && args+=(--duration "$duration")
  "$root/.venv/bin/sapleg" params "${args[@]}" > /dev/null
fi
prefix=()
if [ -n "$rt_priority" ] && [ "$rt_priority" != 0 ]; then
  if ! [[ "$rt_priority" =~ ^[0-9]+$ ]] || [ "$rt_priority" -gt 99 ]; then
    echo "start_node.sh: --rt-priority must be an integer in 0..99, got '$rt_priority'" >&2; exit 2
  fi
  if chrt -f "$rt_priority" true 2> /dev/null; then
    prefix=(chrt -f "$rt_priority")
  else
    echo "start_node.sh: warning: no permission for SCHED_FIFO priority $rt_priority; running at normal priority" >&2
  fi
fi
file=$node; [ "$node" = graph ] && file=plant
robot=$(awk '$1 == "robot:" && ($2 == "leg" || $2 == "quadruped") {print $2; exit}' "$params_dir/$file.yaml" 2> /dev/null || true)
if [ "$robot" = quadruped ]; then
  case "$node:$namespace" in
    plant:/sap|coordinator:/sap|graph:/sap) ;;
    graph:/sap/lf|graph:/sap/rf|graph:/sap/lh|graph:/sap/rh) extra=(--leg "${namespace##*/}" "${extra[@]}");;
    controller:/sap/lf|controller:/sap/rf|controller:/sap/lh|controller:/sap/rh) ;;
    valve_loop:/sap/lf|valve_loop:/sap/rf|valve_loop:/sap/lh|valve_loop:/sap/rh) ;;
    *) echo "start_node.sh: the quadruped has no $node in $namespace (plant and coordinator in /sap; controller and valve_loop in /sap/lf, /sap/rf, /sap/lh, /sap/rh; graph: the whole robot in /sap, one leg's stack in its namespace)" >&2; exit 2;;
  esac
fi
# a graph outside the default namespace is self-contained: its clock, diagnostics and picture live in it too,
# so two graphs can share one ROS domain without a message crossing (the quadruped's are the default's)
own=()
[ "$namespace" != /sap/leg ] && [ "$robot" != quadruped ] && own=(-r "/clock:=$namespace/clock" -r "/diagnostics:=$namespace/diagnostics" -r "/parameter_events:=$namespace/parameter_events"
  -r "/tf:=$namespace/tf" -r "/robot_description:=$namespace/robot_description")
if [ "$node" = graph ]; then
  leg=(); [ "${extra[0]:-}" = --leg ] && { leg=("${extra[@]:0:2}"); extra=("${extra[@]:2}"); }
  entry=sapleg-graph; [ ${#record[@]} -gt 0 ] && entry=sapleg-graph-recorded
  exec "${prefix[@]}" "$root/.venv/bin/$entry" "${record[@]}" --params-dir "$params_dir" "${leg[@]}" \
    --ros-args -r "__ns:=$namespace" "${own[@]}" "${extra[@]}"
fi
entry=${node//_/-}
[ "$robot" = quadruped ] && [ "$node" = plant ] && entry=robot-plant
[ "$robot" = quadruped ] && [ "$node" = coordinator ] && entry=gait-coordinator
exec "${prefix[@]}" "$root/.venv/bin/sapleg-$entry" --ros-args -r "__ns:=$namespace" "${own[@]}" \
  --params-file "$params_dir/$node.yaml" "${extra[@]}"
