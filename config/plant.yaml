# Plant truth: the only place that holds the real leg, actuator, sensor and ground parameters.
# Read by the plant node and by the reference run's plant, never by the controller or coordinator.
# P = value from the paper (section 4.1/4.2); D = not given by the paper, chosen as DESIGN.md section 5.

link_lengths_m: [0.3, 0.3]            # m, D: thigh and shank of a ~0.5 m leg that reaches the ground at -0.48..-0.50 m
com_fraction: [0.5, 0.5]              # -, D: COM at mid-link (uniform links)
link_masses_kg: [1.2, 0.8]            # kg, D: aluminium links carrying a pneumatic cylinder each
link_inertias_kg_m2: [0.009, 0.006]   # kg m^2, D: m l^2 / 12 about the COM (uniform rods)
gravity_m_s2: 9.81                    # m/s^2
actuator_B_per_s: [440.0, 440.0]      # 1/s, D: the pneumatic pole (~70 Hz, section 3.1)
actuator_G_n_m_per_a_s: [3.3e+5, 3.3e+5]  # N m/(A s), D: G/B = 750 N m/A, so 20 mA holds 15 N m
actuator_E_n_m_per_rad: [20.0, 20.0]  # N m/rad, D: back-pressure of the piston motion, eq (2)
torque_per_pressure_m3: [3.14e-5, 3.14e-5]  # m^3, D: k0 S l with a 40 mm bore (S = 1.26e-3 m^2), 25 mm pulley, k0 = 1: 15 N m at 4.8 bar
pad_mass_kg: 0.25                     # kg, P: M_f
sensor_stiffness_n_per_m: 4.0e+4      # N/m, P: K_f
sensor_damping_n_s_per_m: 400.0       # N s/m, P: B_f
ground_stiffness_n_per_m: 2.0e+5      # N/m, P: K_e (K_ef = K_e K_f / (K_e + K_f) = 3.33e4)
ground_damping_n_s_per_m: 150.0       # N s/m, P: B_e
ground_height_m: -0.48                # m, P: true y_e (section 4.2: 2 cm above the believed -0.50)
belt_speed_m_s: -0.1                  # m/s, P: conveyor belt speed (section 3.2)
friction_coefficient: 0.6             # -, D: rubber pad on a belt
stick_stiffness_n_per_m: 2.0e+5       # N/m, D: tangential stick spring, as stiff as the ground normally
stick_damping_n_s_per_m: 150.0        # N s/m, D: as the ground's normal damping
integration_substeps: 10              # -, D: RK4 at 0.1 ms inside each 1 ms tick (0.05 ms gives the same numbers)
initial_foot_position_m: [-0.05, -0.42]  # m, D: foot at rest 6 cm above the true ground at t = 0
knee_sign: 1                          # -, D: q2 > 0, knee behind the hip
ground_stiffness_step_s: 0.0          # s, D: no step of the ground stiffness (the robustness scenario steps it mid-run)
ground_stiffness_after_step_n_per_m: 2.0e+5  # N/m, D: K_e after the step (unused without a step)
encoder_noise_rad: 0.0                # rad, D: the paper's simulations are noise-free; scenario stage12_noise adds a real encoder's
velocity_noise_rad_s: 0.0             # rad/s, D: as above
force_noise_n: 0.0                    # N, D: as above
noise_seed: 1                         # -, D: any fixed seed: a lockstep graph reproduces the reference run's noise exactly
backend: numba                        # -, D: the paper's leg model (RK4, oracle-checked); mujoco: MuJoCo's multibody and contacts (DESIGN.md section 9)
# MuJoCo backend only (the numba backend ignores these); the cross-check table in the README compares the two:
mujoco_contact_impedance: 0.01        # -, D: solimp d, constant: MuJoCo's soft contact is then the spring K_e, B_e on a pad of apparent mass M_f / (1 - d) = 1.01 M_f
mujoco_friction_damping_n_s_per_m: 2.0e+4  # N s/m, D: MuJoCo's friction has no stick spring: below mu F_n the pad creeps at F_t / 2e4 (0.5 mm/s at 10 N, 0.5% of the belt's speed); stable below 2 m_t / dt = 5.5e4 (sap_leg.core.config.blocks.Scenario.check)
mujoco_friction_impratio: 1000.0      # -, D: friction rows regularised 0.1x the pad's inverse mass, so MuJoCo's cone projection moves the friction force, not the normal one (at 1 a sliding pad bounced: slip 1.7% against numba's 15%)
mujoco_pad_radius_m: 0.002            # m, D: the pad's contact sphere; the pad turns with the shank (its slides are in the shank's frame), so its contact point moves omega r faster than its centre: 2 mm keeps that under 0.5 mm/s in stance (omega ~ 0.2 rad/s) against the belt's 100 mm/s
