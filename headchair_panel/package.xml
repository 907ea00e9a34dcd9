<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>headchair_panel</name>
  <version>0.1.0</version>
  <description>How people drive the chair: the caregiver's web panel and the user's hands-free arm/disarm gesture.</description>
  <maintainer email="dev@headchair.invalid">headchair developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>headchair_common</exec_depend>
  <exec_depend>headchair_control</exec_depend>
  <exec_depend>headchair_msgs</exec_depend>
  <exec_depend>headchair_vision</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>std_srvs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-opencv</exec_depend>
  <exec_depend>python3-aiohttp</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <test_depend>python3-selenium-pip</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
