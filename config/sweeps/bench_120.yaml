# The 120-run sweep of scripts/bench_sweep.sh: 6 x 4 grid x 5 seeds of the 8 s stage12 run.
scenario: stage12
duration_s: 8
seeds: 5
grid:
  plant.velocity_noise_rad_s: [0.0, 0.02, 0.05, 0.1, 0.2, 0.5]   # rad/s
  plant.force_noise_n: [0.0, 0.3, 1.0, 3.0]                      # N
