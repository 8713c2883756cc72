description: "Fixed law (14), (16) with perfect knowledge of leg and ground (section 4.1, first case)"
controller:
  theta_hat_0: [0.009, 1.2, 0.006, 0.8]   # = the plant's truth
  stage1_enabled: false
coordinator:
  believed_ground_height_m: -0.48         # = the plant's truth
  believed_stiffness_n_per_m: 3.333e+4    # = K_ef of the plant
  stage2_enabled: false
