# Windows and thresholds of the metrics (SPEC §6.1).
t_transient: 5.0     # s: the headline metrics are taken on W = [t_transient, T)
onset_window: 5.0    # s: onset_peak is the error's rise within this window after a disturbance onset
hf_cutoff_hz: 50.0   # Hz: chatter_rms (zero-phase Butterworth high-pass, order 4) and chattering_hf
lost_pos: 0.5        # m: status lost when e_pos exceeds this over the whole last 10 % of the horizon
