# The tick schedule (sap_leg.core.schedule), shared by the graph and the reference run.

tick_s: 0.001                 # s, D: 1 kHz sensors and valve loop (DESIGN.md section 3)
control_period_ticks: 3       # ticks, P: h = 3 ms (Appendix A) for controller and coordinator
torque_command_lag_ticks: 0   # ticks, D: the valve loop uses the torque command of the same tick
