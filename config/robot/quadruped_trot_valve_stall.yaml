description: "The trot with the left front leg's valve loop stalled 1 s in its contact (SIGSTOP ... SIGCONT on the graph): that leg goes to its safe state (zero current 10 ms in); the body level finds it does not carry its share, rf (at its hip) lands and stands in, lf swings again at 7.0 s, rf catches up to its gait at 8.8 s; the trunk stays within 1.4 deg and 8 mm (README, The robot: a stalled leg)"
leg_scenario: exact
robot:
  gait: trot
leg:
  coordinator:
    stage2_enabled: true            # -, D: as quadruped_trot
faults:
  - {leg: lf, block: valve_loop, from_s: 6.0, for_s: 1.0, kind: freeze}   # s: lf swings 5.0-5.8 s, stands 5.8-7.0 s
