# headchair_driver/driver_node: serial link to the wheelchair base (protocol: docs/chair.md).
/**/driver_node:
  ros__parameters:
    port: /dev/ttyUSB0          # serial device or the chair_emulator --link path (read-only)
    baud: 115200                # serial baud rate, 8N1 (read-only; ignored by pseudo-terminals)
    command_rate: 50.0          # Hz, CMD_VEL frames sent to the chair [1, 200] (read-only)
    cmd_timeout: 0.5            # s, a /cmd_vel older than this is replaced by zero [0.05, 2.0] (read-only)
    telemetry_timeout: 0.5      # s, no telemetry this long -> link fault, re-handshake [0.1, 5.0] (read-only)
    reconnect_backoff_min: 0.1  # s, first retry delay after the port fails [0.01, 5.0] (read-only)
    reconnect_backoff_max: 2.0  # s, retry delay cap (doubles up to this) [0.1, 30.0] (read-only)
    odom_frame: odom            # frame_id of /odom (read-only)
    base_frame: base_link       # child_frame_id of /odom: wheel-axle midpoint (read-only)
