#!/usr/bin/env bash
# The main job: set up (if needed), bring up the ROS 2 graph in lockstep for the stage12 scenario,
# record it, analyse the bag, and run the paper's four scenarios in process for comparison.
#   out/demo/bag/                 rosbag2 (MCAP) of the graph: every topic of /sap/leg, /clock, /diagnostics
#   out/demo/graph_stage12/       metrics.json, trace.npz, figures from that bag (sapleg analyze)
#   out/demo/<scenario>/          the reference runs: exact, fixed, stage1, stage12
#   out/demo/crosscheck/          the paper's four scenarios on the numba and the MuJoCo plant, side by side
#   out/demo/quadruped_trot/      the quadruped trotting on MuJoCo, 8 s in process: body and per-leg metrics,
#                                 figures, stick figures (motion.png), report.html
# ROS_DOMAIN_ID is taken from the environment (default 0); discovery stays on this machine.
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
"$root/scripts/setup.sh"
cd "$root"
export ROS_AUTOMATIC_DISCOVERY_RANGE=${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}
sapleg="$root/.venv/bin/sapleg"

for scenario in exact fixed stage1 stage12; do
  "$sapleg" simulate --scenario "$scenario" --out "out/demo/$scenario"
done

rm -rf out/demo/bag out/demo/graph_stage12
echo "[demo] the graph: four nodes in lockstep, stage12, 8 s of graph time, recorded"
"$root/scripts/launch_graph.sh" --scenario stage12 --mode lockstep --duration 8 --record out/demo/bag \
  --run-dir out/demo/graph_run
"$sapleg" analyze out/demo/bag --out out/demo/graph_stage12

echo "[demo] the robot: the two plant backends on the paper's bench, then the quadruped trotting"
"$sapleg" crosscheck --out out/demo/crosscheck
"$sapleg" simulate --scenario quadruped_trot --out out/demo/quadruped_trot

echo
"$root/.venv/bin/sapleg" summary out/demo/exact out/demo/fixed out/demo/stage1 out/demo/stage12 out/demo/graph_stage12
"$sapleg" report out/demo/fixed out/demo/stage1 out/demo/stage12 out/demo/graph_stage12 --out out/demo/report
echo "[demo] reports in $root/out/demo/ (graph_stage12 is the recorded graph; the others are reference runs)"
echo "[demo] side by side: $root/out/demo/report/report.html"
