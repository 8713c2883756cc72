description: "Robustness: stages I and II with one extra tick (1 ms) of delay on torque_command at the valve loop"
controller:
  theta_hat_0: [0.0, 0.5, 0.0, 0.5]
  stage1_enabled: true
coordinator:
  believed_ground_height_m: -0.50
  stage2_enabled: true
schedule:
  torque_command_lag_ticks: 1
