description: "Stage I adaptation from m_hat(0) = 0.5 kg, I_hat(0) = 0; ground still believed 2 cm low (section 4.2, Figs 10-12)"
controller:
  theta_hat_0: [0.0, 0.5, 0.0, 0.5]
  stage1_enabled: true
coordinator:
  believed_ground_height_m: -0.50
  stage2_enabled: false
