description: "Stages I and II: leg parameters and ground height/stiffness estimated on line (section 4.2, Figs 13-18)"
controller:
  theta_hat_0: [0.0, 0.5, 0.0, 0.5]
  stage1_enabled: true
coordinator:
  believed_ground_height_m: -0.50
  stage2_enabled: true
