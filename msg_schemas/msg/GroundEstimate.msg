# Stage II ground estimate, coordinator at 333.3 Hz (eqs 36, 38, 46).
# header.stamp: graph time of the control tick; the estimate is the one used for that tick's reference.
std_msgs/Header header
float64 stiffness          # N/m, K_e_hat: effective stiffness of force sensor + ground
float64 height             # m, y_e_hat: ground height in the platform frame
float64 force_prediction   # N, F_e_hat = K_e_hat (y_e_hat - y), eq (38)
float64 prediction_error   # N, F_e_hat - F_e (tared normal force)
bool active                # true when eq (46) updated the estimate on this tick (planned contact, F_y above threshold)
