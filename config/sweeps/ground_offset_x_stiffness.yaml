# Ground height error x ground stiffness: stage II's job (eq 46). The coordinator believes y_e = -0.50 m
# and K_e from config; the true ground is drawn here.
scenario: stage12
duration_s: 8
seeds: [1]
grid:
  plant.ground_height_m: [-0.50, -0.49, -0.48, -0.47, -0.46, -0.45]   # m: 0..5 cm above the belief
  plant.ground_stiffness_n_per_m: [2.5e+4, 5.0e+4, 1.0e+5, 2.0e+5, 4.0e+5, 8.0e+5]   # N/m (the paper's 2e5)
