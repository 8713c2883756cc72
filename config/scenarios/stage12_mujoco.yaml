description: "Stages I and II (section 4.2) on the MuJoCo plant: the bench of the cross-check, and the robot's physics"
controller:
  theta_hat_0: [0.0, 0.5, 0.0, 0.5]
  stage1_enabled: true
coordinator:
  believed_ground_height_m: -0.50
  stage2_enabled: true
plant:
  backend: mujoco
