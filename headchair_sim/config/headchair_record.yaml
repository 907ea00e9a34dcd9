# headchair_record: the topic contract (README.md), subscribed at start-up so that a
# recorder started before the graph misses no first message. Other topics that appear (e.g.
# /headchair/debug_image) are found by discovery. Entries: /name:pkg/msg/Type[:latched].
/**/headchair_record:
  ros__parameters:
    topics:
      - /camera/image_raw:sensor_msgs/msg/Image
      - /camera/camera_info:sensor_msgs/msg/CameraInfo
      - /headchair/features:headchair_msgs/msg/FaceFeatures
      - /headchair/pose/homography:headchair_msgs/msg/HeadAngles
      - /headchair/pose/flow:headchair_msgs/msg/HeadAngles
      - /headchair/head:headchair_msgs/msg/HeadAngles
      - /headchair/cmd_vel_ref:geometry_msgs/msg/Twist
      - /cmd_vel:geometry_msgs/msg/Twist
      - /headchair/cmd_vel_stamped:geometry_msgs/msg/TwistStamped
      - /odom:nav_msgs/msg/Odometry
      - /headchair/chair_state:headchair_msgs/msg/ChairState
      - /headchair/control_status:headchair_msgs/msg/ControlStatus
      - /headchair/estop:std_msgs/msg/Bool:latched
      - /headchair/vision/calibration:headchair_msgs/msg/VisionCalibration:latched
      - /diagnostics:diagnostic_msgs/msg/DiagnosticArray
    discover: true
    exclude: [/parameter_events]
    depth: 50              # messages queued per topic while the executor is busy
    discovery_period: 0.2  # s
