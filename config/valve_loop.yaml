# Servovalve torque loop, eq (7), read algebraically: i = G^-1 [K_tau (tau_d - tau) + B_hat tau + E_hat q'],
# held for one valve period, then saturated at the current limit. D = chosen (DESIGN.md section 5).

torque_gain_per_s: 300.0              # 1/s, D: torque-loop bandwidth ~48 Hz, under the valve's pneumatic ~70 Hz (section 3.1)
actuator_B_hat_per_s: [440.0, 440.0]  # 1/s, D: identified actuator B (refs [11, 13] of the paper), equal to the truth
actuator_E_hat_n_m_per_rad: [20.0, 20.0]  # N m/rad, D: identified E, equal to the truth
actuator_G_n_m_per_a_s: [3.3e+5, 3.3e+5]  # N m/(A s), P: "G is known" (section 3.1)
torque_per_pressure_m3: [3.14e-5, 3.14e-5]  # m^3, D: k0 S l from the cylinder and pulley drawings
current_limit_a: 0.02                 # A, P: 20 mA
valve_period_s: 0.001                 # s, D: the 1 kHz valve loop (DESIGN.md section 3)
