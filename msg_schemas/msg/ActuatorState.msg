# Pneumatic actuators' state, plant -> valve_loop at 1 kHz (eq 3: tau = k0 S l z), with the actuators'
# shaft speed: all the inner torque loop of eq (7) reads, in one message a tick.
# header.stamp: graph time of the plant tick the sample belongs to.
std_msgs/Header header
float64[2] pressure   # Pa, differential pressure z = P_p - P_n of each actuator (joint 1, joint 2)
float64[2] torque     # N m, torque from the pressures, k0 S l z (plant's truth)
float64[2] velocity   # rad/s, the actuators' shaft speed, the joint velocities q' (eq 7's E_hat q')
