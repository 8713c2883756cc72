# What every node accepts on its inputs, and how old an input may be (realtime mode) before the node
# goes to its safe state. D = not given by the paper; chosen physically plausible, reason on each line.
# A message with NaN/inf or a value beyond these is rejected, counted in /diagnostics, never used.

joint_position_min_rad: [-3.14159, -3.14159]   # rad, D: hip: the thigh stays below the platform (q1 in [-pi, 0]); knee: the shank cannot pass through the thigh (|q2| < pi)
joint_position_max_rad: [0.0, 3.14159]         # rad, D: as above (the stage12 gait uses q1 -2.5..-2.1, q2 1.26..1.60; a limp leg falling on the belt stays inside)
joint_speed_max_rad_s: 100.0                   # rad/s, D: a 1.2 m/s piston on the 12.5 mm pulley radius; the gait stays under 1 rad/s, a limp fall under 7
joint_torque_max_n_m: 50.0                     # N m, D: 10 bar (above any supply pressure) on k0 S l = 3.14e-5 m^3 gives 31 N m
pressure_max_pa: 1.0e+6                        # Pa, D: 10 bar differential, above any shop-air supply
force_max_n: 2000.0                            # N, D: a 2 kN strain-gauge sensor, ~20x the leg's share of the body weight; the limp-leg impact stays near 220 N
torque_command_max_n_m: 100.0                  # N m, D: ~7x the 15 N m the actuators hold at 20 mA: beyond it a command is a fault, not a demand
current_max_a: 0.04                            # A, D: twice the 20 mA saturation: the valve amplifier cannot source more
reference_position_max_m: 1.0                  # m, D: ~2x the leg's reach (0.6 m)
reference_speed_max_m_s: 10.0                  # m/s, D: the gait's foot speed stays under 0.2 m/s
reference_acceleration_max_m_s2: 1000.0        # m/s^2, D: the gait stays under 10 m/s^2
torque_command_timeout_s: 0.010                # s, D: 3 control periods (h = 3 ms) plus 1 ms: the valve loop then drives the currents to zero
sensor_timeout_s: 0.010                        # s, D: 10 sensor periods; beyond it the sample is too old to control from
reference_timeout_s: 0.010                     # s, D: 3 coordinator periods plus 1 ms: the controller then commands zero torque
current_timeout_s: 0.010                       # s, D: 10 valve periods: the plant then applies zero current (valve closed)
