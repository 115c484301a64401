<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rins_ins</name>
  <version>0.1.0</version>
  <description>Strapdown navigation of the rotational INS: un-rotation by the gimbal angles, WGS-84 strapdown mechanisation, stream synchronisation, and the INS node publishing fix, odometry and navigation error.</description>
  <maintainer email="rins-dev@example.com">rins developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>
  <exec_depend>rins_msgs</exec_depend>
  <exec_depend>rins_common</exec_depend>
  <exec_depend>python3-numpy</exec_depend>

  <test_depend>python3-pytest</test_depend>
  <!-- the tests drive the INS with exact truth increments of a known motion -->
  <test_depend>rins_kinematics</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
