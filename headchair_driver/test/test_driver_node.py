"""driver_node with no chair: it reports the missing port and never claims a velocity."""
import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Twist
from headchair_msgs.msg import ChairState
from rclpy.parameter import Parameter

from headchair_common.qos import command_qos
from headchair_driver.driver_node import DriverNode


def test_missing_port_is_reported_and_velocity_is_unknown(spinner, collector_factory, tmp_path):
    """No device: LINK_DISCONNECTED + FAULT_LINK with NaN velocities, diagnostics ERROR.

    The diagnostics name the port; /cmd_vel (even NaN) is accepted without a crash.
    """
    port = str(tmp_path / 'ttyNOPE')
    node = spinner.add(DriverNode(context=spinner.context,
                                  parameter_overrides=[Parameter('port', value=port)]))
    states, diags = collector_factory(), collector_factory()
    node.create_subscription(ChairState, '/headchair/chair_state', states, 10)
    node.create_subscription(DiagnosticArray, '/diagnostics', diags, 10)
    pub = node.create_publisher(Twist, '/cmd_vel', command_qos())
    bad = Twist()
    bad.linear.x = math.nan
    pub.publish(bad)
    assert spinner.spin_until(lambda: len(states) >= 3 and len(diags) >= 1, 5.0)
    s = states.last
    assert s.link_state == ChairState.LINK_DISCONNECTED
    assert s.fault_flags & ChairState.FAULT_LINK
    assert math.isnan(s.linear_velocity) and math.isnan(s.angular_velocity)
    st = diags.last.status[0]
    assert st.level == DiagnosticStatus.ERROR and st.hardware_id == port
    assert 'cannot open' in st.message and port in st.message
