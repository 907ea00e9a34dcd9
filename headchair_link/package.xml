<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>headchair_link</name>
  <version>0.1.0</version>
  <description>Authenticated relay between the camera computer and the chair computer: HMAC-SHA256 signed frames, replay window, pairing key.</description>
  <maintainer email="dev@headchair.invalid">headchair developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>headchair_common</exec_depend>
  <exec_depend>headchair_control</exec_depend>
  <exec_depend>headchair_msgs</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
