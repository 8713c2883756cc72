# Servovalve currents, valve_loop -> plant at 1 kHz (eq 7, saturated at the current limit).
# header.stamp: graph time of the plant tick the currents are computed for (held over that tick).
std_msgs/Header header
float64[2] current    # A, commanded servovalve currents (20 mA = 0.02 A limit)
bool[2] saturated     # true where eq (7) asked for more than the limit
