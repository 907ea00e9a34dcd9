# State of the wheelchair base as measured by the chair (or its simulator).

uint8 LINK_DISCONNECTED=0
uint8 LINK_CONNECTING=1
uint8 LINK_CONNECTED=2
uint8 LINK_SIMULATED=3

uint32 FAULT_NONE=0
uint32 FAULT_CMD_TIMEOUT=1      # no fresh command: the chair holds zero
uint32 FAULT_LINK=2             # serial link lost or erroring
uint32 FAULT_PROTOCOL=4         # malformed frames, CRC errors or sequence gaps seen recently
uint32 FAULT_MOTOR=8            # chair-side motor or controller fault
uint32 FAULT_ESTOP=16           # chair-side emergency stop engaged
uint32 FAULT_VERSION=32         # protocol version handshake failed
uint32 FAULT_NOT_ARMED=64       # holding zero: the gate is not ACTIVE, its heartbeat is stale, or it
                                # became ACTIVE before this link was last (re)established or faulted

std_msgs/Header header
float64 linear_velocity         # measured u (m/s)
float64 angular_velocity        # measured omega (rad/s), > 0 turning left
uint8 link_state
uint32 fault_flags
