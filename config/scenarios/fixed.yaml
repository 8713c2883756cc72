description: "Fixed law, leg parameters +20% (e_m = e_I = 20%) and the ground believed 2 cm low (section 4.1, Figs 7-9)"
controller:
  theta_hat_0: [0.0108, 1.44, 0.0072, 0.96]   # = 1.2 x the plant's truth
  stage1_enabled: false
coordinator:
  believed_ground_height_m: -0.50
  stage2_enabled: false
