# How the node graph runs (scripts/launch_graph.sh and scripts/start_node.sh override mode and duration).
mode: lockstep              # -, lockstep: the plant owns /clock and waits for every input; realtime: wall-clock timers
robot: leg                  # -, the graph the nodes are in (sap_leg.core.wiring): leg (/sap/leg) or quadruped (/sap; launch_graph.sh --robot)
duration_s: 0.0             # s, graph time after which the plant stops (0: until stopped)
connect_timeout_s: 30.0     # s, wall time the plant waits for every endpoint to match before exiting with an error naming the missing ones (discovery here takes 1-3 s; 10x for a loaded machine); launch_graph.sh allows the nodes 30 s more to start
lockstep_timeout_s: 2.0     # s, wall time the plant waits for a tick's input before exiting with an error naming it (the first tick's: connect_timeout_s, its answer waits for every writer to match its readers)
expected_recorders: 0       # -, recorders the plant waits for on every topic before the first tick (launch_graph --record: 1)
qos_depth: 5000             # messages, reliable history depth (5 s at 1 kHz: a reader behind by a 2 s writer stall still gets every sample re-sent); transient-local in lockstep so a late reader still gets tick 0
diagnostics_period_s: 1.0   # s, /diagnostics period (wall clock)
tf_period_s: 0.02           # s, /tf (every frame of the leg, for Foxglove's or RViz's 3D view) every 20 ms of graph time, 50 Hz: a 3D panel redraws at 60 Hz at most; robot_state_publisher's convention, the joint rate, would be 1 kHz here, 20x the sends and recorded messages for pictures no one sees. A viewer loses the frames between (each frame is its tick's exact pose); joint_states keeps every tick for plots
