# dynamic_node: velocity reference + /odom -> /cmd_vel (paper Eq. 32-34) and the output limits.
# Every value is read_only: the limits are the last line of defence on /cmd_vel.
/**/dynamic_node:
  ros__parameters:
    theta: [0.4087, 0.1925, 0.0047, 1.0042, 0.0044, 0.8744]  # Eq. 29 model (paper section 3)
    k_u: 5.0                     # 1/s, sigma_1 gain (paper: 0.9; see docs/control.md)
    k_omega: 8.0                 # 1/s, sigma_2 gain (paper: 0.2, unstable for a 5 % theta_6 error)
    compensate: true             # false: send the shaped reference without compensation
    derivative_tau: 0.05         # s: low-pass of the finite-difference reference derivative
    control_rate: 50.0           # Hz: fixed-rate control loop
    odom_timeout: 0.5            # s: /odom older than this -> zero at once
    ref_timeout: 0.2             # s: reference older than this by its camera stamp -> ramp to zero
    gate_timeout: 0.25           # s: /headchair/gate_status older than this by its stamp -> no motion
    max_linear_velocity: 0.2     # m/s
    min_linear_velocity: 0.0     # m/s: 0 = never reverse (the user cannot see behind)
    max_linear_acceleration: 0.5 # m/s^2
    max_linear_deceleration: 2.0 # m/s^2: 0.1 m/s -> 0 in 50 ms (stop budget: docs/safety.md)
    max_angular_velocity: 0.6    # rad/s
    max_angular_acceleration: 1.5  # rad/s^2
    max_angular_deceleration: 10.0 # rad/s^2: 0.6 rad/s -> 0 in 60 ms (>= fade slope 0.6/0.06; docs/safety.md)
    status_rate: 1.0             # Hz: periodic /headchair/control_status and /diagnostics
