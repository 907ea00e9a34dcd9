# headchair_sim/sim_node: simulated wheelchair (paper Eq. 28-29) standing in for the real base.
# scripts/graph.sh passes this file (config/<executable>.yaml) to sim_node.
/**/sim_node:
  ros__parameters:
    rate: 50.0                     # Hz, /odom and ChairState publishing and model step rate [10, 200] (read-only)
    cmd_timeout: 0.5               # s, a /cmd_vel older than this is replaced by zero [0.05, 2.0] (read-only)
    a: 0.2                         # m, point of interest ahead of the wheel axle (Eq. 28) [0.0, 2.0] (read-only)
    theta_scale: [1.0, 1.0, 1.0, 1.0, 1.0, 1.0]  # multipliers of the paper theta_1..6: model mismatch (read-only)
    velocity_noise: [0.0, 0.0]     # std of measured u (m/s), omega (rad/s) (read-only)
    disturbance: [0.0, 0.0, 0.0, 0.0]  # delta_x, delta_y (m/s), delta_u (m/s^2), delta_omega (rad/s^2) (read-only)
    start_pose: [0.0, 0.0, 0.0]    # base_link x (m), y (m), yaw (rad) at start (read-only)
    seed: 0                        # noise seed (read-only)
    odom_frame: odom               # frame_id of /odom (read-only)
    base_frame: base_link          # child_frame_id of /odom: wheel-axle midpoint (read-only)
