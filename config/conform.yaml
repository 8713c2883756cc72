# sapleg conform's tolerances (sap_leg.core.conformance): how far a node of yours may be from ours and PASS.
# Ours is the reference run of the same scenario (the lockstep graph equals it bit for bit) and our node
# replayed on your run's recorded inputs. D = not given by the paper; the reason on each line.

lockstep_pos_rms_free_m: 1.0e-6     # m, D: the same equations in float64 differ by rounding only (the example against our fixed law: 5e-16 m); 1 um is 1e-4 of the fixed law's 9.85 mm, far below any law's difference
lockstep_force_err_last_n: 1.0e-3   # N, D: rounding again (measured 1e-13 N); 1 mN is 4e-4 of the fixed law's 2.47 N
lockstep_slip_fraction: 0.002       # -, D: 16 of 8000 ticks: a tick's stick/slip switch may flip on rounding at the friction cone's edge
lockstep_current_peak_a: 1.0e-6     # A, D: 1 uA, 5e-5 of the valves' 20 mA range
realtime_pos_rms_free_rel: 0.2      # -, D: our own realtime graph is 6-17% over the reference run (2.07-2.28 mm against 1.95 mm, stage12); the realtime issue's bound is 20%
realtime_force_err_last_n: 1.0      # N, D: measured: held realtime runs of the fixed law with the example (its torques ours replayed to 5e-15 N m) gave 1.88-2.49 N against the reference's 2.47 (29 runs; the machine's timing within the verdict's bounds moves a contact's mean force: 2 zero-current ticks inside the last contact's window 2.19 N, late samples and 3 zero-current ticks elsewhere 1.88 N); ours started by hand 2.34-2.46 N; the first guesses, 0.25 and 0.5 N, failed held runs; 1.0 N still fails a node that does not tare the sensor pad's weight (2.45 N)
realtime_slip_fraction: 0.05        # -, D: realtime's timing shifts each touchdown by a tick or two; 5% of the run
realtime_current_peak_a: 0.008      # A, D: a peak is one tick's, and a run that held realtime may still have a late sample or a short limp spell (up to 20 ticks) after which the valve loop catches up: two held runs of the example peaked at 9.01 and 12.36 mA (ours 9.00; the first guess, 2 mA, failed the second); 8 mA keeps a node that drives the valves to their 20 mA limit failing
replay_abs: 1.0e-9                  # N m, A, m, N (the output's unit), D: the same inputs, the same equations: rounding only (1e-13 N m measured); 1e-9 is 1e-8 of the torque limit
