# Coordinator: gait and force references (section 4.1, eqs 33-35) and stage II (eqs 36, 38, 46).
# P = value from the paper; D = chosen (DESIGN.md section 5).

link_lengths_m: [0.3, 0.3]            # m, D: known geometry, for the foot height y in eqs (38), (46)
gravity_m_s2: 9.81                    # m/s^2
pad_mass_kg: 0.25                     # kg, P: M_f, to tare the sensor
initial_foot_position_m: [-0.05, -0.42]  # m, D: where the leg starts (phase (a))
initial_phase_s: 2.0                  # s, P: phase (a), 0 < t < 2 s
swing_s: 1.0                          # s, P: phase (b), one cycloid period (omega = 2 pi rad/s)
contact_s: 1.0                        # s, P: phase (c)
step_length_m: 0.1                    # m, D: 1 s contact at the belt's 0.1 m/s; cycloid r = 0.1/(2 pi) m
swing_start_x_m: -0.05                # m, D: steps centred under the hip, x in [-0.05, 0.05] m
force_base_n: 5.0                     # N, D: F_dy0, a light touch at touchdown and lift-off
force_amplitude_n: 40.0               # N, D: C, ~40 N humps: a quarter of a ~16 kg robot's weight
force_q: 0.2                          # -, P: q
force_beta: 0.75                      # -, P: beta
force_f: 0.75                         # 1/s, D: f = beta, so the phase runs -pi/2..pi/2 over the 1 s contact
force_x_ratio_per_s: 0.1              # 1/s, D: v of F_dx = v (t - t_touchdown) F_dy, the mean foot speed 0.1 m/s
believed_ground_height_m: -0.50       # m, P: the believed ground (2 cm below the true -0.48)
believed_stiffness_n_per_m: 3.333e+4  # N/m, P: K_ef = K_e K_f / (K_e + K_f): the effective stiffness seen from the foot
stage2_enabled: false                 # -, stage II off unless a scenario turns it on
gamma_e: [10.0, 10.0]                 # P: gamma_e1 = gamma_e2 = 10, as entries of Gamma_e^-1 in eq (46)
stage2_force_threshold_n: 2.0         # N, D: stage II runs only in contact; 2 N is well above the tared sensor's still reading
recovery_error_m: 0.05                # m, D: the foot this far from its reference means the leg is not under control (limp, stalled): the coordinator plans a recovery from the measured foot; 2x the largest error of a working leg in section 4's runs (2.3 cm, the 2 cm ground error); its height error does not count while the ground holds the foot above the reference (a high ground is stage II's job, 5 cm off gives 5.7 cm)
