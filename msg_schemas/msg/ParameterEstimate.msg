# Stage I state, controller at 333.3 Hz (eqs 25, 30, Appendix A).
# header.stamp: graph time of the control tick; theta_hat is the estimate used on that tick.
std_msgs/Header header
float64[4] theta_hat       # [I1 kg m^2, m1 kg, I2 kg m^2, m2 kg]: estimated inertial parameters
float64[2] impedance_error # m/s, s = (s_x, s_y) of eq (24)
