<?xml version="1.0"?>
<?xml-model href="http://download.ros.org/schema/package_format3.xsd" schematypens="http://www.w3.org/2001/XMLSchema"?>
<package format="3">
  <name>rins_common</name>
  <version>0.1.0</version>
  <description>Foundations of rins, ROS-free except the parameter helper ros_params: units, WGS-84 Earth model, rotations, configuration keys and the scenario schema with the built-in scenarios.</description>
  <maintainer email="rins-dev@example.com">rins developers</maintainer>
  <license>Apache-2.0</license>

  <exec_depend>python3-numpy</exec_depend>
  <exec_depend>python3-scipy</exec_depend>
  <exec_depend>python3-yaml</exec_depend>
  <!-- only rins_common/ros_params.py (the nodes' parameter helper) uses these -->
  <exec_depend>rclpy</exec_depend>
  <exec_depend>rcl_interfaces</exec_depend>
  <exec_depend>rosgraph_msgs</exec_depend>
  <!-- only rins_common/ros_tf.py (the /tf message builder) uses these -->
  <exec_depend>geometry_msgs</exec_depend>
  <exec_depend>tf2_msgs</exec_depend>

  <test_depend>python3-pytest</test_depend>

  <export>
    <build_type>ament_python</build_type>
  </export>
</package>
