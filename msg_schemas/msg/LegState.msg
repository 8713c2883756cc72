# The leg's state at the control rate, plant -> coordinator, controller at 333.3 Hz (h = 3 ms): what the
# impedance law (eqs 14, 18) and stage II (eq 46) read of a control tick's sample, in one message, as
# legged robots' state messages carry the joints and the foot force together (unitree_legged_msgs'
# LowState, say). The same values as that tick's joint_states and foot_wrench (1 kHz, for everyone else).
# header.stamp: graph time of the control tick.
std_msgs/Header header
float64[2] position   # rad, joint angles q1 (hip), q2 (knee)
float64[2] velocity   # rad/s, q'
float64[2] effort     # N m, joint torques from the pressures (eq 3)
float64[2] force      # N, the force sensor's raw reading (x, y) in the platform frame, pad weight included
