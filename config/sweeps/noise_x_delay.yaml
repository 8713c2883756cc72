# Sensor noise x command delay: how far stage12 degrades with the encoder/velocity/force noise of
# stage12_noise scaled 0..10x and the torque command 0..10 ticks (ms) late. Answers "how much noise and
# how much latency does the 1.5 N force claim survive?"
scenario: stage12
duration_s: 8
seeds: 3
grid:
  plant.velocity_noise_rad_s: [0.0, 0.05, 0.1, 0.2, 0.5]     # rad/s: 0, 1x, 2x, 4x, 10x stage12_noise
  schedule.torque_command_lag_ticks: [0, 1, 3, 6, 10]        # ticks of 1 ms
