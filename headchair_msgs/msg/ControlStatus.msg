# State of the safety gate and of the command sent to the chair.

uint8 STATE_UNCALIBRATED=0   # no neutral pose yet: no motion
uint8 STATE_DISABLED=1       # calibrated, not enabled: no motion
uint8 STATE_WAIT_NEUTRAL=2   # enabled, waiting for the head to come back near neutral
uint8 STATE_ACTIVE=3         # motion follows the head
uint8 STATE_STOPPING=4       # fault: ramping the command to zero
uint8 STATE_ESTOP=5          # emergency stop: zero, disabled until enabled again

std_msgs/Header header
uint8 state
bool calibrated
bool enabled
bool estop
string reason                          # why the gate is in this state
builtin_interfaces/Time source_stamp   # camera-frame stamp behind the latest command (zero if none)
float64 linear_velocity                # commanded u (m/s)
float64 angular_velocity               # commanded omega (rad/s)
builtin_interfaces/Time active_since   # when the gate last entered ACTIVE (zero while not ACTIVE)
uint32 activation                      # counts entries into ACTIVE since the gate started
