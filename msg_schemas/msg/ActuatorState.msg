# Pneumatic actuators' state, plant -> valve_loop at 1 kHz (eq 3: tau = k0 S l z).
# header.stamp: graph time of the plant tick the sample belongs to.
std_msgs/Header header
float64[2] pressure   # Pa, differential pressure z = P_p - P_n of each actuator (joint 1, joint 2)
float64[2] torque     # N m, torque from the pressures, k0 S l z (plant's truth)
