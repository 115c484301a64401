<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rins_tools</name>
  <version>0.1.0</version>
  <description>Tools of rins: the ./rins command line, the orchestrator of a run, the MCAP recorder and player, the batch engine and the reports.</description>
  <maintainer email="rins-dev@example.com">rins developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>ament_index_python</exec_depend>
  <exec_depend>rclpy</exec_depend>
  <exec_depend>std_msgs</exec_depend>
  <exec_depend>sensor_msgs</exec_depend>
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>nav_msgs</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <exec_depend>diagnostic_msgs</exec_depend>
  <exec_depend>rins_msgs</exec_depend>
  <exec_depend>rins_common</exec_depend>
  <exec_depend>rins_analytic</exec_depend>
  <exec_depend>rins_kinematics</exec_depend>
  <exec_depend>rins_turntable</exec_depend>
  <exec_depend>rins_imu_sim</exec_depend>
  <exec_depend>rins_ins</exec_depend>
  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <exec_depend>python3-matplotlib</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
