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
# the body level's support (a leg that does not carry, and the other leg at its hip standing in):
limp_force_n: 20.0                  # N, D: a stance leg whose share is at least this (a third of a trot stance leg's 59 N) ...
limp_force_ratio: 0.5               # -, D: ... and which carries less than this fraction of it ...
limp_detect_s: 0.015                # s, D: ... for this long (5 control periods; a stopped valve loop's leg goes to zero current 10 ms in) does not carry: its share goes to the others
limp_probe_s: 0.1                   # s, D: a leg found not to carry, standing on its gait's contact, is given its share again this often to try (a limp one drops its share within limp_detect_s: ~1 N s each try; a stall that ends mid-contact leaves the other leg at its hip standing in 0.1 s longer, 8 mm of belt)
landing_s: 0.1                      # s, D: the other leg at that hip, in the air, lands where it is in this long (a rest-to-rest quintic: 3.2 cm, the swing's height, at a peak 0.6 m/s) and stands in
catch_up_factor: 3.0                # -, D: a robot leg going back to its gait lands on its contact line within this many times the swing's peak speed and acceleration: the fastest multiple that keeps >= 10% of the current limit (the bench leg on a swing 3x the robot's, 0.267 s for 0.1 m: 7.9 mm rms, 17.7 mA of 20 mA, 11.3 N m of 15 N m; at 2.4x 13.7 mA, at 4x 19.4 mA; 2026-12-17)
