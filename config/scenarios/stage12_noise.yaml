description: "Robustness: stages I and II with encoder, velocity and force-sensor noise"
controller:
  theta_hat_0: [0.0, 0.5, 0.0, 0.5]
  stage1_enabled: true
coordinator:
  believed_ground_height_m: -0.50
  stage2_enabled: true
plant:
  encoder_noise_rad: 2.3e-4     # rad, D: quantization of an 8000-count/rev encoder (2000 lines x 4): 7.85e-4 rad / sqrt(12)
  velocity_noise_rad_s: 0.05    # rad/s, D: velocity by filtered differentiation of that encoder (~30 Hz bandwidth)
  force_noise_n: 0.3            # N, D: a 2 kN strain-gauge sensor on a 12-bit ADC (LSB 0.5 N) with amplifier noise
