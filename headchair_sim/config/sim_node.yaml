# headchair_sim/sim_node: simulated wheelchair (paper Eq. 28-29) standing in for the real base.
# scripts/graph.sh passes this file (config/<executable>.yaml) to sim_node.
/**/sim_node:
  ros__parameters:
    rate: 50.0                     # Hz, /odom and ChairState publishing and model step rate [10, 200] (read-only)
    # Chair-end safety as driver_node (docs/safety-chair.md): motion only under a fresh gate activation.
    gate_timeout: 0.25             # s, gate heartbeat older than this (stamp or arrival) -> zero [0.05, 0.4] (read-only)
    cmd_timeout: 0.2               # s, a /cmd_vel older than this -> zero, activation ends [0.05, 0.4] (read-only)
    max_linear_acceleration: 1.0   # m/s^2, growth of |u| from the last value applied [0.1, 5.0] (read-only)
    max_angular_acceleration: 3.0  # rad/s^2, growth of |omega| from the last value applied [0.1, 15.0] (read-only)
    controller_node: dynamic_node  # only this node's /cmd_vel moves the chair (read-only)
    gate_node: kinematic_node      # only this node's gate_status authorises motion (read-only)
    a: 0.2                         # m, point of interest ahead of the wheel axle (Eq. 28) [0.0, 2.0] (read-only)
    theta_scale: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]  # multipliers of the paper theta_1..6: model mismatch (read-only)
    velocity_noise: [0.0, 0.0]     # std of measured u (m/s), omega (rad/s) (read-only)
    disturbance: [0.0, 0.0, 0.0, 0.0]  # delta_x, delta_y (m/s), delta_u (m/s^2), delta_omega (rad/s^2) (read-only)
    start_pose: [0.0, 0.0, 0.0]    # base_link x (m), y (m), yaw (rad) at start (read-only)
    seed: 0                        # noise seed (read-only)
    odom_frame: odom               # frame_id of /odom (read-only)
    base_frame: base_link          # child_frame_id of /odom: wheel-axle midpoint (read-only)
