# Recovery over the stall's length x where in the gait it starts: stage12's valve loop stopped (the plant
# applies zero current 10 ms later, the leg falls) for 0.1-5 s from a point of one 2 s gait cycle (swing
# 4-5 s, contact 5-6 s). Maps force_err_last, pos_rms_free and recovery_time_s (fault's end -> back on
# the gait). The same with faults.0.block: controller or coordinator maps the other nodes' stalls.
scenario: stage12_valve_stall
duration_s: 18
seeds: [1]
grid:
  faults.0.from_s: [4.0, 4.25, 4.5, 4.75, 5.0, 5.25, 5.5, 5.75]   # s of graph time
  faults.0.for_s: [0.1, 0.3, 0.5, 1.0, 2.0, 3.0, 5.0]              # s
