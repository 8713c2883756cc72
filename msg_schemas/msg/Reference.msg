# Coordinator references for the leg-level controller at 333.3 Hz (section 4.1, eqs 33-36).
# header.stamp: graph time the references are for. Platform frame: x forward, y up (m).
std_msgs/Header header
float64[2] position       # m, foot position reference x_d = (x_d, y_d)
float64[2] velocity       # m/s, x_d'
float64[2] acceleration   # m/s^2, x_d''
float64[2] force          # N, force reference F_d = (F_dx, F_dy): force of the ground on the foot
uint8 PHASE_INITIAL=0
uint8 PHASE_SWING=1
uint8 PHASE_CONTACT=2
uint8 PHASE_RECOVERY=3    # off the gait: the foot brought from where it was measured back to the next lift-off
uint8 phase               # gait phase, one of PHASE_*
uint32 step_index         # which swing/contact pair (0 for the first)
float64 phase_start       # s, graph time at which the current phase began
