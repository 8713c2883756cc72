# Initial mass estimate x stage I's mass gain: does law (30) find the masses (truth 1.2, 0.8 kg) from any
# start, and how fast with which gain?
scenario: stage12
duration_s: 8
seeds: [1]
grid:
  controller.theta_hat_0: [[0.0, 0.1, 0.0, 0.1], [0.0, 0.5, 0.0, 0.5], [0.0, 1.0, 0.0, 1.0], [0.0, 2.0, 0.0, 2.0], [0.0, 3.0, 0.0, 3.0]]
  controller.gamma_mass: [0.5, 1.0, 2.0, 4.0, 8.0]    # kg s^2/m^2 (the paper's 2)
