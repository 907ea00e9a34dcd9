# vision_node parameters (also accepted by headchair_estimate --params).
/**/vision_node:
  ros__parameters:
    localizer: auto              # auto (skin, Haar when the skin region is implausible), skin, haar
    eye_localizer: template      # template (paper: corners, K-means, eye templates) or landmarks (dlib 68-point)
    eye_position: measured       # beta_p from the matched eye (measured) or the Kalman state (filtered, paper)
    eye_point: template          # beta_p fitted to the template match centres or the 'iris' centres inside them
    eye_shape: auto              # eye templates foreshortened as the head turns: flat, curved, auto (learned from the turns)
    eye_surface_angle_deg: 45.0  # deg, sideways angle of the skin around an eye on a curved head [1, 80]
    landmark_model: ''           # dlib 68-point shape predictor; '' = /usr/share/dlib (Debian libdlib-data)
    corner_threshold: 100.0      # min-eigenvalue threshold, paper units (sum of grey-level^2 gradients, 5x5)
    min_correlation: 0.55        # eye-template correlation below this: no eye measurement
    eye_distance_mm: 63.0        # user's inter-pupillary distance (mm)
    pivot_behind_mm: 100.0       # head rotation centre behind the eye plane (mm)
    calibration_file: ''         # saved calibration (.npz) to start with; empty: uncalibrated until calibrate
    geometry_turn_deg: 15.0      # calibration turn: yaw to reach each way before fitting the geometry [11, 45]
    geometry_turn_timeout: 10.0  # s, calibration turn gives up after this [1, 60]
    focal_px: 0.0                # px, used until a CameraInfo arrives; 0: 0.9375 * width
    debug_image_rate: 0.0        # Hz for /headchair/debug_image; 0 disables it
    image_topic: camera/image_raw
    compressed_input: false      # take CompressedImage on <image_topic>/compressed instead (remote camera)
    camera_info_topic: camera/camera_info
    flow_fb_max_px: 0.5          # px, optical flow forward-backward error above which a point is rejected [0.05, 5]
    flow_reanchor_gain: 0.05     # fraction of beta_f - beta_p removed per trusted still frame; 0 = paper reset only [0, 1]
    flow_absolute_pitch: true    # anchor alpha_f to the eye-fit pitch (false: relative alpha_f as the paper)
    # plausibility verdict of every beta_p (docs/vision-eyes.md): a failed check = invalid + re-acquire
    plausible_eye_distance_low: 0.8        # (eye distance / neutral) / cos(beta_p) [0.3, 1]
    plausible_eye_distance_high: 1.35      # ... upper bound: leaning in [1, 3]
    plausible_max_eye_tilt: 0.36           # |dv / du| of the eye pair [0.05, 1]
    plausible_max_fit_residual: 0.05       # RMS misfit / neutral eye distance [0.005, 1]
    plausible_max_yaw_deg: 55.0            # deg [10, 90]
    plausible_max_pitch_deg: 40.0          # deg [10, 90]
    plausible_max_turn_rate_deg_s: 250.0   # deg/s against the last valid estimate [50, 2000]
    plausible_rate_window_s: 0.5           # s [0.05, 5]
    plausible_min_rate_interval_s: 0.0333  # s: bunched stamps count one 30-fps period [0, 0.2]
    plausible_max_flow_disagreement_deg: 8.0   # |beta_p - beta_f|, |alpha_p - alpha_f|, deg [1, 90]
    plausible_max_slide_ratio: 0.7         # outline shift / eye shift above this: a slide [0.3, 5]
