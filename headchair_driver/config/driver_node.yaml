# headchair_driver/driver_node: serial link to the wheelchair base (protocol: docs/chair.md).
/**/driver_node:
  ros__parameters:
    port: /dev/ttyUSB0          # serial device or the chair_emulator --link path (read-only)
    baud: 115200                # serial baud rate, 8N1 (read-only; ignored by pseudo-terminals)
    command_rate: 50.0          # Hz, CMD_VEL frames sent to the chair [1, 200] (read-only)
    telemetry_timeout: 0.5      # s, no telemetry (or no serial loop run) this long -> link fault, re-handshake [0.1, 5.0] (read-only)
    reconnect_backoff_min: 0.1  # s, first retry delay after the port fails [0.01, 5.0] (read-only)
    reconnect_backoff_max: 2.0  # s, retry delay cap (doubles up to this) [0.1, 30.0] (read-only)
    # Chair-end safety (docs/safety-chair.md): motion only under a fresh gate activation.
    gate_timeout: 0.25              # s, gate heartbeat older than this (stamp or arrival) -> zero [0.05, 0.4] (read-only)
    cmd_timeout: 0.2                # s, a /cmd_vel older than this -> zero, activation ends [0.05, 0.4] (read-only)
    max_linear_acceleration: 1.0    # m/s^2, growth of |u| from the last value sent [0.1, 5.0] (read-only)
    max_angular_acceleration: 3.0   # rad/s^2, growth of |omega| from the last value sent [0.1, 15.0] (read-only)
    controller_node: dynamic_node   # only this node's /cmd_vel moves the chair (read-only)
    gate_node: kinematic_node       # only this node's gate_status authorises motion (read-only)
    odom_frame: odom            # frame_id of /odom (read-only)
    base_frame: base_link       # child_frame_id of /odom: wheel-axle midpoint (read-only)
