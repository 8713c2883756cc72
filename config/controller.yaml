# Leg-level adaptive impedance controller: beliefs and gains (eqs 16, 18-30, Appendix A).
# Defaults are the stage I scenario's values; scenarios override theta_hat_0 and stage1_enabled.
# P = value from the paper; D = chosen (DESIGN.md section 5).

link_lengths_m: [0.3, 0.3]            # m, D: geometry is known from the drawings (equal to the truth)
com_fraction: [0.5, 0.5]              # -, D: known geometry
gravity_m_s2: 9.81                    # m/s^2
pad_mass_kg: 0.25                     # kg, P: M_f, used to tare the sensor (its weight sits in the raw reading)
theta_hat_0: [0.0, 0.5, 0.0, 0.5]     # [kg m^2, kg, kg m^2, kg], P: I_hat(0) = 0, m_hat(0) = 0.5 kg (section 4.2)
target_inertia_kg: [1.0, 1.0]         # kg, P: M_x = M_y = 1
target_damping_n_s_per_m: [30.0, 30.0]     # N s/m, P: B_x = B_y = 30
target_stiffness_n_per_m: [225.0, 225.0]   # N/m, P: K_x = K_y = 225
stage1_enabled: true                  # -, P: stage I on (section 4.2)
gamma_inertia: 0.001                  # kg m^2 s^2, P: gamma_1 = gamma_3 = gamma_I, read as a continuous-time rate (DESIGN.md 5)
gamma_mass: 2.0                       # kg s^2/m^2, P: gamma_2 = gamma_4 = gamma_m, read as a continuous-time rate
sliding_gain_per_s: [15.0, 15.0]      # 1/s, P: A = diag(15, 15)
s_integration: euler                  # -, P: Appendix A eq (A2); "trapezoid" selects (A3)
projection_enabled: false             # -, D: off, the paper's law (30); on: theta_hat kept in the box below (the standard fix of a gradient law's drift)
theta_min: [0.0, 0.1, 0.0, 0.1]       # [kg m^2, kg, kg m^2, kg], D: no negative inertia; a 0.3 m link carrying a cylinder weighs at least 0.1 kg
theta_max: [0.03, 3.0, 0.03, 3.0]     # [kg m^2, kg, kg m^2, kg], D: at most 3 kg a link, and m l^2/12 of that about its COM (0.0225) with margin
torque_limit_n_m: [15.0, 15.0]        # N m, D: what the actuator delivers at the 20 mA limit, G/B x i_max = 3.3e5/440 x 0.02 (eq 2 in steady state); tau_d is saturated there (section 4's runs peak at 7.4 N m)
adaptation_torque_mismatch_max_n_m: 3.0  # N m, D: anti-windup: no adaptation while the measured torque (eq 3, joint_states effort) differs by more from the last command: 20% of the 15 N m limit, 3x the inner loop's largest lag in section 4's runs (0.9 N m at touchdown); eq (21) holds only when the torque applied is the one commanded
