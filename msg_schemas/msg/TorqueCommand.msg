# Desired joint torques tau_d, controller -> valve_loop at 333.3 Hz (eqs 18-19).
# header.stamp: graph time of the control tick whose sample it was computed from.
std_msgs/Header header
float64[2] torque     # N m, tau_d of joint 1 and joint 2
