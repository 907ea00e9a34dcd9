# headchair_fusion/fusion_node: decentralized Kalman fusion of beta_p and beta_f (paper sec. 2.3).
# Angles in rad (REP 103). Every parameter is read-only; ranges are enforced by the descriptors.
/**/fusion_node:
  ros__parameters:
    variance_mode: innovation     # 'innovation' (default: tracks each source's error) or 'paper' (second moment of the angle)
    paper_lambda: 0.01            # damping factor of the paper recursion [1e-4, 1]
    innovation_lambda: 0.05       # damping factor of the innovation recursion [1e-4, 1]
    accel_std: 5.236              # rad/s^2 (300 deg/s^2), head acceleration std of the constant-rate model [0.1, 100]
    gate_sigma: 4.0               # innovations beyond this many sigma are rejected [1, 20]
    max_gap_s: 0.12               # s of stamp time, no absolute source accepted for longer -> invalid (outliers bridged); one 10 fps frame + 20 ms jitter [0.03, 2]
    max_absent_s: 0.04            # s of stamp time, absolute source absent on every frame for longer -> invalid; 0.04 = one frame at 30 fps [0, 2]
    max_age_s: 0.15               # s, inputs older than this by their camera stamp are refused; invalid output once the last valid one is this old [0.02, 1]
    frozen_frames: 10             # bit-identical values in a row that mark a source frozen, 0 = off [0, 1000]
    pair_window_s: 0.1            # s of stamp time to wait for the other source of a frame [0, 1]
    source_timeout_s: 0.5         # s, a source silent this long is not waited for [0.05, 5]
    homography_floor_std: 0.005236   # rad (0.3 deg), lowest std of beta_p / absolute pitch [1e-4, 0.5]
    flow_floor_std: 0.005236      # rad (0.3 deg), lowest std of beta_f / alpha_f [1e-4, 0.5]
    flow_drift_std: 0.008727      # rad per sqrt(s) (0.5 deg), drift of the flow angles without beta_p [0, 0.5]
    flow_step_std: 0.006981       # rad (0.4 deg), std of one flow step used as a rate measurement (measured: 0.38 deg rms at 30 fps) [1e-5, 0.5]
    flow_scale_std: 0.1           # relative gain error of the flow angles: std grows by this x the angle travelled since anchored on beta_p (measured 0.12 median, 0.17 rms) [0, 1]
    timer_period_s: 0.05          # s, flush / invalid-output timer period [0.01, 1]
    frame_id: camera_optical_frame  # frame_id of /headchair/head
