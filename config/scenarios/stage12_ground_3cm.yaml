description: "Robustness: stages I and II with the true ground 3 cm above the believed one (y_e = -0.47 m)"
controller:
  theta_hat_0: [0.0, 0.5, 0.0, 0.5]
  stage1_enabled: true
coordinator:
  believed_ground_height_m: -0.50
  stage2_enabled: true
plant:
  ground_height_m: -0.47
