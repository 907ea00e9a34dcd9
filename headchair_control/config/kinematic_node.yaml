# kinematic_node: head pose -> velocity reference through the safety gate (paper Eq. 30-31).
# Angles in rad (degrees in the comments), relative to the calibrated neutral pose.
# Every value is read_only: set per user here, never changed under a moving chair.
/**/kinematic_node:
  ros__parameters:
    camera_mount: chair          # chair: psi_tilde = beta | world: psi_tilde = beta - psi (/odom)
    k: 4.0                       # rad/s, omega_ref = k tanh(psi_tilde); range [0, 10]
    v: 0.1                       # m/s, u_ref with the head forward and straight; range [0, 1]
    alpha_go: 0.0872665          # rad (5 deg): pitch forward above this starts motion; [0, 0.5]
    alpha_stop: 0.0349066        # rad (2 deg): pitch below this stops motion; < alpha_go
    beta_dead_zone: 0.0698132    # rad (4 deg): no turn inside +-this, continuous outside; [0, 0.5]
    head_timeout: 0.2            # s: reference exactly zero this long after the last valid pose's camera stamp
    loss_ramp: 0.06              # s: fade length ending at head_timeout (or from an invalid pose's stamp)
    max_head_age: 0.15           # s: a pose older than this by its camera stamp is refused
    chair_fault_grace: 0.3       # s: chair end holding zero this long while following -> wait for neutral
    neutral_tolerance: 0.0698132 # rad (4 deg): resume only near neutral (no lurch); [0.01, 0.3]
    heading_timeout: 0.5         # s: camera_mount=world, max age of the /odom heading
    calibration_duration: 1.0    # s: still-head averaging window of /headchair/calibrate
    calibration_still_tolerance: 0.0698132  # rad (4 deg): max peak-to-peak during calibration
    publish_rate: 50.0           # Hz: watchdog / reference rate when no head pose arrives
    status_rate: 20.0            # Hz: /headchair/gate_status heartbeat (stamped); /diagnostics ~1 Hz
