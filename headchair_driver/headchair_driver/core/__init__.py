"""Pure-Python core of headchair_driver: serial protocol, host-side link logic, command guard.

No rclpy and no I/O here: the serial worker and the ROS node wire these to a port and topics.
"""
from headchair_driver.core.command_guard import CommandGuard, GuardConfig, GuardOutput
from headchair_driver.core.errors import ProtocolError
from headchair_driver.core.framing import (Frame, FrameParser, ParserStats, SequenceTracker, crc16,
                                           encode_frame)
from headchair_driver.core.host_link import HostLink, LinkSnapshot, LinkState, LinkTiming
from headchair_driver.core.messages import (CHAIR_TO_HOST, HOST_TO_CHAIR, PROTOCOL_MAJOR,
                                            PROTOCOL_MINOR, CmdVel, Fault, FrameType, Heartbeat,
                                            Hello, HelloAck, Message, Status, Telemetry, decode,
                                            encode)
from headchair_driver.core.odometry import Odometry

__all__ = ['CHAIR_TO_HOST', 'HOST_TO_CHAIR', 'PROTOCOL_MAJOR', 'PROTOCOL_MINOR', 'CmdVel',
           'CommandGuard', 'Fault', 'Frame', 'FrameParser', 'FrameType', 'GuardConfig',
           'GuardOutput', 'Heartbeat', 'Hello', 'HelloAck', 'HostLink', 'LinkSnapshot', 'LinkState',
           'LinkTiming', 'Message', 'Odometry', 'ParserStats', 'ProtocolError', 'SequenceTracker',
           'Status', 'Telemetry', 'crc16', 'decode', 'encode', 'encode_frame']
