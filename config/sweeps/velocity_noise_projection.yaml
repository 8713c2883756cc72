# Velocity noise with and without parameter projection: law (30) has no projection, and 0.5 rad/s of
# velocity noise (10x stage12_noise) drives m1 negative; projection_enabled keeps theta_hat in
# config/controller.yaml's box.
scenario: stage12
duration_s: 8
seeds: 5
grid:
  plant.velocity_noise_rad_s: [0.0, 0.05, 0.1, 0.2, 0.3, 0.5]   # rad/s
  controller.projection_enabled: [false, true]
