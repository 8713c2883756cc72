# Ground truth of the foot-belt contact, plant at 1 kHz (for analysis; the controller never reads it).
# header.stamp: graph time of the plant tick.
std_msgs/Header header
bool in_contact            # the sensor pad touches the belt
bool slipping              # the pad slips on the belt (Coulomb friction saturated)
float64 belt_position      # m, belt travel along x since t = 0
