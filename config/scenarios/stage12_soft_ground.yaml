description: "Robustness: stages I and II, the ground stiffness stepping from 2e5 to 5e4 N/m at 4.5 s (mid-run, in a swing)"
controller:
  theta_hat_0: [0.0, 0.5, 0.0, 0.5]
  stage1_enabled: true
coordinator:
  believed_ground_height_m: -0.50
  stage2_enabled: true
plant:
  ground_stiffness_step_s: 4.5
  ground_stiffness_after_step_n_per_m: 5.0e+4
