description: "The trot with the left front leg's valve loop stalled 1 s in its contact (SIGSTOP ... SIGCONT on the graph): that leg goes to its safe state (zero current 10 ms in), the other three go on; the body level has no reaction to a limp leg yet, and the trunk pitches over (README, The robot: a stalled leg)"
leg_scenario: exact
robot:
  gait: trot
leg:
  coordinator:
    stage2_enabled: true            # -, D: as quadruped_trot
faults:
  - {leg: lf, block: valve_loop, from_s: 6.0, for_s: 1.0, kind: freeze}   # s: lf swings 5.0-5.8 s, stands 5.8-7.0 s
