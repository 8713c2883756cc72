# The realtime verdict's bounds (sap_leg.core.realtime): did a realtime run get the timing it asked for?
# Every realtime run is judged against them (launch_graph.sh's summary and summary.json, /diagnostics each
# period, sapleg analyze from the bag alone); a lockstep run is not judged (graph time waits for its inputs).
# D = not given by the paper; chosen from what the loop needs, reason on each line. Measured on this
# machine (2026-12-24, 14 s stage12, normal priority): runs that held 0-14 limp ticks, sample->current p99
# 3.0-4.9 ms, lateness p99 1.0-3.9 ms, missed 0-0.2%; with one core taken by another process 859-1621
# limp ticks, 11-16 ms, 146-770 ms, 25-85% (force error 4.7-7.7 N against 0.3 N).

startup_s: 0.25            # s, D: not judged at the start: each connection's first messages take 20-60 ms to flow here (the controller's first command reached the valve loop 22 ms after its first sample), 4x that
end_margin_s: 0.02         # s, D: not judged before the plant's last tick: the answers of the last ticks that the stop may cut off (two control periods and more)
limp_ticks_max: 20         # ticks, D: 20 ms of a limp leg in a run: the machine's own stalls trip every watchdog for ~10 ms now and then (issue 34); a run that went to its safe state with no fault has hundreds
missed_share_max: 0.005    # -, D: each consumer answers >= 99.5% of its ticks with its normal output in time (the realtime issues' target since issue 9): 68 of the valve loop's 13730 ticks in 14 s, 22 of the controller's 4576
latency_p99_max_s: 0.010   # s, D: sample -> currents back, 99th percentile: past the plant's current_timeout_s (safety.yaml, 10 ms) an answer is one the plant no longer takes
lateness_p99_max_s: 0.005  # s, D: the plant's samples published after their deadline, 99th percentile: half the consumers' sensor_timeout_s (10 ms), past which a sample arrives too old to be used
