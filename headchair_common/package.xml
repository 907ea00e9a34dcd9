<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>headchair_common</name>
  <version>0.1.0</version>
  <description>ROS plumbing shared by every headchair package: process life (rclpy start-up, spinning, signal shutdown), parameter descriptors, the QoS of every contract topic, stamp conversion.</description>
  <maintainer email="dev@headchair.invalid">headchair developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>builtin_interfaces</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
