# The quadruped's body level (sap_leg.core.quadruped.support_kernel) on each control tick: which legs carry
# their share of the trunk's weight and which hold for their hip partner. Legs in the order lf, rf, lh, rh
# (sap_leg.core.config.robot.LEGS). Published by the gait coordinator on body/support, for the recorder
# and the tools (no node takes it).
std_msgs/Header header
bool[4] carrying   # false: found not to carry its share (a limp leg, or one in the air off its gait) until it is tried again
bool[4] holding    # true: on the ground holding in its partner's stead (its swing cut short)
