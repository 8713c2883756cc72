description: "Stages I and II with the valve loop stalled 1 s in the second swing (a GC pause, swapping, a starved CPU): the plant applies zero current after 10 ms, the leg falls; the recovery (DESIGN.md section 9) brings it back"
controller:
  theta_hat_0: [0.0, 0.5, 0.0, 0.5]
  stage1_enabled: true
coordinator:
  believed_ground_height_m: -0.50
  stage2_enabled: true
faults:
  - {block: valve_loop, from_s: 4.3, for_s: 1.0, kind: freeze}   # s: in the swing of 4-5 s, stopped 1 s
