# The quadruped: a trunk carrying four of the paper's legs (LF, RF, LH, RH) on the paper's belt, planar:
# the SAP's legs move in the sagittal plane, so the robot is modelled there, trunk height and pitch free and
# its x held by a boom, as a legged robot is tested on a treadmill (left and right legs of a pair share a
# hip position in that plane; they do not touch: only the pads collide, with the belt).
# Nothing here is in the paper (D = chosen, physically plausible); each leg's values are its leg scenario's.

trunk_mass_kg: 3.0                  # kg, D: an aluminium frame with the valve manifold; 12 kg with the four 2.25 kg legs: 59 N a stance leg in a trot, under the 15 N m torque limit (the knee's lever at 0.48 m depth is 0.18 m: 10.6 N m)
trunk_pitch_inertia_kg_m2: 0.0925   # kg m^2, D: a uniform 0.6 m x 0.1 m plate, m (L^2 + h^2) / 12
hip_x_m: [0.25, 0.25, -0.25, -0.25] # m, D: LF, RF, LH, RH: 0.5 m between the front and hind hips, the COM midway
trunk_height_m: 0.48                # m, P: the hips 0.48 m above the belt, the paper's true y_e = -0.48 m in each hip's frame
gait: trot                          # -, D: diagonal pairs (LF+RH, RF+LH)
cycle_s: 2.0                        # s, D: the paper's 2 s cycle (1 s swing + 1 s contact) ...
swing_s: 0.8                        # s, D: ... with 0.2 s taken from the swing, so a trot has two 0.2 s spells on four legs to hand the load over (with the paper's 1 s + 1 s the trunk would be carried by no leg at each switch)
initial_phase_s: 1.0                # s, D: all four legs stand 1 s before the first lift-off
load_ramp_s: 0.2                    # s, D: a leg's share of the weight ramps over the trot's 0.2 s on four legs
height_stiffness_n_per_m: 1900.0    # N/m, D: 2 Hz for the 12 kg robot, M (2 pi 2)^2: well under the legs' force loops, well over the gait's 0.5 Hz
height_damping_n_s_per_m: 300.0     # N s/m, D: critical damping at 2 Hz, 2 M (2 pi 2)
pitch_stiffness_n_m_per_rad: 103.0  # N m/rad, D: 2 Hz for the pitch inertia with the legs, 0.0925 + 9 kg x 0.25^2 = 0.65 kg m^2
pitch_damping_n_m_s_per_rad: 16.0   # N m s/rad, D: critical damping at 2 Hz
pitch_integral_n_m_per_rad_s: 100.0 # N m/(rad s), D: the robot's COM is not under the trunk's centre (the knees point back: 6 cm behind it), which the body level does not model: the integral finds that moment within ~1 s (K_p / K_i)
integration_substeps: 4             # -, D: MuJoCo at 0.25 ms: converged (the bench's exact and stage12 metrics and the trot's body and force errors within 1% of 0.1 ms steps, 2026-12-17), and 2.5x fewer steps than the bench's 0.1 ms; 2 would put the friction damper over its 2 m_t/dt bound
