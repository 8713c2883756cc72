#!/usr/bin/env bash
# Bring up the whole graph: coordinator, controller, valve_loop, plant (and a recorder with --record).
#   scripts/launch_graph.sh --scenario NAME [--mode lockstep|realtime] --duration S [--record DIR]
#                           [--namespace NS] [--keep-going] [--run-dir DIR] [--rt-priority N]
#                           [--wait-for-recorders N] [--composed] [--network] [--respawn [DELAY_S]]
#                           [--params-file FILE]... [--robot leg|quadruped] [--fail-on-overrun]
#                           [--external NODE]...
# --robot quadruped (a scenario of config/robot/): the robot's plant and gait coordinator in /sap, a
# controller and a valve_loop in each leg's namespace /sap/lf, /sap/rf, /sap/lh, /sap/rh (10 processes);
# --composed: the whole robot in one process; --composed-legs: one process per leg's stack (6 processes).
# --mode: lockstep (the default) or realtime. Prints "started NODE pid PID" per process, waits until the plant reports the graph connected, runs S
# seconds of graph time, stops everything (SIGINT, then SIGTERM, then SIGKILL after bounded waits) and
# prints a summary. A node that dies is reported at once (exit status or signal); the rest are stopped
# and the exit status is 1, unless --keep-going keeps the others up (restart the node by hand with
# scripts/start_node.sh; the exit status is still 1). Ctrl-C stops the graph cleanly and closes the bag.
# Logs: RUN_DIR/logs/.
# --wait-for-recorders N: the plant also waits for N recorders started by you (on every topic and /clock;
# not on /tf and /robot_description, the picture for viewers: latched, or in lockstep transient-local).
# --composed: the four nodes in one process ("graph", sap_leg.nodes.composed) instead of one each; with
# --record that process records the graph itself (no recorder process: sap_leg.tools.bag.inprocess).
# --network: discoverable from the network (SUBNET); default: this machine only (LOCALHOST), or the
# ROS_AUTOMATIC_DISCOVERY_RANGE you set.
# --respawn [DELAY_S]: a coordinator, controller or valve_loop that dies is started again after DELAY_S
# (default 0.5 s) with the same params files, priority and namespace (log NAME.restartN.log), reported and
# counted in the summary; the run's exit status stays 0. The plant (the hardware, the clock), the composed
# graph and the recorder are not respawned: their death ends the run as without the flag.
# --params-file FILE (repeatable): a ROS 2 params file (`sapleg param dump`'s YAML, sections /NS/NODE or
# /**) whose values replace the scenario's, validated as a scenario's; --mode, --duration and the
# recorders of this command line still win.
# The summary's last lines are the run's realtime verdict (realtime_held: true|false and why, against
# config/realtime.yaml; RUN_DIR/summary.json holds it too); --fail-on-overrun: exit status 3 when a
# realtime run did not hold it (a node's death still gives 1).
# --external NODE (repeatable; coordinator, controller, valve_loop; the robot's lf/controller ...): the graph
# starts without that node and waits for yours, a node of that name in its namespace, on the contract of
# docs/your-node.md (its params file: RUN_DIR/params/NODE.yaml); when it has not matched every input and
# output within graph.connect_timeout_s (30 s), the launch exits 2 naming the topics nobody answered.
set -uo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
usage() { sed -n '2,37p' "$0" | sed 's/^# \{0,1\}//' >&2; exit 2; }
. "$root/scripts/discovery.sh"
scenario="" robot=leg namespace_given=0 composed_legs=0 mode=lockstep duration="" record="" namespace=/sap/leg keep_going=0 run_dir="" rt_priority=0 external_recorders=0 composed=0 network=0 respawn="" params_files=() fail_on_overrun=() externals=()
while [ $# -gt 0 ]; do
  case "$1" in
    --scenario) scenario=${2:-}; shift 2 || usage;;
    --mode) mode=${2:-}; shift 2 || usage;;
    --duration) duration=${2:-}; shift 2 || usage;;
    --record) record=${2:-}; shift 2 || usage;;
    --namespace) namespace=${2:-}; namespace_given=1; shift 2 || usage;;
    --robot) robot=${2:-}; shift 2 || usage;;
    --run-dir) run_dir=${2:-}; shift 2 || usage;;
    --rt-priority) rt_priority=${2:-}; shift 2 || usage;;
    --wait-for-recorders) external_recorders=${2:-}; shift 2 || usage;;
    --keep-going) keep_going=1; shift;;
    --composed) composed=1; shift;;
    --composed-legs) composed_legs=1; shift;;
    --network) network=1; shift;;
    --fail-on-overrun) fail_on_overrun=(--fail-on-overrun); shift;;
    --external) externals+=("${2:-}"); shift 2 || usage;;
    --respawn)
      respawn=0.5; shift
      if [ $# -gt 0 ] && [[ "$1" != -* ]]; then
        [[ "$1" =~ ^[0-9]+([.][0-9]+)?$ ]] || { echo "launch_graph.sh: --respawn takes a delay in seconds >= 0, got '$1'" >&2; exit 2; }
        respawn=$1; shift
      fi;;
    --params-file)
      [ -n "${2:-}" ] || usage
      [ -r "$2" ] || { echo "launch_graph.sh: --params-file $2: no such readable file" >&2; exit 2; }
      params_files+=(--params-file "$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"); shift 2;;
    -h|--help) usage;;
    *) echo "launch_graph.sh: unknown argument '$1'" >&2; usage;;
  esac
done
[ -n "$scenario" ] || { echo "launch_graph.sh: --scenario is required" >&2; exit 2; }
case "$mode" in lockstep|realtime) ;; *) echo "launch_graph.sh: --mode must be lockstep or realtime, got '$mode'" >&2; exit 2;; esac
if ! [[ "$duration" =~ ^[0-9]+([.][0-9]+)?$ ]] || [ "$(awk -v d="$duration" 'BEGIN{print (d > 0)}')" != 1 ]; then
  echo "launch_graph.sh: --duration must be a number of seconds > 0, got '$duration'" >&2; exit 2
fi
case "$namespace" in /*) ;; *) echo "launch_graph.sh: --namespace must start with /, got '$namespace'" >&2; exit 2;; esac
case "$robot" in leg|quadruped) ;; *) echo "launch_graph.sh: --robot must be leg or quadruped, got '$robot'" >&2; exit 2;; esac
if [ "$robot" = quadruped ]; then
  [ "$namespace_given" = 0 ] || [ "$namespace" = /sap ] || { echo "launch_graph.sh: the quadruped runs in /sap (its legs in /sap/lf ...), not --namespace $namespace" >&2; exit 2; }
  [ "$composed" = 0 ] || [ "$composed_legs" = 0 ] || { echo "launch_graph.sh: --composed or --composed-legs, not both" >&2; exit 2; }
  namespace=/sap
elif [ "$composed_legs" = 1 ]; then
  echo "launch_graph.sh: --composed-legs is the quadruped's layout (--robot quadruped); one leg: --composed" >&2; exit 2
fi
if ! [[ "$external_recorders" =~ ^[0-9]$ ]]; then
  echo "launch_graph.sh: --wait-for-recorders must be an integer in 0..9, got '$external_recorders'" >&2; exit 2
fi
if ! [[ "$rt_priority" =~ ^[0-9]+$ ]] || [ "$rt_priority" -gt 99 ]; then
  echo "launch_graph.sh: --rt-priority must be an integer in 0..99, got '$rt_priority'" >&2; exit 2
fi
if [ -n "$record" ] && [ -e "$record" ]; then
  echo "launch_graph.sh: --record $record exists already; choose a new directory" >&2; exit 2
fi

sapleg_discovery launch_graph.sh "$network"
[ -x "$root/.venv/bin/sapleg" ] || "$root/scripts/setup.sh" >&2 || exit 1
py="$root/.venv/bin/python"
[ -n "$run_dir" ] || run_dir="$root/out/graph/$(date +%Y%m%d-%H%M%S)-$scenario-$mode-$$"
mkdir -p "$run_dir/logs"
# --composed --record: the graph's one process records itself (sap_leg.tools.bag.inprocess, as rosbag2's
# composable recorder records intra-process); otherwise a recorder process of its own, one the plant waits for
in_process=0; [ -n "$record" ] && [ "$composed" = 1 ] && in_process=1
recorders=$external_recorders; [ -n "$record" ] && [ "$in_process" = 0 ] && recorders=$((recorders + 1))
"$root/.venv/bin/sapleg" params --scenario "$scenario" --robot "$robot" --out-dir "$run_dir/params" --mode "$mode" \
  --duration "$duration" --expected-recorders "$recorders" --namespace "$namespace" "${params_files[@]}" > /dev/null || exit 2

declare -A pid_of name_of restarts
order=()
start() {  # name, log name, command...
  local name=$1 log=$2; shift 2
  "$@" > "$run_dir/logs/$log.log" 2>&1 &
  pid_of[$name]=$!; name_of[$!]=$name
  [[ " ${order[*]} " == *" $name "* ]] || order+=("$name")
  echo "started $name pid $!"
}
node_namespace() {  # node (lf/controller: controller in /sap/lf)
  case "$1" in */*) echo "$namespace/${1%%/*}";; *) echo "$namespace";; esac
}
kind_of() {  # launch name -> start_node.sh's node (lf/stack: one leg's stack, start_node.sh graph in /sap/lf)
  local kind=${1##*/}; [ "$kind" = stack ] && kind=graph
  echo "$kind"
}
start_node() {  # node, log name, start_node.sh's options...
  local name=$1 log=$2; shift 2
  start "$name" "$log" "$root/scripts/start_node.sh" "$(kind_of "$name")" --namespace "$(node_namespace "$name")" --params-dir "$run_dir/params" --rt-priority "$rt_priority" "$@"
}
alive() { kill -0 "$1" 2> /dev/null; }
stop_group() {  # pids: SIGINT to all at once, then SIGTERM, then SIGKILL to those left, bounded waits (5, 3, 3 s)
  local left sig_wait polls pid
  for sig_wait in INT:250 TERM:150 KILL:150; do
    left=(); for pid in "$@"; do alive "$pid" && left+=("$pid"); done
    [ ${#left[@]} -gt 0 ] || break
    kill -s "${sig_wait%%:*}" "${left[@]}" 2> /dev/null
    polls=${sig_wait##*:}
    while [ "$polls" -gt 0 ]; do
      left=(); for pid in "$@"; do alive "$pid" && left+=("$pid"); done
      [ ${#left[@]} -gt 0 ] || break
      sleep 0.02; polls=$((polls - 1))
    done
  done
  for pid in "$@"; do wait "$pid" 2> /dev/null; done
  return 0
}
stop_nodes() {  # the plant (the clock) first, then the other nodes together: their last samples answered,
  # a stop ends the run without a watchdog's false alarm (the realtime verdict judges what the plant ran)
  local name pids=()
  for name in plant graph; do
    [ -n "${pid_of[$name]:-}" ] && stop_group "${pid_of[$name]}"
  done
  for name in "${!pid_of[@]}"; do
    [ "$name" != recorder ] && pids+=("${pid_of[$name]}")
  done
  [ ${#pids[@]} -gt 0 ] && stop_group "${pids[@]}"
  return 0
}
stop_all() {  # the nodes, then the recorder (it writes what they sent until they are gone)
  stop_nodes
  [ -n "${pid_of[recorder]:-}" ] && stop_group "${pid_of[recorder]}"
  return 0
}
describe() {  # status -> text
  local status=$1
  if [ "$status" -gt 128 ]; then echo "killed by signal $(kill -l $((status - 128)) 2> /dev/null || echo $((status - 128)))"; else echo "exit status $status"; fi
}
interrupted=0
trap 'interrupted=1' INT TERM HUP
# whatever ends this script (its reader gone, an error), it takes its nodes with it; writes to a closed
# stdout fail instead of killing the script with SIGPIPE
trap '' PIPE
trap 'stop_all' EXIT

record_args=()
if [ -n "$record" ]; then
  mkdir -p "$(dirname "$record")"
  record=$(cd "$(dirname "$record")" && pwd)/$(basename "$record")
  # parameter events: live gain changes; /tf and /robot_description: the leg's picture (a bag replays the 3D view)
  topics="^(${namespace}/|/clock\$|/diagnostics\$|/parameter_events\$|/tf\$|/robot_description\$)"
  # its clock, diagnostics and picture are in the namespace (start_node.sh); the quadruped's are the default's
  [ "$namespace" != /sap/leg ] && [ "$robot" != quadruped ] && topics="^${namespace}/"
  custom=(--custom "scenario=$scenario" --custom "mode=$mode" --custom "namespace=$namespace" --custom "robot=$robot")
  [ "$in_process" = 1 ] && record_args=(--record "$record" --record-regex "$topics" "${custom[@]}")
fi
if [ -n "$record" ] && [ "$in_process" = 0 ]; then
  recorder_prefix=()
  # with --rt-priority the recorder runs at the nodes' priority: one step below, it was starved on two
  # cores, fell behind the writers' histories (1000 deep then) and lost messages
  if [ "$rt_priority" -gt 0 ] && chrt -f "$rt_priority" true 2> /dev/null; then recorder_prefix=(chrt -f "$rt_priority"); fi
  # --stop-quiet: it is stopped once the nodes are gone (stop_all), when what they sent has arrived
  start recorder recorder "${recorder_prefix[@]}" "$root/.venv/bin/sapleg" bag record -o "$record" -e "$topics" \
    "${custom[@]}" --stop-quiet 0.05
fi
nodes=(coordinator controller valve_loop plant); [ "$composed" = 1 ] && nodes=(graph)
if [ "$robot" = quadruped ] && [ "$composed" = 0 ]; then
  nodes=(coordinator lf/controller lf/valve_loop rf/controller rf/valve_loop lh/controller lh/valve_loop rh/controller rh/valve_loop plant)
  [ "$composed_legs" = 1 ] && nodes=(coordinator lf/stack rf/stack lh/stack rh/stack plant)
fi
if [ ${#externals[@]} -gt 0 ] && { [ "$composed" = 1 ] || [ "$composed_legs" = 1 ]; }; then
  echo "launch_graph.sh: --external needs the layout of one process per node (not --composed or --composed-legs)" >&2; stop_all; exit 2
fi
for external in "${externals[@]}"; do  # yours: a node of the graph that is not plant (the hardware) nor a composed process
  case " ${nodes[*]} " in *" $external "*) ;; *) external="";; esac
  if [ -z "$external" ] || [ "${external##*/}" = plant ] || [ "${external##*/}" = stack ] || [ "$external" = graph ]; then
    echo "launch_graph.sh: --external ${externals[*]}: expected nodes of this layout's graph other than the plant: ${nodes[*]/plant/}" >&2
    stop_all; exit 2
  fi
done
for node in "${nodes[@]}"; do
  if [[ " ${externals[*]} " == *" $node "* ]]; then
    full="$(node_namespace "$node")/${node##*/}"
    "$py" -m sap_leg.tools.graph.contract "$robot" "$node" "$full" "$run_dir/params/${node##*/}.yaml" || { stop_all; exit 2; }
    continue
  fi
  if [ "$node" = graph ]; then start_node "$node" "${node//\//.}" "${record_args[@]}"; else start_node "$node" "${node//\//.}"; fi
done
log_of_plant="$run_dir/logs/plant.log"; [ "$composed" = 1 ] && log_of_plant="$run_dir/logs/graph.log"

# readiness: the plant prints one line once every publisher and subscriber of the graph is matched; it
# gives up itself after graph.connect_timeout_s (and dies, which the loop reports); this script allows
# the processes 30 s more to start (imports, numba's cache) before it gives up on a hung one
connect_timeout_s=$(awk '$1 == "connect_timeout_s:" {print $2}' "$run_dir/params/plant.yaml")
wait_limit_s=$(awk -v c="${connect_timeout_s:-30}" 'BEGIN{print c + 30}')
started_wait=$(date +%s.%N)
until grep -q "graph connected" "$log_of_plant" 2> /dev/null; do
  for name in "${order[@]}"; do
    if ! alive "${pid_of[$name]}"; then
      # it died after the plant connected the graph (this poll runs every 50 ms): the run loop reports it
      grep -q "graph connected" "$log_of_plant" 2> /dev/null && break 2
      wait "${pid_of[$name]}"; status=$?
      if [ ${#externals[@]} -gt 0 ] && [ "$status" = 3 ] && grep -q "did not connect" "$run_dir/logs/${name//\//.}.log"; then
        echo "launch_graph.sh: --external ${externals[*]}: not in the graph within graph.connect_timeout_s ($connect_timeout_s s); nobody answered: $(grep -o 'missing: .*' "$run_dir/logs/${name//\//.}.log" | tail -n 1 | cut -c 10-)" >&2
        stop_all; exit 2
      fi
      echo "launch_graph.sh: $name died while starting: $(describe $status); log: $run_dir/logs/${name//\//.}.log" >&2
      tail -n 3 "$run_dir/logs/${name//\//.}.log" | sed 's/^/    /' >&2
      stop_all; exit 1
    fi
  done
  if [ "$interrupted" = 1 ]; then stop_all; exit 130; fi
  if [ "$(awk -v s="$started_wait" -v n="$(date +%s.%N)" -v w="$wait_limit_s" 'BEGIN{print (n - s > w)}')" = 1 ]; then
    echo "launch_graph.sh: the graph did not connect within $wait_limit_s s (graph.connect_timeout_s + 30 s to start); see $run_dir/logs/" >&2; stop_all; exit 1
  fi
  sleep 0.05
done
echo "graph connected ($mode, namespace $namespace); running $duration s of graph time"

status_all=0 died_during_run=0
running=("${pid_of[@]}")
while true; do
  # a node that died while we were not inside `wait -n` (bash may have reaped and reported it already,
  # then `wait -n` no longer knows it), and a Ctrl-C that came then, are seen here
  done_pid=""
  for p in "${running[@]}"; do
    if ! alive "$p"; then done_pid=$p; wait "$p"; status=$?; break; fi
  done
  if [ -z "$done_pid" ] && [ "$interrupted" != 1 ]; then wait -n -p done_pid "${running[@]}"; status=$?; fi
  if [ "$interrupted" = 1 ]; then echo "interrupted: stopping the graph"; stop_all; status_all=130; break; fi
  [ -n "${done_pid:-}" ] || continue
  name=${name_of[$done_pid]}
  running=(); for p in "${pid_of[@]}"; do [ "$p" != "$done_pid" ] && alive "$p" && running+=("$p"); done
  if { [ "$name" = plant ] || [ "$name" = graph ]; } && [ "$status" = 0 ]; then break; fi
  log="${name//\//.}"; [ -n "${restarts[$name]:-}" ] && log="$log.restart${restarts[$name]}"
  echo "launch_graph.sh: $name (pid $done_pid) died: $(describe "$status"); log: $run_dir/logs/$log.log" >&2
  tail -n 2 "$run_dir/logs/$log.log" | sed 's/^/    /' >&2
  if [ -n "$respawn" ] && [[ " coordinator controller valve_loop stack " == *" ${name##*/} "* ]] && [ "$interrupted" != 1 ]; then
    sleep "$respawn"
    restarts[$name]=$(( ${restarts[$name]:-0} + 1 ))
    start_node "$name" "${name//\//.}.restart${restarts[$name]}"
    echo "launch_graph.sh: --respawn: $name started again after ${respawn} s (pid ${pid_of[$name]}, restart ${restarts[$name]}); log: $run_dir/logs/${name//\//.}.restart${restarts[$name]}.log" >&2
    running=(); for p in "${pid_of[@]}"; do alive "$p" && running+=("$p"); done
    continue
  fi
  if [ "$keep_going" = 1 ]; then
    rt_hint=""; [ "$rt_priority" -gt 0 ] && rt_hint=" --rt-priority $rt_priority"
    [ "$ROS_AUTOMATIC_DISCOVERY_RANGE" = SUBNET ] && rt_hint+=" --network"
    echo "launch_graph.sh: --keep-going: the others stay up; restart it with scripts/start_node.sh $(kind_of "$name") --namespace $(node_namespace "$name") --params-dir $run_dir/params$rt_hint" >&2
    died_during_run=1
    [ "$name" = plant ] && echo "launch_graph.sh: --keep-going: without the plant the others stay in their safe states until Ctrl-C" >&2
    [ ${#running[@]} -gt 0 ] || { status_all=1; break; }
    continue
  fi
  status_all=1
  break
done
stop_nodes
[ "$died_during_run" = 1 ] && [ "$status_all" = 0 ] && status_all=1  # a node died (--keep-going): not a clean run
respawned=(); for name in "${!restarts[@]}"; do respawned+=(--restarts "$name=${restarts[$name]}"); done
for name in "${externals[@]}"; do respawned+=(--external "$name"); done
# the table reads the nodes' logs only (complete once they are gone): it is printed while the recorder closes
"$root/.venv/bin/sapleg" graph-summary "$run_dir/logs" ${record:+--bag "$record"} "${respawned[@]}" "${fail_on_overrun[@]}" &
summary_pid=$!
stop_all
wait "$summary_pid"; summary_status=$?
# a node's death (1) or an interrupt (130) first; then a realtime run that did not hold (--fail-on-overrun: 3)
[ "$status_all" = 0 ] && [ "$summary_status" = 3 ] && status_all=3
exit "$status_all"
