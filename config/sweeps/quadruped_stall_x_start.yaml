# One leg's stall on the trotting robot: the left front leg's valve loop stopped (its plant input goes to
# zero current 10 ms later) for 0.05-1 s from a point of one 2 s gait cycle (lf's swing 5.0-5.8 s, its
# contact 5.8-7.0 s, carried with rh). Maps the trunk's worst pitch and height error
# (the body's bounds: 2 deg, 1 cm) and each leg's force_err_last: where the body level, which has no
# reaction to a limp leg yet, still carries the trunk on the other three.
scenario: quadruped_trot_valve_stall
duration_s: 14
seeds: [1]
grid:
  faults.0.from_s: [5.0, 5.25, 5.5, 5.75, 6.0, 6.25, 6.5, 6.75]   # s of graph time
  faults.0.for_s: [0.05, 0.1, 0.2, 0.3, 1.0]                      # s
